//! The closed tactile control loop (001 §5–6): what the host decodes from the skin (samples and
//! tactile events, by cell ID) goes to the controller, whose joint velocity commands drive the
//! world, one control period per [`RobotLink::exchange`] (docs/ARCHITECTURE.md, "The robot/world
//! boundary").
//!
//! The controller sees only what a real robot sees: joint encoders, decoded cell samples by cell
//! ID, the robot's own model (`[robot]`), the skin calibration (cell ID → link and pose, with a
//! reconstruction's error) and the sensory-motor map that the robot explored itself first
//! ([`explore_map`], `selforg::SmmExplorer`, 001 eq. 5–12) — never the ground-truth Jacobian or
//! mounting. The world's ground truth is read only to report (largest cell force, object
//! displacement), by the engine link's probe.
//!
//! Scenario files for `hexskin grasp` and `hexskin buttons` are ordinary scenario files with a
//! `[grasp]` or `[buttons]` section ([`ControlFile`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use cells::events::{FORCE_THRESHOLDS, LevelTracker, Modality, PROXIMITY_THRESHOLDS};
use cells::sensors::force_normalized;
use control::areas::{AreaKind, AreaSpec, TouchAreas};
use control::grasp::{GraspConfig, GraspController, LevelEvent, Outcome};
use control::reaction::CellReading;
use control::trajectory::KeyPoses;
use nalgebra::{Point3, Vector3};
use selforg::{
    ActivityMatrix, ExplorerConfig, NamedPose, PatternConfig, SensoryMotorMap, SmmExplorer,
    StructuralExplorer,
};

/// Reaction vectors shorter than this are cut when the map is decoupled (eq. 13).
pub const SUPPRESSION_THRESHOLD: f64 = 0.2;
use serde::{Deserialize, Serialize};

use crate::calibrate;
use crate::cosim::CoSim;
use crate::link::{EngineWorld, ServeConfig};
use crate::observe::{Observation, ObservationSink, StateChange};
use crate::scenario::{Loaded, ScenarioFile};
use crate::{CliError, config, locate};
use robot::{
    OperatorRequest, RobotCommand, RobotInfo, RobotInput, RobotLink, RobotOutput, SkinCalibration,
    Stage,
};

/// A scenario file with a control section: the sections of [`ScenarioFile`] plus `[grasp]`
/// (`hexskin grasp`) or `[buttons]` (`hexskin buttons`). The shared sections are repeated rather
/// than `#[serde(flatten)]`ed because serde cannot combine `flatten` with `deny_unknown_fields`,
/// and a misspelt key must stay an error.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlFile {
    pub name: Option<String>,
    pub description: Option<String>,
    pub network: Option<network::NetworkConfig>,
    pub robot: Option<crate::cosim::RobotSection>,
    pub skin: Option<body::skin::SkinConfig>,
    pub world: Option<world::WorldConfig>,
    pub run: Option<crate::cosim::RunSection>,
    pub grasp: Option<GraspSection>,
    pub buttons: Option<crate::buttons_loop::ButtonsSection>,
}

/// A control scenario with its text (for error lines).
pub struct LoadedControl {
    pub file: ControlFile,
    pub text: String,
    pub origin: String,
    /// Key poses from a file of their own (`hexskin grasp --poses`): they replace the machine
    /// file's poses of the same names, after `[grasp.overrides]`.
    pub poses_file: Option<PosesFile>,
}

/// A key poses file: a `[key_poses]` table of joint positions (rad) in DoF order, as
/// `hexskin teach-poses --out` writes it (the same table as in the machine file).
#[derive(Debug, Clone)]
pub struct PosesFile {
    pub poses: BTreeMap<String, Vec<f64>>,
    pub text: String,
    pub origin: String,
}

/// Read a key poses file ([`PosesFile`]); anything but a `[key_poses]` table of number lists is
/// a one-line error naming the file (and line).
pub fn load_poses_file(path: &Path) -> Result<PosesFile, CliError> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct File {
        key_poses: BTreeMap<String, Vec<f64>>,
    }
    let text = config::read_text(path)?;
    let origin = path.display().to_string();
    let f = config::parse_toml::<File>(&text, &origin)?;
    if f.key_poses.is_empty() {
        return Err(field_error(&text, &origin, "key_poses", "no poses"));
    }
    Ok(PosesFile {
        poses: f.key_poses,
        text,
        origin,
    })
}

impl LoadedControl {
    /// `FILE:LINE: path: msg` (the line where `path` is, when found).
    pub fn field_error(&self, path: &str, msg: &str) -> CliError {
        field_error(&self.text, &self.origin, path, msg)
    }

    /// The scenario part, for [`CoSim::from_scenario`]; `bare` drops objects, humans and touches
    /// (the world the robot explores itself in).
    pub fn scenario(&self, bare: bool) -> Loaded {
        let f = &self.file;
        let mut world = f.world.clone();
        if bare {
            if let Some(w) = world.as_mut() {
                w.objects.clear();
                w.humans.clear();
                w.touches.clear();
            }
        }
        Loaded {
            file: ScenarioFile {
                name: f.name.clone(),
                description: f.description.clone(),
                network: f.network.clone(),
                robot: f.robot.clone(),
                skin: f.skin.clone(),
                world,
                run: f.run,
            },
            text: self.text.clone(),
            origin: self.origin.clone(),
        }
    }

    /// Directory that relative paths in the file are relative to.
    pub fn base_dir(&self) -> PathBuf {
        Path::new(&self.origin)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
    }
}

/// `FILE:LINE: path: msg`, the line of `path` found with [`locate::line_of`].
pub fn field_error(text: &str, origin: &str, path: &str, msg: &str) -> CliError {
    match locate::line_of(text, path) {
        Some(line) => CliError::input(format!("{origin}:{line}: {path}: {msg}")),
        None => CliError::input(format!("{origin}: {path}: {msg}")),
    }
}

/// Read a control scenario file.
pub fn load_control(path: &Path) -> Result<LoadedControl, CliError> {
    let text = config::read_text(path)?;
    let origin = path.display().to_string();
    let file = config::parse_toml::<ControlFile>(&text, &origin)?;
    Ok(LoadedControl {
        file,
        text,
        origin,
        poses_file: None,
    })
}

// ---------------------------------------------------------------------------------------------
// Touch areas by link and region

/// Keep only the cells whose outward normal, with the robot in key pose `pose`, points within
/// `max_angle_deg` of the direction from the cell to `point_m` (base frame of the world).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Facing {
    pub pose: String,
    pub point_m: [f64; 3],
    pub max_angle_deg: f64,
}

/// One touch area of the scenario (001 §6.3): the cells on `links`, optionally only those that
/// face a point ([`Facing`]); resolved to cell IDs once the network has given them out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreaConfig {
    pub name: String,
    pub kind: AreaKind,
    /// The cells on these links (by the skin calibration)…
    #[serde(default)]
    pub links: Vec<String>,
    /// …and these cells, by ID (each must be calibrated; `facing` does not filter them).
    #[serde(default)]
    pub cells: Vec<u16>,
    #[serde(default)]
    pub facing: Option<Facing>,
    /// Leave out the cells of these (earlier) areas.
    #[serde(default)]
    pub except: Vec<String>,
}

