//! Built-in robot `vision4g` (being written; until then asking for it is an error).

use crate::{BodyError, Robot};

/// The `vision4g` robot.
pub fn vision4g() -> Result<Robot, BodyError> {
    Err(BodyError::Invalid("built-in robot `vision4g` is not available yet".into()))
}
