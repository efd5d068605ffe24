//! `hexskin grasp --object NAME|FILE.toml`: the whole-body hug grasp of 001 §6 in the
//! co-simulation. The robot (`hrp2-upper`) first explores its sensory-motor map (001 §4.3) in a
//! world without the object, then a pat on the shoulder launches the grasp state machine
//! (001 Figure 15, Table 4 defaults in `scenarios/configs/grasp/machine.toml`), which the skin's
//! events and samples drive through the emulated network (`control_loop`).
//!
//! `NAME` is one of the shipped scenarios in `scenarios/configs/grasp/` (`trash-bin`,
//! `sponge-rock`, `moving-box`, `paper-lid`, `computer-box`, `human`, `none`, `wrist-touch`,
//! `pain-push`); anything ending in `.toml` is a file. `--poses POSES.toml` grasps with the key
//! poses of that file (as `hexskin teach-poses --out` writes them) instead of the machine file's.

use std::path::PathBuf;

use serde_json::json;

use adapters::outputs::Outputs;
use adapters::remote;
use apps::grasp::{grasp_robot, load_poses_file, outcome_str};
use engine::grasp::{grasp_setup, robot_model, run_grasp};
use engine::observe::ObservationSink;

use crate::{CliError, Common, Output};

/// The shipped grasp scenarios, by name.
pub const OBJECTS: [&str; 9] = [
    "trash-bin",
    "sponge-rock",
    "moving-box",
    "paper-lid",
    "computer-box",
    "human",
    "none",
    "wrist-touch",
    "pain-push",
];

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// A shipped object scenario (trash-bin, sponge-rock, moving-box, paper-lid, computer-box,
    /// human, none, wrist-touch, pain-push) or a scenario file (`*.toml`).
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub object: String,
    /// Key poses to grasp with instead of the machine file's (a `[key_poses]` table, e.g. from
    /// `hexskin teach-poses --out`); poses the file does not name keep the machine file's.
    #[arg(long, value_name = "POSES.toml")]
    pub poses: Option<PathBuf>,
    /// Start from what the robot learnt in an earlier exploration (`hexskin explore --save
    /// BODY.json`: activity matrix, tree, map, baselines) instead of exploring alone first.
    #[arg(long, value_name = "BODY.json")]
    pub explored: Option<PathBuf>,
    /// Record every raw packet, event, state change and the world's ground truth to MCAP.
    #[arg(long, value_name = "OUT.mcap")]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub robot_side: crate::cmd::RobotSideArgs,
    #[command(flatten)]
    pub bus: adapters::bus::BusArgs,
}

/// Directory of the shipped grasp scenarios.
pub fn configs_dir() -> Result<PathBuf, CliError> {
    Ok(crate::data::data_dir()?.join("configs/grasp"))
}

