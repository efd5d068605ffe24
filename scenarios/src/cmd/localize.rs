//! `hexskin localize`: touches on the `sara` arm, localized intrinsically (joint torques + base and
//! wrist F/T → momentum observer → line of action, 000 eq. 1–11) and by a skin on the same arm.
//!
//! `hexskin localize [--touches N | --touches-file FILE.json] [--moving] [--contacts 1|2] [--json]
//! [--trajectories DIR]`. Random touches land anywhere on the arm (force 0.3–30 N log-uniform,
//! within 30° of the inward normal, 0.5 s each); a touches file is a JSON list of
//! `{"link", "p", "f", "t0", "duration_s"}` (base frame, `p` projected onto the link's surface,
//! equal `t0` = simultaneous). Both methods see the same touches. `--json` prints
//! `{touches, methods: {skin: M, intrinsic: M}}` (see `estimator::intrinsic::experiment::MethodReport`).
//! `--trajectories DIR` writes the intrinsic contact estimates as touch trajectory files
//! (docs/ARCHITECTURE.md, "Files a user writes"), `DIR/touch_000.json`, ….
//!
//! `--zenoh` (the bus flags of `hexskin run`) publishes, and `--record FILE.mcap` records, the
//! contact estimates of both methods (`hexskin/sara/estimator/contacts`, MCAP channel
//! `/estimator/contacts`, one [`ContactEstimates`] per method and instant, `method` = `intrinsic`
//! or `skin`) and the arm's ground truth (`…/world/state`, `/world/state` + `/tf`, 50 Hz). The
//! 8 kHz intrinsic stream and the 250 Hz skin stream are decimated to `--publish-rate` (default
//! 100 Hz) while a method sees a contact, plus one message whenever the set of touched links
//! changes (an empty list: the contact is gone). Times are simulated.

use std::path::{Path, PathBuf};

use body::builtin::sara::{FtSensorFrames, sara};
use body::skin::default_skin;
use estimator::intrinsic::SensorLayout;
use estimator::intrinsic::TouchSensing;
use estimator::intrinsic::experiment::{
    ExperimentConfig, MethodReport, Motion, RandomTouches, Report, Touch, TouchWorld,
    random_touches,
};
use serde_json::json;

use crate::{CliError, Common, Output, progress};
use adapters::outputs::Outputs;
use engine::localize::LocalizeWorld;
use engine::observe::ObservationSink;
use files::config;

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Number of random touches (default 100 when no file is given).
    #[arg(long, conflicts_with = "touches_file")]
    pub touches: Option<usize>,
    /// Press virtual buttons F1–F4 and a slider on the arm instead (000 Fig. 4), driven by the
    /// intrinsic estimates; the report gains `buttons` (press accuracy, slider level error).
    #[arg(long, conflicts_with_all = ["touches", "touches_file", "moving", "contacts"])]
    pub buttons: bool,
    /// A JSON list of touches {link, p, f, t0, duration_s} instead of random ones.
    #[arg(long)]
    pub touches_file: Option<PathBuf>,
    /// Move every joint along a sine while touching (else the arm stands still).
    #[arg(long)]
    pub moving: bool,
    /// Random touches: 1 contact at a time, or 2 at once (one on the structure, one beyond the wrist).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub contacts: u8,
    /// The joints with a torque sensor: `sara` (000's 16 measurements: base and wrist F/T and
    /// four joint torques; the default), `all-joints` (one in every joint: 19), or a list of
    /// joints by number from 1 or by name (`2,4,6`).
    #[arg(long, value_name = "LAYOUT")]
    pub sensors: Option<String>,
    /// How far the estimator's model and the sensors stray from the simulated arm: `none` (the
    /// exact model), `typical` (the default: a calibrated arm, ±5 % masses, 5 mm centres of
    /// mass, drift, noise at 000's 0.1 N resolution) or `poor` (three times that); drawn from
    /// --seed.
    #[arg(long, value_name = "PROFILE")]
    pub model_error: Option<String>,
    /// Follow sensor drift while nothing is detected, with this time constant (s; 0: the
    /// start-up tare only; default 2).
    #[arg(long, value_name = "S")]
    pub drift_tracking_s: Option<f64>,
    /// Read the joints without a torque sensor from their motor currents: the motor's torque,
    /// with the friction in the motor and gear that no link-side sensor sees.
    #[arg(long)]
    pub motor_currents: bool,
    /// A TOML file with an `[intrinsic]` table: `sensors`, `model_error`, `drift_tracking_s`,
    /// `motor_currents` (the flags above win over it).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Untouched time after the touches (s): the false alarms of a robot at rest.
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    pub idle_s: f64,
    /// Write the intrinsic contact estimates as touch trajectory files into this directory.
    #[arg(long)]
    pub trajectories: Option<PathBuf>,
    /// Record the contact estimates of both methods and the arm's ground truth to an MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Contact estimates per second and method on the bus and in the recording (plus one at
    /// every change of the touched links).
    #[arg(long, value_name = "HZ", default_value_t = 100.0)]
    pub publish_rate: f64,
    #[command(flatten)]
    pub bus: adapters::bus::BusArgs,
}

