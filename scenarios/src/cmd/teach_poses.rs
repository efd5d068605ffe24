//! `hexskin teach-poses FILE.toml [--out POSES.toml]`: key poses taught kinesthetically by
//! proximity guidance (001 §5.3, §6.2) in a scripted teaching scenario ([`engine::keypose_teach`]).
//! Writes the taught poses in the `[key_poses]` format of `scenarios/configs/grasp/machine.toml`
//! (atomically: a temporary file, then a rename); `--json` reports per pose the taught joint
//! vector, the teacher's target, the error (max and rms, rad) and the time it took.

use std::path::PathBuf;

use serde_json::json;

use crate::{CliError, Common, Output};
use engine::keypose_teach::{load_teach, poses_toml, run_teach};
use files::config;

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The teaching scenario (default: the shipped `grasp/teach/teach_poses.toml`).
    #[arg(value_name = "FILE.toml")]
    pub file: Option<PathBuf>,
    /// Write the taught poses here (`[key_poses]`, as in machine.toml).
    #[arg(long, value_name = "POSES.toml")]
    pub out: Option<PathBuf>,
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
    let wall = std::time::Instant::now();
    let r = run_teach(&l, common.seed)?;
    let robot = engine::grasp::robot_model(&l.control)?;
    let text = poses_toml(&r, &robot, &file.display().to_string(), common.seed);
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