/// The scenario file `--object` names.
pub fn scenario_path(object: &str) -> Result<PathBuf, CliError> {
    if object.to_ascii_lowercase().ends_with(".toml") {
        return Ok(PathBuf::from(object));
    }
    if OBJECTS.contains(&object) {
        return Ok(configs_dir()?.join(format!("{object}.toml")));
    }
    Err(CliError::input(format!(
        "--object {object}: not a shipped object ({}) nor a .toml file",
        OBJECTS.join(", ")
    )))
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    let path = scenario_path(&args.object)?;
    let mut loaded = engine::scenario::load(&path)?;
    if let Some(p) = &args.poses {
        loaded.poses_file = Some(load_poses_file(p)?);
    }
    if let Some(ep) = &args.robot_side.world {
        return run_remote(args, common, &loaded, ep);
    }
    let robot = match loaded.file.robot.as_ref().and_then(|r| r.builtin.clone()) {
        Some(r) => r,
        None => "robot".into(),
    };
    let mut fan = Outputs::open(args.record.as_deref(), &args.bus, &robot)?;
    let wall = std::time::Instant::now();
    let cal = crate::cmd::calibrate::load_opt(args.robot_side.calibration.as_deref())?;
    let r = run_grasp(
        &loaded,
        common.seed,
        &mut fan,
        cal.as_ref(),
        args.explored.as_deref(),
    )?;
    fan.finish()?;
    drop(fan);
    let name = loaded
        .file
        .name
        .clone()
        .unwrap_or_else(|| path.display().to_string());
    let report = json!({
        "scenario": name,
        "outcome": outcome_str(r.outcome),
        "reason": r.reason,
        "states": r.states,
        "max_cell_force_n": r.max_cell_force_n,
        "max_link_force_n": r.max_link_force_n,
        "max_external_torque_nm": r.max_external_torque_nm,
        "time_to_hold_s": r.time_to_hold_s,
        "object_displacement_m": r.object_displacement_m,
        "object": r.object,
        "damage_bound_n": r.damage_bound_n,
        "cell_damage_ok": r.cell_damage_ok,
        "link_damage_ok": r.link_damage_ok,
        "damage_ok": r.damage_ok,
        "safe_path_rad": r.safe_path_rad,
        "safe_min_speed_rad_s": r.safe_min_speed_rad_s,
        "sim_time_s": r.sim_time_s,
        "explore_time_s": r.explore_time_s,
        "cells": r.cells,
        "area_cells": r.area_cells,
        "expect": loaded.file.grasp.as_ref().and_then(|g| g.expect.clone()),
        "wall_time_s": wall.elapsed().as_secs_f64(),
        "recorded": args.record.as_ref().map(|p| p.display().to_string()),
        "poses_file": args.poses.as_ref().map(|p| p.display().to_string()),
        "explored": args.explored.as_ref().map(|p| p.display().to_string()),
        "seed": common.seed,
    });
    let mut human = format!(
        "{name}: {} ({})\nstates: {}\nlargest cell force {:.2} N, largest link contact {:.2} N (damage bound {:.1} N: {}); largest external joint torque {:.2} N·m\n",
        outcome_str(r.outcome),
        r.reason,
        r.states
            .iter()
            .map(|s| format!("{}@{:.2}s", s.state, s.t))
            .collect::<Vec<_>>()
            .join(" → "),
        r.max_cell_force_n,
        r.max_link_force_n,
        r.damage_bound_n,
        if r.damage_ok { "ok" } else { "EXCEEDED" },
        r.max_external_torque_nm,
    );
    if let Some(t) = r.time_to_hold_s {
        human.push_str(&format!("held {t:.2} s after the launch\n"));
    }
    if let Some(d) = r.object_displacement_m {
        human.push_str(&format!(
            "{} moved {:.3} m\n",
            r.object.as_deref().unwrap_or("object"),
            d
        ));
    }
    Ok(Output {
        json: report,
        human,
    })
}

/// `--world EP`: the robot side only, against a world served by another process. The report
/// holds what the robot knows (no ground truth: the world's process reports that).
fn run_remote(
    args: &Args,
    common: &Common,
    loaded: &engine::scenario::Loaded,
    endpoint: &str,
) -> Result<Output, CliError> {
    args.bus.check_unused()?;
    let robot = robot_model(loaded)?.name;
    let mut link = remote::connect(
        endpoint,
        &robot,
        args.bus.encoding,
        args.robot_side.world_timeout,
    )?;
    let run = |link: &mut remote::ZenohLink| {
        let cal = crate::cmd::calibrate::load_opt(args.robot_side.calibration.as_deref())?;
        let setup = grasp_setup(loaded, common.seed, cal.as_ref(), args.explored.as_deref())?;
        grasp_robot(link, setup)
    };
    // the world hears `end` whatever happened here, so it does not wait for a controller gone
    let side = run(&mut link);
    let served = link.end();
    let side = side?;
    let served = served.map_err(|e| CliError::runtime(format!("robot link: {e}")))?;
    let json = json!({
        "outcome": outcome_str(side.outcome),
        "reason": side.reason,
        "states": side.states,
        "max_external_torque_nm": side.max_external_torque_nm,
        "time_to_hold_s": side.time_to_hold_s,
        "safe_path_rad": side.safe_path_rad,
        "safe_min_speed_rad_s": side.safe_min_speed_rad_s,
        "sim_time_s": side.end_s,
        "explore_time_s": side.explore_time_s,
        "cells": side.cells,
        "cells_silent": side.cells_silent,
        "area_cells": side.area_cells,
        "world": endpoint,
        "served": served,
        "seed": common.seed,
    });
    let human = format!(
        "{}: {} ({}) against the world at {endpoint}\n",
        args.object,
        outcome_str(side.outcome),
        side.reason
    );
    Ok(Output { json, human })
}
