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
//! (SPEC §7.4), `DIR/touch_000.json`, ….

use std::path::PathBuf;

use body::builtin::sara::{FtSensorFrames, sara};
use body::skin::default_skin;
use estimator::intrinsic::experiment::{
    ExperimentConfig, MethodReport, Motion, RandomTouches, Report, Touch, random_touches,
    run_experiment_with_progress,
};

use crate::{CliError, Common, Output, config, progress};

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Number of random touches (default 100 when no file is given).
    #[arg(long, conflicts_with = "touches_file")]
    pub touches: Option<usize>,
    /// A JSON list of touches {link, p, f, t0, duration_s} instead of random ones.
    #[arg(long)]
    pub touches_file: Option<PathBuf>,
    /// Move every joint along a sine while touching (else the arm stands still).
    #[arg(long)]
    pub moving: bool,
    /// Random touches: 1 contact at a time, or 2 at once (one on the structure, one beyond the wrist).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub contacts: u8,
    /// Write the intrinsic contact estimates as touch trajectory files into this directory.
    #[arg(long)]
    pub trajectories: Option<PathBuf>,
}

fn load_touches(path: &PathBuf, robot: &body::Robot) -> Result<Vec<Touch>, CliError> {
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
    let robot = sara().map_err(|e| CliError::runtime(e.to_string()))?;
    let frames = FtSensorFrames::sara();
    let skin = default_skin(&robot).map_err(|e| CliError::runtime(e.to_string()))?;
    let motion = if args.moving {
        Motion::sara_sines()
    } else {
        Motion::sara_rest()
    };
    let touches = match &args.touches_file {
        Some(path) => load_touches(path, &robot)?,
        None => {
            let n = args.touches.unwrap_or(100);
            if n == 0 {
                return Err(CliError::input("--touches must be at least 1"));
            }
            let plan = RandomTouches::new(n, args.contacts as usize);
            random_touches(&robot, &frames, &motion, &plan, common.seed)
                .map_err(|e| CliError::input(e.to_string()))?
        }
    };
    let cfg = ExperimentConfig {
        record_trajectories: args.trajectories.is_some(),
        ..ExperimentConfig::default()
    };
    let bar = progress::bar(100, "localize", common.json);
    let origin = args
        .touches_file
        .as_ref()
        .map(|p| format!("{}: ", p.display()))
        .unwrap_or_default();
    let result = run_experiment_with_progress(
        &robot,
        &frames,
        &skin,
        &touches,
        &motion,
        &cfg,
        common.seed,
        &mut |d, n| bar.set_position((100 * d / n.max(1)) as u64),
    )
    .map_err(|e| CliError::input(format!("{origin}{e}")))?;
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
    let json =
        serde_json::to_value(&result.report).map_err(|e| CliError::runtime(e.to_string()))?;
    Ok(Output {
        json,
        human: human(&result.report, args, result.trajectories.len()),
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
        "{} touches on sara ({}), skin vs intrinsic sense of touch\n\n",
        r.touches,
        if args.moving { "moving" } else { "at rest" }
    );
    s += "method     detected  loc p50/p95 mm  force p50/p95 N  latency ms\n";
    for (name, m) in [
        ("skin", &r.methods.skin),
        ("intrinsic", &r.methods.intrinsic),
    ] {
        s += &format!(
            "{name:<10} {:>8}  {:>6} / {:<6}  {:>6} / {:<6}  {:>6}\n",
            pct(m.detection_rate),
            mm(m.loc_err_mm.p50),
            mm(m.loc_err_mm.p95),
            mm(m.force_err_n.p50),
            mm(m.force_err_n.p95),
            mm(m.latency_ms)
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
