//! Evaluation of one test pattern from a cell's accelerometer time series (001 §4.3.2, eq. 10–12).
//!
//! Steps: subtract the mean of every axis (removes offsets and gravity), low-pass with a
//! bandwidth B > 10 f, take the per-axis amplitude max − min (eq. 10), the sign from the order of
//! the first maximum and the first minimum of the normal axis (eq. 11), and the weight
//! w = s·A_z / (A_x + A_y + A_z) ∈ [−1, 1] (eq. 12).
//!
//! The low-pass filter is a zero-phase Gaussian kernel smoother over the samples' own time stamps,
//! so irregular rates and missing samples need no resampling. Its −3 dB frequency is B:
//! |H(f)| = exp(−2π²σ²f²) gives σ = √(ln 2 / (4π²)) / B.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Response of one cell to one DoF pattern.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PatternResponse {
    /// Per-axis amplitude max − min after filtering (m/s²), eq. 10.
    pub amplitude_mps2: Vector3<f64>,
    /// Sign s^z of eq. 11: +1 when the maximum of the normal axis comes after its minimum.
    pub sign_z: f64,
    /// Weight w^z of eq. 12.
    pub weight_z: f64,
    /// Number of samples used.
    pub samples: usize,
}

/// Gaussian σ (s) whose −3 dB frequency is `bandwidth_hz`.
pub fn gaussian_sigma_s(bandwidth_hz: f64) -> f64 {
    (std::f64::consts::LN_2 / (4.0 * std::f64::consts::PI * std::f64::consts::PI)).sqrt()
        / bandwidth_hz
}

/// Zero-phase Gaussian low-pass of `values` sampled at ascending `times_s`, −3 dB at
/// `bandwidth_hz`; the kernel is cut at ±3σ and renormalized (also at the ends of the series).
pub fn low_pass(times_s: &[f64], values: &[Vector3<f64>], bandwidth_hz: f64) -> Vec<Vector3<f64>> {
    let sigma = gaussian_sigma_s(bandwidth_hz);
    let reach = 3.0 * sigma;
    let n = times_s.len().min(values.len());
    let mut filtered = Vec::with_capacity(n);
    let mut lo = 0;
    for i in 0..n {
        let t = times_s[i];
        while times_s[lo] < t - reach {
            lo += 1;
        }
        let mut acc = Vector3::zeros();
        let mut wsum = 0.0;
        for j in lo..n {
            let dt = times_s[j] - t;
            if dt > reach {
                break;
            }
            let w = (-0.5 * (dt / sigma).powi(2)).exp();
            acc += values[j] * w;
            wsum += w;
        }
        filtered.push(acc / wsum);
    }
    filtered
}

