//! `hexskin skin --robot R [--rate HZ] [--out SKIN.toml]`: the skin a robot gets when its
//! scenario names none — the built-in robot's own, else the default tiling of every link's
//! collision geometry (meshes included, `body::skin::default_skin_config`) — summarized, and
//! written out as a scenario file to edit and run (`hexskin run SKIN.toml`).
//!
//! The file lists every patch with its region (a mesh patch with its lattice points) and its
//! interfaces, placed for `--rate` so that no port serves more cells than it carries at that rate
//! (`body::skin::cells_per_interface`). Mounting the file gives the layout summarized here, cell
//! for cell.

use std::path::{Path, PathBuf};

use body::robot::Robot;
use body::skin::{SkinConfig, SkinLayout, cells_per_interface, config_with_interfaces};
use engine::scenario::RobotSection;
use serde::Serialize;
use serde_json::json;

use crate::{CliError, Common, Output};

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// A built-in robot's name or a URDF file (`.urdf`).
    #[arg(long)]
    pub robot: String,
    /// A folder to look for a URDF's `package://` meshes in (repeatable; before
    /// `ROS_PACKAGE_PATH`).
    #[arg(long = "package-path", value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
    /// The streaming rate the interfaces are placed for (Hz): one per 64 cells of a patch up to
    /// 250 Hz, one per ⌊64 · 250 / rate⌋ above.
    #[arg(long, value_name = "HZ", default_value_t = 250.0)]
    pub rate: f64,
    /// Write the skin as a scenario file (`[robot]`, `[network.stream]` and `[[skin.patches]]`),
    /// atomically.
    #[arg(long, value_name = "SKIN.toml")]
    pub out: Option<PathBuf>,
}

/// The scenario file `--out` writes.
#[derive(Serialize)]
struct SkinFile {
    name: String,
    description: String,
    robot: RobotSection,
    network: NetworkPart,
    skin: SkinConfig,
}

#[derive(Serialize)]
struct NetworkPart {
    stream: StreamPart,
}

#[derive(Serialize)]
struct StreamPart {
    mode: &'static str,
    rate_hz: f64,
}

pub fn run(args: &Args, _common: &Common) -> Result<Output, CliError> {
    if !(args.rate.is_finite() && args.rate > 0.0 && args.rate <= 10_000.0) {
        return Err(CliError::input(format!(
            "--rate {}: give a rate in (0, 10000] Hz",
            args.rate
        )));
    }
    let robot = crate::cmd::explore::robot_from_arg(&args.robot, &args.package_path)?;
    let what = |e: body::BodyError| CliError::input(format!("--robot {}: skin: {e}", args.robot));
    let config = match body::builtin::builtin_skin(&robot.name) {
        Some(c) if args.robot == robot.name => c,
        _ => body::skin::default_skin_config(&robot).map_err(what)?,
    };
    let per = cells_per_interface(args.rate);
    let layout = body::skin::mount_patches_at(&robot, &config.patches, per).map_err(what)?;
    let config = config_with_interfaces(&config, &layout);
    let served = layout.nearest_interfaces();
    let summary = summarize(&robot, &layout, &served, per, args.rate);
    if let Some(out) = &args.out {
        write_file(args, &robot, &layout, config, out)?;
    }
    let human = human(&summary, args.out.as_deref());
    let mut json = summary;
    json["out"] = json!(args.out.as_ref().map(|p| p.display().to_string()));
    Ok(Output { json, human })
}

fn summarize(
    robot: &Robot,
    layout: &SkinLayout,
    served: &[Option<usize>],
    per: usize,
    rate_hz: f64,
) -> serde_json::Value {
    let mut load = vec![0usize; layout.interfaces.len()];
    for k in served.iter().flatten() {
        load[*k] += 1;
    }
    let links: Vec<serde_json::Value> = robot
        .links
        .iter()
        .enumerate()
        .filter_map(|(li, l)| {
            let patches = layout.patches.iter().filter(|p| p.link == li).count();
            let cells: usize = layout
                .patches
                .iter()
                .filter(|p| p.link == li)
                .map(|p| p.cells.len())
                .sum();
            (cells > 0).then(|| json!({ "link": l.name, "cells": cells, "patches": patches }))
        })
        .collect();
    json!({
        "robot": robot.name,
        "cells": layout.cell_count(),
        "patches": layout.patches.len(),
        "interfaces": layout.interfaces.len(),
        "wires": layout.wires().len(),
        "rate_hz": rate_hz,
        "cells_per_interface": per,
        "max_cells_served": load.iter().max().copied().unwrap_or(0),
        "cut_off_cells": served.iter().filter(|s| s.is_none()).count(),
        "links": links,
        "uncovered_links": layout.uncovered(robot),
    })
}

fn human(s: &serde_json::Value, out: Option<&Path>) -> String {
    let mut h = format!(
        "{}: {} cells on {} patches, {} interfaces, {} wires; at {} Hz an interface serves at \
         most {} cells (bound {}); {} cells reach no interface\n",
        s["robot"].as_str().unwrap_or(""),
        s["cells"],
        s["patches"],
        s["interfaces"],
        s["wires"],
        s["rate_hz"],
        s["max_cells_served"],
        s["cells_per_interface"],
        s["cut_off_cells"],
    );
    for u in s["uncovered_links"].as_array().into_iter().flatten() {
        h.push_str(&format!(
            "  no cell on `{}`: {}\n",
            u["link"].as_str().unwrap_or(""),
            u["reason"].as_str().unwrap_or("")
        ));
    }
    if let Some(o) = out {
        h.push_str(&format!("wrote {}\n", o.display()));
    }
    h
}

fn write_file(
    args: &Args,
    robot: &Robot,
    layout: &SkinLayout,
    skin: SkinConfig,
    out: &Path,
) -> Result<(), CliError> {
    let dir = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let robot_section = if args.robot.to_ascii_lowercase().ends_with(".urdf") {
        RobotSection {
            builtin: None,
            urdf: Some(path_from(dir, Path::new(&args.robot))),
            package_path: args
                .package_path
                .iter()
                .map(|p| path_from(dir, p))
                .collect(),
        }
    } else {
        RobotSection {
            builtin: Some(robot.name.clone()),
            urdf: None,
            package_path: Vec::new(),
        }
    };
    let file = SkinFile {
        name: format!("{}_skin", robot.name),
        description: format!(
            "The skin of {} as `hexskin skin` placed it: {} cells on {} patches, {} interfaces \
             for {} Hz. Edit the patches (a mesh patch's `cells` are its lattice points [q, r]; \
             a patch without `interfaces` gets them by the default rule) and run it with \
             `hexskin run`.",
            robot.name,
            layout.cell_count(),
            layout.patches.len(),
            layout.interfaces.len(),
            args.rate
        ),
        robot: robot_section,
        network: NetworkPart {
            stream: StreamPart {
                mode: "periodic",
                rate_hz: args.rate,
            },
        },
        skin,
    };
    let text = toml::to_string(&file)
        .map_err(|e| CliError::runtime(format!("{}: cannot write the skin: {e}", out.display())))?;
    files::config::write_atomic(out, text.as_bytes())
}

/// `p` (given relative to the working folder) as the scenario file in `dir` should name it:
/// relative to `dir` when it lies below it, else absolute.
fn path_from(dir: &Path, p: &Path) -> PathBuf {
    let abs = std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    match std::fs::canonicalize(dir) {
        Ok(d) => abs.strip_prefix(&d).map(Path::to_path_buf).unwrap_or(abs),
        Err(_) => abs,
    }
}
