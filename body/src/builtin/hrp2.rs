//! Built-in robot `hrp2-upper` (being written; until then asking for it is an error).

use crate::{BodyError, Robot};

/// The `hrp2-upper` robot.
pub fn hrp2_upper() -> Result<Robot, BodyError> {
    Err(BodyError::Invalid("built-in robot `hrp2-upper` is not available yet".into()))
}
