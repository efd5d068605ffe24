//! `hexskin explore`: kinematic self-exploration (001 §4) of a robot through the co-simulation.
//!
//! The host side sees only what a real host sees: joint positions (encoders), the joint velocity
//! commands it sends, and accelerometer samples by cell ID that came through the emulated network
//! (periodic mode, default cell noise, quantization and latency). It runs
//! 1. the structural exploration ([`selforg::StructuralExplorer`], ±Δφ runs, eq. 4) standing; when
//!    a DoF column stays empty (an axis aligned with gravity) it explores again lying — the static
//!    base turned by 90° about the world y axis, which is parallel to the pitch axes of the
//!    built-in robots — and OR-s the two matrices (001 §4.2.1);
//! 2. the tree extraction ([`selforg::extract_tree`], §4.2.2–4.2.4);
//! 3. the sensory-motor map ([`selforg::SmmExplorer`], eq. 5–12) over key poses, standing.
//!
//! Progress and results are published as `Observation::State { source: "selforg", state: STAGE }`
//! into the same sink the co-simulation feeds (bus key `hexskin/<robot>/selforg/<stage>`, MCAP).
//! Only afterwards, and only here, are the results compared with the simulated world's ground
//! truth: the true activity matrix from `Robot::dof_moves_link` of each cell's link, the true map
//! w = −J_z/(|J_x|+|J_y|+|J_z|) from the Jacobian of each cell's position in the cell frame.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use body::Robot;
use nalgebra::{Isometry3, Point3, Vector3};
use network::NetworkConfig;
use selforg::{
    ActivityMatrix, ExplorationResult, ExplorerConfig, KinematicTree, PatternConfig, Progress,
    RelativeThreshold, SensoryMotorMap, SmmExplorer, StructuralExplorer, extract_tree,
};
use serde_json::json;
use world::WorldConfig;
use world::physics::World;

use crate::{CliError, Common, Output, progress};
use adapters::bus::BusArgs;
use adapters::record::{McapRecorder, RecordOptions};
use engine::cosim::{CoSim, load_robot, load_skin, skin_topology};
use engine::observe::Fanout;
use engine::observe::{Observation, ObservationSink, StateChange};
use engine::scenario::RobotSection;
use files::config;

/// Orientations of the static base for the structural exploration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Orientation {
    /// Standing; a second, lying run only when some DoF column stayed empty.
    Auto,
    /// Standing only.
    Standing,
    /// Lying only (base turned 90° about the world y axis).
    Lying,
    /// Standing and lying, OR-ed.
    Both,
}

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The robot: a built-in (`hrp2-upper`, `sara`, `vision4g`) or a URDF file (`*.urdf`).
    #[arg(long, value_name = "NAME|FILE.urdf")]
    pub robot: String,
    /// Orientation(s) of the static base for the structural exploration.
    #[arg(long, value_enum, default_value_t = Orientation::Auto)]
    pub orientation: Orientation,
    /// Save the sensory-motor map (raw weights, eq. 12) as JSON (written atomically).
    #[arg(long, value_name = "MAP")]
    pub save: Option<PathBuf>,
    /// Skip the sensory-motor map (structure only).
    #[arg(long)]
    pub no_smm: bool,
    /// Use the per-move relative threshold (10 % of the move's largest change, floor 0.05 m/s²)
    /// instead of the fixed lth = 0.1 m/s² of 001 §4.2.5.
    #[arg(long)]
    pub relative_threshold: bool,
    /// A sparse skin instead of the robot's own (or the default tiling of every link): on each
    /// link's first collision shape a band of 3 cells (cylinders, capsules) or 1 cell (boxes,
    /// spheres). Small and fast, enough for the tree (one cell per body part).
    #[arg(long)]
    pub sparse_skin: bool,
    /// Streaming rate of every cell (Hz), accelerometer included; the network's default is 250.
    #[arg(long, value_name = "HZ", default_value_t = 250.0)]
    pub rate: f64,
    /// Record every raw packet, event, state change and the world's ground truth to MCAP.
    #[arg(long, value_name = "OUT.mcap")]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub bus: BusArgs,
}

