//! What a run lets the outside see: one stream of timestamped observations that the zenoh bus
//! publishes and the MCAP recorder writes. The co-simulation produces them in simulated-time order;
//! `t_ns` is simulated time in nanoseconds.
//!
//! Field names are part of the contract: the JSON encoding on the bus and in recordings uses them as
//! they are here (serde), and the bincode encoding serializes the same structs in field order.

use serde::{Deserialize, Serialize};

/// A raw 20-byte cell packet as it reached an interface.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RawPacket {
    pub t_ns: u64,
    pub interface: u16,
    pub bytes: Vec<u8>,
}

/// A decoded cell sample (host side), in physical units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellSample {
    pub t_ns: u64,
    pub cell_id: u16,
    /// Which values are fresh: bit 0 force, 1 proximity, 2 acceleration, 3 temperature.
    pub fresh: u8,
    pub force_n: [f64; 3],
    /// Normalized proximity reading in [0, 1] (1 = contact).
    pub proximity: f64,
    pub accel_mps2: [f64; 3],
    pub temperature_c: f64,
}

/// A tactile event (001 §5.2): a level change of force or proximity at one cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TactileEvent {
    pub t_ns: u64,
    pub cell_id: u16,
    /// `force` or `proximity`.
    pub modality: String,
    /// Level index (0 = none … 4 = pain / close contact) and its name.
    pub level: u8,
    pub level_name: String,
    /// Normalized reading that caused it.
    pub value: f64,
}

/// The network topology as the host knows it: per cell ID, the neighbour ID on each port
/// (0 = none, 65534 = an interface).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopologySnapshot {
    pub t_ns: u64,
    pub epoch: u16,
    pub organized: bool,
    pub cells: Vec<CellNeighbors>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellNeighbors {
    pub cell_id: u16,
    pub neighbors: [u16; 4],
    pub hops: u16,
    pub interface: u16,
}

/// A pose: translation in metres, rotation as a unit quaternion (x, y, z, w).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: [f64; 3],
    pub orientation: [f64; 4],
}

impl Pose {
    pub fn from_isometry(iso: &nalgebra::Isometry3<f64>) -> Self {
        let t = iso.translation.vector;
        let q = iso.rotation.coords; // (i, j, k, w)
        Self {
            position: [t.x, t.y, t.z],
            orientation: [q.x, q.y, q.z, q.w],
        }
    }
}

/// Ground truth of the simulated world at one instant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldState {
    pub t_ns: u64,
    pub robot: String,
    /// Joint positions (rad) and velocities (rad/s) in DoF order, with their names.
    pub joint_names: Vec<String>,
    pub q_rad: Vec<f64>,
    pub qd_rad_s: Vec<f64>,
    /// World pose of every link, with link names (parent frame `world`).
    pub link_names: Vec<String>,
    pub link_poses: Vec<Pose>,
    /// World pose of every cell, by cell index (the co-simulation's index, not the network ID).
    pub cell_poses: Vec<Pose>,
    /// Total normal force per cell (N) and proximity distance (m, or null beyond range), ground truth.
    pub cell_force_n: Vec<f64>,
    pub cell_proximity_m: Vec<Option<f64>>,
    /// Objects: name, pose, and shape for drawing.
    pub objects: Vec<ObjectState>,
    /// Contacts: link name, point (world, m), force on the robot (N).
    pub contacts: Vec<ContactState>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectState {
    pub name: String,
    /// `object`, `human` or `table`.
    pub kind: String,
    /// World pose of the body frame.
    pub pose: Pose,
    /// The convex parts it is made of, each with its world pose.
    pub parts: Vec<PartState>,
}

/// One convex part of an object, for drawing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartState {
    /// World pose of the part (cylinders and capsules run along its z axis).
    pub pose: Pose,
    /// `box`, `cylinder`, `sphere` or `capsule`.
    pub shape: String,
    /// Full extents: box [x, y, z]; cylinder and capsule [diameter, diameter, length (capsule: with
    /// its caps)]; sphere [diameter, diameter, diameter].
    pub size_m: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactState {
    pub link: String,
    pub point_m: [f64; 3],
    pub force_n: [f64; 3],
}

/// A state change of a controller or a self-organization stage (free-form name and detail).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateChange {
    pub t_ns: u64,
    pub source: String,
    pub state: String,
    pub detail: String,
}

