//! The cell's sensors and ADCs (001 Table 1): what the physical world looks like to the firmware.
//!
//! `Stimulus` is physical truth at the cell (newtons, metres, m/s², °C), supplied by the runtime
//! (scripted, or the physics of the `world` crate). The ADC models turn it into raw codes of the
//! documented widths, with offsets, noise and saturation; the normalized readings ρ ∈ [0, 1] used by
//! tactile events and reactions come from the codes, as on the real cell.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Standard gravity, for accelerometer scaling.
pub const G_MPS2: f64 = 9.806_65;

/// Physical quantities at one cell at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Stimulus {
    /// Normal force on each of the three force sensors.
    pub force_n: [f64; 3],
    /// Reflected-light intensity at the proximity sensor, normalized: 0 (nothing within reach) to
    /// 1 (contact). The world's optics produce it (the `world` crate's VCNL4010 model in a
    /// co-simulation; [`proximity_normalized`] for scripted stimuli).
    pub proximity_signal: f64,
    /// Specific force in the cell frame (what an accelerometer measures; at rest, z up: +9.81 on z).
    pub accel_mps2: [f64; 3],
    pub temperature_c: f64,
}

impl Stimulus {
    /// A cell at rest, z up, at room temperature, nothing near.
    pub fn at_rest() -> Self {
        Self {
            force_n: [0.0; 3],
            proximity_signal: 0.0,
            accel_mps2: [0.0, 0.0, G_MPS2],
            temperature_c: 25.0,
        }
    }
}

/// Noise levels of the sensor chain (standard deviations, in ADC codes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    pub force_codes: f64,
    pub proximity_codes: f64,
    pub accel_codes: f64,
    pub temperature_codes: f64,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            force_codes: 1.0,
            proximity_codes: 20.0,
            accel_codes: 1.0,
            temperature_codes: 1.0,
        }
    }
}

impl NoiseConfig {
    pub fn none() -> Self {
        Self {
            force_codes: 0.0,
            proximity_codes: 0.0,
            accel_codes: 0.0,
            temperature_codes: 0.0,
        }
    }
}

/// Force sensor: 12 bit, 0–10 N (001 Table 1).
pub const FORCE_BITS: u32 = 12;
pub const FORCE_RANGE_N: f64 = 10.0;
/// Proximity sensor (VCNL4010-like): 16 bit, 1–200 mm.
pub const PROXIMITY_RANGE_M: f64 = 0.200;
/// Accelerometer (BMA250): 10 bit, ±2 g by default.
pub const ACCEL_BITS: u32 = 10;
/// Temperature (LM71): 14 bit, 0.03125 °C per code, −40…150 °C.
pub const TEMP_LSB_C: f64 = 0.031_25;

/// Accelerometer range setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum AccelRange {
    #[default]
    #[serde(rename = "2g")]
    G2,
    #[serde(rename = "8g")]
    G8,
    #[serde(rename = "16g")]
    G16,
}

impl AccelRange {
    pub fn full_scale_g(self) -> f64 {
        match self {
            AccelRange::G2 => 2.0,
            AccelRange::G8 => 8.0,
            AccelRange::G16 => 16.0,
        }
    }
    /// m/s² per code.
    pub fn lsb_mps2(self) -> f64 {
        2.0 * self.full_scale_g() * G_MPS2 / f64::from(1u32 << ACCEL_BITS)
    }
}

/// The nearest code (halves away from zero, as `f64::round`), saturated to `lo..=hi`.
///
/// Without the libm `round` call (eight per conversion): the value is kept within one code of the
/// range, so the truncation cannot overflow, and the exact remainder of the truncation decides.
fn quantize(value: f64, lo: i32, hi: i32) -> i32 {
    if value.is_nan() {
        return lo.max(0).min(hi);
    }
    let v = value.clamp(lo as f64 - 1.0, hi as f64 + 1.0);
    let t = v as i64;
    let frac = v - t as f64;
    let r = if frac >= 0.5 {
        t + 1
    } else if frac <= -0.5 {
        t - 1
    } else {
        t
    };
    r.clamp(lo as i64, hi as i64) as i32
}

/// Force ADC code for a force (linear over the range, saturating).
pub fn force_code(force_n: f64) -> u16 {
    let max = (1 << FORCE_BITS) - 1;
    quantize(force_n / FORCE_RANGE_N * max as f64, 0, max) as u16
}