/// `[intrinsic]` of a `--config` file.
#[derive(Debug, Clone, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct IntrinsicSection {
    sensors: Option<String>,
    model_error: Option<String>,
    drift_tracking_s: Option<f64>,
    motor_currents: Option<bool>,
}

#[derive(Debug, Clone, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    #[serde(default)]
    intrinsic: IntrinsicSection,
}

/// The intrinsic settings of the run: the flag, else the `--config` file's `[intrinsic]`, else
/// the default; a bad value in the file names its line.
struct Intrinsic {
    sensors: String,
    model_error: String,
    drift_tracking_s: f64,
    motor_currents: bool,
}

fn intrinsic_settings(args: &Args) -> Result<Intrinsic, CliError> {
    let (file, text, origin) = match &args.config {
        Some(p) => {
            let text = config::read_text(p)?;
            let origin = p.display().to_string();
            (
                config::parse_toml::<ConfigFile>(&text, &origin)?,
                text,
                origin,
            )
        }
        None => Default::default(),
    };
    let from_file = |field: &str, e: String| match &args.config {
        Some(_) => files::field_error(&text, &origin, &format!("intrinsic.{field}"), &e),
        None => CliError::input(format!("--{}: {e}", field.replace('_', "-"))),
    };
    let f = &file.intrinsic;
    let sensors = args.sensors.clone().or(f.sensors.clone());
    let model_error = args.model_error.clone().or(f.model_error.clone());
    let drift = args.drift_tracking_s.or(f.drift_tracking_s);
    let robot = sara().map_err(|e| CliError::runtime(e.to_string()))?;
    let s = Intrinsic {
        sensors: sensors.unwrap_or_else(|| "sara".into()),
        model_error: model_error.unwrap_or_else(|| "typical".into()),
        drift_tracking_s: drift.unwrap_or(2.0),
        motor_currents: args.motor_currents || f.motor_currents.unwrap_or(false),
    };
    // a flag's bad value is the flag's error; one from the file names the file's line
    let blame = |field: &str, flag_given: bool, e: String| {
        if flag_given {
            CliError::input(format!("--{}: {e}", field.replace('_', "-")))
        } else {
            from_file(field, e)
        }
    };
    SensorLayout::new(&robot, &FtSensorFrames::sara())
        .and_then(|l| l.with_joint_sensors(&s.sensors))
        .map_err(|e| blame("sensors", args.sensors.is_some(), e.to_string()))?;
    estimator::intrinsic::ModelError::profile(&s.model_error)
        .map_err(|e| blame("model_error", args.model_error.is_some(), e.to_string()))?;
    if !(s.drift_tracking_s.is_finite() && s.drift_tracking_s >= 0.0) {
        return Err(blame(
            "drift_tracking_s",
            args.drift_tracking_s.is_some(),
            format!("seconds >= 0, got {}", s.drift_tracking_s),
        ));
    }
    Ok(s)
}