/// Evaluate one pattern (001 eq. 10–12) from `(time_s, accel_cell_frame_mps2)` samples of one
/// cell, in any order. Returns `None` with fewer than `min_samples` samples.
///
/// Sign convention (eq. 11 as written): s = sign(first index of max − first index of min). For an
/// acceleration that follows the pattern's α(t) = 2πfA·cos(2πft) in phase along +z the maximum
/// comes first, so s = −1: a positive weight means a positive DoF velocity moves the cell against
/// its surface normal, i.e. away from a pressing object (evasive with a positive gain, eq. 14).
pub fn evaluate_pattern(
    samples: &[(f64, Vector3<f64>)],
    bandwidth_hz: f64,
    min_samples: usize,
) -> Option<PatternResponse> {
    if samples.len() < min_samples.max(2) {
        return None;
    }
    let mut sorted: Vec<(f64, Vector3<f64>)> = samples.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = sorted.len();
    let mean = sorted.iter().map(|s| s.1).sum::<Vector3<f64>>() / n as f64;
    let centred: Vec<Vector3<f64>> = sorted.iter().map(|s| s.1 - mean).collect();
    let times: Vec<f64> = sorted.iter().map(|s| s.0).collect();
    let filtered = low_pass(&times, &centred, bandwidth_hz);
    let mut amplitude = Vector3::zeros();
    for axis in 0..3 {
        let (mut max, mut min) = (f64::NEG_INFINITY, f64::INFINITY);
        for v in &filtered {
            max = max.max(v[axis]);
            min = min.min(v[axis]);
        }
        amplitude[axis] = max - min;
    }
    // eq. 11: first occurrence of the maximum and of the minimum of the normal axis.
    let (mut i_max, mut i_min) = (0, 0);
    for (i, v) in filtered.iter().enumerate() {
        if v.z > filtered[i_max].z {
            i_max = i;
        }
        if v.z < filtered[i_min].z {
            i_min = i;
        }
    }
    let sign_z = match i_max.cmp(&i_min) {
        std::cmp::Ordering::Greater => 1.0,
        std::cmp::Ordering::Less => -1.0,
        std::cmp::Ordering::Equal => 0.0,
    };
    let total = amplitude.x + amplitude.y + amplitude.z;
    let weight_z = if total > 0.0 {
        sign_z * amplitude.z / total
    } else {
        0.0
    };
    Some(PatternResponse {
        amplitude_mps2: amplitude,
        sign_z,
        weight_z,
        samples: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(
        f: impl Fn(f64) -> Vector3<f64>,
        rate_hz: f64,
        span_s: f64,
    ) -> Vec<(f64, Vector3<f64>)> {
        let n = (span_s * rate_hz) as usize;
        (0..n)
            .map(|i| {
                let t = i as f64 / rate_hz;
                (t, f(t))
            })
            .collect()
    }

    #[test]
    fn in_phase_normal_motion_gives_weight_near_minus_one() {
        let w = std::f64::consts::TAU * 2.0;
        // α(t) = 2πfA cos(2πft) along z on top of gravity, over the first 3/4 period.
        let s = series(
            |t| Vector3::new(0.0, 3.0, 9.0 + 0.8 * (w * t).cos()),
            250.0,
            0.375,
        );
        let r = evaluate_pattern(&s, 25.0, 5).unwrap();
        assert_eq!(r.sign_z, -1.0);
        assert!(r.weight_z < -0.99, "{r:?}");
        assert!((r.amplitude_mps2.z - 1.6).abs() < 0.15, "{r:?}");
    }

    #[test]
    fn anti_phase_and_mixed_axes() {
        let w = std::f64::consts::TAU * 2.0;
        let s = series(
            |t| Vector3::new(0.3 * (w * t).cos(), 0.0, -0.6 * (w * t).cos()),
            250.0,
            0.375,
        );
        let r = evaluate_pattern(&s, 25.0, 5).unwrap();
        assert_eq!(r.sign_z, 1.0);
        assert!((r.weight_z - 2.0 / 3.0).abs() < 0.05, "{r:?}");
    }

    #[test]
    fn order_of_samples_does_not_matter_and_few_samples_give_none() {
        let w = std::f64::consts::TAU * 2.0;
        let mut s = series(
            |t| Vector3::new(0.1 * (w * t).sin(), 0.2, (w * t).cos()),
            200.0,
            0.375,
        );
        let a = evaluate_pattern(&s, 25.0, 5).unwrap();
        s.reverse();
        let b = evaluate_pattern(&s, 25.0, 5).unwrap();
        assert_eq!(a, b);
        assert!(evaluate_pattern(&s[..3], 25.0, 5).is_none());
    }

    #[test]
    fn the_filter_attenuates_by_three_decibels_at_the_bandwidth() {
        let b = 25.0;
        for (f, expected) in [
            (b, std::f64::consts::FRAC_1_SQRT_2),
            (2.0, 0.997),
            (4.0 * b, 0.0),
        ] {
            let s = series(
                |t| Vector3::new(0.0, 0.0, (std::f64::consts::TAU * f * t).sin()),
                5000.0,
                1.0,
            );
            let (t, v): (Vec<f64>, Vec<Vector3<f64>>) = s.into_iter().unzip();
            let out = low_pass(&t, &v, b);
            // Away from the ends, where the kernel is whole.
            let gain = out[1000..4000]
                .iter()
                .map(|v| v.z.abs())
                .fold(0.0, f64::max);
            assert!((gain - expected).abs() < 0.01, "f = {f} Hz: gain {gain}");
        }
    }
}