/// Resolve the areas to cell IDs by the skin calibration (each cell's link and pose in the link
/// as the robot knows them) and the robot's own kinematic model. Errors name the file line and
/// the field: an unknown link, an unknown pose, an area with no cells, two areas sharing a cell.
pub fn resolve_areas(
    l: &LoadedControl,
    prefix: &str,
    areas: &[AreaConfig],
    robot: &body::Robot,
    cal: &SkinCalibration,
    poses: &KeyPoses,
) -> Result<TouchAreas, CliError> {
    let mut specs = Vec::new();
    for (i, a) in areas.iter().enumerate() {
        let at = format!("{prefix}[{i}]");
        let mut links = Vec::new();
        for name in &a.links {
            let li = robot.link_index(name).ok_or_else(|| {
                l.field_error(
                    &format!("{at}.links"),
                    &format!("link \"{name}\" does not exist on robot `{}`", robot.name),
                )
            })?;
            links.push(li);
        }
        let facing = match &a.facing {
            Some(f) => {
                let q = poses
                    .get(&f.pose)
                    .map_err(|e| l.field_error(&format!("{at}.facing.pose"), &e.to_string()))?;
                if !(f.max_angle_deg.is_finite() && f.max_angle_deg > 0.0) {
                    return Err(l.field_error(
                        &format!("{at}.facing.max_angle_deg"),
                        &format!("must be > 0, got {}", f.max_angle_deg),
                    ));
                }
                Some((robot.link_poses(q), f))
            }
            None => None,
        };
        if a.links.is_empty() && a.cells.is_empty() {
            return Err(l.field_error(&at, "an area names `links`, `cells` or both"));
        }
        for (j, id) in a.cells.iter().enumerate() {
            if cal.get(*id).is_none() {
                return Err(l.field_error(
                    &format!("{at}.cells"),
                    &format!(
                        "cells[{j}]: cell {id} is not in the skin calibration ({})",
                        cal.origin_or_default()
                    ),
                ));
            }
        }
        let mut chosen = Vec::new();
        for c in cal.cells() {
            if a.cells.contains(&c.id) {
                if !specs
                    .iter()
                    .any(|s: &AreaSpec| a.except.contains(&s.name) && s.cells.contains(&c.id))
                {
                    chosen.push(c.id);
                }
                continue;
            }
            let Some(link) = robot.link_index(&c.link).filter(|li| links.contains(li)) else {
                continue;
            };
            if let Some((lp, f)) = &facing {
                let w = lp[link] * c.pose_in_link;
                let n = w.rotation * Vector3::z();
                let to = Point3::from(f.point_m) - Point3::from(w.translation.vector);
                let cos = n.dot(&to) / to.norm().max(1e-9);
                if cos < f.max_angle_deg.to_radians().cos() {
                    continue;
                }
            }
            if specs
                .iter()
                .any(|s: &AreaSpec| a.except.contains(&s.name) && s.cells.contains(&c.id))
            {
                continue;
            }
            chosen.push(c.id);
        }
        for (j, e) in a.except.iter().enumerate() {
            if !specs.iter().any(|s: &AreaSpec| &s.name == e) {
                return Err(l.field_error(
                    &format!("{at}.except"),
                    &format!("except[{j}]: \"{e}\" is not an area defined before this one"),
                ));
            }
        }
        if chosen.is_empty() {
            return Err(l.field_error(&at, &format!("touch area \"{}\" names no cells", a.name)));
        }
        specs.push(AreaSpec {
            name: a.name.clone(),
            kind: a.kind,
            cells: chosen,
        });
    }
    TouchAreas::new(specs, cal.cells().iter().map(|c| c.id)).map_err(|e| {
        let culprit = match &e {
            control::areas::AreaError::Overlap { second, .. }
            | control::areas::AreaError::DuplicateName { name: second } => {
                areas.iter().position(|a| &a.name == second)
            }
            control::areas::AreaError::Empty { name } => areas.iter().position(|a| &a.name == name),
        };
        match culprit {
            Some(i) => l.field_error(&format!("{prefix}[{i}]"), &e.to_string()),
            None => l.field_error(prefix, &e.to_string()),
        }
    })
}

// ---------------------------------------------------------------------------------------------
// The grasp section and the machine file

fn rate() -> f64 {
    200.0
}
fn damage() -> f64 {
    15.0
}
fn after() -> f64 {
    2.0
}

/// `[grasp]` of a scenario file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspSection {
    /// The state machine and key poses file (TOML, [`MachineFile`]), relative to the scenario.
    pub machine: PathBuf,
    /// Deep-merged onto the machine file's tables before it is read (override any default).
    #[serde(default)]
    pub overrides: Option<toml::Table>,
    /// Touch areas (001 §6.3); every cell no area names is NCA `remaining`.
    pub areas: Vec<AreaConfig>,
    /// Controller rate (Hz).
    #[serde(default = "rate")]
    pub control_rate_hz: f64,
    /// Damage bound: the largest contact force (N) any cell, and any link (cells and bare spots
    /// together), may carry (ground truth, checked every control step of every run).
    #[serde(default = "damage")]
    pub damage_bound_n: f64,
    /// Simulated time the run goes on after the machine reaches an outcome state.
    #[serde(default = "after")]
    pub after_outcome_s: f64,
    /// The body whose displacement is reported (default: the first object or human).
    #[serde(default)]
    pub object: Option<String>,
    /// What the scenario should show (documentation; tests compare with it).
    #[serde(default)]
    pub expect: Option<String>,
    /// The robot's external joint torque estimate ([`JointTorqueSensor`]).
    #[serde(default)]
    pub joint_torque_sensor: JointTorqueSensorConfig,
}

// ---------------------------------------------------------------------------------------------
// The external joint torque sensor

/// Noise and resolution of the external joint torque estimate (`[grasp.joint_torque_sensor]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointTorqueSensorConfig {
    /// Standard deviation of the white noise on every DoF and reading (N·m).
    #[serde(default = "torque_noise")]
    pub noise_nm: f64,
    /// Quantization step of the reading (N·m).
    #[serde(default = "torque_resolution")]
    pub resolution_nm: f64,
}

/// Our estimate for a current-based external torque estimate of an HRP-2-class arm joint
/// (60 N·m peak effort here): 0.2 N·m noise, 0.05 N·m steps. 001 gives no figure.
fn torque_noise() -> f64 {
    0.2
}
fn torque_resolution() -> f64 {
    0.05
}

impl Default for JointTorqueSensorConfig {
    fn default() -> Self {
        Self {
            noise_nm: torque_noise(),
            resolution_nm: torque_resolution(),
        }
    }
}

