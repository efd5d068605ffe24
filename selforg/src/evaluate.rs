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

/// How the sign s^z of a weight is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SignMethod {
    /// 001 eq. 11 as written: the order of the first maximum and the first minimum of the
    /// normal axis over the evaluation span.
    FirstExtremum,
    /// From the acceleration jumps at the pattern's edges, where the rectangular window (eq. 9)
    /// switches α between 0 and 2πfA while the DoF is still at its start position: the jump is
    /// tangential acceleration only. Inside the period the rotated gravity vector adds a term
    /// ∝ φ(t) = A/(2πf)(1 − cos 2πft), which after mean removal is collinear with α(t) and of
    /// opposite sign; near a DoF axis (lever arm below g/(2πf)² ≈ 6 cm at f = 2 Hz) it flips the
    /// eq. 11 sign. The jumps see that term reduced about tenfold. Same sign convention as eq. 11.
    EdgeJump,
}

/// Timing of one played pattern, for [`evaluate_pattern`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PatternTiming {
    /// Start of the pattern (s).
    pub start_s: f64,
    /// Period T = 1/f (s).
    pub period_s: f64,
    /// Evaluation span for eq. 10–11 from the start, in periods.
    pub evaluation_span_periods: f64,
    /// Rest recorded before the start (s).
    pub rest_before_s: f64,
    /// Rest recorded after the end (s).
    pub rest_after_s: f64,
}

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
    /// Mean acceleration jump at the pattern edges (m/s²), for [`SignMethod::EdgeJump`].
    pub edge_jump_mps2: Option<Vector3<f64>>,
}