/// Force in newtons for a code.
pub fn force_from_code(code: u16) -> f64 {
    code as f64 / ((1 << FORCE_BITS) - 1) as f64 * FORCE_RANGE_N
}

/// Distance constant of the proximity response: counts ∝ (d₀ / (d + d₀))², so that the
/// normalized reading is ~0.005 at 200 mm (below the lowest event level) and ~0.88 at 1 mm.
pub const PROXIMITY_D0_M: f64 = 0.0152;

/// A simple VCNL4010-like response for scripted stimuli: normalized signal for a distance (1 at
/// contact, falling with distance, 0 beyond range).
pub fn proximity_normalized(distance_m: Option<f64>) -> f64 {
    match distance_m {
        Some(d) if d <= PROXIMITY_RANGE_M => {
            let d = d.max(0.0);
            (PROXIMITY_D0_M / (d + PROXIMITY_D0_M)).powi(2)
        }
        _ => 0.0,
    }
}

/// Normalized force ρ for a force: the cell's calibration curve, piecewise linear through the
/// published points of 001 §5.3 (ρ = 0.05 at 0.6 N, ρ = 0.14 at 1.0 N) and the end of range
/// (ρ = 1 at 10 N).
pub fn force_normalized(force_n: f64) -> f64 {
    const PTS: [(f64, f64); 4] = [(0.0, 0.0), (0.6, 0.05), (1.0, 0.14), (FORCE_RANGE_N, 1.0)];
    let f = force_n.clamp(0.0, FORCE_RANGE_N);
    for w in PTS.windows(2) {
        let ((f0, r0), (f1, r1)) = (w[0], w[1]);
        if f <= f1 {
            return r0 + (r1 - r0) * (f - f0) / (f1 - f0);
        }
    }
    1.0
}

/// Inverse of [`force_normalized`].
pub fn force_from_normalized(rho: f64) -> f64 {
    const PTS: [(f64, f64); 4] = [(0.0, 0.0), (0.05, 0.6), (0.14, 1.0), (1.0, FORCE_RANGE_N)];
    let r = rho.clamp(0.0, 1.0);
    for w in PTS.windows(2) {
        let ((r0, f0), (r1, f1)) = (w[0], w[1]);
        if r <= r1 {
            return f0 + (f1 - f0) * (r - r0) / (r1 - r0);
        }
    }
    FORCE_RANGE_N
}

/// A noise deviation as the ADC uses it: `sd` if it is positive and finite, else 0 (no noise, no
/// draw).
fn usable_sd(sd: f64) -> f64 {
    if sd > 0.0 && sd.is_finite() { sd } else { 0.0 }
}

/// Calibration offsets kept in non-volatile memory (codes subtracted after conversion).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Calibration {
    pub force_offset: [i16; 3],
    pub proximity_offset: i16,
    pub accel_offset: [i16; 3],
}

/// Raw codes of one conversion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Codes {
    pub force: [u16; 3],
    pub proximity: u16,
    pub accel: [i16; 3],
    pub temperature: i16,
}

/// The analog front end of one cell: fixed per-cell offsets (manufacturing spread), noise, ADC.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Adc {
    pub noise: NoiseConfig,
    pub accel_range: AccelRange,
    /// Per-cell analog offsets in codes (what a tare measures and calibration removes).
    pub analog_offset: Codes,
    rng: ChaCha8Rng,
}

impl Adc {
    /// An ADC with offsets drawn from `rng_seed` (a few codes, as on real parts).
    pub fn new(noise: NoiseConfig, accel_range: AccelRange, rng_seed: u64) -> Self {
        use rand::SeedableRng;
        let mut rng = ChaCha8Rng::seed_from_u64(rng_seed);
        let mut off = || rng.random_range(-4i16..=4);
        let analog_offset = Codes {
            force: [
                off().unsigned_abs(),
                off().unsigned_abs(),
                off().unsigned_abs(),
            ],
            proximity: off().unsigned_abs() * 10,
            accel: [off(), off(), off()],
            temperature: 0,
        };
        Self {
            noise,
            accel_range,
            analog_offset,
            rng,
        }
    }

