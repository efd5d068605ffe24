//! Non-volatile memory of a cell: what survives a reset or a power cycle (001 §2.1.4).

use serde::{Deserialize, Serialize};

use crate::sensors::Calibration;

/// Contents of a cell's non-volatile memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Nvm {
    /// Factory serial number, unique per physical cell.
    pub serial: u32,
    /// The ID distributed by self-organization (0 = none yet).
    pub id: u16,
    /// Sensor calibration offsets.
    pub calibration: Calibration,
}

impl Nvm {
    pub fn blank(serial: u32) -> Self {
        Self {
            serial,
            id: crate::packet::ID_NONE,
            calibration: Calibration::default(),
        }
    }
}
