//! The second held-out writer ("writer B"): the test set ([`super::eval::WriterSet::Test`]) of
//! the second round. The first held-out writer ([`super::heldout`]) was the test of the first
//! round; its results (the 1/7 confusion of its continental 1) guided the second round's training
//! change, so from then on it is a set for choosing ([`super::eval::WriterSet::HeldOutA`]) and
//! this writer is the one reported.
//!
//! It shares nothing with training ([`super::font`], [`super::synth::design`]), the validation
//! writer or writer A but the class list, the output type and the Bézier path syntax:
//!
//! - **Glyphs**: its own drawings, drawn after the first round's results and before any network
//!   saw them: a 0 with a slash, a based 1 with a flag, a 1 with a tiny head, open-topped 4s, a
//!   hooked-top 5 and an angular 5, a 7 with a curved bar, a figure-of-8 drawn in one stroke, a
//!   round-topped A, a B drawn as a 3 with a stem, a two-stroke C, a D with a curl, an E drawn
//!   as a C with a bar, a curved H, a bare stroke for I, and so on.
//! - **The writer model**: its own laws. The upper half of a symbol is wider or narrower than
//!   the lower (a writer's proportion habit; the width switches at mid-height, so a stroke that
//!   crosses it gets a small kink), the symbol is a trapezoid rather than a sheared box, strokes
//!   carry a slow tremor instead of per-stroke placement errors, stroke ends overshoot or stop
//!   short (now and then both) instead of hooking, slant is a writer's back-leaning habit
//!   (uniform, mostly to the left), and the pressure swells in a stroke's middle instead of
//!   fading.
//!
//! Drawings and model were fixed before any network was trained or scored against them; they are
//! not to be changed to make a run pass.

use std::f64::consts::TAU;

use nalgebra::Vector2;
use rand::Rng;

use super::font;
use super::heldout::{box_middle, path_points, round_corners};
use super::synth::Design;

/// Writer B's variation (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriterB {
    pub height_m: (f64, f64),
    /// Slant (a shear, radians; negative leans left), uniform.
    pub slant_rad: (f64, f64),
    /// Width of the upper half relative to the lower half, uniform.
    pub top_width: (f64, f64),
    /// Trapezoid: x scaled by 1 + taper·(y − 0.5), uniform.
    pub taper: (f64, f64),
    /// Tremor: amplitude and wavelength along the stroke, in heights.
    pub tremor_amp: (f64, f64),
    pub tremor_wavelength: (f64, f64),
    /// Probability that a stroke's end overshoots, and by how much (heights).
    pub overshoot_p: f64,
    pub overshoot_len: (f64, f64),
    /// Probability that a stroke stops short, and the fraction of it left out.
    pub shortfall_p: f64,
    pub shortfall: (f64, f64),
    /// Corner rounding window, fraction of the height.
    pub rounding: (f64, f64),
    pub force_n: (f64, f64),
    /// Extra pressure in the middle of a stroke (fraction), uniform.
    pub swell: (f64, f64),
}

impl Default for WriterB {
    fn default() -> Self {
        Self {
            height_m: (0.03, 0.07),
            slant_rad: (-0.35, 0.1),
            top_width: (0.8, 1.25),
            taper: (-0.3, 0.3),
            tremor_amp: (0.003, 0.012),
            tremor_wavelength: (0.12, 0.35),
            overshoot_p: 0.3,
            overshoot_len: (0.02, 0.07),
            shortfall_p: 0.2,
            shortfall: (0.02, 0.08),
            rounding: (0.01, 0.05),
            force_n: (4.0, 16.0),
            swell: (0.0, 0.5),
        }
    }
}

