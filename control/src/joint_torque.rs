//! Reaction to the external joint torque: the robot's sense for contacts the skin cannot see.
//!
//! The hrp2-upper skin covers part of each link only (001 §4.2.5: 74 cells); where the arm is
//! bare, 001 eq. 14 cannot react, and a position-controlled arm keeps pressing. A
//! position-controlled robot like HRP-2 still has one sense for such contacts: the external joint
//! torque τ_ext, estimated from the motor currents minus the model torques (the intrinsic sense of
//! touch of 000 §2 does the same with torque sensors). The host reads τ_ext per DoF — a noisy,
//! quantized measurement, not the contacts — and this module turns it into
//!
//! - a joint-space admittance, ω_d = k·sgn(τ_d)·max(0, |τ_d| − τ_yield): the arm yields along the
//!   measured torque (τ_ext = Σ Jᵀ F with F the force on the robot, so q̇ = k·τ_ext moves every
//!   contact point with a positive component along its F: away from what pushes). It needs no
//!   Jacobian and no map: each joint gives way to the torque it feels, like a compliant joint.
//!   Below τ_yield (the grasp's own light contact forces and the sensor noise) nothing happens;
//! - a collision level for the state machine ([`crate::grasp::Trigger::ExternalTorqueAtLeast`]).

use nalgebra::DVector;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Admittance on the measured external joint torque (`[machine.joint_torque]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueReaction {
    /// |τ_ext,d| at or below this gives no reaction on DoF d (N·m).
    pub yield_nm: f64,
    /// Joint velocity per N·m above `yield_nm` (rad/s per N·m); 0 switches the admittance off.
    pub gain_rad_s_per_nm: f64,
}

/// A bad [`TorqueReaction`].
#[derive(Debug, Error, PartialEq)]
pub enum TorqueReactionError {
    #[error("joint_torque.{field}: {value}, expected a finite value >= 0")]
    Bad { field: &'static str, value: f64 },
}

/// Default yield torque (ours, see docs/GRASP.md): above the sensor noise (σ = 0.2 N·m) and the
/// launch pat (1.0 N·m measured); a contact 0.3 m from a joint axis carries 5 N at this torque.
/// Measured with it: no link contact above 15 N in the nine shipped grasp runs.
pub const YIELD_NM: f64 = 1.5;
/// Default admittance gain (ours): with contact stiffnesses up to 20 kN/m at 0.4 m (3200 N·m/rad
/// at a shoulder joint) and the 200 Hz control step, k·K·dt = 0.8 < 2, so the yield does not
/// oscillate; a 0.1 rad/s trajectory is balanced 1 N·m above the yield.
pub const GAIN_RAD_S_PER_NM: f64 = 0.05;

impl Default for TorqueReaction {
    fn default() -> Self {
        Self {
            yield_nm: YIELD_NM,
            gain_rad_s_per_nm: GAIN_RAD_S_PER_NM,
        }
    }
}

impl TorqueReaction {
    pub fn validate(&self) -> Result<(), TorqueReactionError> {
        for (field, value) in [
            ("yield_nm", self.yield_nm),
            ("gain_rad_s_per_nm", self.gain_rad_s_per_nm),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(TorqueReactionError::Bad { field, value });
            }
        }
        Ok(())
    }

    /// ω_d = k·sgn(τ_d)·max(0, |τ_d| − τ_yield) per DoF (rad/s).
    pub fn omega(&self, tau_ext_nm: &DVector<f64>) -> DVector<f64> {
        tau_ext_nm.map(|t| t.signum() * self.gain_rad_s_per_nm * (t.abs() - self.yield_nm).max(0.0))
    }
}

/// The largest |τ_ext,d| (N·m).
pub fn max_abs_nm(tau_ext_nm: &[f64]) -> f64 {
    tau_ext_nm.iter().fold(0.0, |m, t| m.max(t.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_reaction_below_the_yield_torque() {
        let r = TorqueReaction::default();
        let w = r.omega(&DVector::from_vec(vec![1.4, -1.5, 0.0]));
        assert_eq!(w, DVector::zeros(3));
    }

    #[test]
    fn yields_along_the_torque_in_proportion_above_the_yield() {
        let r = TorqueReaction {
            yield_nm: 1.0,
            gain_rad_s_per_nm: 0.1,
        };
        let w = r.omega(&DVector::from_vec(vec![3.0, -2.0, 0.5]));
        assert!((w[0] - 0.2).abs() < 1e-12, "{w}");
        assert!((w[1] + 0.1).abs() < 1e-12, "{w}");
        assert_eq!(w[2], 0.0);
    }

    #[test]
    fn bad_values_are_named() {
        let r = TorqueReaction {
            yield_nm: -1.0,
            gain_rad_s_per_nm: 0.1,
        };
        assert_eq!(
            r.validate().unwrap_err().to_string(),
            "joint_torque.yield_nm: -1, expected a finite value >= 0"
        );
    }
}