/// Host control period: the explorers are polled at 200 Hz (every 5 world steps of 1 ms).
const CONTROL_PERIOD_STEPS: u64 = 5;
/// Longest wait for the skin network to organize and stream before exploring (simulated s).
const ORGANIZE_TIMEOUT_S: f64 = 5.0;
/// Quiet time after organization before exploring, so all cells stream (simulated s).
const WARMUP_S: f64 = 0.2;
/// Entries of the map scored: those whose true |w| exceeds this.
const SCORE_MIN_TRUE: f64 = 0.2;

pub use apps::explore::key_poses;

/// Load `--robot`: a URDF file when the name ends in `.urdf`, else a built-in.
fn robot_from_arg(arg: &str) -> Result<Robot, CliError> {
    let section = if arg.to_ascii_lowercase().ends_with(".urdf") {
        RobotSection {
            builtin: None,
            urdf: Some(PathBuf::from(arg)),
        }
    } else {
        RobotSection {
            builtin: Some(arg.to_string()),
            urdf: None,
        }
    };
    load_robot(&section, Path::new("."), "--robot")
}

pub use engine::link::lying_pose;

/// The network of a robot's skin: periodic streaming, default rates, noise and link timing.
fn network_config(rate_hz: f64) -> NetworkConfig {
    NetworkConfig {
        patches: vec![],
        joins: vec![],
        interfaces: Default::default(),
        link: Default::default(),
        stream: network::config::StreamConfig {
            mode: cells::Mode::Periodic,
            rate_hz,
            ..Default::default()
        },
        faults: vec![],
        load: network::config::LoadConfig {
            presses_per_s: 0.0,
            ..Default::default()
        },
    }
}

/// The skin of `--sparse-skin`: one small patch on every link's first collision shape.
fn sparse_skin(robot: &Robot) -> Result<body::skin::SkinLayout, body::BodyError> {
    use body::robot::Shape;
    use body::skin::{Face, PatchConfig, Region, SkinConfig};
    let mut patches = Vec::new();
    for link in &robot.links {
        let Some(g) = link.collision.first() else {
            continue;
        };
        let region = match &g.shape {
            Shape::Box { .. } => Region::Face {
                face: Face::PosX,
                rows: 1,
                cols: 1,
                center_m: [0.0, 0.0],
            },
            Shape::Cylinder { .. } | Shape::Capsule { .. } => Region::Band {
                rows: 1,
                cols: Some(3),
                center_m: 0.0,
                angle_center_rad: 0.0,
            },
            Shape::Sphere { .. } => Region::Cap {
                rings: 0,
                pole: Face::PosZ,
            },
            Shape::Mesh { .. } => continue,
        };
        patches.push(PatchConfig {
            name: format!("{}/sparse", link.name),
            link: link.name.clone(),
            geometry: 0,
            region,
            max_cells: None,
            interfaces: Vec::new(),
        });
    }
    body::skin::mount_skin(robot, &SkinConfig { patches })
}

/// An exploration driver as the host loop sees it.
trait Driver {
    fn poll(&mut self, now_s: f64, q: &[f64]) -> Result<Option<Vec<f64>>, selforg::ExploreError>;
    fn sample(&mut self, t_s: f64, id: u16, a: Vector3<f64>) -> Result<(), selforg::ExploreError>;
    fn progress(&self) -> Progress;
}

impl Driver for StructuralExplorer {
    fn poll(&mut self, now_s: f64, q: &[f64]) -> Result<Option<Vec<f64>>, selforg::ExploreError> {
        Ok(self.poll_command(now_s, q)?.map(|c| c.velocities_rad_s))
    }
    fn sample(&mut self, t_s: f64, id: u16, a: Vector3<f64>) -> Result<(), selforg::ExploreError> {
        self.handle_sample(t_s, id, a).map(|_| ())
    }
    fn progress(&self) -> Progress {
        StructuralExplorer::progress(self)
    }
}