fn drawings_b(class: usize) -> &'static [&'static [&'static str]] {
    match font::CLASSES.get(class).copied().unwrap_or("") {
        "0" => &[
            &[
                "M 0.35 0.0 C 0.8 0.0 0.75 1.0 0.35 1.0 C -0.05 1.0 -0.1 0.0 0.35 0.0",
                "M 0.62 0.88 L 0.08 0.12",
            ],
            &[
                "M 0.4 1.0 C 0.1 0.98 0.0 0.7 0.0 0.45 C 0.0 0.1 0.25 0.0 0.4 0.0 C 0.6 0.0 0.72 0.25 0.7 0.55 C 0.68 0.85 0.55 1.0 0.3 0.95",
            ],
        ],
        "1" => &[
            &["M 0.05 0.78 L 0.3 1.0 L 0.3 0.0", "M 0.08 0.0 L 0.52 0.0"],
            &["M 0.2 0.92 C 0.24 0.96 0.27 1.0 0.28 1.02 C 0.26 0.7 0.22 0.35 0.2 0.0"],
        ],
        "2" => &[
            &[
                "M 0.12 0.78 C 0.0 0.88 0.08 0.98 0.2 0.92 C 0.35 1.06 0.68 1.0 0.64 0.72 C 0.6 0.48 0.25 0.3 0.0 0.0 C 0.25 0.02 0.5 0.05 0.75 0.0",
            ],
            &[
                "M 0.0 0.82 C 0.15 1.02 0.55 1.05 0.62 0.8 C 0.68 0.6 0.4 0.42 0.05 0.02 L 0.72 0.02",
            ],
        ],
        "3" => &[
            &[
                "M 0.08 0.95 C 0.3 1.04 0.6 1.0 0.6 0.78 C 0.6 0.6 0.4 0.53 0.05 0.52 C 0.4 0.52 0.68 0.42 0.66 0.22 C 0.64 0.0 0.25 -0.05 0.0 0.1",
            ],
            &[
                "M 0.02 0.9 C 0.2 1.05 0.56 1.02 0.55 0.8 C 0.54 0.62 0.35 0.55 0.22 0.55",
                "M 0.22 0.55 C 0.5 0.55 0.7 0.38 0.62 0.18 C 0.55 0.0 0.2 -0.02 0.02 0.15",
            ],
        ],
        "4" => &[
            &["M 0.45 1.0 L 0.0 0.3 L 0.8 0.3", "M 0.58 1.05 L 0.58 0.0"],
            &[
                "M 0.3 1.0 C 0.22 0.75 0.1 0.5 0.0 0.38 C 0.3 0.4 0.55 0.4 0.8 0.42",
                "M 0.52 0.65 L 0.52 0.0",
            ],
        ],
        "5" => &[
            &[
                "M 0.7 0.98 C 0.5 1.0 0.3 1.0 0.15 0.98 L 0.1 0.58 C 0.3 0.66 0.62 0.66 0.66 0.38 C 0.7 0.05 0.3 -0.08 0.0 0.15",
            ],
            &[
                "M 0.12 1.0 L 0.1 0.55 L 0.55 0.55 L 0.68 0.35 L 0.6 0.1 L 0.35 0.0 L 0.05 0.06",
                "M 0.12 1.0 L 0.68 1.02",
            ],
        ],
        "6" => &[
            &[
                "M 0.55 1.0 C 0.15 0.9 -0.05 0.45 0.02 0.2 C 0.1 -0.05 0.6 -0.05 0.62 0.3 C 0.64 0.65 0.1 0.72 0.05 0.4",
            ],
            &["M 0.6 0.95 L 0.12 0.3 C 0.0 0.05 0.4 -0.08 0.52 0.12 C 0.62 0.3 0.4 0.45 0.15 0.3"],
        ],
        "7" => &[
            &[
                "M 0.0 0.92 C 0.2 1.02 0.45 0.92 0.72 1.0 L 0.3 0.0",
                "M 0.12 0.5 L 0.6 0.5",
            ],
            &["M 0.02 1.0 L 0.72 1.0 C 0.5 0.75 0.38 0.45 0.36 0.0"],
        ],
        "8" => &[
            &[
                "M 0.35 0.58 C 0.1 0.6 0.1 1.0 0.35 1.0 C 0.6 1.0 0.6 0.6 0.35 0.58",
                "M 0.35 0.58 C 0.0 0.56 0.0 0.0 0.35 0.0 C 0.72 0.0 0.72 0.56 0.35 0.58",
            ],
            &[
                "M 0.6 0.85 C 0.5 1.05 0.1 1.0 0.12 0.78 C 0.15 0.55 0.62 0.45 0.64 0.2 C 0.66 -0.04 0.05 -0.04 0.08 0.2 L 0.6 0.85",
            ],
        ],
        "A" => &[
            &["M 0.0 0.0 L 0.38 1.0 L 0.78 0.0", "M 0.02 0.42 L 0.82 0.38"],
            &[
                "M 0.02 0.0 C 0.05 0.6 0.2 1.0 0.4 1.0 C 0.6 1.0 0.75 0.6 0.78 0.0",
                "M 0.08 0.48 L 0.72 0.5",
            ],
        ],
        "B" => &[
            &[
                "M 0.05 0.0 L 0.05 1.0",
                "M 0.05 1.0 C 0.55 1.0 0.55 0.55 0.05 0.55",
                "M 0.05 0.55 C 0.7 0.55 0.7 0.0 0.05 0.0",
            ],
            &[
                "M 0.0 0.95 C 0.3 1.05 0.6 0.95 0.55 0.75 C 0.5 0.58 0.25 0.54 0.12 0.54 C 0.5 0.5 0.72 0.35 0.62 0.15 C 0.5 -0.03 0.2 0.0 0.08 0.02",
                "M 0.1 1.0 L 0.1 0.0",
            ],
        ],
        "C" => &[
            &[
                "M 0.68 0.78 C 0.7 0.92 0.62 1.0 0.45 1.0 C 0.1 1.0 0.0 0.7 0.0 0.5 C 0.0 0.2 0.15 0.0 0.42 0.0 C 0.6 0.0 0.7 0.12 0.72 0.25",
            ],
            &[
                "M 0.58 0.98 C 0.62 0.9 0.64 0.85 0.62 0.8",
                "M 0.62 0.95 C 0.3 1.05 0.02 0.85 0.02 0.5 C 0.02 0.12 0.4 -0.05 0.7 0.12",
            ],
        ],
        "D" => &[
            &[
                "M 0.08 0.0 L 0.08 1.0",
                "M 0.08 0.0 C 0.85 -0.05 0.9 1.02 0.08 1.0",
            ],
            &[
                "M 0.0 1.0 C 0.05 0.7 0.1 0.3 0.05 0.0 C 0.4 0.05 0.72 0.2 0.72 0.5 C 0.72 0.82 0.4 0.98 0.1 0.98 C -0.05 0.98 0.0 0.9 0.05 0.88",
            ],
        ],
        "E" => &[
            &[
                "M 0.68 0.85 C 0.55 1.02 0.0 1.05 0.0 0.5 C 0.0 0.0 0.55 -0.02 0.7 0.15",
                "M 0.0 0.5 L 0.5 0.52",
            ],
            &[
                "M 0.1 1.0 L 0.1 0.0 L 0.7 0.0",
                "M 0.1 1.0 C 0.3 1.05 0.5 0.95 0.68 1.0",
                "M 0.1 0.55 L 0.5 0.55",
            ],
        ],
        "F" => &[
            &[
                "M 0.15 0.0 L 0.15 1.0",
                "M 0.15 1.0 C 0.35 1.05 0.5 0.95 0.7 1.02",
                "M 0.15 0.55 L 0.55 0.58",
            ],
            &["M 0.72 1.0 L 0.12 1.0 L 0.1 0.0", "M 0.0 0.55 L 0.5 0.55"],
        ],
        "G" => &[
            &[
                "M 0.7 0.82 C 0.6 1.02 0.0 1.05 0.0 0.5 C 0.0 0.0 0.45 -0.05 0.7 0.2 L 0.72 0.45 L 0.42 0.45",
            ],
            &[
                "M 0.68 0.9 C 0.4 1.05 0.02 0.9 0.02 0.5 C 0.02 0.1 0.35 0.0 0.55 0.02 L 0.7 0.1 L 0.7 0.42",
                "M 0.4 0.42 L 0.82 0.42",
            ],
        ],
        "H" => &[
            &[
                "M 0.08 1.0 C 0.0 0.66 0.0 0.33 0.08 0.0",
                "M 0.62 1.0 C 0.7 0.66 0.7 0.33 0.62 0.0",
                "M 0.04 0.5 L 0.66 0.5",
            ],
            &[
                "M 0.05 1.0 L 0.05 0.0",
                "M 0.05 0.5 L 0.62 0.5 L 0.62 1.0",
                "M 0.62 0.5 L 0.62 0.0",
            ],
        ],
        "I" => &[
            &[
                "M 0.0 1.0 L 0.45 1.0",
                "M 0.22 1.0 C 0.2 0.66 0.24 0.33 0.22 0.0",
                "M 0.0 0.0 L 0.45 0.0",
            ],
            &["M 0.18 1.0 C 0.2 0.7 0.2 0.3 0.15 0.0"],
        ],
        "Z" => &[
            &["M 0.0 0.95 L 0.7 1.0 L 0.0 0.0 C 0.25 0.05 0.45 -0.05 0.72 0.02"],
            &[
                "M 0.02 1.0 C 0.3 1.0 0.5 1.0 0.7 0.98 C 0.5 0.65 0.25 0.35 0.0 0.02 L 0.72 0.0",
                "M 0.1 0.5 L 0.62 0.5",
            ],
        ],
        _ => &[],
    }
}