/// One estimated contact: on which link, where (world frame, m), the force on the robot (N).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactEstimate {
    pub link: String,
    pub point_m: [f64; 3],
    pub force_n: [f64; 3],
}

/// The contacts one localization method sees at one instant (issue 6, SPEC §5): `intrinsic`
/// (joint torque and force-torque sensing, 000 eq. 10–11) or `skin` (cell readings). An empty
/// list means "no contact".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactEstimates {
    pub t_ns: u64,
    pub method: String,
    pub contacts: Vec<ContactEstimate>,
}

/// A class label with its confidence (softmax probability).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelScore {
    pub label: String,
    pub confidence: f64,
}

/// A symbol read from a touch trajectory written on the robot (issue 7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecognizedSymbol {
    pub t_ns: u64,
    pub label: String,
    pub confidence: f64,
    /// The three best labels, best first.
    pub top3: Vec<LabelScore>,
    /// The set the answer was restricted to: `digits`, `letters` or `all`.
    pub charset: String,
}

/// A virtual button or slider on the skin changed (issue 5, 000 "virtual buttons").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ButtonEvent {
    pub t_ns: u64,
    pub name: String,
    /// `function` (Boolean), `continuous` (force magnitude), `slider` (position) or `arrow`.
    pub kind: String,
    pub active: bool,
    /// Function: 1/0; continuous: force (N); slider: normalized position in [0, 1] (or the
    /// parameter it maps to); arrow: 1/0.
    pub value: f64,
}

/// One observation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Observation {
    Packet(RawPacket),
    Sample(CellSample),
    Event(TactileEvent),
    Topology(TopologySnapshot),
    World(WorldState),
    State(StateChange),
    Contacts(ContactEstimates),
    Symbol(RecognizedSymbol),
    Button(ButtonEvent),
}

impl Observation {
    pub fn t_ns(&self) -> u64 {
        match self {
            Observation::Packet(x) => x.t_ns,
            Observation::Sample(x) => x.t_ns,
            Observation::Event(x) => x.t_ns,
            Observation::Topology(x) => x.t_ns,
            Observation::World(x) => x.t_ns,
            Observation::State(x) => x.t_ns,
            Observation::Contacts(x) => x.t_ns,
            Observation::Symbol(x) => x.t_ns,
            Observation::Button(x) => x.t_ns,
        }
    }
}

/// Where observations go (the bus, the recorder, a test's vector).
pub trait ObservationSink {
    fn observe(&mut self, o: &Observation) -> Result<(), crate::CliError>;
    /// Called once at the end of a run (flush, close).
    fn finish(&mut self) -> Result<(), crate::CliError> {
        Ok(())
    }
}

impl ObservationSink for Vec<Observation> {
    fn observe(&mut self, o: &Observation) -> Result<(), crate::CliError> {
        self.push(o.clone());
        Ok(())
    }
}

/// Where a command's observations go beyond its own report: an MCAP recording (`--record`) and
/// the zenoh bus (`--zenoh`), opened from the command's flags; either, both or neither.
pub struct Outputs {
    pub recorder: Option<crate::record::McapRecorder>,
    pub bus: Option<crate::bus::BusSink>,
}

impl Outputs {
    /// Open what the flags ask for; the bus publishes under `hexskin/<robot>/` (or the robot the
    /// flags name).
    pub fn open(
        record: Option<&std::path::Path>,
        bus: &crate::bus::BusArgs,
        robot: &str,
    ) -> Result<Self, crate::CliError> {
        let recorder = match record {
            Some(path) => Some(crate::record::McapRecorder::create(
                path,
                crate::record::RecordOptions::default(),
            )?),
            None => None,
        };
        Ok(Self {
            recorder,
            bus: bus.open_for(robot)?,
        })
    }

    /// Nothing to record or publish.
    pub fn is_empty(&self) -> bool {
        self.recorder.is_none() && self.bus.is_none()
    }
}

impl ObservationSink for Outputs {
    fn observe(&mut self, o: &Observation) -> Result<(), crate::CliError> {
        if let Some(r) = self.recorder.as_mut() {
            r.observe(o)?;
        }
        if let Some(b) = self.bus.as_mut() {
            b.observe(o)?;
        }
        Ok(())
    }
    fn finish(&mut self) -> Result<(), crate::CliError> {
        if let Some(r) = self.recorder.as_mut() {
            r.finish()?;
        }
        if let Some(b) = self.bus.as_mut() {
            b.finish()?;
        }
        Ok(())
    }
}
