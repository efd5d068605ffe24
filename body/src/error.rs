//! Errors of the body crate: one line, naming the thing that is wrong.

/// Something about a robot, its skin or its world is invalid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BodyError {
    /// A robot, skin or world description that cannot be used (the message says which part).
    #[error("{0}")]
    Invalid(String),
}
