//! `hexskin teach-poses FILE.toml [--out POSES.toml]`: key poses taught kinesthetically by
//! proximity guidance (001 §5.3, §6.2) in a scripted teaching scenario ([`engine::keypose_teach`]).
//! Writes the taught poses in the `[key_poses]` format of `scenarios/configs/grasp/machine.toml`
//! (atomically: a temporary file, then a rename); `--json` reports per pose the taught joint
//! vector, the teacher's target, the error (max and rms, rad) and the time it took.

use std::path::PathBuf;

use serde_json::json;

use crate::{CliError, Common, Output};
use adapters::outputs::Outputs;
use adapters::remote;
use engine::keypose_teach::{LoadedTeach, load_teach, poses_toml, run_teach, teach_setup};
use engine::observe::ObservationSink;
use files::config;

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The teaching scenario (default: the shipped `grasp/teach/teach_poses.toml`).
    #[arg(value_name = "FILE.toml")]
    pub file: Option<PathBuf>,
    /// Write the taught poses here (`[key_poses]`, as in machine.toml).
    #[arg(long, value_name = "POSES.toml")]
    pub out: Option<PathBuf>,
    /// Record the teaching run (the scene: packets, events, the robot's states, ground truth).
    #[arg(long, value_name = "OUT.mcap")]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub robot_side: crate::cmd::RobotSideArgs,
    #[command(flatten)]
    pub bus: adapters::bus::BusArgs,
}

/// The shipped teaching scenario.
pub fn shipped_file() -> Result<PathBuf, CliError> {
    Ok(crate::data::data_dir()?.join("configs/grasp/teach/teach_poses.toml"))
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    let file = match &args.file {
        Some(f) => f.clone(),
        None => shipped_file()?,
    };
    let l = load_teach(&file)?;
    let cal = crate::cmd::calibrate::load_opt(args.robot_side.calibration.as_deref())?;
    if let Some(ep) = &args.robot_side.world {
        return run_remote(args, common, &l, &file, cal.as_ref(), ep);
    }
    let wall = std::time::Instant::now();
    let robot = engine::grasp::robot_model(&l.control)?;
    let r = {
        let mut fan = Outputs::open(args.record.as_deref(), &args.bus, &robot.name)?;
        let r = run_teach(&l, common.seed, cal.as_ref(), &mut fan);
        fan.finish()?;
        r?
    };
    let taught: Vec<(String, Vec<f64>)> = r
        .poses
        .iter()
        .map(|p| (p.name.clone(), p.taught_rad.clone()))
        .collect();
    let text = poses_toml(&taught, &robot, &file.display().to_string(), common.seed);
    if let Some(out) = &args.out {
        config::write_atomic(out, text.as_bytes())?;
    }
    let name = l
        .control
        .file
        .name
        .clone()
        .unwrap_or_else(|| file.display().to_string());
    let report = json!({
        "scenario": name,
        "poses": r.poses,
        "max_arm_force_n": r.max_arm_force_n,
        "max_pat_force_n": r.max_pat_force_n,
        "min_fingertip_clearance_m": r.min_fingertip_clearance_m,
        "max_omega_rad_s": r.max_omega_rad_s,
        "explore_time_s": r.explore_time_s,
        "explore_poses": r.explore_poses,
        "teach_time_s": r.teach_time_s,
        "cells": r.cells,
        "pat_cells": r.pat_cells,
        "lead_cells": r.lead_cells,
        "out": args.out.as_ref().map(|p| p.display().to_string()),
        "recorded": args.record.as_ref().map(|p| p.display().to_string()),
        "wall_time_s": wall.elapsed().as_secs_f64(),
        "seed": common.seed,
    });
    let mut human = format!(
        "{name}: {} poses taught by proximity guidance\n",
        r.poses.len()
    );
    for p in &r.poses {
        human.push_str(&format!(
            "  {:7} error max {:.3} rad, rms {:.3} rad, {:.1} s{}\n",
            p.name,
            p.error_max_rad,
            p.error_rms_rad,
            p.time_s,
            if p.teacher_gave_up {
                " (teacher gave up)"
            } else {
                ""
            }
        ));
    }
    human.push_str(&format!(
        "largest force on the arms {:.3} N; closest fingertip {:.1} mm\n",
        r.max_arm_force_n,
        r.min_fingertip_clearance_m * 1000.0
    ));
    if args.out.is_none() {
        human.push_str(&text);
    }
    Ok(Output {
        json: report,
        human,
    })
}

/// `--world EP`: the robot side only, taught by the person of a world served by another process
/// (`hexskin run FILE --serve-robot`). The report holds what the robot knows: the poses it stored
/// and when; the teacher's ground truth is in the world's report.
fn run_remote(
    args: &Args,
    common: &Common,
    l: &LoadedTeach,
    file: &std::path::Path,
    cal: Option<&robot::SkinCalibration>,
    endpoint: &str,
) -> Result<Output, CliError> {
    args.bus.check_unused()?;
    let setup = teach_setup(l, common.seed, cal)?;
    let mut link = remote::connect(
        endpoint,
        &setup.robot.name,
        args.bus.encoding,
        args.robot_side.world_timeout,
    )?;
    // the world hears `end` whatever happened here, so it does not wait for a controller gone
    let side = apps::teach_poses::teach_poses(&mut link, &setup.me, &setup.cal);
    let served = link.end();
    let taught = side?;
    let served = served.map_err(|e| CliError::runtime(format!("robot link: {e}")))?;
    let named: Vec<(String, Vec<f64>)> = l
        .teach
        .poses
        .iter()
        .cloned()
        .zip(taught.stored.iter().map(|(_, q)| q.clone()))
        .collect();
    let text = poses_toml(
        &named,
        &setup.robot,
        &file.display().to_string(),
        common.seed,
    );
    if let Some(out) = &args.out {
        config::write_atomic(out, text.as_bytes())?;
    }
    let poses: Vec<serde_json::Value> = named
        .iter()
        .zip(&taught.stored)
        .map(|((name, q), (at, _))| json!({"name": name, "taught_rad": q, "stored_at_s": at}))
        .collect();
    let json = json!({
        "poses": poses,
        "max_omega_rad_s": taught.max_omega_rad_s,
        "explore_time_s": taught.explore_time_s,
        "teach_time_s": taught.end_s - taught.start_s,
        "out": args.out.as_ref().map(|p| p.display().to_string()),
        "world": endpoint,
        "served": served,
        "seed": common.seed,
    });
    let mut human = format!(
        "{}: {} poses taught against the world at {endpoint}\n",
        file.display(),
        named.len()
    );
    if args.out.is_none() {
        human.push_str(&text);
    }
    Ok(Output { json, human })
}
