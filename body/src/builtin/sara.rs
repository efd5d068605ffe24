//! Built-in robot `sara` (being written; until then asking for it is an error).

use crate::{BodyError, Robot};

/// The `sara` robot.
pub fn sara() -> Result<Robot, BodyError> {
    Err(BodyError::Invalid("built-in robot `sara` is not available yet".into()))
}
