//! `hexskin buttons FILE.toml`: virtual buttons and sliders on the skin (seed 000, "Virtual
//! buttons and applications"): a scripted finger teaches shapes, presses F1–F4, sweeps a slider,
//! holds direction arrows and drags a button; the report lists every activation and checks the
//! scenario's probes. Button events go on the bus (`hexskin/<robot>/buttons/<name>`) and into the
//! MCAP recording (`/buttons`).

use std::path::PathBuf;

use serde_json::json;

use engine::buttons::run_buttons;

use adapters::outputs::Outputs;
use engine::observe::ObservationSink;

use crate::{CliError, Common, Output};

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The buttons scenario file (see `scenarios/configs/buttons/`).
    pub file: PathBuf,
    /// Record every raw packet, event, state change and button event to MCAP.
    #[arg(long, value_name = "OUT.mcap")]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub robot_side: crate::cmd::RobotSideArgs,
    #[command(flatten)]
    pub bus: adapters::bus::BusArgs,
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    let loaded = engine::scenario::load(&args.file)?;
    let robot = loaded
        .file
        .robot
        .as_ref()
        .and_then(|r| r.builtin.clone())
        .unwrap_or_else(|| "robot".into());
    let cal = crate::cmd::calibrate::load_opt(args.robot_side.calibration.as_deref())?;
    let r = match &args.robot_side.world {
        Some(ep) => {
            let name = engine::grasp::robot_model(&loaded)?.name;
            let mut link = adapters::remote::connect(
                ep,
                &name,
                args.bus.encoding,
                args.robot_side.world_timeout,
            )?;
            let r =
                engine::buttons::run_buttons_remote(&loaded, common.seed, &mut link, cal.as_ref())?;
            link.end()
                .map_err(|e| CliError::runtime(format!("robot link: {e}")))?;
            r
        }
        None => {
            let mut fan = Outputs::open(args.record.as_deref(), &args.bus, &robot)?;
            let r = run_buttons(&loaded, common.seed, &mut fan, cal.as_ref())?;
            fan.finish()?;
            r
        }
    };
    let name = loaded
        .file
        .name
        .clone()
        .unwrap_or_else(|| args.file.display().to_string());
    let mut human = format!("{name}: {} activations\n", r.activations.len());
    for a in &r.activations {
        if a.event != "level" {
            human.push_str(&format!("  {:7.2} s  {:<10} {}\n", a.t, a.name, a.event));
        }
    }
    for p in &r.probes {
        human.push_str(&format!(
            "probe {}: {}\n",
            p["name"].as_str().unwrap_or(""),
            if p["ok"].as_bool() == Some(true) {
                "ok"
            } else {
                "FAILED"
            }
        ));
    }
    let report = json!({
        "scenario": name,
        "activations": r.activations,
        "taught": r.taught,
        "buttons": r.buttons,
        "probes": r.probes,
        "probes_ok": r.probes_ok,
        "arrows": r.arrow_displacement_m,
        "sim_time_s": r.sim_time_s,
        "recorded": args.record.as_ref().map(|p| p.display().to_string()),
        "seed": common.seed,
    });
    Ok(Output {
        json: report,
        human,
    })
}
