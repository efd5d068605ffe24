//! From raw samples to clean ink (000, "Touch trajectory"): strokes split by a force threshold,
//! symbols ended by a time threshold, jitter filtering on the position level, equidistant
//! resampling along the path, and the piecewise cubic Bézier fit of [`super::bezier`].

use nalgebra::{Point3, Unit, Vector3};

use super::{TouchError, TouchSample, bezier};

/// Knobs of the trajectory processing (000: 4–6 N stroke threshold for recognition).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryParams {
    /// A sample is ink when ‖f‖ is at least this.
    pub stroke_force_n: f64,
    /// A pause longer than this between two strokes ends a symbol.
    pub symbol_gap_s: f64,
    /// Standard deviation of the Gaussian jitter filter, in time.
    pub jitter_sigma_s: f64,
    /// Distance between resampled points along the path.
    pub resample_step_m: f64,
    /// A Bézier piece is split when its sum of squared errors exceeds this (000 eq. 12).
    pub sse_bound_m2: f64,
    /// Strokes shorter than this (taps, glitches) are dropped.
    pub min_stroke_length_m: f64,
}

impl Default for TrajectoryParams {
    fn default() -> Self {
        Self {
            stroke_force_n: 5.0,
            symbol_gap_s: 0.8,
            jitter_sigma_s: 0.008,
            resample_step_m: 0.001,
            sse_bound_m2: 4.0e-6,
            min_stroke_length_m: 0.0015,
        }
    }
}

impl TrajectoryParams {
    pub fn validate(&self) -> Result<(), TouchError> {
        let pos = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(TouchError::BadParameter {
                    name,
                    why: format!("{v} is not a positive number"),
                })
            }
        };
        pos("stroke_force_n", self.stroke_force_n)?;
        pos("symbol_gap_s", self.symbol_gap_s)?;
        pos("resample_step_m", self.resample_step_m)?;
        pos("sse_bound_m2", self.sse_bound_m2)?;
        if !(self.jitter_sigma_s.is_finite() && self.jitter_sigma_s >= 0.0) {
            return Err(TouchError::BadParameter {
                name: "jitter_sigma_s",
                why: "must be ≥ 0".into(),
            });
        }
        Ok(())
    }
}

/// One point of ink: where, how hard, when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InkPoint {
    pub p_m: Point3<f64>,
    pub force_n: f64,
    pub t_s: f64,
}

/// A pen stroke: ink between a force rising above and falling below the threshold.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Stroke {
    pub points: Vec<InkPoint>,
}

impl Stroke {
    pub fn length_m(&self) -> f64 {
        self.points
            .windows(2)
            .map(|w| (w[1].p_m - w[0].p_m).norm())
            .sum()
    }
}

/// One written symbol: its strokes in writing order and the outward surface normal estimated from
/// the contact forces (the force pushes into the surface, so the normal is −mean f̂).
#[derive(Debug, Clone, PartialEq)]
pub struct Symbol {
    pub strokes: Vec<Stroke>,
    pub outward_normal: Unit<Vector3<f64>>,
}

impl Symbol {
    pub fn points(&self) -> impl Iterator<Item = &InkPoint> {
        self.strokes.iter().flat_map(|s| s.points.iter())
    }

    /// Jitter filter, equidistant resampling and piecewise Bézier smoothing of every stroke.
    pub fn smoothed(&self, params: &TrajectoryParams) -> Symbol {
        let strokes = self
            .strokes
            .iter()
            .map(|s| {
                let filtered = jitter_filter(&s.points, params.jitter_sigma_s);
                let resampled = resample_equidistant(&filtered, params.resample_step_m);
                bezier_smooth(&resampled, params.sse_bound_m2)
            })
            .filter(|s| s.length_m() >= params.min_stroke_length_m || s.points.len() == 1)
            .collect();
        Symbol {
            strokes,
            outward_normal: self.outward_normal,
        }
    }
}