fn load_touches(path: &Path, robot: &body::Robot) -> Result<Vec<Touch>, CliError> {
    let touches: Vec<Touch> = config::load_json(path)?;
    for (i, t) in touches.iter().enumerate() {
        if robot.link_index(&t.link).is_none() {
            return Err(CliError::input(format!(
                "{}: touch [{i}]: link `{}` does not exist on robot `{}`",
                path.display(),
                t.link,
                robot.name
            )));
        }
    }
    if touches.is_empty() {
        return Err(CliError::input(format!(
            "{}: the list of touches is empty",
            path.display()
        )));
    }
    Ok(touches)
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    let mut outputs = Outputs::open(args.record.as_deref(), &args.bus, "sara")?;
    check_rate(args.publish_rate)?;
    if outputs.is_empty() {
        return run_with_sink(args, common, None);
    }
    let out = run_with_sink(args, common, Some(&mut outputs))?;
    outputs.finish()?;
    Ok(out)
}

fn check_rate(hz: f64) -> Result<(), CliError> {
    if !(hz.is_finite() && hz > 0.0 && hz <= 8000.0) {
        return Err(CliError::input(format!(
            "--publish-rate: must be in (0, 8000] Hz, got {hz}"
        )));
    }
    Ok(())
}

/// [`run`] with the observations going to `sink` (the bus, the recorder, a test's vector; the
/// sink is not finished here). With a sink the JSON report gains
/// `published: {contacts_intrinsic, contacts_skin, world}`, the messages handed to it.
pub fn run_with_sink(
    args: &Args,
    common: &Common,
    sink: Option<&mut dyn ObservationSink>,
) -> Result<Output, CliError> {
    check_rate(args.publish_rate)?;
    if let Some(n) = args.touches {
        crate::cmd::at_most("touches", n, 100_000)?;
    }
    let robot = sara().map_err(|e| CliError::runtime(e.to_string()))?;
    let frames = FtSensorFrames::sara();
    let settings = intrinsic_settings(args)?;
    if !(args.idle_s.is_finite() && (0.0..=3600.0).contains(&args.idle_s)) {
        return Err(CliError::input(format!(
            "--idle-s: seconds in [0, 3600], got {}",
            args.idle_s
        )));
    }
    let skin = default_skin(&robot).map_err(|e| CliError::runtime(e.to_string()))?;
    let motion = if args.moving {
        Motion::sara_sines()
    } else {
        Motion::sara_rest()
    };
    let presses = if args.buttons {
        Some(crate::cmd::localize_buttons::presses(&robot, common.seed)?)
    } else {
        None
    };
    let touches = match (&args.touches_file, &presses) {
        (_, Some(p)) => p.iter().map(|(_, t)| t.clone()).collect(),
        (Some(path), None) => load_touches(path, &robot)?,
        (None, None) => {
            let n = args.touches.unwrap_or(100);
            if n == 0 {
                return Err(CliError::input("--touches must be at least 1"));
            }
            let plan = RandomTouches::new(n, args.contacts as usize);
            random_touches(&robot, &frames, &motion, &plan, common.seed)
                .map_err(|e| CliError::input(e.to_string()))?
        }
    };
    let d = settings.drift_tracking_s;
    let intrinsic = estimator::intrinsic::IntrinsicConfig {
        drift_tracking_s: (d > 0.0).then_some(d),
        ..Default::default()
    };
    let cfg = ExperimentConfig {
        intrinsic,
        record_trajectories: args.trajectories.is_some(),
        joint_sensors: settings.sensors.clone(),
        model_error: settings.model_error.clone(),
        motor_currents: settings.motor_currents,
        idle_s: args.idle_s,
        ..ExperimentConfig::default()
    };
    let bar = progress::bar(100, "localize", common.json);
    let origin = args
        .touches_file
        .as_ref()
        .map(|p| format!("{}: ", p.display()))
        .unwrap_or_default();
    let bad = |e: estimator::intrinsic::IntrinsicError| CliError::input(format!("{origin}{e}"));
    let world = TouchWorld::new(&robot, &frames, &skin, &touches, &motion, &cfg, common.seed)
        .map_err(bad)?;
    // what the robot knows of itself: its model and sensors, its skin's layout
    let sensing = TouchSensing::new(world.robot_model(), &skin, &cfg).map_err(bad)?;
    let mut line = LocalizeWorld::new(world, &robot, sink.map(|s| (s, args.publish_rate)))?
        .with_progress({
            let bar = bar.clone();
            move |d, n| bar.set_position((100 * d / n.max(1)) as u64)
        });
    let plan = apps::localize::LocalizePlan {
        sensing,
        skin_every: estimator::intrinsic::experiment::skin_every(&cfg),
        panel: match &presses {
            Some(_) => Some(crate::cmd::localize_buttons::panel()?),
            None => None,
        },
        ticks: line.ticks(),
    };
    let run = apps::localize::run(&mut line, plan).map_err(|e| CliError::runtime(e.to_string()))?;
    let outcome = line.finish()?;
    let mut result = outcome.result;
    result.trajectories = run.trajectories;
    let published = outcome.published;
    bar.finish_and_clear();
    if let Some(dir) = &args.trajectories {
        std::fs::create_dir_all(dir).map_err(|e| {
            CliError::runtime(format!("{}: cannot create directory: {e}", dir.display()))
        })?;
        for (i, t) in result.trajectories.iter().enumerate() {
            let path = dir.join(format!("touch_{i:03}.json"));
            let text =
                serde_json::to_vec_pretty(t).map_err(|e| CliError::runtime(e.to_string()))?;
            config::write_atomic(&path, &text)?;
        }
    }
    let mut json =
        serde_json::to_value(&result.report).map_err(|e| CliError::runtime(e.to_string()))?;
    let mut human_text = human(&result.report, args, result.trajectories.len());
    if let Some(p) = &presses {
        let b = crate::cmd::localize_buttons::score(p, &run.button_events);
        human_text.push_str(&format!(
            "\nbuttons: {} of {} presses on the right button ({} on another, {} missed); \
             slider level errors {:?}; {} of {} presses where no button is pressed one\n",
            b.correct,
            b.button_presses,
            b.wrong_button,
            b.missed,
            b.slider_level_errors
                .iter()
                .map(|e| e.map(|x| (x * 1000.0).round() / 1000.0))
                .collect::<Vec<_>>(),
            b.false_presses,
            b.presses_where_no_button_is
        ));
        json["buttons"] = serde_json::to_value(&b).map_err(|e| CliError::runtime(e.to_string()))?;
    }
    if let Some(published) = published {
        json["published"] = json!({
            "contacts_intrinsic": published.contacts[0],
            "contacts_skin": published.contacts[1],
            "world": published.world,
        });
    }
    Ok(Output {
        json,
        human: human_text,
    })
}