/// What a position-controlled robot like HRP-2 can know of contacts without skin: the external
/// joint torque, estimated from the motor currents minus the torques of its own dynamic model
/// (the model error is in the noise). The world's physics gives the true value,
/// τ_ext = Σ_contacts J_link(p)ᵀ F (every ground-truth contact, skin or bare, object or touch, with
/// F the force on the robot at the contact's force-weighted point); the robot reads it per DoF
/// with seeded white noise and quantized — a torque, never the contacts.
#[derive(Debug, Clone)]
pub struct JointTorqueSensor {
    config: JointTorqueSensorConfig,
    rng: rand_chacha::ChaCha8Rng,
}

impl JointTorqueSensor {
    pub fn new(config: JointTorqueSensorConfig, seed: u64) -> Self {
        use rand::SeedableRng;
        Self {
            config,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x7a75_6a74_6f72_7175),
        }
    }

    /// The true external joint torque now (N·m per DoF): physics, not what the robot reads.
    pub fn true_torque_nm(world: &world::physics::World) -> Vec<f64> {
        let robot = world.robot();
        let axes = robot.dof_axes_world(world.link_poses());
        let mut tau = vec![0.0; robot.dof()];
        for c in world.contacts() {
            for (d, (axis, origin)) in axes.iter().enumerate() {
                if robot.dof_moves_link(d, c.link) {
                    tau[d] += axis.dot(&(c.point_m - origin).cross(&c.force_n));
                }
            }
        }
        tau
    }

    /// One reading (N·m per DoF): the true torque plus noise, quantized.
    pub fn read(&mut self, world: &world::physics::World) -> Vec<f64> {
        use rand::Rng;
        let step = self.config.resolution_nm;
        Self::true_torque_nm(world)
            .into_iter()
            .map(|t| {
                // Box–Muller: one standard normal draw
                let u1: f64 = self.rng.random::<f64>().max(f64::MIN_POSITIVE);
                let u2: f64 = self.rng.random::<f64>();
                let n = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                let v = t + self.config.noise_nm * n;
                if step > 0.0 {
                    (v / step).round() * step
                } else {
                    v
                }
            })
            .collect()
    }
}

/// The state machine file: key poses (rad, in DoF order) and the machine (001 Table 4 defaults
/// in `scenarios/configs/grasp/machine.toml`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MachineFile {
    pub key_poses: BTreeMap<String, Vec<f64>>,
    pub machine: GraspConfig,
}

fn merge(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// Read the machine file named by `[grasp] machine`, apply `[grasp.overrides]`, validate.
/// Errors name the file (and line) and the field.
pub fn load_machine(
    l: &LoadedControl,
    g: &GraspSection,
    dof: usize,
) -> Result<(KeyPoses, GraspConfig), CliError> {
    let path = if g.machine.is_absolute() {
        g.machine.clone()
    } else {
        l.base_dir().join(&g.machine)
    };
    let text = config::read_text(&path)?;
    let origin = path.display().to_string();
    let mut table = config::parse_toml::<toml::Table>(&text, &origin)?;
    let (text, origin) = match &g.overrides {
        Some(o) => {
            merge(&mut table, o);
            (l.text.clone(), format!("{} (grasp.overrides)", l.origin))
        }
        None => (text, origin),
    };
    let file: MachineFile =
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| {
                CliError::input(format!("{origin}: {}", e.message().trim()))
            })?;
    let mut key_poses = file.key_poses.clone();
    if let Some(pf) = &l.poses_file {
        for (name, q) in &pf.poses {
            let bad = if q.len() != dof {
                Some(format!("{} values, the robot has {dof} DoFs", q.len()))
            } else if q.iter().any(|v| !v.is_finite()) {
                Some("a value is not a finite number".to_string())
            } else {
                None
            };
            if let Some(msg) = bad {
                return Err(field_error(
                    &pf.text,
                    &pf.origin,
                    &format!("key_poses.{name}"),
                    &msg,
                ));
            }
            key_poses.insert(name.clone(), q.clone());
        }
    }
    let poses = KeyPoses::new(dof, key_poses)
        .map_err(|e| field_error(&text, &origin, "key_poses", &e.to_string()))?;
    file.machine.validate().map_err(|e| {
        // point at the line that names the culprit state, when there is one
        let msg = e.to_string();
        let quoted = msg.split('"').nth(3).or_else(|| msg.split('"').nth(1));
        let line = quoted.and_then(|q| {
            text.lines()
                .position(|line| line.contains(&format!("\"{q}\"")))
                .map(|i| i + 1)
        });
        match line {
            Some(n) => CliError::input(format!("{origin}:{n}: machine: {msg}")),
            None => CliError::input(format!("{origin}: machine: {msg}")),
        }
    })?;
    for (name, s) in &file.machine.states {
        if let Some(m) = &s.pose {
            poses.get(&m.pose).map_err(|e| {
                field_error(
                    &text,
                    &origin,
                    &format!("machine.states.{name}.pose"),
                    &e.to_string(),
                )
            })?;
        }
    }
    Ok((poses, file.machine))
}

// ---------------------------------------------------------------------------------------------
// Host-side taps

/// What the host has decoded so far: the latest normalized readings and the new tactile events,
/// by cell ID. Readings are corrected by a per-cell baseline (what the cell reads of the robot
/// itself with nothing around, learnt during the self-exploration), and the events are made
/// host-side from the corrected readings with the levels and hysteresis of 001 Table 3 — 001 §5.2:
/// "currently, this is still done on the computer".
#[derive(Debug, Default)]
pub struct HostView {
    pub readings: BTreeMap<u16, CellReading>,
    pub events: Vec<LevelEvent>,
    /// Latest force level per cell.
    pub force_level: BTreeMap<u16, u8>,
    /// Latest decoded samples (force per sensor, N), by ID.
    pub force_n: BTreeMap<u16, [f64; 3]>,
    /// Baseline (force ρ, proximity ρ) per cell, subtracted from the readings.
    pub baseline: BTreeMap<u16, (f64, f64)>,
    /// Smallest raw (force ρ, proximity ρ) seen per cell while `learning` (to learn a baseline).
    pub minimum: BTreeMap<u16, (f64, f64)>,
    /// Record `minimum`: only while the robot stands still in a key pose, not while it travels
    /// between poses (the travel's readings belong to other poses) nor during the patterns.
    pub learning: bool,
    /// Baselines per key pose (the cells see other parts of the robot differently in each), and
    /// the key pose they are taken from now (the nearest tile of the map).
    pub tile_baseline: BTreeMap<String, BTreeMap<u16, (f64, f64)>>,
    pub tile: Option<String>,
    trackers: BTreeMap<u16, (LevelTracker, LevelTracker)>,
}

