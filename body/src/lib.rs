//! `body` — the robot's own model: what a robot may know about itself.
//!
//! Kinematic trees of revolute joints (built-ins and URDF), link geometry, rigid-body dynamics,
//! and the skin's design (patches mounted on link surfaces). The world around the robot — objects,
//! humans, touches and the physics that turns them into stimuli — is the `world` crate, which
//! robot-side code cannot reach. Knows nothing of networks, files or buses.

pub mod builtin;
pub mod dynamics;
pub mod error;
pub mod humanoid;
pub mod mesh;
pub mod robot;
pub mod skin;
pub mod urdf;
pub mod urdf_text;

pub use error::BodyError;
pub use robot::{
    DofAxis, Geometry, Inertial, Joint, JointKind, JointLimits, Link, LinkMotion, Robot, Shape,
};
pub use skin::{
    InterfacePort, MountedCell, PatchConfig, Region, SkinConfig, SkinLayout, SkinPatch, Wire,
    default_skin, mount_patches, mount_skin,
};
pub use urdf::{robot_from_urdf, robot_from_urdf_with_meshes};
