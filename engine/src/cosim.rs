//! The co-simulation (docs/ARCHITECTURE.md, "One clock, one loop"): the world steps at a fixed rate, the cells
//! sample it when their timers fire, the network carries packets event by event in between, and the
//! host's decoded output becomes observations for the bus, the recorder and the report.
//!
//! Sampling is sample-and-hold: a cell sampling at time t ∈ (tₖ₋₁, tₖ] sees the world as stepped to
//! tₖ (the world step is 1 ms by default, so a sample is at most one step stale).

use std::path::{Path, PathBuf};

use body::skin::{SkinConfig, SkinLayout};
use body::{BodyError, Robot};
use cells::Stimulus;
use cells::events::{FORCE_LEVELS, PROXIMITY_LEVELS};
use cells::sensors::{
    AccelRange, accel_from_code, force_from_code, proximity_from_code, temperature_from_code,
};
use network::host::HostOutput;
use network::stimulus::{SharedStimulus, StimulusSource};
use network::topology::{PortAt, Site, Topology};
use network::{NetworkConfig, Sim};
use serde::Serialize;
use world::WorldConfig;
use world::physics::{StimulusCache, World};

use crate::CliError;
use crate::observe::*;
use crate::scenario::{Loaded, RobotSection};

/// The longest run of simulated time a scenario or `--duration` may ask for (s): a day.
pub const MAX_DURATION_S: f64 = 86_400.0;

/// Load a robot for a scenario: a built-in by name, or a URDF file read here.
pub fn load_robot(
    section: &RobotSection,
    base_dir: &Path,
    origin: &str,
) -> Result<Robot, CliError> {
    match (&section.builtin, &section.urdf) {
        (Some(name), None) => body::builtin::builtin(name)
            .map_err(|e| CliError::input(format!("{origin}: robot.builtin: {e}"))),
        (None, Some(path)) => {
            let p = if path.is_absolute() {
                path.clone()
            } else {
                base_dir.join(path)
            };
            let mut search: Vec<PathBuf> = section
                .package_path
                .iter()
                .map(|d| {
                    if d.is_absolute() {
                        d.clone()
                    } else {
                        base_dir.join(d)
                    }
                })
                .collect();
            search.extend(crate::urdf_files::ros_package_path());
            crate::urdf_files::load_urdf(&p, &search)
        }
        _ => Err(CliError::input(format!(
            "{origin}: robot: give exactly one of `builtin` or `urdf`"
        ))),
    }
}

/// The skin of a robot: the scenario's patches, else the skin the built-in robot comes with
/// (`body::builtin::builtin_skin`), else the default skin tiled over the links' collision geometry.
/// A patch that names no interfaces gets enough for cells streaming at `rate_hz`
/// (`body::skin::cells_per_interface`).
pub fn load_skin(
    robot: &Robot,
    skin: Option<&SkinConfig>,
    rate_hz: f64,
) -> Result<SkinLayout, BodyError> {
    let per = body::skin::cells_per_interface(rate_hz);
    match skin {
        Some(s) if !s.patches.is_empty() => body::skin::mount_patches_at(robot, &s.patches, per),
        _ => match body::builtin::builtin_skin(&robot.name) {
            Some(cfg) => body::skin::mount_patches_at(robot, &cfg.patches, per),
            None => body::skin::default_skin_at(robot, rate_hz),
        },
    }
}

/// The network topology a mounted skin implies: patches as mounted, wires across shared edges
/// (and wrap seams), interfaces where the skin config put them.
pub fn skin_topology(skin: &SkinLayout) -> Result<Topology, network::ConfigError> {
    let names = skin.patches.iter().map(|p| p.name.clone()).collect();
    let sites = skin
        .cells()
        .map(|c| Site {
            patch: c.patch as u16,
            axial: c.axial,
        })
        .collect();
    let interfaces: Vec<PortAt> = skin
        .interfaces
        .iter()
        .map(|i| PortAt {
            cell: i.cell as u32,
            port: i.port,
        })
        .collect();
    Topology::from_wiring(names, sites, &skin.neighbors(), &interfaces)
}

/// Cell stimuli of the current world step, as the firmware's sensors see them, computed only for
/// the cells that sample during the step (a cell at 250 Hz on a 1 kHz world samples every fourth
/// step) and remembered for the rest of it. Readable from several threads at once (the cache
/// keeps a lock per cluster of cells), so the sim may run the skin's patches in parallel; a
/// cell's stimulus is the same whichever thread asks first.
struct Held<'a> {
    world: &'a World,
    cache: &'a StimulusCache,
}