impl HostView {
    fn sample(&mut self, id: u16, force_n: [f64; 3], proximity: f64) {
        // ρ_F of a cell: its largest sensor, normalized (001 §5.3 calibration points)
        let force_raw = force_n
            .iter()
            .map(|&f| force_normalized(f))
            .fold(0.0, f64::max);
        if self.learning {
            let m = self.minimum.entry(id).or_insert((force_raw, proximity));
            m.0 = m.0.min(force_raw);
            m.1 = m.1.min(proximity);
        }
        let (b_f, b_p) = self
            .tile
            .as_ref()
            .and_then(|t| self.tile_baseline.get(t))
            .and_then(|b| b.get(&id))
            .or_else(|| self.baseline.get(&id))
            .copied()
            .unwrap_or((0.0, 0.0));
        let force_rho = (force_raw - b_f).max(0.0);
        let proximity_rho = (proximity - b_p).max(0.0);
        self.readings.insert(
            id,
            CellReading {
                cell_id: id,
                force_rho,
                proximity_rho,
            },
        );
        self.force_n.insert(id, force_n);
        let (tf, tp) = self.trackers.entry(id).or_insert_with(|| {
            (
                LevelTracker::new(FORCE_THRESHOLDS),
                LevelTracker::new(PROXIMITY_THRESHOLDS),
            )
        });
        if let Some(level) = tf.update(force_rho) {
            self.force_level.insert(id, level);
            self.events.push(LevelEvent {
                cell_id: id,
                modality: Modality::Force,
                level,
            });
        }
        if let Some(level) = tp.update(proximity_rho) {
            self.events.push(LevelEvent {
                cell_id: id,
                modality: Modality::Proximity,
                level,
            });
        }
    }
}

/// The robot side's handle on a [`RobotLink`] for one stage: numbers the ticks, turns link
/// errors into CLI errors.
pub struct Ticker<'l> {
    pub link: &'l mut dyn RobotLink,
    pub info: RobotInfo,
    tick: u64,
}

impl<'l> Ticker<'l> {
    /// Start `stage` on `link`.
    pub fn start(link: &'l mut dyn RobotLink, stage: Stage) -> Result<Self, CliError> {
        let info = link.start(stage).map_err(link_error)?;
        Ok(Self {
            link,
            info,
            tick: 0,
        })
    }

    pub fn dof(&self) -> usize {
        self.info.dof
    }

    /// The control period (s).
    pub fn period_s(&self) -> f64 {
        self.info.tick_ns as f64 * 1e-9
    }

    /// One tick with joint velocities `v`.
    pub fn velocity(&mut self, v: &[f64]) -> Result<RobotInput, CliError> {
        self.command(v, None)
    }

    /// One tick with joint velocities `v`, after asking the operator for `request`.
    pub fn command(
        &mut self,
        v: &[f64],
        request: Option<OperatorRequest>,
    ) -> Result<RobotInput, CliError> {
        let mut cmd = RobotCommand::velocity(self.tick, v.to_vec());
        cmd.operator = request;
        let input = self.link.exchange(&cmd).map_err(link_error)?;
        self.tick += 1;
        Ok(input)
    }

    /// Tell the recording about the robot side.
    pub fn publish(&mut self, o: impl Into<RobotOutput>) -> Result<(), CliError> {
        self.link.publish(&o.into()).map_err(link_error)
    }
}

fn link_error(e: robot::LinkError) -> CliError {
    CliError::runtime(format!("robot link: {e}"))
}

/// Forwards every observation and keeps the decoded samples in a [`HostView`] (for loops that
/// still step a co-simulation themselves: the key-pose teaching, whose teacher is part of the
/// world).
pub struct Tap<'a> {
    pub next: &'a mut dyn ObservationSink,
    pub view: &'a mut HostView,
}

impl ObservationSink for Tap<'_> {
    fn observe(&mut self, o: &Observation) -> Result<(), CliError> {
        if let Observation::Sample(s) = o {
            if s.fresh & 0b11 != 0 {
                self.view.sample(s.cell_id, s.force_n, s.proximity);
            }
        }
        self.next.observe(o)
    }
}

impl HostView {
    /// Take in a tick's decoded samples (force and proximity).
    pub fn take(&mut self, input: &RobotInput) {
        for s in &input.skin.samples {
            if s.fresh & 0b11 != 0 {
                self.sample(s.cell_id, s.force_n, s.proximity);
            }
        }
    }
}

/// Tick at rest until the host's view is complete and every cell the calibration lists has sent
/// a sample (at most 5 s of the robot's clock). Once the host's neighbour map is complete the
/// calibration is checked against it: an ID the skin does not have, or a cell the calibration
/// lacks, is a one-line error naming the calibration's line.
pub fn wait_for_network(
    t: &mut Ticker,
    view: &mut HostView,
    cal: &SkinCalibration,
) -> Result<RobotInput, CliError> {
    let zero = vec![0.0; t.dof()];
    let mut known: Vec<u16> = Vec::new();
    let mut checked = false;
    loop {
        let input = t.velocity(&zero)?;
        view.take(&input);
        if let Some(topo) = &input.skin.topology {
            known = topo.cells.iter().map(|c| c.cell_id).collect();
        }
        if input.skin.host.organized && !checked && !known.is_empty() {
            cal.check_ids(&known).map_err(|e| CliError::input(e.0))?;
            checked = true;
        }
        let heard = cal
            .cells()
            .iter()
            .filter(|c| view.readings.contains_key(&c.id))
            .count();
        if checked && heard >= cal.len() {
            return Ok(input);
        }
        if input.time_s() > 5.0 {
            return Err(CliError::runtime(format!(
                "the skin network did not organize within 5 s: {heard} of {} cells streamed",
                cal.len()
            )));
        }
    }
}

/// The accelerometer samples of a tick, for the explorers.
fn accel_samples(input: &RobotInput) -> impl Iterator<Item = (f64, u16, Vector3<f64>)> + '_ {
    input
        .skin
        .samples
        .iter()
        .filter(|s| s.fresh & 0b100 != 0)
        .map(|s| (s.t_ns as f64 * 1e-9, s.cell_id, Vector3::from(s.accel_mps2)))
}

/// The key poses of the sensory-motor map. Every robot has `home` (its zero pose);
/// `hrp2-upper` also has `open`, `closed` and `pulled` (see `docs/EXPLORATION.md`).
pub fn key_poses(robot: &body::Robot) -> Vec<NamedPose> {
    let n = robot.dof();
    let mut poses = vec![NamedPose {
        name: "home".into(),
        joints_rad: vec![0.0; n],
    }];
    if robot.name == "hrp2-upper" && n == 14 {
        // Per arm: shoulder pitch, roll, yaw, elbow, wrist yaw, pitch, roll; right arm first.
        // Negative pitch raises the arm forward; the right arm's outward roll is negative.
        let arm = |sp: f64, sr: f64, e: f64| [sp, sr, 0.0, e, 0.0, 0.0, 0.0];
        let both = |r: [f64; 7], l: [f64; 7]| r.iter().chain(l.iter()).copied().collect();
        poses.push(NamedPose {
            name: "open".into(),
            joints_rad: both(arm(-0.6, -0.5, -0.2), arm(-0.6, 0.5, -0.2)),
        });
        poses.push(NamedPose {
            name: "closed".into(),
            joints_rad: both(arm(-0.9, 0.3, -0.6), arm(-0.9, -0.3, -0.6)),
        });
        poses.push(NamedPose {
            name: "pulled".into(),
            joints_rad: both(arm(-0.5, 0.2, -1.2), arm(-0.5, -0.2, -1.2)),
        });
    }
    poses
}

