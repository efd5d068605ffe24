//! The closed tactile control loop over the co-simulation (issue 5, 001 §5–6, ARCHITECTURE
//! "one clock, one loop"): what the host decodes from the skin (samples and tactile events, by
//! cell ID) goes to the controller, whose joint velocity commands drive [`CoSim::step`].
//!
//! The controller sees only what a real host sees: joint encoders, decoded cell samples and events
//! by cell ID, and the sensory-motor map that the robot explored itself first
//! ([`explore_map`], `selforg::SmmExplorer`, 001 eq. 5–12) — never the ground-truth Jacobian. The
//! world's ground truth is read only to report (largest cell force, object displacement).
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

use crate::cosim::CoSim;
use crate::observe::{Observation, ObservationSink, StateChange};
use crate::scenario::{Loaded, ScenarioFile};
use crate::{CliError, config, locate};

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
    pub world: Option<body::WorldConfig>,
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
    pub links: Vec<String>,
    #[serde(default)]
    pub facing: Option<Facing>,
    /// Leave out the cells of these (earlier) areas.
    #[serde(default)]
    pub except: Vec<String>,
}

/// Resolve the areas to cell IDs (`ids[i]` = network ID of skin cell `i`). Errors name the file
/// line and the field: an unknown link, an unknown pose, an area with no cells, two areas sharing
/// a cell.
pub fn resolve_areas(
    l: &LoadedControl,
    prefix: &str,
    areas: &[AreaConfig],
    cosim: &CoSim,
    poses: &KeyPoses,
    ids: &[u16],
) -> Result<TouchAreas, CliError> {
    let robot = cosim.world.robot();
    let cells: Vec<_> = cosim.world.skin().cells().collect();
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
        let mut chosen = Vec::new();
        for (ci, c) in cells.iter().enumerate() {
            if !links.contains(&c.link) {
                continue;
            }
            if let Some((lp, f)) = &facing {
                let w = lp[c.link] * c.pose_in_link;
                let n = w.rotation * Vector3::z();
                let to = Point3::from(f.point_m) - Point3::from(w.translation.vector);
                let cos = n.dot(&to) / to.norm().max(1e-9);
                if cos < f.max_angle_deg.to_radians().cos() {
                    continue;
                }
            }
            if specs
                .iter()
                .any(|s: &AreaSpec| a.except.contains(&s.name) && s.cells.contains(&ids[ci]))
            {
                continue;
            }
            chosen.push(ids[ci]);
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
    TouchAreas::new(specs, ids.iter().copied()).map_err(|e| {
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
    pub fn true_torque_nm(world: &body::physics::World) -> Vec<f64> {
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
    pub fn read(&mut self, world: &body::physics::World) -> Vec<f64> {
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

/// Drops every observation.
pub struct NullSink;

impl ObservationSink for NullSink {
    fn observe(&mut self, _: &Observation) -> Result<(), CliError> {
        Ok(())
    }
}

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

/// Forwards every observation and keeps what the controller needs.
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

/// Step at rest until the network is organized and every cell has sent a sample.
pub fn wait_for_network(
    cosim: &mut CoSim,
    sink: &mut dyn ObservationSink,
    view: &mut HostView,
) -> Result<(), CliError> {
    let zero = vec![0.0; cosim.world.robot().dof()];
    let cells = cosim.world.skin().cell_count();
    loop {
        cosim.step(&zero, &mut Tap { next: sink, view })?;
        if cosim.sim.host.view_complete() && view.readings.len() >= cells {
            return Ok(());
        }
        if cosim.world.time_s() > 5.0 {
            return Err(CliError::runtime(format!(
                "the skin network did not organize within 5 s: {} of {cells} cells streamed",
                view.readings.len()
            )));
        }
    }
}

/// Network ID of every skin cell, in skin order.
pub fn cell_ids(cosim: &CoSim) -> Vec<u16> {
    cosim.sim.cells.iter().map(|c| c.id()).collect()
}

struct Accel<'a> {
    next: &'a mut dyn ObservationSink,
    samples: Vec<(u64, u16, [f64; 3])>,
    view: HostView,
}

impl ObservationSink for Accel<'_> {
    fn observe(&mut self, o: &Observation) -> Result<(), CliError> {
        if let Observation::Sample(s) = o {
            if s.fresh & 0b11 != 0 {
                self.view.sample(s.cell_id, s.force_n, s.proximity);
            }
            if s.fresh & 0b100 != 0 {
                self.samples.push((s.t_ns, s.cell_id, s.accel_mps2));
            }
        }
        self.next.observe(o)
    }
}

/// The robot explores its sensory-motor map itself (001 §4.3, eq. 5–12: `selforg::SmmExplorer`
/// over the key poses, accelerometer samples by cell ID through the emulated network) in
/// `cosim`, a world without objects. Returns the raw map (eq. 12), the smallest readings every
/// cell gave on the way (its baseline: what it sees of the robot itself) and the simulated time.
pub fn explore_map(
    cosim: &mut CoSim,
    poses: &KeyPoses,
    sink: &mut dyn ObservationSink,
) -> Result<(SensoryMotorMap, HostView, f64), CliError> {
    let dof = cosim.world.robot().dof();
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
    wait_for_network(cosim, sink, &mut view)?;
    let start = cosim.world.time_s();
    let mut acc = Accel {
        next: sink,
        samples: Vec::new(),
        view: HostView::default(),
    };
    let mut cmd = vec![0.0; dof];
    // 1. Structural exploration (001 §4.2, eq. 4): which DoF moves which cell. Standing; lying
    //    as well when a DoF column stays empty (§4.2.1), the two matrices OR-ed.
    let standing = cosim.world.robot().base_pose;
    let mut activity: Option<ActivityMatrix> = None;
    for lying in [false, true] {
        if lying {
            cosim
                .world
                .set_base_pose(crate::cmd::explore::lying_pose(&standing));
        }
        let mut s = StructuralExplorer::new(ExplorerConfig::default(), dof).map_err(bad)?;
        let mut k = 0u64;
        loop {
            if k % 5 == 0 {
                match s
                    .poll_command(cosim.world.time_s(), cosim.world.q())
                    .map_err(bad)?
                {
                    Some(v) => cmd = v.velocities_rad_s,
                    None => break,
                }
            }
            cosim.step(&cmd, &mut acc)?;
            for (t, id, a) in acc.samples.drain(..) {
                s.handle_sample(t as f64 * 1e-9, id, Vector3::from(a))
                    .map_err(bad)?;
            }
            k += 1;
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
    cosim.world.set_base_pose(standing);
    let activity = activity.expect("one orientation explored");
    cmd.iter_mut().for_each(|v| *v = 0.0);
    cosim.step(&cmd, &mut acc)?;
    acc.samples.clear();
    // 2. The sensory-motor map over the key poses (eq. 5–12).
    let mut k = 0u64;
    let mut current: Option<String> = None;
    loop {
        if k % 5 == 0 {
            match x
                .poll_command(cosim.world.time_s(), cosim.world.q())
                .map_err(bad)?
            {
                Some(v) => cmd = v.velocities_rad_s,
                None => break,
            }
        }
        let progress = x.progress();
        // the baseline of a pose: what the cells read while the robot stands still in it
        // (the settle before the patterns; the patterns turn cells towards or away from the
        // robot's own parts, their minimum would under-correct the pose itself)
        acc.view.learning = progress.phase == selforg::Phase::PoseSettle;
        let pose = progress.pose;
        if pose != current {
            if let Some(name) = current.take() {
                acc.view
                    .tile_baseline
                    .insert(name, std::mem::take(&mut acc.view.minimum));
            }
            acc.view.minimum.clear();
            current = pose;
        }
        cosim.step(&cmd, &mut acc)?;
        for (t, id, a) in acc.samples.drain(..) {
            x.handle_sample(t as f64 * 1e-9, id, Vector3::from(a))
                .map_err(bad)?;
        }
        k += 1;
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
        let m = std::mem::take(&mut acc.view.minimum);
        acc.view.tile_baseline.insert(name, m);
    }
    // the overall baseline: the smallest over every pose
    let mut all: BTreeMap<u16, (f64, f64)> = BTreeMap::new();
    for b in acc.view.tile_baseline.values() {
        for (&id, &(f, p)) in b {
            let e = all.entry(id).or_insert((f, p));
            e.0 = e.0.min(f);
            e.1 = e.1.min(p);
        }
    }
    acc.view.baseline = all;
    Ok((map, acc.view, cosim.world.time_s() - start))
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

/// Run a grasp scenario: explore the map in a bare world, then the grasp in the scenario's world.
/// Every observation (with the `grasp` and `reaction` state changes) goes to `sink`.
pub fn run_grasp(
    l: &LoadedControl,
    seed: u64,
    sink: &mut dyn ObservationSink,
) -> Result<GraspReport, CliError> {
    let g = l
        .file
        .grasp
        .as_ref()
        .ok_or_else(|| CliError::input(format!("{}: no [grasp] section", l.origin)))?;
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
    let mut cosim = CoSim::from_scenario(&l.scenario(false), seed)?;
    let dof = cosim.world.robot().dof();
    let (poses, machine) = load_machine(l, g, dof)?;
    // The network gives out the cell IDs while it organizes (a few ms of simulated time).
    let mut view = HostView::default();
    wait_for_network(&mut cosim, sink, &mut view)?;
    let ids = cell_ids(&cosim);
    let areas = resolve_areas(l, "grasp.areas", &g.areas, &cosim, &poses, &ids)?;
    if std::env::var_os("HEXSKIN_GRASP_TRACE").is_some() {
        let robot = cosim.world.robot();
        for (i, c) in cosim.world.skin().cells().enumerate() {
            eprintln!(
                "cell {} on {} in {:?}",
                ids[i],
                robot.links[c.link].name,
                areas.kind_of(ids[i])
            );
        }
    }
    let area_cells = areas
        .areas()
        .iter()
        .map(|a| (a.name.clone(), a.cells.len()))
        .collect();

    // 1. Self-exploration of the map, in the same robot without the objects.
    let mut bare = CoSim::from_scenario(&l.scenario(true), seed)?;
    // (its observations stay private: its clock is not the grasp run's)
    let (map, learnt, explore_time_s) = explore_map(&mut bare, &poses, &mut NullSink)?;
    view.baseline = learnt.baseline;
    view.tile_baseline = learnt.tile_baseline;
    if cell_ids(&bare) != ids {
        return Err(CliError::runtime(
            "the exploration run gave the cells other IDs than the grasp run",
        ));
    }
    drop(bare);

    // 2. The grasp.
    let mut controller = GraspController::new(machine, areas, poses, map)
        .map_err(|e| CliError::input(format!("{}: grasp: {e}", l.origin)))?;
    let run = l.file.run.unwrap_or_default();
    let step_s = cosim.world.config().step_s;
    let every = ((1.0 / g.control_rate_hz) / step_s).round().max(1.0) as u64;
    let total_steps = (run.duration_s / step_s).round() as u64;
    let object_name = g.object.clone().or_else(|| {
        cosim
            .world
            .bodies()
            .iter()
            .find(|b| b.kind != body::world::bodies::BodyKind::Table)
            .map(|b| b.name.clone())
    });
    let object_pos = |c: &CoSim| {
        object_name.as_ref().and_then(|n| {
            c.world
                .bodies()
                .iter()
                .find(|b| &b.name == n)
                .map(|b| b.world_pose().translation.vector)
        })
    };
    if let Some(n) = &g.object {
        if object_pos(&cosim).is_none() {
            return Err(l.field_error("grasp.object", &format!("no body named \"{n}\" in [world]")));
        }
    }
    let start_pos = object_pos(&cosim);

    let publish =
        |sink: &mut dyn ObservationSink, t_ns: u64, source: &str, state: &str, detail: String| {
            sink.observe(&Observation::State(StateChange {
                t_ns,
                source: source.into(),
                state: state.into(),
                detail,
            }))
        };
    let mut states = vec![StateAt {
        state: controller.state().to_string(),
        t: 0.0,
    }];
    publish(sink, 0, "grasp", controller.state(), "initial".into())?;
    let mut cmd = vec![0.0; dof];
    let mut stimuli = Vec::new();
    let mut max_force: f64 = 0.0;
    let mut max_link_force: f64 = 0.0;
    let mut max_torque: f64 = 0.0;
    let mut torque_sensor = JointTorqueSensor::new(g.joint_torque_sensor, seed);
    let mut reaction_active = false;
    let mut outcome_at: Option<f64> = None;
    let mut last_reason = String::new();
    let mut launch_s: Option<f64> = None;
    let mut hold_s: Option<f64> = None;
    let mut safe_path: Option<f64> = None;
    let mut safe_min: Option<f64> = None;
    let mut last_q = cosim.world.q().to_vec();
    // HEXSKIN_GRASP_TRACE=1 (every 0.5 s) or =SECONDS: a trace line per period on stderr
    let trace_every = std::env::var("HEXSKIN_GRASP_TRACE").ok().map(|v| {
        let period_s = v
            .parse::<f64>()
            .ok()
            .filter(|p| *p > 0.0 && *p != 1.0)
            .unwrap_or(0.5);
        ((period_s * g.control_rate_hz).round() as u64).max(1)
    });
    for k in 0..total_steps {
        if k % every == 0 {
            let t = cosim.world.time_s();
            let t_ns = cosim.now_ns();
            for ev in view.events.drain(..) {
                if trace_every.is_some() && ev.modality == Modality::Force {
                    eprintln!(
                        "t {t:.3} force event cell {} ({:?}) level {} rho {:.3}",
                        ev.cell_id,
                        controller.areas().kind_of(ev.cell_id),
                        ev.level,
                        view.readings.get(&ev.cell_id).map_or(0.0, |r| r.force_rho)
                    );
                }
                controller.handle_event(ev);
            }
            let tau = torque_sensor.read(&cosim.world);
            max_torque = max_torque.max(control::joint_torque::max_abs_nm(&tau));
            controller.handle_external_torque(&tau);
            let readings: Vec<CellReading> = view.readings.values().copied().collect();
            let q = cosim.world.q().to_vec();
            view.tile = Some(map_tile(&controller, &q));
            let step = controller
                .step(t, &q, &readings)
                .map_err(|e| CliError::runtime(format!("grasp controller: {e}")))?;
            if let Some(tr) = &step.transition {
                states.push(StateAt {
                    state: tr.to.clone(),
                    t,
                });
                let detail = serde_json::json!({
                    "from": tr.from, "trigger": tr.trigger, "reason": tr.reason,
                })
                .to_string();
                publish(sink, t_ns, "grasp", &tr.to, detail)?;
                let directives = serde_json::to_string(&controller.machine().spec().directives)
                    .unwrap_or_default();
                publish(sink, t_ns, "reaction", &tr.to, directives)?;
                if tr.to == control::grasp::states::OPEN && launch_s.is_none() {
                    launch_s = Some(t);
                }
                if tr.to == control::grasp::states::HOLD && hold_s.is_none() {
                    hold_s = Some(t);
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
                        outcome_at.get_or_insert(t);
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
                publish(sink, t_ns, "reaction", state, detail)?;
            }
            cmd = step.omega_rad_s.iter().copied().collect();
            if trace_every.is_some_and(|n| k % (every * n) == 0) {
                let top: Vec<(u16, f64, f64)> = readings
                    .iter()
                    .filter(|r| {
                        controller.reaction().gains(r.cell_id).drive(r) != 0.0 || r.force_rho > 0.04
                    })
                    .map(|r| (r.cell_id, r.force_rho, r.proximity_rho))
                    .collect();
                eprintln!(
                    "t {t:.2} {} q {:?} tau {:?} adm {:?} tact {:?} traj {:?} active {:?}",
                    controller.state(),
                    q.iter()
                        .map(|v| (v * 100.0).round() / 100.0)
                        .collect::<Vec<_>>(),
                    tau.iter()
                        .map(|v| (v * 100.0).round() / 100.0)
                        .collect::<Vec<_>>(),
                    step.admittance_rad_s
                        .iter()
                        .map(|v| (v * 1000.0).round() / 1000.0)
                        .collect::<Vec<_>>(),
                    step.tactile_rad_s
                        .iter()
                        .map(|v| (v * 1000.0).round() / 1000.0)
                        .collect::<Vec<_>>(),
                    step.trajectory_rad_s
                        .iter()
                        .map(|v| (v * 1000.0).round() / 1000.0)
                        .collect::<Vec<_>>(),
                    top
                );
                if std::env::var_os("HEXSKIN_GRASP_TRACE_CONTACTS").is_some() {
                    let links = &cosim.world.robot().links;
                    let poses = cosim.world.link_poses();
                    for ct in cosim.world.contacts() {
                        let local = poses[ct.link].inverse_transform_point(&ct.point_m);
                        eprintln!(
                            "  contact {} {:?} at {:.3?} (link frame {:.3?}) {:.2} N",
                            links[ct.link].name,
                            ct.source,
                            ct.point_m.coords.as_slice(),
                            local.coords.as_slice(),
                            ct.force_n.norm()
                        );
                    }
                }
            }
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
            cosim.world.cell_stimuli(&mut stimuli);
            for s in &stimuli {
                max_force = max_force.max(s.total_force_n());
            }
            for ct in cosim.world.contacts() {
                max_link_force = max_link_force.max(ct.force_n.norm());
            }
            if outcome_at.is_some_and(|t0| t - t0 >= g.after_outcome_s) {
                break;
            }
        }
        cosim.step(
            &cmd,
            &mut Tap {
                next: sink,
                view: &mut view,
            },
        )?;
    }
    let (outcome, reason) = match controller.outcome() {
        Some(o) => (o, last_reason),
        None => (
            Outcome::Failed,
            format!(
                "run ended after {:.1} s in state {}",
                cosim.world.time_s(),
                controller.state()
            ),
        ),
    };
    let end_pos = object_pos(&cosim);
    Ok(GraspReport {
        outcome,
        reason,
        states,
        max_cell_force_n: max_force,
        max_link_force_n: max_link_force,
        time_to_hold_s: match (launch_s, hold_s) {
            (Some(a), Some(b)) => Some(b - a),
            _ => None,
        },
        object_displacement_m: match (start_pos, end_pos) {
            (Some(a), Some(b)) => Some((b - a).norm()),
            _ => None,
        },
        object: object_name,
        damage_bound_n: g.damage_bound_n,
        max_external_torque_nm: max_torque,
        cell_damage_ok: max_force <= g.damage_bound_n,
        link_damage_ok: max_link_force <= g.damage_bound_n,
        damage_ok: max_force <= g.damage_bound_n && max_link_force <= g.damage_bound_n,
        safe_path_rad: safe_path,
        safe_min_speed_rad_s: safe_min,
        sim_time_s: cosim.world.time_s(),
        explore_time_s,
        cells: ids.len(),
        area_cells,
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

/// A diagnostic, not a test (it asserts nothing; run it by name with `--ignored --nocapture`):
/// docs/GRASP.md cites its output. `OBJ`, `POSE`, and `CELLS`, `SWEEP`, `MAP` choose what it prints.
#[cfg(test)]
mod diag {
    use super::*;

    /// Ground-truth proximity of every cell in a key pose, scenario world vs the exploration world.
    #[test]
    #[ignore]
    fn diag_proximity() {
        let obj = std::env::var("OBJ").unwrap_or("computer-box".into());
        let pose = std::env::var("POSE").unwrap_or("open".into());
        let p = crate::cmd::grasp::scenario_path(&obj).unwrap();
        let l = load_control(&p).unwrap();
        let g = l.file.grasp.as_ref().unwrap();
        let mut a = CoSim::from_scenario(&l.scenario(false), 1).unwrap();
        let mut b = CoSim::from_scenario(&l.scenario(true), 1).unwrap();
        let (poses, _) = load_machine(&l, g, a.world.robot().dof()).unwrap();
        let q = match poses.get(&pose) {
            Ok(q) => q.to_vec(),
            Err(_) => pose.split(',').map(|x| x.trim().parse().unwrap()).collect(),
        };
        a.world.set_joint_positions(&q).unwrap();
        b.world.set_joint_positions(&q).unwrap();
        let (mut sa, mut sb) = (Vec::new(), Vec::new());
        a.world.cell_stimuli(&mut sa);
        b.world.cell_stimuli(&mut sb);
        let cells: Vec<_> = a.world.skin().cells().cloned().collect();
        let links = a.world.robot().links.clone();
        for (i, (x, y)) in sa.iter().zip(&sb).enumerate() {
            if x.proximity_m.is_some() || y.proximity_m.is_some() {
                println!(
                    "cell {i:2} {:12} world {:?} ({:.3}) bare {:?} ({:.3})",
                    links[cells[i].link].name,
                    x.proximity_m.map(|v| (v * 1000.0).round() / 1000.0),
                    x.proximity_signal,
                    y.proximity_m.map(|v| (v * 1000.0).round() / 1000.0),
                    y.proximity_signal
                );
            }
        }
        if std::env::var_os("CELLS").is_some() {
            for (i, c) in cells.iter().enumerate() {
                let t = c.pose_in_link.translation.vector;
                let n = c.pose_in_link.rotation * Vector3::z();
                println!(
                    "cellpos {i} {} [{:.3}, {:.3}, {:.3}] n [{:.2}, {:.2}, {:.2}]",
                    links[c.link].name, t.x, t.y, t.z, n.x, n.y, n.z
                );
            }
        }
        if std::env::var_os("SWEEP").is_some() {
            let (o, c) = (poses.get("open").unwrap(), poses.get("closed").unwrap());
            for i in 0..=40 {
                let f = i as f64 / 40.0;
                let q: Vec<f64> = o.iter().zip(c).map(|(a, b)| a + f * (b - a)).collect();
                a.world.set_joint_positions(&q).unwrap();
                for ct in a.world.contacts() {
                    println!(
                        "f {f:.3} {} {:?} at {:.3?} {:.2} N",
                        links[ct.link].name,
                        ct.source,
                        ct.point_m.coords.as_slice(),
                        ct.force_n.norm()
                    );
                }
            }
        }
        if std::env::var_os("MAP").is_some() {
            let mut bare = CoSim::from_scenario(&l.scenario(true), 1).unwrap();
            let (map, _, _) = explore_map(&mut bare, &poses, &mut NullSink).unwrap();
            let ids = cell_ids(&bare);
            for t in &map.tiles {
                for (ci, c) in cells.iter().enumerate() {
                    let row = map.row_of(ids[ci]).unwrap();
                    let w = &t.weights[row];
                    let n = w.iter().map(|x| x * x).sum::<f64>().sqrt();
                    println!(
                        "{} cell {ci:2} {:12} |w| {n:.3} {:?}",
                        t.name,
                        links[c.link].name,
                        w.iter()
                            .map(|v| (v * 100.0).round() / 100.0)
                            .collect::<Vec<_>>()
                    );
                }
            }
        }
    }
}