impl SharedStimulus for Held<'_> {
    fn stimulus_at(&self, cell: u32, _now_ns: u64) -> Stimulus {
        // (`cell_poses` is one per cell; `skin().cell_count()` would sum over the patches.)
        if cell as usize >= self.world.cell_poses().len() {
            return Stimulus::at_rest();
        }
        to_cell_stimulus(&self.world.cached_stimulus_shared(self.cache, cell as usize))
    }
}

impl StimulusSource for Held<'_> {
    fn stimulus(&mut self, cell: u32, now_ns: u64) -> Stimulus {
        self.stimulus_at(cell, now_ns)
    }
    fn shared(&self) -> Option<&dyn SharedStimulus> {
        Some(self)
    }
    /// The world's stimuli are one world step's, whatever the instant in it: a shard fetches
    /// them per step.
    fn describe(&self) -> Option<network::stimulus::StimulusSpec> {
        Some(network::stimulus::StimulusSpec::PerStep)
    }
}

pub(crate) fn to_cell_stimulus(b: &world::physics::CellStimulus) -> Stimulus {
    Stimulus {
        force_n: b.force_n,
        proximity_signal: b.proximity_signal,
        accel_mps2: [b.accel_mps2.x, b.accel_mps2.y, b.accel_mps2.z],
        temperature_c: b.temperature_c,
    }
}

/// Counters of what the host received.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Received {
    pub packets: u64,
    pub samples: u64,
    pub events: u64,
    pub force_events: u64,
    pub proximity_events: u64,
    pub decode_errors: u64,
    /// Per cell ID: samples, events, the largest decoded total force.
    pub per_cell: Vec<PerCell>,
}

#[derive(Debug, Clone, Default, Serialize)]
pub struct PerCell {
    pub cell_id: u16,
    pub samples: u64,
    pub events: u64,
    pub max_force_n: f64,
    pub max_proximity: f64,
}

/// Turns the host's decoded output into observations and counts them: the co-simulation's, and
/// the live runtime's (`hexskin run --runtime actors`).
#[derive(Debug, Clone)]
pub struct HostObserver {
    pub received: Received,
    /// Indexed by cell ID (grown on demand); `samples + events == 0` means "not heard from".
    per_cell: Vec<PerCell>,
    accel_range: AccelRange,
    /// The buffer raw packets are handed to the sink in, reused (one allocation, not one per
    /// packet).
    packet_bytes: Vec<u8>,
}

impl Default for HostObserver {
    fn default() -> Self {
        Self {
            received: Received::default(),
            per_cell: Vec::new(),
            accel_range: AccelRange::G2,
            packet_bytes: Vec::new(),
        }
    }
}

impl HostObserver {
    /// The observation a host output is, counted.
    pub fn observe(&mut self, o: &HostOutput) -> Option<Observation> {
        match *o {
            HostOutput::Raw { t_ns, iface, wire } => {
                self.received.packets += 1;
                let mut bytes = std::mem::take(&mut self.packet_bytes);
                bytes.clear();
                bytes.extend_from_slice(&wire);
                Some(Observation::Packet(RawPacket {
                    t_ns,
                    interface: iface,
                    bytes,
                }))
            }
            HostOutput::Sample { id, t_ns, sample } => {
                self.received.samples += 1;
                let force_n = sample.force.map(force_from_code);
                let proximity = proximity_from_code(sample.proximity);
                let pc = self.per_cell_entry(id);
                pc.samples += 1;
                pc.max_force_n = pc.max_force_n.max(force_n.iter().sum());
                pc.max_proximity = pc.max_proximity.max(proximity);
                Some(Observation::Sample(CellSample {
                    t_ns,
                    cell_id: id,
                    fresh: sample.fresh,
                    force_n,
                    proximity,
                    accel_mps2: sample.accel.map(|a| accel_from_code(a, self.accel_range)),
                    temperature_c: temperature_from_code(sample.temperature),
                }))
            }
            HostOutput::Event {
                id,
                t_ns,
                modality,
                level,
                value,
            } => {
                self.received.events += 1;
                let pc = self.per_cell_entry(id);
                pc.events += 1;
                let (name, levels, rho) = if modality == 0 {
                    self.received.force_events += 1;
                    ("force", &FORCE_LEVELS, value as f64 / 65535.0)
                } else {
                    self.received.proximity_events += 1;
                    ("proximity", &PROXIMITY_LEVELS, value as f64 / 65535.0)
                };
                Some(Observation::Event(TactileEvent {
                    t_ns,
                    cell_id: id,
                    modality: name.to_string(),
                    level,
                    level_name: levels.get(level as usize).unwrap_or(&"?").to_string(),
                    value: rho,
                }))
            }
            HostOutput::Topology { .. } => None,
        }
    }

