//! `world` — the simulated world the robot lives in: the simulator's truth.
//!
//! Objects (boxes, cylinders, spheres, composites), humans as compliant bodies, scripted touches
//! and a table ([`scene`]), and the physics that moves them and turns contact, distance, motion
//! and heat into per-cell stimuli ([`physics`]).
//!
//! Invariant: only the engine and the reports read this crate. Robot-side crates (`robot`,
//! `control`, `selforg`, `estimator`, and the apps once they leave `scenarios`) must not depend
//! on it — the top-level `tests` crate checks it with `cargo metadata` — so a controller cannot
//! read the world's state by accident. The robot's own model (kinematics, dynamics, skin design) is in `body`.

pub mod physics;
pub mod scene;

pub use physics::{CellStimulus, Contact, ContactSource, StimulusCache, World};
pub use scene::{
    Body, BodyKind, HumanConfig, Motion, ObjectConfig, PartConfig, PathPoint, PoseConfig,
    Primitive, PrimitiveConfig, ShapeConfig, SkinPhysicsConfig, TableConfig, TouchConfig, TouchKey,
    WorldConfig,
};