    /// A Gaussian draw with standard deviation `sd` (0 when `sd` is not positive and finite):
    /// `0 + sd·z` with z from `StandardNormal`, which is what `Normal::new(0, sd).sample` computes,
    /// without building and checking a `Normal` per draw. (A conversion draws through
    /// [`Adc::conversion_noise`]; this is the one-draw form its tests compare with.)
    #[cfg(test)]
    fn noise(&mut self, sd: f64) -> f64 {
        let sd = usable_sd(sd);
        if sd == 0.0 {
            return 0.0;
        }
        self.draw(sd)
    }

    /// `0 + sd·z`, z drawn from `StandardNormal` (`sd` usable: see [`usable_sd`]).
    #[inline]
    fn draw(&mut self, sd: f64) -> f64 {
        let z: f64 = StandardNormal.sample(&mut self.rng);
        0.0 + sd * z
    }

    /// The noise of one conversion, drawn in channel order: three forces, proximity, three
    /// accelerations, temperature — 0 or `0 + sd·z` per channel as above, with one loop
    /// around one inlined sampler instead of eight calls, and each deviation checked once (the
    /// positive-and-finite test compiles to a classification of the float).
    fn conversion_noise(&mut self) -> [f64; 8] {
        let n = self.noise;
        let (f, p, a, t) = (
            usable_sd(n.force_codes),
            usable_sd(n.proximity_codes),
            usable_sd(n.accel_codes),
            usable_sd(n.temperature_codes),
        );
        let sd = [f, f, f, p, a, a, a, t];
        let mut z = [0.0; 8];
        for (z, sd) in z.iter_mut().zip(sd) {
            *z = if sd == 0.0 { 0.0 } else { self.draw(sd) };
        }
        z
    }

    /// Convert a stimulus to raw codes (offset, noise, quantization, saturation), then subtract the
    /// stored calibration.
    pub fn convert(&mut self, s: &Stimulus, cal: &Calibration) -> Codes {
        // the draws come in the order the channels use them (nothing else draws in between)
        let z = self.conversion_noise();
        let fmax = (1 << FORCE_BITS) - 1;
        let mut force = [0u16; 3];
        for (i, f) in force.iter_mut().enumerate() {
            let ideal = s.force_n[i] / FORCE_RANGE_N * fmax as f64;
            let raw = quantize(ideal + self.analog_offset.force[i] as f64 + z[i], 0, fmax);
            *f = (raw - cal.force_offset[i] as i32).clamp(0, fmax) as u16;
        }
        let prox_ideal = s.proximity_signal.clamp(0.0, 1.0) * 65535.0;
        let prox_raw = quantize(
            prox_ideal + self.analog_offset.proximity as f64 + z[3],
            0,
            65535,
        );
        let proximity = (prox_raw - cal.proximity_offset as i32).clamp(0, 65535) as u16;
        let lsb = self.accel_range.lsb_mps2();
        let amax = (1 << (ACCEL_BITS - 1)) - 1;
        let mut accel = [0i16; 3];
        for (i, a) in accel.iter_mut().enumerate() {
            let raw = quantize(
                s.accel_mps2[i] / lsb + self.analog_offset.accel[i] as f64 + z[4 + i],
                -amax - 1,
                amax,
            );
            *a = (raw - cal.accel_offset[i] as i32).clamp(-amax - 1, amax) as i16;
        }
        let temperature = quantize(
            s.temperature_c.clamp(-40.0, 150.0) / TEMP_LSB_C + z[7],
            -8192,
            8191,
        ) as i16;
        Codes {
            force,
            proximity,
            accel,
            temperature,
        }
    }

    /// Tare: measure the offsets of an unloaded cell at rest (z up) and return a calibration that
    /// removes them (the accelerometer keeps gravity on z).
    pub fn tare(&mut self, samples: usize) -> Calibration {
        let rest = Stimulus::at_rest();
        let n = samples.max(1);
        let mut sums = [0f64; 7];
        for _ in 0..n {
            let c = self.convert(&rest, &Calibration::default());
            for i in 0..3 {
                sums[i] += c.force[i] as f64;
                sums[4 + i] += c.accel[i] as f64;
            }
            sums[3] += c.proximity as f64;
        }
        let lsb = self.accel_range.lsb_mps2();
        let g_codes = [0.0, 0.0, G_MPS2 / lsb];
        let avg = |v: f64| (v / n as f64).round() as i16;
        Calibration {
            force_offset: [avg(sums[0]), avg(sums[1]), avg(sums[2])],
            proximity_offset: avg(sums[3]),
            accel_offset: [
                avg(sums[4] - g_codes[0] * n as f64),
                avg(sums[5] - g_codes[1] * n as f64),
                avg(sums[6] - g_codes[2] * n as f64),
            ],
        }
    }
}