/// Split raw samples into symbols of strokes. Errors: empty input, or no sample above the stroke
/// threshold. Samples are expected validated (finite, time non-decreasing).
pub fn split_symbols(
    samples: &[TouchSample],
    params: &TrajectoryParams,
) -> Result<Vec<Symbol>, TouchError> {
    params.validate()?;
    if samples.is_empty() {
        return Err(TouchError::EmptyTrajectory);
    }
    let mut strokes: Vec<Stroke> = Vec::new();
    let mut current = Stroke::default();
    let mut normal_sum: Vec<Vector3<f64>> = Vec::new();
    let mut normal_acc = Vector3::zeros();
    for s in samples {
        let f = s.force_n();
        let mag = f.norm();
        if mag >= params.stroke_force_n {
            current.points.push(InkPoint {
                p_m: s.point_m(),
                force_n: mag,
                t_s: s.t,
            });
            normal_acc -= f / mag;
        } else if !current.points.is_empty() {
            strokes.push(std::mem::take(&mut current));
            normal_sum.push(std::mem::replace(&mut normal_acc, Vector3::zeros()));
        }
    }
    if !current.points.is_empty() {
        strokes.push(current);
        normal_sum.push(normal_acc);
    }
    if strokes.is_empty() {
        return Err(TouchError::NoContact {
            threshold_n: params.stroke_force_n,
        });
    }
    let mut symbols = Vec::new();
    let mut group: Vec<Stroke> = Vec::new();
    let mut acc = Vector3::zeros();
    let mut last_t = f64::NEG_INFINITY;
    for (stroke, n) in strokes.into_iter().zip(normal_sum) {
        let start = stroke.points[0].t_s;
        if !group.is_empty() && start - last_t > params.symbol_gap_s {
            symbols.push(make_symbol(std::mem::take(&mut group), acc));
            acc = Vector3::zeros();
        }
        last_t = stroke.points.last().map_or(start, |p| p.t_s);
        acc += n;
        group.push(stroke);
    }
    symbols.push(make_symbol(group, acc));
    Ok(symbols)
}

fn make_symbol(strokes: Vec<Stroke>, normal_acc: Vector3<f64>) -> Symbol {
    let outward_normal = Unit::try_new(normal_acc, 1e-12).unwrap_or(Vector3::z_axis());
    Symbol {
        strokes,
        outward_normal,
    }
}

/// Gaussian low-pass of the positions in time (σ = `sigma_s`), normalized at the stroke ends so
/// that the filter never pulls in points that do not exist. Forces are filtered the same way.
pub fn jitter_filter(points: &[InkPoint], sigma_s: f64) -> Vec<InkPoint> {
    if sigma_s <= 0.0 || points.len() < 3 {
        return points.to_vec();
    }
    let reach = 3.0 * sigma_s;
    let inv = 1.0 / (2.0 * sigma_s * sigma_s);
    let mut out = Vec::with_capacity(points.len());
    let mut lo = 0;
    let mut hi = 0;
    for (i, pi) in points.iter().enumerate() {
        while points[lo].t_s < pi.t_s - reach {
            lo += 1;
        }
        while hi + 1 < points.len() && points[hi + 1].t_s <= pi.t_s + reach {
            hi += 1;
        }
        let (mut w_sum, mut p_sum, mut f_sum) = (0.0, Vector3::zeros(), 0.0);
        for q in &points[lo..=hi.max(i)] {
            let dt = q.t_s - pi.t_s;
            let w = (-dt * dt * inv).exp();
            w_sum += w;
            p_sum += w * q.p_m.coords;
            f_sum += w * q.force_n;
        }
        out.push(InkPoint {
            p_m: Point3::from(p_sum / w_sum),
            force_n: f_sum / w_sum,
            t_s: pi.t_s,
        });
    }
    out
}

/// Equidistant linear resampling along the path, `step_m` apart; duplicate points vanish.
/// The first and last points are kept.
pub fn resample_equidistant(points: &[InkPoint], step_m: f64) -> Vec<InkPoint> {
    let Some(first) = points.first() else {
        return Vec::new();
    };
    let mut out = vec![*first];
    let mut carried = 0.0; // path length since the last output point
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let seg = (b.p_m - a.p_m).norm();
        if seg <= 1e-12 {
            continue;
        }
        let mut s = step_m - carried; // distance along this segment of the next output point
        while s <= seg {
            let u = s / seg;
            out.push(InkPoint {
                p_m: a.p_m + (b.p_m - a.p_m) * u,
                force_n: a.force_n + (b.force_n - a.force_n) * u,
                t_s: a.t_s + (b.t_s - a.t_s) * u,
            });
            s += step_m;
        }
        carried = seg - (s - step_m);
    }
    let last = points[points.len() - 1];
    if out.len() == 1 || (last.p_m - out[out.len() - 1].p_m).norm() > 0.25 * step_m {
        if out.len() > 1 || (last.p_m - first.p_m).norm() > 1e-12 {
            out.push(last);
        }
    } else {
        let n = out.len();
        out[n - 1] = last;
    }
    out
}