    /// Give back a raw packet's buffer for the next one.
    pub fn reuse(&mut self, o: Observation) {
        if let Observation::Packet(p) = o {
            self.packet_bytes = p.bytes;
        }
    }

    fn per_cell_entry(&mut self, id: u16) -> &mut PerCell {
        let i = id as usize;
        if self.per_cell.len() <= i {
            let from = self.per_cell.len();
            self.per_cell.extend((from..=i).map(|k| PerCell {
                cell_id: k as u16,
                ..Default::default()
            }));
        }
        &mut self.per_cell[i]
    }

    /// Per-cell counters of every cell heard from, sorted by cell ID.
    pub fn per_cell(&self) -> Vec<PerCell> {
        self.per_cell
            .iter()
            .filter(|p| p.samples + p.events > 0)
            .cloned()
            .collect()
    }
}

/// Ground truth of a world at `t_ns`, as the recorder takes it.
pub fn world_state(w: &World, t_ns: u64) -> WorldState {
    let robot = w.robot();
    let poses = w.link_poses();
    let mut stimuli = Vec::with_capacity(w.skin().cell_count());
    w.cell_stimuli(&mut stimuli);
    WorldState {
        t_ns,
        robot: robot.name.clone(),
        joint_names: robot.dof_names().iter().map(|s| s.to_string()).collect(),
        q_rad: w.q().to_vec(),
        qd_rad_s: w.qd().to_vec(),
        link_names: robot.links.iter().map(|l| l.name.clone()).collect(),
        link_poses: poses.iter().map(Pose::from_isometry).collect(),
        link_parts: crate::observe::link_parts(robot, poses),
        cell_poses: w.cell_poses().iter().map(Pose::from_isometry).collect(),
        cell_force_n: stimuli.iter().map(|s| s.total_force_n()).collect(),
        cell_proximity_m: stimuli.iter().map(|s| s.proximity_m).collect(),
        objects: object_states(w),
        contacts: w
            .contacts()
            .iter()
            .map(|c| ContactState {
                link: robot
                    .links
                    .get(c.link)
                    .map(|l| l.name.clone())
                    .unwrap_or_default(),
                point_m: [c.point_m.x, c.point_m.y, c.point_m.z],
                force_n: [c.force_n.x, c.force_n.y, c.force_n.z],
            })
            .collect(),
    }
}

/// The host's map as the robot side and the recorder take it: its reports, by cell ID.
pub fn topology_of(
    t_ns: u64,
    epoch: u16,
    organized: bool,
    reports: &std::collections::BTreeMap<u16, network::host::Report>,
) -> TopologySnapshot {
    TopologySnapshot {
        t_ns,
        epoch,
        organized,
        cells: reports
            .iter()
            .map(|(&id, r)| CellNeighbors {
                cell_id: id,
                neighbors: r.neighbors,
                hops: r.hops,
                interface: r.interface,
            })
            .collect(),
    }
}

/// A running co-simulation.
pub struct CoSim {
    pub world: World,
    pub sim: Sim,
    pub robot: String,
    step_ns: u64,
    cache: StimulusCache,
    outputs: Vec<HostOutput>,
    next_world_state_ns: u64,
    world_state_period_ns: u64,
    topology_emitted_at: Option<u64>,
    obs: HostObserver,
}

/// The rate every cell streams at, for placing interfaces: the periodic stream's, or 250 Hz for
/// events (a port's load is then the events', not a rate's).
pub fn streaming_rate_hz(net: &NetworkConfig) -> f64 {
    match net.stream.mode {
        cells::Mode::Periodic => net.stream.rate_hz,
        _ => 250.0,
    }
}

