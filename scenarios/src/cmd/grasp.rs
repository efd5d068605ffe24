//! `hexskin grasp --object NAME|FILE.toml [--trials N [--jitter POS_M,YAW_DEG]]`: the
//! whole-body hug grasp of 001 §6 in the co-simulation. The robot (`hrp2-upper`) first explores its
//! sensory-motor map (001 §4.3) in a world without the object, then a pat on the shoulder launches
//! the grasp state machine (001 Figure 15, Table 4 defaults in `scenarios/configs/grasp/machine.toml`),
//! which the skin's events and samples drive through the emulated network.
//!
//! `NAME` is an item of the catalogue `scenarios/configs/grasp/objects.toml` (the five objects of
//! 001 Figure 16 and a person, each value with its source, placed in the hug scene by one rule) or
//! one of the shipped scenes `none`, `wrist-touch`, `pain-push`. A `.toml` file is an object file
//! when it holds `[[object]]` or `[person]` entries in the catalogue's format (placed by the shipped
//! rule unless it has its own `[placement]`), else a scenario file. `--trials N` runs N
//! independent grasps, the item shifted and turned by seeded random amounts, and reports the
//! success rate. `--poses POSES.toml` grasps with the key poses of that file (as `hexskin
//! teach-poses --out` writes them) instead of the machine file's.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::json;

use adapters::outputs::Outputs;
use adapters::remote;
use apps::grasp::{grasp_robot, load_poses_file, outcome_str};
use engine::catalogue::{self, Catalogue, Jitter, Offset};
use engine::grasp::{GraspReport, Trial, grasp_setup, robot_model, run_grasp, run_trials};
use engine::observe::ObservationSink;
use engine::scenario::Loaded;

use crate::{CliError, Common, Output};

/// The shipped scenes that are not catalogue items, by name.
pub const SCENES: [&str; 3] = ["none", "wrist-touch", "pain-push"];

/// Most trials one command runs.
const MAX_TRIALS: usize = 1000;

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// A catalogue item (trash-bin, sponge-rock, moving-box, paper-lid, computer-box, human), a
    /// shipped scene (none, wrist-touch, pain-push), an object file or a scenario file (`*.toml`).
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub object: String,
    /// Run N independent grasps (trial k with seed + k, the item offset by the jitter) and report
    /// the success rate; without it one run reports as before.
    #[arg(long, value_name = "N")]
    pub trials: Option<usize>,
    /// With --trials: the item shifted by up to ±POS_M on x and y and turned by up to ±YAW_DEG
    /// about the vertical, uniformly (default 0.05,15).
    #[arg(
        long,
        value_name = "POS_M,YAW_DEG",
        requires = "trials",
        allow_hyphen_values = true
    )]
    pub jitter: Option<String>,
    /// Options of ours to switch on, beside 001's machine with Table 4 as printed: joint_torque,
    /// timeouts, contact_gain (comma-separated), all, or none; default: the scenario's
    /// `[grasp] extras` (none in the shipped scenes and the catalogue's).
    #[arg(long, value_name = "LIST")]
    pub extras: Option<String>,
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
    /// sim: the deterministic co-simulation; actors: the grasp live, its world on a thread at
    /// the wall clock and its skin as tokio tasks (docs/GRASP.md, "Live"). Not reproducible.
    #[arg(long, value_enum, default_value = "sim", conflicts_with_all = ["trials", "world"])]
    pub runtime: super::topology::Runtime,
    /// With --runtime actors: simulated seconds per wall second, in (0, 1].
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub time_scale: f64,
    #[command(flatten)]
    pub robot_side: crate::cmd::RobotSideArgs,
    #[command(flatten)]
    pub bus: adapters::bus::BusArgs,
}

/// Directory of the shipped grasp scenarios.
pub fn configs_dir() -> Result<PathBuf, CliError> {
    Ok(crate::data::data_dir()?.join("configs/grasp"))
}

/// What `--object` names: a catalogue item, or a scenario file.
enum Subject {
    Item {
        catalogue: Box<Catalogue>,
        name: String,
    },
    Scenario(PathBuf),
}

/// A `.toml` file with `[[object]]` or `[person]` at its top is an object file.
fn is_object_file(path: &Path) -> Result<bool, CliError> {
    let text = files::config::read_text(path)?;
    let table: toml::Table = files::config::parse_toml(&text, &path.display().to_string())?;
    Ok(table.contains_key("object") || table.contains_key("person"))
}

