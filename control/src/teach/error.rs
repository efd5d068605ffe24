//! Errors of touch teaching: one line, naming the sensor, joint, field or file part that is wrong.

use body::BodyError;

/// Bad input to the teaching system.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TeachError {
    /// A touch names a sensor the robot does not have.
    #[error("touch on sensor `{0}` that does not exist")]
    UnknownSensor(String),
    /// A correction names a joint the robot does not have.
    #[error("correction of joint `{0}` that does not exist")]
    UnknownJoint(String),
    /// A vector has the wrong length.
    #[error("{what} has {got} entries, expected {expected}")]
    Dimension {
        what: String,
        expected: usize,
        got: usize,
    },
    /// A value that must be finite (and, for push durations, non-negative) is not.
    #[error("{0}")]
    Value(String),
    /// An example set that cannot be used (the message says which example and field).
    #[error("example set: {0}")]
    Corrupt(String),
    /// Something the operation needs is missing (e.g. a correction without a preceding touch).
    #[error("{0}")]
    State(String),
    /// The robot model refused a posture.
    #[error("robot: {0}")]
    Body(#[from] BodyError),
}