/// Host-side conversion of codes back to physical units.
pub fn accel_from_code(code: i16, range: AccelRange) -> f64 {
    code as f64 * range.lsb_mps2()
}

/// Temperature in °C for a code.
pub fn temperature_from_code(code: i16) -> f64 {
    code as f64 * TEMP_LSB_C
}

/// Normalized proximity for a code.
pub fn proximity_from_code(code: u16) -> f64 {
    code as f64 / 65535.0
}

#[allow(dead_code)]
fn _assert_rng_is_rng<R: Rng>(_: R) {}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn quantize_by_round(value: f64, lo: i32, hi: i32) -> i32 {
        if value.is_nan() {
            return lo.max(0).min(hi);
        }
        (value.round() as i64).clamp(lo as i64, hi as i64) as i32
    }

    proptest! {
        /// Same codes as rounding with `f64::round` then saturating, for any value: halves,
        /// negatives, far out of range, infinities.
        #[test]
        fn quantize_equals_round_then_clamp(
            v in prop_oneof![
                any::<f64>(),
                (-70_000i32..70_000).prop_map(|k| k as f64 * 0.5),
                -1e5f64..1e5,
                Just(f64::INFINITY),
                Just(f64::NEG_INFINITY),
                Just(-0.5),
                Just(0.49999999999999994),
            ],
            range in prop_oneof![Just((0, 4095)), Just((0, 65535)), Just((-512, 511)), Just((-8192, 8191))],
        ) {
            prop_assert_eq!(quantize(v, range.0, range.1), quantize_by_round(v, range.0, range.1));
        }
    }

    #[test]
    fn force_code_saturates_at_range() {
        assert_eq!(force_code(0.0), 0);
        assert_eq!(force_code(10.0), 4095);
        assert_eq!(force_code(25.0), 4095);
        assert!((force_from_code(force_code(3.3)) - 3.3).abs() < 10.0 / 4095.0);
    }

    #[test]
    fn force_calibration_hits_published_points() {
        assert!((force_normalized(0.6) - 0.05).abs() < 1e-12);
        assert!((force_normalized(1.0) - 0.14).abs() < 1e-12);
        for f in [0.1, 0.6, 0.8, 1.0, 4.0, 9.9] {
            assert!((force_from_normalized(force_normalized(f)) - f).abs() < 1e-9);
        }
    }

    #[test]
    fn proximity_is_monotone_and_saturates() {
        let mut last = 0.0;
        for mm in (0..=200).rev() {
            let r = proximity_normalized(Some(mm as f64 / 1000.0));
            assert!(r >= last, "not monotone at {mm} mm");
            last = r;
        }
        assert_eq!(proximity_normalized(Some(0.0)), 1.0);
        assert_eq!(proximity_normalized(Some(0.3)), 0.0);
        assert!(proximity_normalized(Some(0.2)) < 0.01);
    }

    #[test]
    fn tare_removes_offsets() {
        let mut adc = Adc::new(NoiseConfig::none(), AccelRange::G2, 7);
        let cal = adc.tare(4);
        let c = adc.convert(&Stimulus::at_rest(), &cal);
        assert_eq!(c.force, [0, 0, 0]);
        assert_eq!(c.accel[0], 0);
        assert_eq!(c.accel[1], 0);
        let g = accel_from_code(c.accel[2], AccelRange::G2);
        assert!((g - G_MPS2).abs() < AccelRange::G2.lsb_mps2());
    }

    #[test]
    fn accel_saturates_at_full_scale() {
        let mut adc = Adc::new(NoiseConfig::none(), AccelRange::G2, 1);
        let s = Stimulus {
            accel_mps2: [100.0, -100.0, 0.0],
            ..Stimulus::at_rest()
        };
        let c = adc.convert(&s, &Calibration::default());
        assert_eq!(c.accel[0], 511);
        assert_eq!(c.accel[1], -512);
    }

    proptest! {
        /// `Adc::noise` draws what `Normal::new(0, sd).sample` draws from the same generator, bit
        /// for bit (recordings made before it changed stay reproducible), and 0 without a draw
        /// for a standard deviation that is not positive and finite.
        #[test]
        fn noise_equals_a_normal_draw(seed in any::<u64>(), sd in prop_oneof![
            Just(0.0), Just(-1.0), Just(f64::NAN), Just(f64::INFINITY), 1e-6f64..1e3,
        ]) {
            use rand::Rng;
            use rand_distr::Normal;
            let mut adc = Adc::new(NoiseConfig::none(), AccelRange::G2, seed);
            let mut reference = adc.rng.clone();
            for _ in 0..16 {
                let got = adc.noise(sd);
                // the function as it was
                let want = if sd <= 0.0 {
                    0.0
                } else {
                    Normal::new(0.0, sd)
                        .map(|n| n.sample(&mut reference))
                        .unwrap_or(0.0)
                };
                prop_assert_eq!(got.to_bits(), want.to_bits());
            }
            // both generators are at the same place afterwards
            prop_assert_eq!(adc.rng.random::<u64>(), reference.random::<u64>());
        }

        /// `Adc::convert` (the noise drawn first, in channel order) gives the codes of the
        /// conversion as it was written before, with each draw where its channel used it.
        #[test]
        fn convert_equals_drawing_per_channel(
            seed in any::<u64>(),
            sd in prop_oneof![Just(0.0), Just(f64::NAN), 1e-3f64..50.0],
            force in proptest::array::uniform3(-1.0f64..12.0),
            proximity in -0.1f64..1.1,
            accel in proptest::array::uniform3(-30.0f64..30.0),
            temperature in -50.0f64..160.0,
        ) {
            let noise = NoiseConfig {
                force_codes: sd,
                proximity_codes: 20.0,
                accel_codes: 1.0,
                temperature_codes: sd,
            };
            let mut adc = Adc::new(noise, AccelRange::G2, seed);
            let mut reference = adc.clone();
            let cal = Calibration {
                force_offset: [1, -2, 3],
                proximity_offset: 40,
                accel_offset: [-1, 2, 0],
            };
            let s = Stimulus {
                force_n: force,
                proximity_signal: proximity,
                accel_mps2: accel,
                temperature_c: temperature,
            };
            for _ in 0..4 {
                prop_assert_eq!(adc.convert(&s, &cal), convert_per_channel(&mut reference, &s, &cal));
            }
        }
    }

    /// `Adc::convert` as it was: each channel draws its noise as it is computed.
    fn convert_per_channel(adc: &mut Adc, s: &Stimulus, cal: &Calibration) -> Codes {
        let fmax = (1 << FORCE_BITS) - 1;
        let mut force = [0u16; 3];
        for (i, f) in force.iter_mut().enumerate() {
            let ideal = s.force_n[i] / FORCE_RANGE_N * fmax as f64;
            let raw = quantize(
                ideal + adc.analog_offset.force[i] as f64 + adc.noise(adc.noise.force_codes),
                0,
                fmax,
            );
            *f = (raw - cal.force_offset[i] as i32).clamp(0, fmax) as u16;
        }
        let prox_ideal = s.proximity_signal.clamp(0.0, 1.0) * 65535.0;
        let prox_raw = quantize(
            prox_ideal + adc.analog_offset.proximity as f64 + adc.noise(adc.noise.proximity_codes),
            0,
            65535,
        );
        let proximity = (prox_raw - cal.proximity_offset as i32).clamp(0, 65535) as u16;
        let lsb = adc.accel_range.lsb_mps2();
        let amax = (1 << (ACCEL_BITS - 1)) - 1;
        let mut accel = [0i16; 3];
        for (i, a) in accel.iter_mut().enumerate() {
            let raw = quantize(
                s.accel_mps2[i] / lsb
                    + adc.analog_offset.accel[i] as f64
                    + adc.noise(adc.noise.accel_codes),
                -amax - 1,
                amax,
            );
            *a = (raw - cal.accel_offset[i] as i32).clamp(-amax - 1, amax) as i16;
        }
        let temperature = quantize(
            s.temperature_c.clamp(-40.0, 150.0) / TEMP_LSB_C
                + adc.noise(adc.noise.temperature_codes),
            -8192,
            8191,
        ) as i16;
        Codes {
            force,
            proximity,
            accel,
            temperature,
        }
    }
}