fn bezier_smooth(points: &[InkPoint], sse_bound_m2: f64) -> Stroke {
    if points.len() < 4 {
        return Stroke {
            points: points.to_vec(),
        };
    }
    let pos: Vec<Point3<f64>> = points.iter().map(|p| p.p_m).collect();
    let pieces = bezier::fit_piecewise(&pos, sse_bound_m2);
    let mut out = Vec::with_capacity(points.len());
    for (k, piece) in pieces.iter().enumerate() {
        let skip_first = usize::from(k > 0);
        for (j, &u) in piece.params.iter().enumerate().skip(skip_first) {
            let src = points[piece.start + j];
            out.push(InkPoint {
                p_m: piece.curve.eval(u),
                ..src
            });
        }
    }
    Stroke { points: out }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, x: f64, f: f64) -> TouchSample {
        TouchSample {
            t,
            p: [x, 0.0, 0.0],
            f: [0.0, 0.0, -f],
        }
    }

    #[test]
    fn strokes_split_by_force_and_symbols_by_time() {
        let mut s = Vec::new();
        // stroke 1, pen up 0.1 s, stroke 2, then a 1.5 s pause, stroke 3
        for i in 0..10 {
            s.push(sample(i as f64 * 0.01, i as f64 * 0.001, 8.0));
        }
        s.push(sample(0.15, 0.0, 1.0));
        for i in 0..10 {
            s.push(sample(0.2 + i as f64 * 0.01, 0.02 + i as f64 * 0.001, 8.0));
        }
        s.push(sample(0.4, 0.0, 0.0));
        for i in 0..10 {
            s.push(sample(2.0 + i as f64 * 0.01, 0.05 + i as f64 * 0.001, 8.0));
        }
        let symbols = split_symbols(&s, &TrajectoryParams::default()).unwrap();
        assert_eq!(symbols.len(), 2);
        assert_eq!(symbols[0].strokes.len(), 2);
        assert_eq!(symbols[1].strokes.len(), 1);
        // force along −z on the robot ⇒ outward normal +z
        assert!((symbols[0].outward_normal.z - 1.0).abs() < 1e-9);
    }

    #[test]
    fn no_contact_and_empty_are_errors() {
        let p = TrajectoryParams::default();
        assert_eq!(split_symbols(&[], &p), Err(TouchError::EmptyTrajectory));
        let weak = vec![sample(0.0, 0.0, 1.0), sample(0.1, 0.01, 2.0)];
        assert!(matches!(
            split_symbols(&weak, &p),
            Err(TouchError::NoContact { .. })
        ));
    }

    #[test]
    fn resampling_is_equidistant_and_drops_duplicates() {
        let pts: Vec<InkPoint> = [0.0, 0.0, 0.0013, 0.0013, 0.004, 0.0101]
            .iter()
            .enumerate()
            .map(|(i, &x)| InkPoint {
                p_m: Point3::new(x, 0.0, 0.0),
                force_n: 6.0,
                t_s: i as f64,
            })
            .collect();
        let r = resample_equidistant(&pts, 0.001);
        assert_eq!(r.len(), 11);
        for w in r.windows(2) {
            let d = (w[1].p_m - w[0].p_m).norm();
            assert!(d > 0.0009 && d < 0.00111, "{d}");
        }
        assert_eq!(r[r.len() - 1].p_m.x, 0.0101);
    }

    #[test]
    fn jitter_filter_reduces_noise() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let pts: Vec<InkPoint> = (0..1000)
            .map(|i| {
                let t = i as f64 * 0.001;
                let noise = rng.random_range(-0.001..0.001);
                InkPoint {
                    p_m: Point3::new(0.1 * t, noise, 0.0),
                    force_n: 6.0,
                    t_s: t,
                }
            })
            .collect();
        let rms = |v: &[InkPoint]| {
            (v.iter().map(|p| p.p_m.y * p.p_m.y).sum::<f64>() / v.len() as f64).sqrt()
        };
        let f = jitter_filter(&pts, 0.008);
        assert!(rms(&f) < 0.25 * rms(&pts), "{} vs {}", rms(&f), rms(&pts));
    }

    #[test]
    fn smoothing_keeps_a_corner() {
        // an "L": 20 mm down, 20 mm right, sampled at 1 kHz at 0.1 m/s
        let mut pts = Vec::new();
        for i in 0..=200 {
            let t = i as f64 * 0.001;
            pts.push(TouchSample {
                t,
                p: [0.0, 0.02 - 0.0001 * i as f64, 0.0],
                f: [0.0, 0.0, -8.0],
            });
        }
        for i in 1..=200 {
            let t = 0.2 + i as f64 * 0.001;
            pts.push(TouchSample {
                t,
                p: [0.0001 * i as f64, 0.0, 0.0],
                f: [0.0, 0.0, -8.0],
            });
        }
        let sym = &split_symbols(&pts, &TrajectoryParams::default()).unwrap()[0];
        let sm = sym.smoothed(&TrajectoryParams::default());
        let corner = sm.strokes[0]
            .points
            .iter()
            .map(|p| p.p_m.coords.norm())
            .fold(f64::MAX, f64::min);
        assert!(corner < 0.0015, "corner rounded off by {corner} m");
    }
}