fn mean_in(samples: &[(f64, Vector3<f64>)], from_s: f64, to_s: f64) -> Option<Vector3<f64>> {
    let (sum, n) = samples
        .iter()
        .filter(|s| s.0 >= from_s && s.0 < to_s)
        .fold((Vector3::zeros(), 0usize), |(sum, n), s| (sum + s.1, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// Acceleration jump at the edges of a pattern: (mean over the first eighth of the period −
/// mean of the rest before) and (mean over the last eighth − mean of the settled rest after),
/// averaged over the edges that have samples.
pub fn edge_jump(samples: &[(f64, Vector3<f64>)], timing: &PatternTiming) -> Option<Vector3<f64>> {
    let t0 = timing.start_s;
    let t1 = t0 + timing.period_s;
    let edge = timing.period_s / 8.0;
    let before = timing.rest_before_s.min(0.2);
    let after = timing.rest_after_s.min(0.2);
    let start = match (
        mean_in(samples, t0 - before, t0),
        mean_in(samples, t0, t0 + edge),
    ) {
        (Some(rest), Some(early)) => Some(early - rest),
        _ => None,
    };
    let end = match (
        mean_in(samples, t1 - edge, t1),
        mean_in(samples, t1 + after / 2.0, t1 + after),
    ) {
        (Some(late), Some(rest)) if after > 0.0 => Some(late - rest),
        _ => None,
    };
    match (start, end) {
        (Some(a), Some(b)) => Some((a + b) / 2.0),
        (a, b) => a.or(b),
    }
}

/// Evaluate one played pattern (001 eq. 10–12) from the samples of one cell recorded around it,
/// in any order: eq. 10 amplitudes over the evaluation span, the sign by `sign_method`, eq. 12.
pub fn evaluate_pattern(
    samples: &[(f64, Vector3<f64>)],
    timing: &PatternTiming,
    bandwidth_hz: f64,
    sign_method: SignMethod,
    min_samples: usize,
) -> Option<PatternResponse> {
    let span_end = timing.start_s + timing.evaluation_span_periods * timing.period_s;
    let span: Vec<(f64, Vector3<f64>)> = samples
        .iter()
        .copied()
        .filter(|s| s.0 >= timing.start_s && s.0 < span_end)
        .collect();
    let mut r = evaluate_series(&span, bandwidth_hz, min_samples)?;
    if sign_method == SignMethod::EdgeJump
        && let Some(jump) = edge_jump(samples, timing)
    {
        r.edge_jump_mps2 = Some(jump);
        // In phase along +z: positive jump, s = −1 as in eq. 11.
        r.sign_z = if jump.z > 0.0 {
            -1.0
        } else if jump.z < 0.0 {
            1.0
        } else {
            0.0
        };
        let total = r.amplitude_mps2.sum();
        r.weight_z = if total > 0.0 {
            r.sign_z * r.amplitude_mps2.z / total
        } else {
            0.0
        };
    }
    Some(r)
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

/// Evaluate a series as one pattern (001 eq. 10–12) from `(time_s, accel_cell_frame_mps2)`
/// samples of one cell, in any order. Returns `None` with fewer than `min_samples` samples.
///
/// Sign convention (eq. 11 as written): s = sign(first index of max − first index of min). For an
/// acceleration that follows the pattern's α(t) = 2πfA·cos(2πft) in phase along +z the maximum
/// comes first, so s = −1: a positive weight means a positive DoF velocity moves the cell against
/// its surface normal, i.e. away from a pressing object (evasive with a positive gain, eq. 14).
pub fn evaluate_series(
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
        edge_jump_mps2: None,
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
        let r = evaluate_series(&s, 25.0, 5).unwrap();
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
        let r = evaluate_series(&s, 25.0, 5).unwrap();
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
        let a = evaluate_series(&s, 25.0, 5).unwrap();
        s.reverse();
        let b = evaluate_series(&s, 25.0, 5).unwrap();
        assert_eq!(a, b);
        assert!(evaluate_series(&s[..3], 25.0, 5).is_none());
    }

    /// Accelerometer z of a cell with lever `j_m` along its normal and a gravity derivative
    /// `g_mps2_per_rad` on z, playing the pattern from t = 0 (ideal servo): eq. 3 with eq. 5, 7.
    fn pattern_z(t: f64, j_m: f64, g_mps2_per_rad: f64) -> f64 {
        let (a, f) = (0.4, 2.0);
        let w = std::f64::consts::TAU * f;
        if !(0.0..0.5).contains(&t) {
            return 9.0;
        }
        9.0 + j_m * w * a * (w * t).cos() + g_mps2_per_rad * a / w * (1.0 - (w * t).cos())
    }

    #[test]
    fn edge_jump_keeps_the_sign_where_rotated_gravity_flips_eq_11() {
        let timing = PatternTiming {
            start_s: 0.0,
            period_s: 0.5,
            evaluation_span_periods: 0.75,
            rest_before_s: 0.3,
            rest_after_s: 0.2,
        };
        // 3 cm lever along +z, gravity derivative 9 m/s² per rad: the rotated-gravity term
        // (9 · 0.0637 = 0.57 m/s² peak to peak) outweighs the tangential one (0.03 · 5.03 · 2 = 0.30).
        let s: Vec<(f64, Vector3<f64>)> = (-75..175)
            .map(|i| {
                let t = i as f64 * 0.004;
                (t, Vector3::new(0.0, 0.0, pattern_z(t, 0.03, 9.0)))
            })
            .collect();
        let eq11 = evaluate_pattern(&s, &timing, 25.0, SignMethod::FirstExtremum, 5).unwrap();
        let edge = evaluate_pattern(&s, &timing, 25.0, SignMethod::EdgeJump, 5).unwrap();
        // In phase along +z should give s = −1 (eq. 11 convention).
        assert_eq!(eq11.sign_z, 1.0, "eq. 11 is fooled here");
        assert_eq!(edge.sign_z, -1.0);
        assert!(edge.edge_jump_mps2.unwrap().z > 0.0);
        // Far from the axis both agree.
        let far: Vec<(f64, Vector3<f64>)> = (-75..175)
            .map(|i| {
                let t = i as f64 * 0.004;
                (t, Vector3::new(0.0, 0.0, pattern_z(t, 0.3, 9.0)))
            })
            .collect();
        let eq11 = evaluate_pattern(&far, &timing, 25.0, SignMethod::FirstExtremum, 5).unwrap();
        let edge = evaluate_pattern(&far, &timing, 25.0, SignMethod::EdgeJump, 5).unwrap();
        assert_eq!((eq11.sign_z, edge.sign_z), (-1.0, -1.0));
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
