//! Built-in robots, by name: `hrp2-upper`, `sara`, `vision4g`.

use crate::{BodyError, Robot};

pub mod hrp2;
pub mod sara;
pub mod vision4g;

/// Names of the built-in robots.
pub const NAMES: [&str; 3] = ["hrp2-upper", "sara", "vision4g"];

/// A built-in robot by name.
pub fn builtin(name: &str) -> Result<Robot, BodyError> {
    match name {
        "hrp2-upper" => hrp2::hrp2_upper(),
        "sara" => sara::sara(),
        "vision4g" => vision4g::vision4g(),
        other => Err(BodyError::Invalid(format!(
            "unknown built-in robot `{other}` (known: {})",
            NAMES.join(", ")
        ))),
    }
}

/// The skin a built-in robot is made with, if it has one (`hrp2-upper`: its 74-cell skin); other
/// robots get the default skin tiled over their collision geometry.
pub fn builtin_skin(name: &str) -> Option<crate::skin::SkinConfig> {
    match name {
        "hrp2-upper" => Some(hrp2::hrp2_skin_config()),
        _ => None,
    }
}
