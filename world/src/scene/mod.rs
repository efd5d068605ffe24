//! The world around the robot: objects (box, cylinder, sphere, composites), humans as compliant
//! bodies, scripted touches and a table — their config types and their runtime form.

pub mod bodies;
pub mod config;
pub mod primitive;

pub use bodies::{Body, BodyKind, Motion};
pub use config::{
    HumanConfig, ObjectConfig, PartConfig, PathPoint, PoseConfig, PrimitiveConfig, ShapeConfig,
    SkinPhysicsConfig, TableConfig, TouchConfig, TouchKey, WorldConfig,
};
pub use primitive::Primitive;