impl CoSim {
    /// Build robot, skin, world and network from a loaded scenario file.
    pub fn from_scenario(l: &Loaded, seed: u64) -> Result<CoSim, CliError> {
        let f = &l.file;
        let section = f
            .robot
            .as_ref()
            .ok_or_else(|| CliError::input(format!("{}: no [robot] section", l.origin)))?;
        let base_dir = Path::new(&l.origin).parent().unwrap_or(Path::new("."));
        let robot = load_robot(section, base_dir, &l.origin)?;
        let net = f.network.clone().unwrap_or_else(empty_network);
        let skin = load_skin(&robot, f.skin.as_ref(), streaming_rate_hz(&net))
            .map_err(|e| l.body_error(&e))?;
        let world_cfg = f.world.clone().unwrap_or_default();
        if !net.patches.is_empty() {
            return Err(l.field_error(
                "network.patches",
                "a robot's skin network comes from its skin; leave out [[network.patches]]",
            ));
        }
        if !net.faults.is_empty() {
            return Err(l.field_error(
                "network.faults",
                "faults are not applied to a robot's skin in a co-simulation; \
                 `hexskin topology` runs a network with faults",
            ));
        }
        network::validate(&net)
            .map_err(|e| l.field_error(&format!("network.{}", e.path), &e.msg))?;
        let run = f.run.unwrap_or_default();
        if !(run.duration_s.is_finite() && run.duration_s > 0.0 && run.duration_s <= MAX_DURATION_S)
        {
            return Err(l.field_error(
                "run.duration_s",
                &format!("seconds in (0, {MAX_DURATION_S}], got {}", run.duration_s),
            ));
        }
        if !(run.world_state_period_s.is_finite() && run.world_state_period_s > 0.0) {
            return Err(l.field_error(
                "run.world_state_period_s",
                &format!("must be > 0, got {}", run.world_state_period_s),
            ));
        }
        let world = World::new(robot, skin, world_cfg, seed).map_err(|e| l.body_error(&e))?;
        let topo = skin_topology(world.skin())
            .map_err(|e| l.field_error(&format!("skin.{}", e.path), &e.msg))?;
        Self::new(world, topo, &net, seed, run.world_state_period_s)
    }

    /// Wire a world and a topology together.
    pub fn new(
        world: World,
        topo: Topology,
        net: &NetworkConfig,
        seed: u64,
        world_state_period_s: f64,
    ) -> Result<CoSim, CliError> {
        let mut sim = Sim::new(topo, net, seed);
        sim.host.set_collect_outputs(true);
        sim.boot();
        let step_ns = (world.config().step_s * 1e9).round().max(1.0) as u64;
        Ok(CoSim {
            cache: StimulusCache::new(),
            robot: world.robot().name.clone(),
            world,
            sim,
            step_ns,
            outputs: Vec::new(),
            next_world_state_ns: 0,
            world_state_period_ns: (world_state_period_s * 1e9).round().max(1.0) as u64,
            topology_emitted_at: None,
            obs: HostObserver::default(),
        })
    }

    pub fn now_ns(&self) -> u64 {
        self.sim.now_ns().max(self.time_ns())
    }

    fn time_ns(&self) -> u64 {
        (self.world.time_s() * 1e9).round() as u64
    }

    pub fn step_ns(&self) -> u64 {
        self.step_ns
    }

    /// One world step with joint velocity commands, then the network up to the same time; every
    /// observation produced goes to `sink`.
    pub fn step(
        &mut self,
        joint_velocity_cmd_rad_s: &[f64],
        sink: &mut dyn ObservationSink,
    ) -> Result<(), CliError> {
        let dt = self.world.config().step_s;
        self.world
            .step(dt, joint_velocity_cmd_rad_s)
            .map_err(|e| CliError::runtime(e.to_string()))?;
        self.cache.invalidate();
        self.world.prepare_stimulus_cache(&mut self.cache);
        let t = self.time_ns();
        self.sim.run_until(
            t,
            &mut Held {
                world: &self.world,
                cache: &self.cache,
            },
        );
        self.sim.host.drain_outputs_into(&mut self.outputs);
        let outputs = std::mem::take(&mut self.outputs);
        for o in &outputs {
            if let Some(obs) = self.obs.observe(o) {
                let done = sink.observe(&obs);
                self.obs.reuse(obs);
                done?;
            }
        }
        self.outputs = outputs;
        self.outputs.clear();
        if self.sim.host.started_ns().is_some()
            && self
                .topology_emitted_at
                .is_none_or(|e| self.sim.host.last_view_change_ns() > e)
        {
            let snap = self.topology_snapshot(t);
            self.topology_emitted_at = Some(t);
            sink.observe(&Observation::Topology(snap))?;
        }
        if t >= self.next_world_state_ns {
            self.next_world_state_ns = t + self.world_state_period_ns;
            sink.observe(&Observation::World(self.world_state(t)))?;
        }
        Ok(())
    }

