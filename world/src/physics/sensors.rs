//! What a cell's sensors see, as physical truth: the stimulus type, the accelerometer model
//! (001 eq. 1–3) and a VCNL4010-like proximity response.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use body::robot::LinkMotion;

/// Range of the proximity sensor (001 Table 1: VCNL4010, 1–200 mm).
pub const PROXIMITY_RANGE_M: f64 = 0.2;
/// Distance at which the normalized proximity signal has fallen to 1/4.
pub const PROXIMITY_HALF_DISTANCE_M: f64 = 0.02;

/// The physical quantities at one cell at one instant (before any ADC, filter or noise).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellStimulus {
    /// Normal force on each of the three force sensors (pressing = positive).
    pub force_n: [f64; 3],
    /// Distance along the cell normal to the nearest surface in front of it; 0 in contact; None
    /// beyond [`PROXIMITY_RANGE_M`].
    pub proximity_m: Option<f64>,
    /// Normalized reflected-light intensity, 0 (nothing in range) … 1 (contact); see
    /// [`vcnl4010_signal`].
    pub proximity_signal: f64,
    /// Specific force in the cell frame (what a MEMS accelerometer measures): R_cellᵀ (a − g).
    /// A cell at rest with its z axis up reads (0, 0, +9.81).
    pub accel_mps2: Vector3<f64>,
    pub temperature_c: f64,
}

impl CellStimulus {
    /// Sum of the three normal forces.
    pub fn total_force_n(&self) -> f64 {
        self.force_n.iter().sum()
    }
}

/// Normalized response of an active IR proximity sensor like the VCNL4010: the reflected
/// intensity falls with the square of the distance, `(d0 / (d0 + d))²` with d0 =
/// [`PROXIMITY_HALF_DISTANCE_M`]: 1 at contact, strictly decreasing, 0 beyond the range.
pub fn vcnl4010_signal(distance_m: Option<f64>) -> f64 {
    match distance_m {
        Some(d) if d <= PROXIMITY_RANGE_M => {
            let d = d.max(0.0);
            (PROXIMITY_HALF_DISTANCE_M / (PROXIMITY_HALF_DISTANCE_M + d)).powi(2)
        }
        _ => 0.0,
    }
}

/// Accelerometer reading of a cell (001 eq. 3): the acceleration of the mounting point (origin
/// acceleration, tangential α×r of eq. 1, centripetal ω×(ω×r) of eq. 2) minus gravity, rotated
/// into the cell frame. `cell_world` is the cell pose, `link_origin` the link-frame origin in the
/// world and `motion` the link's motion.
pub fn accelerometer(
    motion: &LinkMotion,
    link_origin: &Point3<f64>,
    cell_world: &Isometry3<f64>,
    gravity_mps2: &Vector3<f64>,
) -> Vector3<f64> {
    let r = cell_world.translation.vector - link_origin.coords;
    let a = motion.point_acceleration(&r);
    cell_world
        .rotation
        .inverse_transform_vector(&(a - gravity_mps2))
}