fn subject(object: &str) -> Result<Subject, CliError> {
    if SCENES.contains(&object) {
        return Ok(Subject::Scenario(
            configs_dir()?.join(format!("{object}.toml")),
        ));
    }
    let shipped = catalogue::read(&catalogue::shipped(&configs_dir()?), None)?;
    if object.to_ascii_lowercase().ends_with(".toml") {
        let path = PathBuf::from(object);
        if !is_object_file(&path)? {
            return Ok(Subject::Scenario(path));
        }
        let catalogue = catalogue::read(&path, Some(&shipped))?;
        let names = catalogue.names();
        let [name] = names.as_slice() else {
            return Err(CliError::input(format!(
                "{object}: an object file holds one item, this one {} ({})",
                names.len(),
                names.join(", ")
            )));
        };
        let name = name.clone();
        return Ok(Subject::Item {
            catalogue: Box::new(catalogue),
            name,
        });
    }
    if shipped.names().iter().any(|n| n == object) {
        return Ok(Subject::Item {
            catalogue: Box::new(shipped),
            name: object.into(),
        });
    }
    Err(CliError::input(format!(
        "--object {object}: not an item of the catalogue ({}), a shipped scene ({}) nor a .toml file",
        shipped.names().join(", "),
        SCENES.join(", ")
    )))
}

impl Subject {
    /// The scenario of one run with the item offset by `offset`, the offset applied, and the
    /// item's damage force.
    fn loaded(&self, offset: Offset) -> Result<(Loaded, Offset, Option<f64>), CliError> {
        match self {
            Subject::Item { catalogue, name } => {
                let placed = catalogue
                    .place(name, offset)?
                    .ok_or_else(|| CliError::input(format!("no item \"{name}\"")))?;
                Ok((placed.loaded, placed.offset, Some(placed.damage_force_n)))
            }
            Subject::Scenario(path) => {
                let mut l = engine::scenario::load(path)?;
                catalogue::offset_scenario(&mut l, offset)?;
                Ok((l, offset, None))
            }
        }
    }
}

/// `--extras LIST`: option names (checked against the machine file when it is read), `all`, or
/// `none`.
fn parse_extras(s: &str) -> Result<Vec<String>, CliError> {
    let names: Vec<String> = s.split(',').map(|n| n.trim().to_string()).collect();
    if names.iter().any(String::is_empty) {
        return Err(CliError::input(format!(
            "bad --extras {s}: option names separated by commas ({}), all, or none",
            control::grasp::EXTRAS.join(", ")
        )));
    }
    if names == ["none"] {
        return Ok(Vec::new());
    }
    Ok(names)
}

/// The options of ours a run switches on (`all` expanded).
fn extras_of(l: &Loaded) -> Vec<String> {
    l.file
        .grasp
        .as_ref()
        .map(|g| apps::grasp::extras_named(&g.extras))
        .unwrap_or_default()
}

/// `--jitter POS_M,YAW_DEG`: two numbers, a shift in [0, 0.5] m and a yaw in [0, 180] degrees.
fn parse_jitter(s: &str) -> Result<Jitter, CliError> {
    let bad = || {
        CliError::input(format!(
            "bad --jitter {s}: two numbers POS_M,YAW_DEG (a shift in [0, 0.5] m and a turn in [0, 180] degrees), e.g. 0.05,15"
        ))
    };
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [pos, yaw] = parts.as_slice() else {
        return Err(bad());
    };
    let (pos, yaw): (f64, f64) = (
        pos.parse().map_err(|_| bad())?,
        yaw.parse().map_err(|_| bad())?,
    );
    if !((0.0..=0.5).contains(&pos) && (0.0..=180.0).contains(&yaw)) {
        return Err(bad());
    }
    Ok(Jitter {
        shift_m: pos,
        yaw_deg: yaw,
    })
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    let subject = subject(&args.object)?;
    let poses = args.poses.as_deref().map(load_poses_file).transpose()?;
    let extras = args.extras.as_deref().map(parse_extras).transpose()?;
    let prepare = |l: &mut Loaded| {
        l.poses_file = poses.clone();
        if let (Some(e), Some(g)) = (&extras, l.file.grasp.as_mut()) {
            g.extras = e.clone();
        }
    };
    if let Some(n) = args.trials {
        return run_trials_cmd(args, common, &subject, &prepare, n);
    }
    let (mut loaded, _, damage_force_n) = subject.loaded(Offset::default())?;
    prepare(&mut loaded);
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
    let live = args.runtime == super::topology::Runtime::Actors;
    super::time_scale(args.time_scale, args.runtime)?;
    let mut live_stats = None;
    let r = if live {
        let (r, stats) = engine::grasp::run_grasp_live(
            &loaded,
            common.seed,
            args.time_scale,
            &mut fan,
            cal.as_ref(),
            args.explored.as_deref(),
        )?;
        live_stats = Some(stats);
        r
    } else {
        run_grasp(
            &loaded,
            common.seed,
            &mut fan,
            cal.as_ref(),
            args.explored.as_deref(),
        )?
    };
    fan.finish()?;
    drop(fan);
    let name = loaded
        .file
        .name
        .clone()
        .unwrap_or_else(|| args.object.clone());
    let mut report = run_json(&r, damage_force_n);
    let extra = json!({
        "scenario": name,
        "extras": extras_of(&loaded),
        "expect": loaded.file.grasp.as_ref().and_then(|g| g.expect.clone()),
        "wall_time_s": wall.elapsed().as_secs_f64(),
        "recorded": args.record.as_ref().map(|p| p.display().to_string()),
        "poses_file": args.poses.as_ref().map(|p| p.display().to_string()),
        "explored": args.explored.as_ref().map(|p| p.display().to_string()),
        "seed": common.seed,
    });
    merge(&mut report, extra);
    if let Some(s) = live_stats {
        report["live"] = serde_json::to_value(&s).map_err(|e| CliError::runtime(e.to_string()))?;
    }
    let human = run_text(&name, &r, damage_force_n);
    Ok(Output {
        json: report,
        human,
    })
}

