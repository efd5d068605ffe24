//! Joint-space motion primitives shared by the exploration drivers.
//!
//! The host talks to the robot as 001 §3 requires: it sends joint velocities and reads joint
//! positions back. Every command is a feed-forward velocity from a planned profile plus a
//! proportional correction towards the planned reference position, clamped to a speed limit.

use serde::{Deserialize, Serialize};

/// One joint velocity command for every DoF, in rad/s, in DoF index order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointVelocityCommand {
    /// Desired velocity per DoF (rad/s).
    pub velocities_rad_s: Vec<f64>,
}

/// Raised-cosine displacement of `delta_rad` over `duration_s`: the velocity
/// v(τ) = Δ/T · (1 − cos(2πτ/T)) starts and ends at zero with zero acceleration jump.
/// Returns (displacement so far in rad, feed-forward velocity in rad/s) at time `tau_s` in the move.
pub(crate) fn raised_cosine(delta_rad: f64, duration_s: f64, tau_s: f64) -> (f64, f64) {
    if duration_s <= 0.0 || tau_s >= duration_s {
        return (delta_rad, 0.0);
    }
    if tau_s <= 0.0 {
        return (0.0, 0.0);
    }
    let x = std::f64::consts::TAU * tau_s / duration_s;
    let offset = delta_rad * (tau_s / duration_s - x.sin() / std::f64::consts::TAU);
    let velocity = delta_rad / duration_s * (1.0 - x.cos());
    (offset, velocity)
}

/// Sine velocity test pattern of 001 eq. 5–6 with a rectangular window of one period (eq. 9):
/// φ(τ) = A/(2πf)·(1 − cos 2πfτ), ω(τ) = A·sin 2πfτ for 0 ≤ τ < 1/f, zero otherwise.
/// Returns (displacement in rad, velocity in rad/s).
pub(crate) fn sine_pattern(amplitude_rad_s: f64, frequency_hz: f64, tau_s: f64) -> (f64, f64) {
    if tau_s <= 0.0 || tau_s >= 1.0 / frequency_hz {
        return (0.0, 0.0);
    }
    let w = std::f64::consts::TAU * frequency_hz;
    (
        amplitude_rad_s / w * (1.0 - (w * tau_s).cos()),
        amplitude_rad_s * (w * tau_s).sin(),
    )
}

/// Feed-forward plus proportional tracking, clamped to ±`limit_rad_s`.
pub(crate) fn track(
    reference_rad: f64,
    feedforward_rad_s: f64,
    measured_rad: f64,
    gain_per_s: f64,
    limit_rad_s: f64,
) -> f64 {
    let v = feedforward_rad_s + gain_per_s * (reference_rad - measured_rad);
    v.clamp(-limit_rad_s, limit_rad_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raised_cosine_integrates_to_the_step() {
        let (delta, t) = (0.1, 0.5);
        let n = 10_000;
        let dt = t / n as f64;
        let integral: f64 = (0..n)
            .map(|i| raised_cosine(delta, t, (i as f64 + 0.5) * dt).1 * dt)
            .sum();
        assert!((integral - delta).abs() < 1e-6, "{integral}");
        assert!((raised_cosine(delta, t, t).0 - delta).abs() < 1e-12);
        assert!((raised_cosine(delta, t, t / 2.0).0 - delta / 2.0).abs() < 1e-12);
    }

    #[test]
    fn sine_pattern_returns_to_its_start() {
        let (a, f) = (0.4, 2.0);
        let n = 10_000;
        let dt = 1.0 / f / n as f64;
        let integral: f64 = (0..n)
            .map(|i| sine_pattern(a, f, (i as f64 + 0.5) * dt).1 * dt)
            .sum();
        assert!(integral.abs() < 1e-9, "{integral}");
        let peak = sine_pattern(a, f, 0.25).0;
        assert!((peak - 2.0 * a / (std::f64::consts::TAU * f)).abs() < 1e-12);
    }

    #[test]
    fn tracking_is_clamped() {
        assert_eq!(track(1.0, 0.0, 0.0, 10.0, 0.5), 0.5);
        assert_eq!(track(-1.0, 0.0, 0.0, 10.0, 0.5), -0.5);
        assert!((track(0.1, 0.2, 0.0, 1.0, 1.0) - 0.3).abs() < 1e-12);
    }
}