    /// The host's neighbour map now.
    pub fn topology_snapshot(&self, t_ns: u64) -> TopologySnapshot {
        let h = &self.sim.host;
        topology_of(t_ns, h.epoch(), h.view_complete(), h.reports())
    }

    /// Ground truth of the world now.
    pub fn world_state(&self, t_ns: u64) -> WorldState {
        world_state(&self.world, t_ns)
    }

    /// Per-cell counters of every cell heard from, sorted by cell ID.
    pub fn per_cell(&self) -> Vec<PerCell> {
        self.obs.per_cell()
    }

    /// What the host received so far.
    pub fn received(&self) -> &Received {
        &self.obs.received
    }
}

fn object_states(w: &World) -> Vec<ObjectState> {
    use world::scene::bodies::BodyKind;
    use world::scene::primitive::Primitive;
    w.bodies()
        .iter()
        .map(|b| {
            let pose = b.world_pose();
            let parts = b
                .parts
                .iter()
                .map(|(local, prim)| {
                    let (shape, size_m) = match *prim {
                        Primitive::Box { half_extents_m: h } => {
                            ("box", [2.0 * h.x, 2.0 * h.y, 2.0 * h.z])
                        }
                        Primitive::Cylinder {
                            radius_m,
                            half_length_m,
                        } => (
                            "cylinder",
                            [2.0 * radius_m, 2.0 * radius_m, 2.0 * half_length_m],
                        ),
                        Primitive::Sphere { radius_m } => ("sphere", [2.0 * radius_m; 3]),
                        Primitive::Capsule {
                            radius_m,
                            half_length_m,
                        } => (
                            "capsule",
                            [
                                2.0 * radius_m,
                                2.0 * radius_m,
                                2.0 * (half_length_m + radius_m),
                            ],
                        ),
                    };
                    PartState {
                        pose: Pose::from_isometry(&(pose * local)),
                        shape: shape.into(),
                        size_m,
                    }
                })
                .collect();
            let kind = match b.kind {
                BodyKind::Object => "object",
                BodyKind::Human => "human",
                BodyKind::Table => "table",
            };
            ObjectState {
                name: b.name.clone(),
                kind: kind.into(),
                pose: Pose::from_isometry(&pose),
                parts,
            }
        })
        .collect()
}

fn empty_network() -> NetworkConfig {
    NetworkConfig {
        patches: vec![],
        joins: vec![],
        interfaces: Default::default(),
        link: Default::default(),
        stream: Default::default(),
        faults: vec![],
        load: Default::default(),
    }
}

/// Used by `WorldConfig` consumers that want the default world.
pub fn default_world() -> WorldConfig {
    WorldConfig::default()
}

/// Co-simulations the unit tests of several modules share.
#[cfg(test)]
pub(crate) mod testing {
    use super::CoSim;

    /// `configs/hrp2_touch.toml` with seed 1: HRP-2's upper body, its 74 cells, touches.
    pub fn hrp2_touch() -> CoSim {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenarios/configs/hrp2_touch.toml");
        let loaded = crate::scenario::load(&path).unwrap();
        CoSim::from_scenario(&loaded, 1).unwrap()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The raw packets handed to the sink (one reused buffer) are each one whole 20-byte wire
    /// packet that decodes, one per packet the host received — not a buffer that kept growing or
    /// kept an older packet.
    #[test]
    fn raw_packets_reach_the_sink_whole_and_one_each() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenarios/configs/hrp2_touch.toml");
        let loaded = crate::scenario::load(&path).unwrap();
        let mut cosim = CoSim::from_scenario(&loaded, 1).unwrap();
        let zero = vec![0.0; cosim.world.robot().dof()];
        let mut obs: Vec<Observation> = Vec::new();
        for _ in 0..100 {
            cosim.step(&zero, &mut obs).unwrap();
        }
        let packets: Vec<&RawPacket> = obs
            .iter()
            .filter_map(|o| match o {
                Observation::Packet(p) => Some(p),
                _ => None,
            })
            .collect();
        assert!(packets.len() > 100, "{} packets", packets.len());
        assert_eq!(packets.len() as u64, cosim.received().packets);
        let mut distinct = std::collections::HashSet::new();
        for p in &packets {
            let wire: [u8; 20] = p.bytes.as_slice().try_into().expect("20 bytes");
            assert!(cells::Packet::decode(&wire).is_ok(), "{:02x?}", p.bytes);
            distinct.insert(wire);
        }
        assert!(
            distinct.len() > packets.len() / 2,
            "{} distinct",
            distinct.len()
        );
    }
}