/// The robot explores its sensory-motor map itself (001 §4.3, eq. 5–12: `selforg::SmmExplorer`
/// over the key poses, accelerometer samples by cell ID through the emulated network) over a
/// link to a world without objects. The explorers are polled once per tick (the link's period,
/// 5 ms in the shipped scenarios). Returns the raw map (eq. 12), the smallest readings every cell
/// gave on the way (its baseline: what it sees of the robot itself) and the robot's time spent.
pub fn explore_map(
    t: &mut Ticker,
    poses: &KeyPoses,
    cal: &SkinCalibration,
) -> Result<(SensoryMotorMap, HostView, f64), CliError> {
    let dof = t.dof();
    let named: Vec<NamedPose> = poses
        .poses
        .iter()
        .map(|(name, q)| NamedPose {
            name: name.clone(),
            joints_rad: q.clone(),
        })
        .collect();
    let bad = |e: selforg::ExploreError| CliError::runtime(format!("sensory-motor map: {e}"));
    let mut x = SmmExplorer::new(PatternConfig::default(), dof, named).map_err(bad)?;
    let mut view = HostView::default();
    let mut input = wait_for_network(t, &mut view, cal)?;
    let start = input.time_s();
    let mut view = HostView::default();
    let mut cmd = vec![0.0; dof];
    // 1. Structural exploration (001 §4.2, eq. 4): which DoF moves which cell. Standing; lying
    //    as well when a DoF column stays empty (§4.2.1), the two matrices OR-ed.
    let mut activity: Option<ActivityMatrix> = None;
    for lying in [false, true] {
        let mut s = StructuralExplorer::new(ExplorerConfig::default(), dof).map_err(bad)?;
        let mut lay_down = lying;
        while let Some(v) = s
            .poll_command(input.time_s(), &input.encoders.q_rad)
            .map_err(bad)?
        {
            cmd = v.velocities_rad_s;
            let request = std::mem::take(&mut lay_down).then_some(OperatorRequest::LayDown);
            input = t.command(&cmd, request)?;
            view.take(&input);
            for (ts, id, a) in accel_samples(&input) {
                s.handle_sample(ts, id, a).map_err(bad)?;
            }
        }
        let r = s.finish().map_err(bad)?;
        let again = !lying && r.needs_second_orientation();
        activity = Some(match activity {
            None => r.matrix,
            Some(m) => m.or(&r.matrix).map_err(|e| {
                CliError::runtime(format!("activity matrix: OR of the orientations: {e}"))
            })?,
        });
        if !again {
            break;
        }
    }
    let activity = activity.expect("one orientation explored");
    cmd.iter_mut().for_each(|v| *v = 0.0);
    input = t.command(&cmd, Some(OperatorRequest::StandUp))?;
    view.take(&input);
    // 2. The sensory-motor map over the key poses (eq. 5–12).
    let mut current: Option<String> = None;
    while let Some(v) = x
        .poll_command(input.time_s(), &input.encoders.q_rad)
        .map_err(bad)?
    {
        cmd = v.velocities_rad_s;
        let progress = x.progress();
        // the baseline of a pose: what the cells read while the robot stands still in it
        // (the settle before the patterns; the patterns turn cells towards or away from the
        // robot's own parts, their minimum would under-correct the pose itself)
        view.learning = progress.phase == selforg::Phase::PoseSettle;
        let pose = progress.pose;
        if pose != current {
            if let Some(name) = current.take() {
                view.tile_baseline
                    .insert(name, std::mem::take(&mut view.minimum));
            }
            view.minimum.clear();
            current = pose;
        }
        input = t.velocity(&cmd)?;
        view.take(&input);
        for (ts, id, a) in accel_samples(&input) {
            x.handle_sample(ts, id, a).map_err(bad)?;
        }
    }
    let r = x.finish().map_err(bad)?;
    // 3. Decoupling (eq. 13): W_p ∘ AM, reaction vectors shorter than the suppression threshold
    //    cut, the others normalized. Without it every cell's row holds eq. 12's noise ratio
    //    (about ±1/3 per DoF) for the DoFs that do not move it — the chest cells, on the static
    //    torso, would drive every arm joint.
    let map = r
        .map
        .decoupled(&activity, SUPPRESSION_THRESHOLD)
        .map_err(|e| CliError::runtime(format!("sensory-motor map: {e}")))?;
    if let Some(name) = current.take() {
        let m = std::mem::take(&mut view.minimum);
        view.tile_baseline.insert(name, m);
    }
    // the overall baseline: the smallest over every pose
    let mut all: BTreeMap<u16, (f64, f64)> = BTreeMap::new();
    for b in view.tile_baseline.values() {
        for (&id, &(f, p)) in b {
            let e = all.entry(id).or_insert((f, p));
            e.0 = e.0.min(f);
            e.1 = e.1.min(p);
        }
    }
    view.baseline = all;
    Ok((map, view, input.time_s() - start))
}

// ---------------------------------------------------------------------------------------------
// The grasp loop

/// One entered state of the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StateAt {
    pub state: String,
    pub t: f64,
}

/// What a grasp run did.
#[derive(Debug, Clone, Serialize)]
pub struct GraspReport {
    /// held | cancelled | failed | safe.
    pub outcome: Outcome,
    pub reason: String,
    pub states: Vec<StateAt>,
    /// Largest total normal force on any cell (N, ground truth, every control step).
    pub max_cell_force_n: f64,
    /// Largest contact force on any link (N, ground truth, every control step): what the skin
    /// feels and what lands on the links' bare, cell-less spots.
    pub max_link_force_n: f64,
    /// Largest |τ_ext,d| the robot read from its joint torque estimate (N·m).
    pub max_external_torque_nm: f64,
    /// From the launch (entering `open`) to entering `hold`, simulated seconds.
    pub time_to_hold_s: Option<f64>,
    /// How far the reported body moved from its start (m, ground truth).
    pub object_displacement_m: Option<f64>,
    pub object: Option<String>,
    pub damage_bound_n: f64,
    /// No cell carried more than the damage bound (`max_cell_force_n`).
    pub cell_damage_ok: bool,
    /// No contact on any link, cell or bare, carried more than the damage bound
    /// (`max_link_force_n`).
    pub link_damage_ok: bool,
    /// Both: no contact force above the damage bound in the run.
    pub damage_ok: bool,
    /// After entering `safe`: joint-space path (rad, Σ of the largest DoF step) and the slowest
    /// commanded speed (rad/s, largest DoF) while some cell still felt a force.
    pub safe_path_rad: Option<f64>,
    pub safe_min_speed_rad_s: Option<f64>,
    /// Simulated time of the grasp run and of the exploration before it.
    pub sim_time_s: f64,
    pub explore_time_s: f64,
    pub cells: usize,
    pub area_cells: BTreeMap<String, usize>,
}