fn merge(into: &mut serde_json::Value, from: serde_json::Value) {
    if let (Some(a), serde_json::Value::Object(b)) = (into.as_object_mut(), from) {
        a.extend(b);
    }
}

/// The item's damage: the largest contact force on it above its stated limit.
fn damaged(r: &GraspReport, damage_force_n: Option<f64>) -> Option<bool> {
    damage_force_n.map(|limit| r.max_object_force_n > limit)
}

/// A run's report fields (one run, or one trial).
fn run_json(r: &GraspReport, damage_force_n: Option<f64>) -> serde_json::Value {
    json!({
        "outcome": outcome_str(r.outcome),
        "reason": r.reason,
        "reason_code": r.reason_code.as_str(),
        "states": r.states,
        "max_cell_force_n": r.max_cell_force_n,
        "max_link_force_n": r.max_link_force_n,
        "max_object_force_n": r.max_object_force_n,
        "damage_force_n": damage_force_n,
        "damaged": damaged(r, damage_force_n),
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
    })
}

fn run_text(name: &str, r: &GraspReport, damage_force_n: Option<f64>) -> String {
    let mut human = format!(
        "{name}: {} ({}, {})\nstates: {}\nlargest cell force {:.2} N, largest link contact {:.2} N (damage bound {:.1} N: {}); largest external joint torque {:.2} N·m\n",
        outcome_str(r.outcome),
        r.reason,
        r.reason_code.as_str(),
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
    if let Some(limit) = damage_force_n {
        human.push_str(&format!(
            "largest contact force on {name} {:.2} N (its damage limit {limit:.0} N: {})\n",
            r.max_object_force_n,
            if r.max_object_force_n > limit {
                "DAMAGED"
            } else {
                "ok"
            }
        ));
    }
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
    human
}

/// `--trials N`: N independent grasps of the item, each offset by the jitter; the success rate.
fn run_trials_cmd(
    args: &Args,
    common: &Common,
    subject: &Subject,
    prepare: &(dyn Fn(&mut Loaded) + Sync),
    n: usize,
) -> Result<Output, CliError> {
    if !(1..=MAX_TRIALS).contains(&n) {
        return Err(CliError::input(format!(
            "bad --trials {n}: a number of runs from 1 to {MAX_TRIALS}"
        )));
    }
    let one_run = if args.record.is_some() {
        Some("--record")
    } else if args.bus.zenoh {
        Some("--zenoh")
    } else if args.bus.live.foxglove.is_some() {
        Some("--foxglove")
    } else if args.robot_side.world.is_some() {
        Some("--world")
    } else {
        None
    };
    if let Some(flag) = one_run {
        return Err(CliError::input(format!(
            "{flag} serves one run: drop it, or drop --trials"
        )));
    }
    args.bus.check_unused()?;
    let jitter = match &args.jitter {
        Some(j) => parse_jitter(j)?,
        None => Jitter::default(),
    };
    let cal = crate::cmd::calibrate::load_opt(args.robot_side.calibration.as_deref())?;
    // bad input says so before any trial runs
    let (mut first, _, damage_force_n) = subject.loaded(Offset::default())?;
    prepare(&mut first);
    let name = first
        .file
        .name
        .clone()
        .unwrap_or_else(|| args.object.clone());
    let extras = extras_of(&first);
    // the machine (and its options) is read by every trial: say what is wrong with it first
    apps::grasp::load_machine(
        first.source(),
        first.poses_file.as_ref(),
        first.grasp_section()?,
        robot_model(&first)?.dof(),
    )?;
    let build = |o: Offset| -> Result<(Loaded, Offset), CliError> {
        let (mut l, applied, _) = subject.loaded(o)?;
        prepare(&mut l);
        Ok((l, applied))
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let wall = std::time::Instant::now();
    let trials = run_trials(
        &build,
        n,
        jitter,
        common.seed,
        threads,
        cal.as_ref(),
        args.explored.as_deref(),
    )?;
    let summary = TrialSummary::of(&trials, damage_force_n);
    let outcomes: Vec<serde_json::Value> = trials
        .iter()
        .map(|t| {
            let mut v = json!({
                "trial": t.trial, "seed": t.seed,
                "shift_m": t.offset.shift_m, "yaw_deg": t.offset.yaw_deg,
            });
            match &t.report {
                Ok(r) => merge(&mut v, run_json(r, damage_force_n)),
                Err(e) => merge(&mut v, json!({ "error": e.msg })),
            }
            v
        })
        .collect();
    let json = json!({
        "object": name,
        "trials": n,
        "held": summary.held,
        "success_rate": summary.held as f64 / n as f64,
        "reason_codes": summary.codes,
        "errors": summary.errors,
        "max_cell_force_n": summary.max_cell_force_n,
        "max_link_force_n": summary.max_link_force_n,
        "max_object_force_n": summary.max_object_force_n,
        "damage_force_n": damage_force_n,
        "damaged": summary.damaged,
        "extras": extras,
        "jitter": jitter,
        "outcomes": outcomes,
        "seed": common.seed,
        "threads": threads.min(n),
        "wall_time_s": wall.elapsed().as_secs_f64(),
    });
    let human = trials_text(&name, &trials, &summary, n);
    Ok(Output { json, human })
}

/// What a set of trials adds up to.
struct TrialSummary {
    held: usize,
    errors: usize,
    codes: BTreeMap<&'static str, usize>,
    max_cell_force_n: f64,
    max_link_force_n: f64,
    max_object_force_n: f64,
    /// Trials with a contact force on the item above its damage limit (none without a limit).
    damaged: Option<usize>,
}

impl TrialSummary {
    fn of(trials: &[Trial], damage_force_n: Option<f64>) -> Self {
        let mut s = TrialSummary {
            held: 0,
            errors: 0,
            codes: BTreeMap::new(),
            max_cell_force_n: 0.0,
            max_link_force_n: 0.0,
            max_object_force_n: 0.0,
            damaged: damage_force_n.map(|_| 0),
        };
        for t in trials {
            let Ok(r) = &t.report else {
                s.errors += 1;
                continue;
            };
            s.held += usize::from(r.outcome == control::grasp::Outcome::Held);
            *s.codes.entry(r.reason_code.as_str()).or_default() += 1;
            s.max_cell_force_n = s.max_cell_force_n.max(r.max_cell_force_n);
            s.max_link_force_n = s.max_link_force_n.max(r.max_link_force_n);
            s.max_object_force_n = s.max_object_force_n.max(r.max_object_force_n);
            if let (Some(d), Some(true)) = (s.damaged.as_mut(), damaged(r, damage_force_n)) {
                *d += 1;
            }
        }
        s
    }
}

fn trials_text(name: &str, trials: &[Trial], s: &TrialSummary, n: usize) -> String {
    let mut out = format!("{name}: held {} of {n}\n", s.held);
    for t in trials {
        let at = format!(
            "trial {:>3} (seed {}, shift {:+.3} {:+.3} m, yaw {:+.1}°)",
            t.trial, t.seed, t.offset.shift_m[0], t.offset.shift_m[1], t.offset.yaw_deg
        );
        match &t.report {
            Ok(r) => out.push_str(&format!(
                "{at}: {} ({}), largest force on the item {:.1} N, on a link {:.1} N\n",
                outcome_str(r.outcome),
                r.reason_code.as_str(),
                r.max_object_force_n,
                r.max_link_force_n
            )),
            Err(e) => out.push_str(&format!("{at}: error: {e}\n")),
        }
    }
    let codes: Vec<String> = s.codes.iter().map(|(c, k)| format!("{c} {k}")).collect();
    out.push_str(&format!("reasons: {}\n", codes.join(", ")));
    if let Some(d) = s.damaged {
        out.push_str(&format!("damaged in {d} of {n} trials\n"));
    }
    out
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