impl Driver for SmmExplorer {
    fn poll(&mut self, now_s: f64, q: &[f64]) -> Result<Option<Vec<f64>>, selforg::ExploreError> {
        Ok(self.poll_command(now_s, q)?.map(|c| c.velocities_rad_s))
    }
    fn sample(&mut self, t_s: f64, id: u16, a: Vector3<f64>) -> Result<(), selforg::ExploreError> {
        self.handle_sample(t_s, id, a).map(|_| ())
    }
    fn progress(&self) -> Progress {
        SmmExplorer::progress(self)
    }
}

/// Forwards every observation and keeps the fresh accelerometer samples for the host.
struct Tap<'a> {
    next: &'a mut dyn ObservationSink,
    samples: &'a mut Vec<(u64, u16, [f64; 3])>,
}

impl ObservationSink for Tap<'_> {
    fn observe(&mut self, o: &Observation) -> Result<(), CliError> {
        if let Observation::Sample(s) = o {
            if s.fresh & 0b100 != 0 {
                self.samples.push((s.t_ns, s.cell_id, s.accel_mps2));
            }
        }
        self.next.observe(o)
    }
}

/// The host loop around the co-simulation.
struct Host<'a> {
    cosim: CoSim,
    sink: Fanout<'a>,
    samples: Vec<(u64, u16, [f64; 3])>,
    states: u64,
}

impl Host<'_> {
    fn step(&mut self, cmd: &[f64]) -> Result<(), CliError> {
        let mut tap = Tap {
            next: &mut self.sink,
            samples: &mut self.samples,
        };
        self.cosim.step(cmd, &mut tap)
    }

    fn publish(&mut self, state: &str, detail: String) -> Result<(), CliError> {
        self.states += 1;
        let o = Observation::State(StateChange {
            t_ns: self.cosim.now_ns(),
            source: "selforg".into(),
            state: state.into(),
            detail,
        });
        self.sink.observe(&o)
    }

    /// Step at rest until the network is organized and every cell streams accelerometer data.
    fn wait_for_network(&mut self) -> Result<(), CliError> {
        let zero = vec![0.0; self.cosim.world.robot().dof()];
        let cells = self.cosim.world.skin().cell_count();
        let mut seen = std::collections::BTreeSet::new();
        let mut ready_at: Option<f64> = None;
        loop {
            self.step(&zero)?;
            seen.extend(self.samples.drain(..).map(|(_, id, _)| id));
            let now = self.cosim.world.time_s();
            if ready_at.is_none() && self.cosim.sim.host.view_complete() && seen.len() >= cells {
                ready_at = Some(now);
            }
            if ready_at.is_some_and(|t| now >= t + WARMUP_S) {
                return Ok(());
            }
            if now > ORGANIZE_TIMEOUT_S {
                return Err(CliError::runtime(format!(
                    "the skin network did not organize within {ORGANIZE_TIMEOUT_S} s: {} of {cells} cells streamed",
                    seen.len()
                )));
            }
        }
    }

    /// Run one driver to its end; publish its progress under `stage` whenever its phase, run or
    /// pose, or DoF changes. Returns the simulated time it took.
    fn drive(
        &mut self,
        driver: &mut dyn Driver,
        stage: &str,
        bar: &indicatif::ProgressBar,
        bar_offset_s: f64,
    ) -> Result<f64, CliError> {
        let dof = self.cosim.world.robot().dof();
        let mut cmd = vec![0.0; dof];
        let start_s = self.cosim.world.time_s();
        let mut last_key = None;
        let mut k: u64 = 0;
        let bad = |e: selforg::ExploreError| CliError::runtime(format!("{stage}: {e}"));
        loop {
            if k % CONTROL_PERIOD_STEPS == 0 {
                let now_s = self.cosim.world.time_s();
                match driver.poll(now_s, self.cosim.world.q()).map_err(bad)? {
                    Some(v) => cmd = v,
                    None => break,
                }
                let p = driver.progress();
                let key = (p.phase, p.run_or_pose, p.dof);
                if last_key != Some(key) {
                    last_key = Some(key);
                    let detail = serde_json::to_string(&p).unwrap_or_default();
                    self.publish(stage, detail)?;
                }
                bar.set_position(((bar_offset_s + now_s - start_s) * 10.0) as u64);
            }
            self.step(&cmd)?;
            for (t_ns, id, a) in self.samples.drain(..) {
                driver
                    .sample(t_ns as f64 * 1e-9, id, Vector3::from(a))
                    .map_err(bad)?;
            }
            k += 1;
        }
        // Stop the robot where it is.
        self.step(&vec![0.0; dof])?;
        self.samples.clear();
        Ok(self.cosim.world.time_s() - start_s)
    }
}

