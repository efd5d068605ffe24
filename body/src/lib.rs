//! `body` — the robot and the world the skin sits in.
//!
//! Kinematic trees of revolute joints (built-ins and URDF), link geometry, skin mounting on link
//! surfaces, objects and scripted touches, and the physics that turns them into per-cell stimuli
//! (contact forces, proximity, acceleration, temperature). Knows nothing of networks, files or buses.

pub mod builtin;
pub mod dynamics;
pub mod error;
pub mod humanoid;
pub mod physics;
pub mod robot;
pub mod skin;
pub mod urdf;
pub mod world;

pub use error::BodyError;
pub use physics::{CellStimulus, Contact, ContactSource, World};
pub use robot::{
    Geometry, Inertial, Joint, JointKind, JointLimits, Link, LinkMotion, Robot, Shape,
};
pub use skin::{
    InterfacePort, MountedCell, PatchConfig, Region, SkinConfig, SkinLayout, SkinPatch, Wire,
    default_skin, mount_patches, mount_skin,
};
pub use urdf::{robot_from_urdf, robot_from_urdf_with_meshes};
pub use world::{
    HumanConfig, ObjectConfig, PoseConfig, ShapeConfig, TableConfig, TouchConfig, TouchKey,
    WorldConfig,
};