fn uniform(rng: &mut impl Rng, (lo, hi): (f64, f64)) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

/// A stroke's tremor: a slow sine across the stroke, with its own phase.
fn tremble(pts: &mut [Vector2<f64>], amp: f64, wavelength: f64, phase: f64) {
    let mut along = 0.0;
    let n = pts.len();
    let orig = pts.to_vec();
    for i in 0..n {
        if i > 0 {
            along += (orig[i] - orig[i - 1]).norm();
        }
        let (a, b) = (orig[i.saturating_sub(1)], orig[(i + 1).min(n - 1)]);
        let Some(dir) = (b - a).try_normalize(1e-12) else {
            continue;
        };
        let normal = Vector2::new(-dir.y, dir.x);
        pts[i] = orig[i] + normal * (amp * (TAU * along / wavelength + phase).sin());
    }
}

/// Draw class `class` as writer B would: upright (the test rotates it), centred on the origin,
/// in metres, with a writing force per point.
pub fn design(class: usize, w: &WriterB, rng: &mut impl Rng) -> Design {
    let forms = drawings_b(class);
    let form: &[&str] = if forms.is_empty() {
        &["M 0 0 L 0 1"]
    } else {
        forms[rng.random_range(0..forms.len())]
    };
    let step = 0.01;
    let slant = uniform(rng, w.slant_rad).tan();
    let top = uniform(rng, w.top_width);
    let taper = uniform(rng, w.taper);
    let window = (uniform(rng, w.rounding) / step).round() as usize;
    let height = uniform(rng, w.height_m);
    let mut strokes: Vec<Vec<Vector2<f64>>> = Vec::new();
    for path in form {
        let mut pts = path_points(path, step);
        if pts.len() < 4 {
            continue;
        }
        if rng.random_bool(w.shortfall_p) {
            let cut = ((pts.len() as f64) * uniform(rng, w.shortfall)).round() as usize;
            pts.truncate(pts.len() - cut.min(pts.len() - 3));
        }
        if rng.random_bool(w.overshoot_p) {
            let n = pts.len();
            let dir = (pts[n - 1] - pts[n - 2])
                .try_normalize(1e-12)
                .unwrap_or_default();
            let len = uniform(rng, w.overshoot_len);
            let k = (len / step).ceil().max(1.0) as usize;
            let end = pts[n - 1];
            pts.extend((1..=k).map(|i| end + dir * (len * i as f64 / k as f64)));
        }
        let amp = uniform(rng, w.tremor_amp);
        let wavelength = uniform(rng, w.tremor_wavelength);
        let phase = rng.random_range(0.0..TAU);
        tremble(&mut pts, amp, wavelength, phase);
        strokes.push(round_corners(&pts, window));
    }
    let xm = {
        let all: Vec<f64> = strokes.iter().flatten().map(|p| p.x).collect();
        all.iter().sum::<f64>() / all.len().max(1) as f64
    };
    let shaped: Vec<Vec<Vector2<f64>>> = strokes
        .into_iter()
        .map(|s| {
            s.into_iter()
                .map(|p| {
                    // the upper half's own width, then the trapezoid, then the slant
                    let half = if p.y > 0.5 { top } else { 1.0 };
                    let x = xm + (p.x - xm) * half * (1.0 + taper * (p.y - 0.5));
                    Vector2::new(x + slant * (p.y - 0.5), p.y) * height
                })
                .collect()
        })
        .collect();
    let mid = box_middle(&shaped);
    let strokes = shaped
        .into_iter()
        .map(|s| {
            let force = uniform(rng, w.force_n);
            let swell = uniform(rng, w.swell);
            let n = s.len().max(2) as f64;
            s.into_iter()
                .enumerate()
                .map(|(i, p)| {
                    let u = i as f64 / (n - 1.0);
                    (p - mid, force * (1.0 + swell * 4.0 * u * (1.0 - u)))
                })
                .collect()
        })
        .collect();
    Design { class, strokes }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recognize::heldout::{self, checks};
    use rand::SeedableRng;

    #[test]
    fn every_class_has_its_own_drawings_that_parse_into_the_box() {
        checks::drawings_parse_into_the_box(drawings_b);
    }

    /// No form (a whole glyph) is one of writer A's, and the only strokes the two writers share
    /// are single straight lines (a straight stem is a straight stem).
    #[test]
    fn no_form_and_no_curved_or_bent_stroke_is_one_of_writer_a() {
        let single_line = |path: &str| {
            let cmds: Vec<&str> = path
                .split_whitespace()
                .filter(|t| t.parse::<f64>().is_err())
                .collect();
            cmds == ["M", "L"]
        };
        for c in 0..font::CLASSES.len() {
            let a = heldout::drawings(c);
            for form in drawings_b(c) {
                let name = font::CLASSES[c];
                assert!(!a.contains(form), "class {name}: {form:?}");
                for path in *form {
                    let shared = a.iter().any(|f| f.contains(path));
                    assert!(!shared || single_line(path), "class {name}: {path}");
                }
            }
        }
    }

    #[test]
    fn designs_are_centred_finite_and_of_the_drawn_height() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let w = WriterB::default();
        checks::designs_are_centred_finite_and_of_the_drawn_height(|c| design(c, &w, &mut rng));
    }
}