/// Name of the map tile nearest to `q` (whose baseline the readings use).
fn map_tile(c: &GraspController, q: &[f64]) -> String {
    c.map()
        .nearest_tile(q)
        .map(|t| t.name.clone())
        .unwrap_or_default()
}

fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Held => "held",
        Outcome::Cancelled => "cancelled",
        Outcome::Failed => "failed",
        Outcome::Safe => "safe",
    }
}

pub fn outcome_str(o: Outcome) -> &'static str {
    outcome_name(o)
}

/// What the grasp run's report takes from the world's truth, read by the link's probe after
/// every control tick of the scene (engine side: the controller never sees it).
#[derive(Debug, Default)]
pub struct GraspTruth {
    object: Option<String>,
    start_pos: Option<Vector3<f64>>,
    end_pos: Option<Vector3<f64>>,
    max_cell_force_n: f64,
    max_link_force_n: f64,
    stimuli: Vec<world::CellStimulus>,
}

impl GraspTruth {
    fn object_pos(&self, c: &CoSim) -> Option<Vector3<f64>> {
        let n = self.object.as_ref()?;
        c.world
            .bodies()
            .iter()
            .find(|b| &b.name == n)
            .map(|b| b.world_pose().translation.vector)
    }

    pub fn probe(&mut self, c: &CoSim) {
        c.world.cell_stimuli(&mut self.stimuli);
        for s in &self.stimuli {
            self.max_cell_force_n = self.max_cell_force_n.max(s.total_force_n());
        }
        let trace = tracing::enabled!(target: "hexskin::grasp::contacts", tracing::Level::DEBUG);
        let (links, poses) = (&c.world.robot().links, c.world.link_poses());
        for ct in c.world.contacts() {
            self.max_link_force_n = self.max_link_force_n.max(ct.force_n.norm());
            if trace {
                let local = poses[ct.link].inverse_transform_point(&ct.point_m);
                tracing::debug!(
                    target: "hexskin::grasp::contacts",
                    "t {:.3} contact {} {:?} at {:.3?} (link frame {:.3?}) {:.2} N",
                    c.world.time_s(),
                    links[ct.link].name,
                    ct.source,
                    ct.point_m.coords.as_slice(),
                    local.coords.as_slice(),
                    ct.force_n.norm()
                );
            }
        }
        self.end_pos = self.object_pos(c);
    }
}

/// The skin calibration a run uses: the given file, or one exported from the scenario's skin
/// with the default reconstruction error ([`calibrate::CalibrationNoise::default`]) for `seed`
/// — as if the robot's skin had been reconstructed before the run.
pub fn calibration_for(
    l: &LoadedControl,
    seed: u64,
    given: Option<&SkinCalibration>,
) -> Result<SkinCalibration, CliError> {
    if let Some(c) = given {
        return Ok(c.clone());
    }
    let mut c = CoSim::from_scenario(&l.scenario(true), seed)?;
    let ids = calibrate::organize(&mut c)?;
    let noise = calibrate::CalibrationNoise::default();
    let source = format!(
        "exported from {} (seed {seed}), {}",
        l.origin,
        noise.describe()
    );
    calibrate::export(&c, &ids, noise, seed, source)
}

/// The robot's own model, from the scenario's `[robot]` (a file a user writes).
pub fn robot_model(l: &LoadedControl) -> Result<body::Robot, CliError> {
    let section = l
        .file
        .robot
        .as_ref()
        .ok_or_else(|| CliError::input(format!("{}: no [robot] section", l.origin)))?;
    crate::cosim::load_robot(section, &l.base_dir(), &l.origin)
}

fn check_grasp_section(l: &LoadedControl, g: &GraspSection) -> Result<(), CliError> {
    if !(g.control_rate_hz.is_finite() && g.control_rate_hz > 0.0 && g.control_rate_hz <= 1000.0) {
        return Err(l.field_error(
            "grasp.control_rate_hz",
            &format!("a rate in (0, 1000] Hz, got {}", g.control_rate_hz),
        ));
    }
    if !(g.damage_bound_n.is_finite() && g.damage_bound_n > 0.0) {
        return Err(l.field_error(
            "grasp.damage_bound_n",
            &format!("must be > 0, got {}", g.damage_bound_n),
        ));
    }
    for (field, v) in [
        ("noise_nm", g.joint_torque_sensor.noise_nm),
        ("resolution_nm", g.joint_torque_sensor.resolution_nm),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(l.field_error(
                &format!("grasp.joint_torque_sensor.{field}"),
                &format!("must be >= 0, got {v}"),
            ));
        }
    }
    if !(g.after_outcome_s.is_finite() && g.after_outcome_s >= 0.0) {
        return Err(l.field_error(
            "grasp.after_outcome_s",
            &format!("must be >= 0, got {}", g.after_outcome_s),
        ));
    }
    Ok(())
}

/// What the robot side of a grasp needs before it starts: its own model, key poses, machine,
/// touch areas (by calibrated cell) and the skin calibration.
pub struct GraspSetup {
    pub poses: KeyPoses,
    pub machine: GraspConfig,
    pub areas: TouchAreas,
    pub cal: SkinCalibration,
    pub duration_s: f64,
    pub after_outcome_s: f64,
}

/// Everything the robot side of a grasp scenario knows, from its file (and `calibration`, else
/// [`calibration_for`]).
pub fn grasp_setup(
    l: &LoadedControl,
    seed: u64,
    calibration: Option<&SkinCalibration>,
) -> Result<GraspSetup, CliError> {
    let g = grasp_section(l)?;
    let robot = robot_model(l)?;
    let (poses, machine) = load_machine(l, g, robot.dof())?;
    let cal = calibration_for(l, seed, calibration)?;
    cal.check_links(robot.links.iter().map(|k| k.name.as_str()))
        .map_err(|e| CliError::input(e.0))?;
    let areas = resolve_areas(l, "grasp.areas", &g.areas, &robot, &cal, &poses)?;
    Ok(GraspSetup {
        poses,
        machine,
        areas,
        cal,
        duration_s: l.file.run.unwrap_or_default().duration_s,
        after_outcome_s: g.after_outcome_s,
    })
}

/// The `[grasp]` section, checked.
pub fn grasp_section(l: &LoadedControl) -> Result<&GraspSection, CliError> {
    let g = l
        .file
        .grasp
        .as_ref()
        .ok_or_else(|| CliError::input(format!("{}: no [grasp] section", l.origin)))?;
    check_grasp_section(l, g)?;
    Ok(g)
}

