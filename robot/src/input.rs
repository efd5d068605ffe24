//! What the robot side receives each control tick ([`RobotInput`]).
//!
//! Field names are part of the contract: the JSON encoding on the bus and in recordings uses them
//! as they are here (serde), and the bincode encoding serializes the same structs in field order.

use serde::{Deserialize, Serialize};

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

/// The host's state at the end of the tick: what the robot's own computer knows of its skin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct HostStatus {
    /// The host's view of the network is complete and has been stable (its own criterion; it
    /// cannot know of cells that never reported).
    pub organized: bool,
    /// Cells that have reported their neighbours to the host.
    pub cells_reporting: u32,
    /// Topology epoch (grows with every re-organization).
    pub epoch: u16,
}

/// The skin part of a tick: everything the host decoded during it, in time order.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SkinInput {
    pub samples: Vec<CellSample>,
    pub events: Vec<TactileEvent>,
    /// The host's neighbour map, when it changed during the tick.
    pub topology: Option<TopologySnapshot>,
    pub host: HostStatus,
    /// Packets that arrived damaged (CRC) during the tick.
    pub decode_errors: u64,
}

/// Joint encoders at the end of the tick, in DoF order. Link side always; motor side where the
/// robot has both (elastic joints).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Encoders {
    pub q_rad: Vec<f64>,
    pub qd_rad_s: Vec<f64>,
    pub q_motor_rad: Option<Vec<f64>>,
}

/// One reading of the link-side joint encoders, taken with the force sensors (for an estimator
/// that needs positions and velocities in step with a stream faster than the control tick).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EncoderSample {
    pub t_ns: u64,
    pub q_rad: Vec<f64>,
    pub qd_rad_s: Vec<f64>,
}

/// One reading of the joint-torque sensors the robot has (`joints`: their DoF indices).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TorqueSample {
    pub t_ns: u64,
    pub joints: Vec<u16>,
    pub tau_nm: Vec<f64>,
}

/// One reading of a 6-D force-torque sensor, in its own frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WrenchSample {
    pub t_ns: u64,
    pub sensor: String,
    pub force_n: [f64; 3],
    pub torque_nm: [f64; 3],
}

/// Everything the robot sensed during one control tick.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RobotInput {
    /// The control period this input covers (the command's tick).
    pub tick: u64,
    /// The robot's clock at the end of the tick (ns; simulated time in sim mode).
    pub t_ns: u64,
    pub skin: SkinInput,
    pub encoders: Encoders,
    /// Joint-torque readings during the tick (empty for a robot without such sensors).
    pub joint_torques: Vec<TorqueSample>,
    /// Force-torque sensor readings during the tick (empty for a robot without one).
    pub wrenches: Vec<WrenchSample>,
    /// The link-side encoders at every force sensor reading of the tick (empty when the force
    /// sensors are no faster than the tick, or the robot has none).
    #[serde(default)]
    pub encoder_samples: Vec<EncoderSample>,
}

impl RobotInput {
    /// The robot's clock in seconds.
    pub fn time_s(&self) -> f64 {
        self.t_ns as f64 * 1e-9
    }

    /// Append the input of a later tick of the same stage, for a world that ran several ticks
    /// between two answers (a served world paced to the wall clock, its controller late): the
    /// samples, events and force readings stay in time order; the clock, the tick, the encoders
    /// and the host's status become the later ones; the topology the latest sent.
    pub fn absorb(&mut self, later: RobotInput) {
        self.tick = later.tick;
        self.t_ns = later.t_ns;
        self.skin.samples.extend(later.skin.samples);
        self.skin.events.extend(later.skin.events);
        if later.skin.topology.is_some() {
            self.skin.topology = later.skin.topology;
        }
        self.skin.host = later.skin.host;
        self.skin.decode_errors += later.skin.decode_errors;
        self.encoders = later.encoders;
        self.joint_torques.extend(later.joint_torques);
        self.wrenches.extend(later.wrenches);
        self.encoder_samples.extend(later.encoder_samples);
    }
}

/// A state change of a controller or a self-organization stage (free-form name and detail): what
/// the robot side tells the recording about itself ([`crate::RobotLink::publish`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateChange {
    pub t_ns: u64,
    pub source: String,
    pub state: String,
    pub detail: String,
}

#[cfg(test)]
mod absorb_tests {
    use super::*;

    fn tick(n: u64, organized: bool) -> RobotInput {
        let mut i = RobotInput {
            tick: n,
            t_ns: (n + 1) * 5_000_000,
            ..Default::default()
        };
        i.skin.samples.push(CellSample {
            t_ns: i.t_ns,
            cell_id: 7,
            fresh: 1,
            force_n: [n as f64; 3],
            proximity: 0.0,
            accel_mps2: [0.0; 3],
            temperature_c: 25.0,
        });
        i.skin.host.organized = organized;
        i.skin.decode_errors = 1;
        i.encoders.q_rad = vec![n as f64];
        i
    }

    #[test]
    fn absorbing_keeps_time_order_and_the_latest_state() {
        let mut a = tick(0, false);
        a.absorb(tick(1, false));
        a.absorb(tick(2, true));
        assert_eq!((a.tick, a.t_ns), (2, 15_000_000));
        let t: Vec<u64> = a.skin.samples.iter().map(|s| s.t_ns).collect();
        assert_eq!(t, vec![5_000_000, 10_000_000, 15_000_000]);
        assert!(a.skin.host.organized);
        assert_eq!(a.skin.decode_errors, 3);
        assert_eq!(a.encoders.q_rad, vec![2.0]);
    }
}
