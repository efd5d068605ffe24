//! What a run lets the outside see: one stream of timestamped observations that the zenoh bus
//! publishes and the MCAP recorder writes. The co-simulation produces them in simulated-time order;
//! `t_ns` is simulated time in nanoseconds.
//!
//! Field names are part of the contract: the JSON encoding on the bus and in recordings uses them as
//! they are here (serde), and the bincode encoding serializes the same structs in field order.

use files::CliError;
use serde::{Deserialize, Serialize};

/// A raw 20-byte cell packet as it reached an interface.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RawPacket {
    pub t_ns: u64,
    pub interface: u16,
    pub bytes: Vec<u8>,
}

// The robot-visible observations are the boundary's own types (`robot::input`): what a
// controller receives and what the bus and the recorder carry are the same structs.
pub use robot::output::{
    ButtonEvent, ContactEstimate, ContactEstimates, LabelScore, RecognizedSymbol,
};
pub use robot::{CellNeighbors, CellSample, StateChange, TactileEvent, TopologySnapshot};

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
    /// The robot's collision geometry, per link (in `link_names` order): one part per shape, in
    /// world pose; a mesh as the box that bounds it.
    pub link_parts: Vec<Vec<PartState>>,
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

/// The collision geometry of a robot posed at `link_poses` (one entry per link, in link order),
/// for [`WorldState::link_parts`].
pub fn link_parts(
    robot: &body::robot::Robot,
    link_poses: &[nalgebra::Isometry3<f64>],
) -> Vec<Vec<PartState>> {
    robot
        .links
        .iter()
        .zip(link_poses)
        .map(|(link, pose)| {
            link.collision
                .iter()
                .map(|g| geometry_part(&(pose * g.origin), &g.shape))
                .collect()
        })
        .collect()
}

/// One shape at world pose `at` as a drawable part.
fn geometry_part(at: &nalgebra::Isometry3<f64>, shape: &body::robot::Shape) -> PartState {
    use body::robot::Shape;
    let part = |shape: &str, size_m: [f64; 3], at: &nalgebra::Isometry3<f64>| PartState {
        pose: Pose::from_isometry(at),
        shape: shape.into(),
        size_m,
    };
    match shape {
        Shape::Box { half_extents_m: h } => part("box", [2.0 * h.x, 2.0 * h.y, 2.0 * h.z], at),
        Shape::Cylinder { radius_m, length_m } => {
            part("cylinder", [2.0 * radius_m, 2.0 * radius_m, *length_m], at)
        }
        Shape::Capsule { radius_m, length_m } => part(
            "capsule",
            [2.0 * radius_m, 2.0 * radius_m, length_m + 2.0 * radius_m],
            at,
        ),
        Shape::Sphere { radius_m } => part("sphere", [2.0 * radius_m; 3], at),
        Shape::Mesh { vertices_m, .. } => {
            let (lo, hi) = vertices_m.iter().fold(
                (
                    nalgebra::Vector3::repeat(f64::INFINITY),
                    nalgebra::Vector3::repeat(f64::NEG_INFINITY),
                ),
                |(lo, hi), v| (lo.inf(&v.coords), hi.sup(&v.coords)),
            );
            if vertices_m.is_empty() {
                return part("box", [0.0; 3], at);
            }
            let centre = nalgebra::Translation3::from((lo + hi) / 2.0);
            let e = hi - lo;
            part("box", [e.x, e.y, e.z], &(at * centre))
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactState {
    pub link: String,
    pub point_m: [f64; 3],
    pub force_n: [f64; 3],
}

/// One observation.
// A world state's twelve vectors make its variant the largest (~260 bytes inline). Observations
// go to the sinks by reference, one at a time, and world states come at most once a world step,
// so boxing it would buy nothing but an allocation per world state.
#[allow(clippy::large_enum_variant)]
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

impl From<robot::RobotOutput> for Observation {
    fn from(o: robot::RobotOutput) -> Self {
        match o {
            robot::RobotOutput::State(x) => Observation::State(x),
            robot::RobotOutput::Contacts(x) => Observation::Contacts(x),
            robot::RobotOutput::Symbol(x) => Observation::Symbol(x),
            robot::RobotOutput::Button(x) => Observation::Button(x),
        }
    }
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
    fn observe(&mut self, o: &Observation) -> Result<(), CliError>;
    /// Called once at the end of a run (flush, close).
    fn finish(&mut self) -> Result<(), CliError> {
        Ok(())
    }
}

/// Drops every observation.
pub struct NullSink;

impl ObservationSink for NullSink {
    fn observe(&mut self, _: &Observation) -> Result<(), CliError> {
        Ok(())
    }
}

impl ObservationSink for Vec<Observation> {
    fn observe(&mut self, o: &Observation) -> Result<(), CliError> {
        self.push(o.clone());
        Ok(())
    }
}

/// Fans one observation out to several sinks.
pub struct Fanout<'a>(pub Vec<&'a mut dyn ObservationSink>);

impl ObservationSink for Fanout<'_> {
    fn observe(&mut self, o: &Observation) -> Result<(), CliError> {
        for s in self.0.iter_mut() {
            s.observe(o)?;
        }
        Ok(())
    }
    fn finish(&mut self) -> Result<(), CliError> {
        for s in self.0.iter_mut() {
            s.finish()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use body::robot::{Geometry, Shape};
    use nalgebra::{Isometry3, Point3, Translation3, Vector3};

    /// Shapes become parts at link pose × shape origin, with full extents; a mesh becomes the
    /// box around its vertices, centred on them.
    #[test]
    fn link_parts_place_every_shape_and_bound_a_mesh() {
        let mut robot = body::builtin::builtin("hrp2-upper").unwrap();
        let link = &mut robot.links[0];
        link.collision = vec![
            Geometry {
                origin: Isometry3::translation(0.0, 0.0, 0.1),
                shape: Shape::Capsule {
                    radius_m: 0.05,
                    length_m: 0.2,
                },
            },
            Geometry {
                origin: Isometry3::identity(),
                shape: Shape::Mesh {
                    vertices_m: vec![Point3::new(0.0, 0.0, 0.0), Point3::new(0.2, 0.4, 0.6)],
                    triangles: vec![],
                },
            },
        ];
        let mut poses = vec![Isometry3::identity(); robot.links.len()];
        poses[0] = Isometry3::from_parts(Translation3::new(1.0, 0.0, 0.0), Default::default());
        let parts = link_parts(&robot, &poses);
        assert_eq!(parts.len(), robot.links.len());
        let [capsule, mesh] = &parts[0][..] else {
            panic!("{:?}", parts[0])
        };
        assert_eq!(capsule.shape, "capsule");
        assert!((Vector3::from(capsule.size_m) - Vector3::new(0.1, 0.1, 0.3)).norm() < 1e-12);
        assert_eq!(capsule.pose.position, [1.0, 0.0, 0.1]);
        assert_eq!(mesh.shape, "box");
        assert!((Vector3::from(mesh.size_m) - Vector3::new(0.2, 0.4, 0.6)).norm() < 1e-12);
        assert!((Vector3::from(mesh.pose.position) - Vector3::new(1.1, 0.2, 0.3)).norm() < 1e-12);
    }
}