/// The robot side of a grasp over any [`RobotLink`] (in-process, or another process's world over
/// zenoh): explore the map alone ([`Stage::Alone`]), then the grasp in the scene.
pub fn grasp_robot(link: &mut dyn RobotLink, setup: GraspSetup) -> Result<GraspSide, CliError> {
    let area_cells = setup
        .areas
        .areas()
        .iter()
        .map(|a| (a.name.clone(), a.cells.len()))
        .collect();
    let cells = setup.cal.len();
    // 1. Self-exploration of the map, the robot alone.
    let (map, learnt, explore_time_s) = {
        let mut t = Ticker::start(link, Stage::Alone)?;
        explore_map(&mut t, &setup.poses, &setup.cal)?
    };
    // 2. The grasp.
    let controller = GraspController::new(setup.machine, setup.areas, setup.poses, map)
        .map_err(|e| CliError::input(format!("grasp: {e}")))?;
    let mut view = HostView {
        baseline: learnt.baseline,
        tile_baseline: learnt.tile_baseline,
        ..Default::default()
    };
    let mut t = Ticker::start(link, Stage::Scene)?;
    let first = wait_for_network(&mut t, &mut view, &setup.cal)?;
    let mut side = grasp_loop(
        &mut t,
        controller,
        view,
        first,
        setup.duration_s,
        setup.after_outcome_s,
    )?;
    side.explore_time_s = explore_time_s;
    side.cells = cells;
    side.area_cells = area_cells;
    Ok(side)
}

/// Run a grasp scenario in-process: the robot side ([`grasp_robot`]) over an [`EngineWorld`] of
/// the scenario, its truth probed for the report. Every observation (with the `grasp` and
/// `reaction` state changes) goes to `sink`.
pub fn run_grasp(
    l: &LoadedControl,
    seed: u64,
    sink: &mut dyn ObservationSink,
    calibration: Option<&SkinCalibration>,
) -> Result<GraspReport, CliError> {
    let setup = grasp_setup(l, seed, calibration)?;
    let g = grasp_section(l)?;
    let mut truth = GraspTruth::for_scenario(l, g, seed)?;
    let mut probe = |c: &CoSim| truth.probe(c);
    let mut world = EngineWorld::new(l, seed, ServeConfig::of(l)?, sink).with_probe(&mut probe);
    let side = grasp_robot(&mut world, setup).map_err(|e| world.take_error().unwrap_or(e))?;
    drop(world);
    Ok(truth.report(side, g.damage_bound_n))
}

impl GraspTruth {
    /// The truth a grasp scenario is judged by: which body's displacement, from where.
    pub fn for_scenario(l: &LoadedControl, g: &GraspSection, seed: u64) -> Result<Self, CliError> {
        let cosim = CoSim::from_scenario(&l.scenario(false), seed)?;
        let mut truth = GraspTruth {
            object: g.object.clone().or_else(|| {
                cosim
                    .world
                    .bodies()
                    .iter()
                    .find(|b| b.kind != world::scene::bodies::BodyKind::Table)
                    .map(|b| b.name.clone())
            }),
            ..Default::default()
        };
        truth.start_pos = truth.object_pos(&cosim);
        if let (Some(n), None) = (&g.object, truth.start_pos) {
            return Err(l.field_error("grasp.object", &format!("no body named \"{n}\" in [world]")));
        }
        Ok(truth)
    }

    pub fn max_cell_force_n(&self) -> f64 {
        self.max_cell_force_n
    }

    pub fn max_link_force_n(&self) -> f64 {
        self.max_link_force_n
    }

    pub fn object(&self) -> Option<&str> {
        self.object.as_deref()
    }

    /// How far the reported body moved from its start (m).
    pub fn displacement_m(&self) -> Option<f64> {
        Some((self.end_pos? - self.start_pos?).norm())
    }

    /// The whole report: the robot side's account and the truth's.
    pub fn report(&self, side: GraspSide, damage_bound_n: f64) -> GraspReport {
        let (cell, link) = (self.max_cell_force_n, self.max_link_force_n);
        GraspReport {
            outcome: side.outcome,
            reason: side.reason,
            states: side.states,
            max_cell_force_n: cell,
            max_link_force_n: link,
            time_to_hold_s: side.time_to_hold_s,
            object_displacement_m: match (self.start_pos, self.end_pos) {
                (Some(a), Some(b)) => Some((b - a).norm()),
                _ => None,
            },
            object: self.object.clone(),
            damage_bound_n,
            max_external_torque_nm: side.max_external_torque_nm,
            cell_damage_ok: cell <= damage_bound_n,
            link_damage_ok: link <= damage_bound_n,
            damage_ok: cell <= damage_bound_n && link <= damage_bound_n,
            safe_path_rad: side.safe_path_rad,
            safe_min_speed_rad_s: side.safe_min_speed_rad_s,
            sim_time_s: side.end_s,
            explore_time_s: side.explore_time_s,
            cells: side.cells,
            area_cells: side.area_cells,
        }
    }
}

/// What the robot side of a grasp run knows at its end.
#[derive(Debug, Clone, Serialize)]
pub struct GraspSide {
    pub outcome: Outcome,
    pub reason: String,
    pub states: Vec<StateAt>,
    pub time_to_hold_s: Option<f64>,
    pub max_external_torque_nm: f64,
    pub safe_path_rad: Option<f64>,
    pub safe_min_speed_rad_s: Option<f64>,
    /// The scene's clock at the end (s).
    pub end_s: f64,
    pub explore_time_s: f64,
    pub cells: usize,
    pub area_cells: BTreeMap<String, usize>,
}