/// Cell ID → index of the cell in the skin (the co-simulation's order), as the network assigned.
fn id_to_index(cosim: &CoSim) -> HashMap<u16, usize> {
    cosim
        .sim
        .cells
        .iter()
        .enumerate()
        .map(|(i, c)| (c.id(), i))
        .collect()
}

/// Ground truth: the activity matrix a perfect exploration finds, from the robot's kinematics.
fn true_activity(world: &World, ids: &HashMap<u16, usize>) -> Result<ActivityMatrix, CliError> {
    let robot = world.robot();
    let links: Vec<usize> = world.skin().cells().map(|c| c.link).collect();
    let mut rows: Vec<(u16, Vec<bool>)> = ids
        .iter()
        .map(|(&id, &i)| {
            let row = (0..robot.dof())
                .map(|d| robot.dof_moves_link(d, links[i]))
                .collect();
            (id, row)
        })
        .collect();
    rows.sort_by_key(|r| r.0);
    ActivityMatrix::from_rows(robot.dof(), &rows)
        .map_err(|e| CliError::runtime(format!("ground truth: {e}")))
}

/// Ground truth of a map tile: w = −J_z/(|J_x|+|J_y|+|J_z|), J = ∂(cell position)/∂q in the cell
/// frame, one row per `cell_ids` entry.
fn true_weights(
    world: &World,
    ids: &HashMap<u16, usize>,
    cell_ids: &[u16],
    q: &[f64],
) -> Vec<Vec<f64>> {
    let robot = world.robot();
    let cells: Vec<_> = world.skin().cells().collect();
    let poses = robot.link_poses(q);
    cell_ids
        .iter()
        .map(|id| {
            let Some(&i) = ids.get(id) else {
                return vec![0.0; robot.dof()];
            };
            let c = cells[i];
            let pose = poses[c.link] * c.pose_in_link;
            let jac = robot.point_jacobian(q, c.link, &Point3::from(pose.translation.vector));
            (0..robot.dof())
                .map(|d| {
                    let v: Vector3<f64> = pose.rotation.inverse()
                        * Vector3::new(jac[(0, d)], jac[(1, d)], jac[(2, d)]);
                    let sum = v.x.abs() + v.y.abs() + v.z.abs();
                    if sum > 1e-9 { -v.z / sum } else { 0.0 }
                })
                .collect()
        })
        .collect()
}

/// Entries where two matrices over the same DoFs differ (cells missing in `found` count as
/// wrong in every DoF whose true entry is set).
fn matrix_errors(found: &ActivityMatrix, truth: &ActivityMatrix) -> usize {
    let mut errors = 0;
    for &id in truth.cell_ids() {
        for d in 0..truth.dof_count() {
            let t = truth.get(id, d).unwrap_or(false);
            let f = found.get(id, d).unwrap_or(false);
            errors += usize::from(t != f);
        }
    }
    errors
        + found
            .cell_ids()
            .iter()
            .filter(|id| truth.row_of(**id).is_none())
            .count()
}

