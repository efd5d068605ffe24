//! Errors of the body crate: one line, naming the thing that is wrong.

/// Something about a robot, its skin or its world is invalid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BodyError {
    /// A robot, skin or world description that cannot be used (the message says which part).
    #[error("{0}")]
    Invalid(String),
    /// A URDF text that does not parse or describes an unusable robot.
    #[error("{0}")]
    Urdf(String),
    /// An object of the world overlaps a robot link at the start.
    #[error("object `{object}` overlaps robot link `{link}` at the start (by {depth_m:.4} m)")]
    Overlap {
        object: String,
        link: String,
        depth_m: f64,
    },
}