/// The grasp controller over a link, one control step per tick, until `duration_s` of the
/// robot's clock or `after_outcome_s` after an outcome state.
fn grasp_loop(
    t: &mut Ticker,
    mut controller: GraspController,
    mut view: HostView,
    first: RobotInput,
    duration_s: f64,
    after_outcome_s: f64,
) -> Result<GraspSide, CliError> {
    let publish = |t: &mut Ticker, t_ns: u64, source: &str, state: &str, detail: String| {
        t.publish(StateChange {
            t_ns,
            source: source.into(),
            state: state.into(),
            detail,
        })
    };
    let mut states = vec![StateAt {
        state: controller.state().to_string(),
        t: 0.0,
    }];
    publish(t, 0, "grasp", controller.state(), "initial".into())?;
    let dof = t.dof();
    let mut cmd = vec![0.0; dof];
    let mut max_torque: f64 = 0.0;
    let mut reaction_active = false;
    let mut outcome_at: Option<f64> = None;
    let mut last_reason = String::new();
    let mut launch_s: Option<f64> = None;
    let mut hold_s: Option<f64> = None;
    let mut safe_path: Option<f64> = None;
    let mut safe_min: Option<f64> = None;
    let total_ticks = (duration_s / t.period_s()).round() as u64;
    let mut input = first;
    let mut last_q = input.encoders.q_rad.clone();
    for _ in 0..total_ticks {
        let now = input.time_s();
        let t_ns = input.t_ns;
        for ev in view.events.drain(..) {
            controller.handle_event(ev);
        }
        if let Some(tau) = input.joint_torques.last() {
            max_torque = max_torque.max(control::joint_torque::max_abs_nm(&tau.tau_nm));
            controller.handle_external_torque(&tau.tau_nm);
        }
        let readings: Vec<CellReading> = view.readings.values().copied().collect();
        let q = input.encoders.q_rad.clone();
        view.tile = Some(map_tile(&controller, &q));
        let step = controller
            .step(now, &q, &readings)
            .map_err(|e| CliError::runtime(format!("grasp controller: {e}")))?;
        if let Some(tr) = &step.transition {
            states.push(StateAt {
                state: tr.to.clone(),
                t: now,
            });
            let detail = serde_json::json!({
                "from": tr.from, "trigger": tr.trigger, "reason": tr.reason,
            })
            .to_string();
            publish(t, t_ns, "grasp", &tr.to, detail)?;
            let directives =
                serde_json::to_string(&controller.machine().spec().directives).unwrap_or_default();
            publish(t, t_ns, "reaction", &tr.to, directives)?;
            if tr.to == control::grasp::states::OPEN && launch_s.is_none() {
                launch_s = Some(now);
            }
            if tr.to == control::grasp::states::HOLD && hold_s.is_none() {
                hold_s = Some(now);
            }
            if tr.to == control::grasp::states::SAFE && safe_path.is_none() {
                safe_path = Some(0.0);
            }
            match controller.outcome() {
                Some(_) => {
                    last_reason = if tr.reason.is_empty() {
                        tr.trigger.clone()
                    } else {
                        tr.reason.clone()
                    };
                    outcome_at.get_or_insert(now);
                }
                None => outcome_at = None,
            }
        }
        let tactile = step.tactile_rad_s.amax();
        if (tactile > 0.005) != reaction_active {
            reaction_active = !reaction_active;
            let active_cells: Vec<u16> = readings
                .iter()
                .filter(|r| controller.reaction().gains(r.cell_id).drive(r) != 0.0)
                .map(|r| r.cell_id)
                .collect();
            let detail = serde_json::json!({
                "max_rad_s": tactile, "cells": active_cells,
            })
            .to_string();
            let state = if reaction_active { "active" } else { "idle" };
            publish(t, t_ns, "reaction", state, detail)?;
        }
        cmd = step.omega_rad_s.iter().copied().collect();
        tracing::debug!(
            target: "hexskin::grasp",
            "t {now:.2} {} q {:.2?} admittance {:.3?} tactile {:.3?} trajectory {:.3?}",
            controller.state(),
            q,
            step.admittance_rad_s.as_slice(),
            step.tactile_rad_s.as_slice(),
            step.trajectory_rad_s.as_slice(),
        );
        if let Some(p) = safe_path.as_mut() {
            let d = q
                .iter()
                .zip(&last_q)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            *p += d;
            if view.force_level.values().any(|&lv| lv >= 1) {
                let speed = step.omega_rad_s.amax();
                safe_min = Some(safe_min.map_or(speed, |m: f64| m.min(speed)));
            }
        }
        last_q = q;
        if outcome_at.is_some_and(|t0| now - t0 >= after_outcome_s) {
            break;
        }
        input = t.velocity(&cmd)?;
        view.take(&input);
    }
    let end_s = input.time_s();
    let (outcome, reason) = match controller.outcome() {
        Some(o) => (o, last_reason),
        None => (
            Outcome::Failed,
            format!(
                "run ended after {end_s:.1} s in state {}",
                controller.state()
            ),
        ),
    };
    Ok(GraspSide {
        outcome,
        reason,
        states,
        time_to_hold_s: match (launch_s, hold_s) {
            (Some(a), Some(b)) => Some(b - a),
            _ => None,
        },
        max_external_torque_nm: max_torque,
        safe_path_rad: safe_path,
        safe_min_speed_rad_s: safe_min,
        end_s,
        explore_time_s: 0.0,
        cells: 0,
        area_cells: BTreeMap::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped machine file is exactly the Table 4 defaults of `GraspConfig::default()`.
    #[test]
    fn shipped_machine_file_is_table_4() {
        let dir = crate::cmd::grasp::configs_dir();
        let text = std::fs::read_to_string(dir.join("machine.toml")).unwrap();
        let f: MachineFile = toml::from_str(&text).unwrap();
        assert_eq!(f.machine, GraspConfig::default());
        assert_eq!(f.key_poses.len(), 4);
    }

    /// The joint torque sensor's truth is Σ Jᵀ F over the world's contacts (checked against
    /// `Robot::point_jacobian`, which recomputes the kinematics from q), and its readings scatter
    /// around it with the configured noise, on the configured grid.
    #[test]
    fn joint_torque_sensor_reads_jt_f_with_noise() {
        let p = crate::cmd::grasp::scenario_path("computer-box").unwrap();
        let l = load_control(&p).unwrap();
        let g = l.file.grasp.as_ref().unwrap();
        let mut c = CoSim::from_scenario(&l.scenario(false), 1).unwrap();
        let (poses, _) = load_machine(&l, g, c.world.robot().dof()).unwrap();
        // the closed pose reaches into the box: the forearms press on it
        let q = poses.get("closed").unwrap().to_vec();
        c.world.set_joint_positions(&q).unwrap();
        let contacts = c.world.contacts().to_vec();
        assert!(contacts.len() >= 2, "{contacts:?}");
        let robot = c.world.robot();
        let mut want = nalgebra::DVector::zeros(robot.dof());
        for ct in &contacts {
            let j = robot.point_jacobian(&q, ct.link, &ct.point_m);
            want += j.transpose() * ct.force_n;
        }
        let truth = JointTorqueSensor::true_torque_nm(&c.world);
        for (d, (a, b)) in truth.iter().zip(want.iter()).enumerate() {
            assert!((a - b).abs() < 1e-9, "DoF {d}: {a} vs {b}");
        }
        assert!(control::joint_torque::max_abs_nm(&truth) > 2.0, "{truth:?}");

        let cfg = JointTorqueSensorConfig::default();
        let mut sensor = JointTorqueSensor::new(cfg, 7);
        let n = 2000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for _ in 0..n {
            for (r, t) in sensor.read(&c.world).iter().zip(&truth) {
                let k = r / cfg.resolution_nm;
                assert!((k - k.round()).abs() < 1e-6, "{r} is not on the grid");
                sum += r - t;
                sq += (r - t) * (r - t);
            }
        }
        let m = (n * truth.len()) as f64;
        let (mean, std) = (sum / m, (sq / m - (sum / m).powi(2)).sqrt());
        assert!(mean.abs() < 0.01, "mean error {mean}");
        assert!((std - cfg.noise_nm).abs() < 0.01, "noise {std}");
        // seeded: the same seed reads the same
        let a = JointTorqueSensor::new(cfg, 7).read(&c.world);
        let b = JointTorqueSensor::new(cfg, 7).read(&c.world);
        assert_eq!(a, b);
    }
}