fn tree_json(tree: &KinematicTree, dof_names: &[&str]) -> serde_json::Value {
    json!(
        tree.rows()
            .iter()
            .map(|r| json!({
                "joint": r.joint,
                "dofs": r.dofs,
                "dof_names": r.dofs.iter().map(|&d| dof_names.get(d).copied().unwrap_or("?")).collect::<Vec<_>>(),
                "parent": r.parent,
                "child": r.child,
            }))
            .collect::<Vec<_>>()
    )
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    let wall = std::time::Instant::now();
    let robot = robot_from_arg(&args.robot)?;
    if robot.dof() == 0 {
        return Err(CliError::input(format!(
            "--robot {}: the robot has no revolute DoF to explore",
            args.robot
        )));
    }
    if !(args.rate.is_finite() && (20.0..=1000.0).contains(&args.rate)) {
        return Err(CliError::input(format!(
            "--rate {}: a streaming rate in [20, 1000] Hz",
            args.rate
        )));
    }
    if let Some(p) = &args.save {
        if p.file_name().is_none() {
            return Err(CliError::input(format!(
                "--save {}: not a file path",
                p.display()
            )));
        }
    }
    let skin = if args.sparse_skin {
        sparse_skin(&robot)
    } else {
        load_skin(&robot, None)
    };
    let skin = skin.map_err(|e| CliError::input(format!("{}: skin: {e}", args.robot)))?;
    let world = World::new(robot, skin, WorldConfig::default(), common.seed)
        .map_err(|e| CliError::input(format!("{}: {e}", args.robot)))?;
    let topo = skin_topology(world.skin()).map_err(|e| {
        CliError::input(format!(
            "{}: skin network: {}: {}",
            args.robot, e.path, e.msg
        ))
    })?;
    let cosim = CoSim::new(world, topo, &network_config(args.rate), common.seed, 0.02)?;
    let robot_name = cosim.robot.clone();
    let dof = cosim.world.robot().dof();
    let cells = cosim.world.skin().cell_count();
    let dof_names: Vec<String> = cosim
        .world
        .robot()
        .dof_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let standing = cosim.world.robot().base_pose;

    let mut explorer_config = ExplorerConfig::default();
    if args.relative_threshold {
        explorer_config.relative_threshold = Some(RelativeThreshold::default());
    }
    let poses = key_poses(cosim.world.robot());
    let pattern = PatternConfig::default();

    // Sinks: recorder and bus, if asked for.
    let mut recorder = match &args.record {
        Some(p) => Some(McapRecorder::create(p, RecordOptions::default())?),
        None => None,
    };
    let mut bus = args.bus.open_for(&robot_name)?;
    let mut sinks: Vec<&mut dyn ObservationSink> = Vec::new();
    if let Some(r) = recorder.as_mut() {
        sinks.push(r);
    }
    if let Some(b) = bus.as_mut() {
        sinks.push(b);
    }
    let mut host = Host {
        cosim,
        sink: Fanout(sinks),
        samples: Vec::new(),
        states: 0,
    };

    // Progress bar in tenths of simulated seconds over the whole plan (a second orientation may
    // extend it).
    let structure_s = explorer_config.schedule_duration_s(dof);
    let runs_planned = match args.orientation {
        Orientation::Both => 2,
        _ => 1,
    };
    let smm_planned_s = if args.no_smm {
        0.0
    } else {
        poses.len() as f64 * (pattern.per_pose_s(dof) + 2.0)
    };
    let bar = progress::bar(
        ((runs_planned as f64 * structure_s + smm_planned_s) * 10.0) as u64,
        "exploring",
        common.json,
    );

    host.wait_for_network()?;
    host.publish(
        "start",
        json!({"robot": robot_name, "dof": dof, "cells": cells}).to_string(),
    )?;

    // 1. Structural exploration, one or two orientations.
    let mut order: Vec<(&str, Isometry3<f64>)> = match args.orientation {
        Orientation::Auto | Orientation::Standing => vec![("standing", standing)],
        Orientation::Lying => vec![("lying", lying_pose(&standing))],
        Orientation::Both => vec![("standing", standing), ("lying", lying_pose(&standing))],
    };
    let mut results: Vec<(String, ExplorationResult)> = Vec::new();
    let mut exploration_time_s = 0.0;
    let mut i = 0;
    while i < order.len() {
        let (name, pose) = order[i];
        host.cosim.world.set_base_pose(pose);
        host.publish("orientation", name.to_string())?;
        let mut explorer = StructuralExplorer::new(explorer_config.clone(), dof)
            .map_err(|e| CliError::runtime(e.to_string()))?;
        exploration_time_s += host.drive(&mut explorer, "structure", &bar, exploration_time_s)?;
        let result = explorer
            .finish()
            .map_err(|e| CliError::runtime(e.to_string()))?;
        host.publish(
            "activity",
            json!({"orientation": name, "empty_dofs": result.empty_dofs, "unmeasured": result.unmeasured.len(),
                   "matrix": result.matrix.to_text()})
            .to_string(),
        )?;
        if args.orientation == Orientation::Auto && i == 0 && result.needs_second_orientation() {
            order.push(("lying", lying_pose(&standing)));
            bar.set_length(bar.length().unwrap_or(0) + (structure_s * 10.0) as u64);
        }
        results.push((name.to_string(), result));
        i += 1;
    }
    host.cosim.world.set_base_pose(standing);
    let mut matrix = results[0].1.matrix.clone();
    for (_, r) in &results[1..] {
        matrix = matrix
            .or(&r.matrix)
            .map_err(|e| CliError::runtime(format!("OR of the orientations: {e}")))?;
    }
    let empty_first = results[0].1.empty_dofs.clone();
    let empty_after = matrix.empty_dofs();

    // 2. The tree.
    let tree = extract_tree(&matrix);
    match &tree {
        Ok(t) => host.publish("tree", t.to_text())?,
        Err(e) => host.publish("tree", format!("no tree: {e}"))?,
    }

    // 3. The sensory-motor map, standing.
    let mut smm = None;
    if !args.no_smm {
        let mut x = SmmExplorer::new(pattern, dof, poses.clone())
            .map_err(|e| CliError::runtime(e.to_string()))?;
        let t = host.drive(&mut x, "smm", &bar, exploration_time_s)?;
        let r = x.finish().map_err(|e| CliError::runtime(e.to_string()))?;
        // the map itself, as `--save` writes it: latched on the bus for late subscribers
        host.publish("map", r.map.to_json())?;
        smm = Some((r, t));
    }
    host.publish("done", String::new())?;
    bar.finish_and_clear();
    let sim_time_s = host.cosim.world.time_s();
    let states = host.states;
    let Host {
        cosim, mut sink, ..
    } = host;
    sink.finish()?;
    drop(sink);

    // Save the map (raw weights).
    if let (Some(path), Some((r, _))) = (&args.save, &smm) {
        config::write_atomic(path, r.map.to_json().as_bytes())?;
    }

    // Ground truth, here only.
    let ids = id_to_index(&cosim);
    let truth_am = true_activity(&cosim.world, &ids)?;
    let truth_tree = extract_tree(&truth_am)
        .map_err(|e| CliError::runtime(format!("ground truth tree: {e}")))?;
    let tree_correct = tree.as_ref().is_ok_and(|t| t.same_structure(&truth_tree));
    let names: Vec<&str> = dof_names.iter().map(|s| s.as_str()).collect();
    let mut orientation_json = BTreeMap::new();
    for (name, r) in &results {
        orientation_json.insert(
            name.clone(),
            json!({
                "empty_dofs": r.empty_dofs,
                "matrix_errors": matrix_errors(&r.matrix, &truth_am),
                "unmeasured": r.unmeasured.len(),
                "duration_s": r.duration_s,
            }),
        );
    }
    let smm_json = smm.as_ref().map(|(r, t)| {
        let truth: Vec<Vec<Vec<f64>>> = r
            .map
            .tiles
            .iter()
            .map(|tile| true_weights(&cosim.world, &ids, &r.map.cell_ids, &tile.pose_rad))
            .collect();
        let per_pose: Vec<serde_json::Value> = r
            .map
            .tiles
            .iter()
            .zip(&truth)
            .map(|(tile, tr)| {
                let one = SensoryMotorMap {
                    tiles: vec![tile.clone()],
                    ..r.map.clone()
                };
                let s = one.score(std::slice::from_ref(tr), SCORE_MIN_TRUE).ok();
                json!({
                    "name": tile.name,
                    "pose_rad": tile.pose_rad,
                    "entries": s.map(|s| s.entries),
                    "sign_agreement": s.map(|s| s.sign_agreement),
                    "mean_abs_error": s.map(|s| s.mean_abs_error),
                })
            })
            .collect();
        let scores = r.map.score(&truth, SCORE_MIN_TRUE).ok();
        json!({
            "poses": r.map.tiles.iter().map(|t| t.name.clone()).collect::<Vec<_>>(),
            "min_true_magnitude": SCORE_MIN_TRUE,
            "entries": scores.map(|s| s.entries),
            "sign_agreement": scores.map(|s| s.sign_agreement),
            "mean_abs_error": scores.map(|s| s.mean_abs_error),
            "unmeasured": r.unmeasured.len(),
            "duration_s": t,
            "per_pose": per_pose,
            "saved": args.save.as_ref().map(|p| p.display().to_string()),
        })
    });
    let second_orientation_used = results.len() > 1;
    let report = json!({
        "robot": robot_name,
        "dof": dof,
        "dof_names": dof_names,
        "cells": cells,
        "cells_seen": matrix.cell_count(),
        "orientation": format!("{:?}", args.orientation).to_lowercase(),
        "empty_dofs": empty_first,
        "empty_dofs_after": empty_after,
        "second_orientation_used": second_orientation_used,
        "orientations": orientation_json,
        "matrix_errors": matrix_errors(&matrix, &truth_am),
        "body_parts": tree.as_ref().ok().map(|t| t.body_parts.len()),
        "joints": tree.as_ref().ok().map(|t| t.joints.len()),
        "tree": tree.as_ref().ok().map(|t| tree_json(t, &names)),
        "tree_error": tree.as_ref().err().map(|e| e.to_string()),
        "tree_correct": tree_correct,
        "true_body_parts": truth_tree.body_parts.len(),
        "true_joints": truth_tree.joints.len(),
        "leaves": tree.as_ref().ok().map(|t| t.leaves.len()),
        "limbs": tree.as_ref().ok().map(|t| t.limbs.len()),
        "exploration_time_s": exploration_time_s,
        "smm": smm_json,
        "sim_time_s": sim_time_s,
        "states_published": states,
        "wall_time_s": wall.elapsed().as_secs_f64(),
        "recorded": args.record.as_ref().map(|p| p.display().to_string()),
        "rate_hz": args.rate,
        "seed": common.seed,
    });

    let mut human = String::new();
    human.push_str(&format!(
        "{robot_name}: {dof} DoF, {cells} cells; structural exploration {exploration_time_s:.1} s simulated ({})\n",
        results.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(" + ")
    ));
    if !empty_first.is_empty() {
        human.push_str(&format!(
            "empty DoF columns {}: {:?}{}\n",
            results[0].0,
            empty_first,
            if second_orientation_used {
                " → explored again lying and OR-ed"
            } else {
                ""
            }
        ));
    }
    match &tree {
        Ok(t) => {
            human.push_str(&format!(
                "kinematic tree: {} body parts, {} joints\n",
                t.body_parts.len(),
                t.joints.len()
            ));
            human.push_str(&t.to_text());
            if !human.ends_with('\n') {
                human.push('\n');
            }
        }
        Err(e) => human.push_str(&format!("no kinematic tree: {e}\n")),
    }
    human.push_str(&format!(
        "ground truth: tree {}, {} wrong activity entries\n",
        if tree_correct { "correct" } else { "WRONG" },
        report["matrix_errors"]
    ));
    if let Some(s) = &smm_json {
        human.push_str(&format!(
            "sensory-motor map over {} pose(s): sign agreement {:.1} % over {} entries with |w| > {SCORE_MIN_TRUE}, mean |error| {:.3}\n",
            s["poses"].as_array().map_or(0, |a| a.len()),
            100.0 * s["sign_agreement"].as_f64().unwrap_or(0.0),
            s["entries"],
            s["mean_abs_error"].as_f64().unwrap_or(0.0),
        ));
    }
    Ok(Output {
        json: report,
        human,
    })
}