fn mm(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.1}"))
}

fn pct(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{:.0} %", 100.0 * x))
}

fn human(r: &Report, args: &Args, trajectories: usize) -> String {
    let mut s = format!(
        "{} touches on sara ({}), skin vs intrinsic sense of touch (sensors {}: {} measurements; model error {})\n\n",
        r.touches,
        if args.moving { "moving" } else { "at rest" },
        r.sensors,
        r.measurements,
        r.model_error
    );
    s += "method     detected  misplaced  loc p50/p95 mm  force p50/p95 N  latency ms  false/min\n";
    for (name, m) in [
        ("skin", &r.methods.skin),
        ("intrinsic", &r.methods.intrinsic),
    ] {
        s += &format!(
            "{name:<10} {:>8}  {:>9}  {:>6} / {:<6}  {:>6} / {:<6}  {:>6}  {:>9}\n",
            pct(m.detection_rate),
            pct(m.false_localization_rate),
            mm(m.loc_err_mm.p50),
            mm(m.loc_err_mm.p95),
            mm(m.force_err_n.p50),
            mm(m.force_err_n.p95),
            mm(m.latency_ms),
            mm(m.false_alarms_per_min)
        );
    }
    s += "\nby force    skin: detected, loc p95 mm | intrinsic: detected, loc p95 mm\n";
    let bins = |m: &MethodReport| m.by_force.clone();
    for (a, b) in bins(&r.methods.skin)
        .iter()
        .zip(bins(&r.methods.intrinsic).iter())
    {
        let range = match a.hi_n {
            Some(h) => format!("{}–{} N", a.lo_n, h),
            None => format!("> {} N", a.lo_n),
        };
        s += &format!(
            "{range:<11} ({:>3})  {:>6}, {:>6} | {:>6}, {:>6}\n",
            a.touches,
            pct(a.detection_rate),
            mm(a.loc_err_mm.p95),
            pct(b.detection_rate),
            mm(b.loc_err_mm.p95)
        );
    }
    if args.trajectories.is_some() {
        s += &format!("\n{trajectories} touch trajectories written\n");
    }
    s
}
