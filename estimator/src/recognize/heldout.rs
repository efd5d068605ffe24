//! The held-out writer: a second, independent generator of handwriting, used only for the test
//! set of the first round ([`super::eval::WriterSet::HeldOutA`] since), never for training
//! (choices were made on [`super::eval::WriterSet::Validation`]; see [`super::heldout_b`] for
//! how it became a set for choosing).
//!
//! It shares nothing with the training generator ([`super::font`], [`super::synth::design`])
//! but the class list and the output type:
//!
//! - **Glyphs** are their own drawings, written as cubic Bézier paths (`M`, `L`, `C` commands
//!   in a box of height 1, y up) instead of arcs and polylines, with forms the training font did
//!   not have in round 1: a one-stroke closed 4, a continental 1 with a long flag (training has
//!   had one of its own since round 2, drawn after this writer's results), a cursive ε-shaped E,
//!   a G with a spur, curved 7 and Z diagonals, a looped 2, an 8 of two stacked loops, and so on.
//! - **The writer model** is its own too: every stroke gets its own small affine error (so
//!   crossbars miss, joins gap or overlap), corners are rounded by a moving average whose length
//!   is the writer's speed, strokes may start or end with a hook, the baseline bends, slant and
//!   aspect are drawn from normal and log-normal laws instead of uniform ones, and the pressure
//!   fades along each stroke.
//!
//! The drawings and the model were fixed before any network was trained against them; they are
//! not to be changed to make a run pass.

use nalgebra::Vector2;
use rand::Rng;
use rand_distr::{Distribution, LogNormal, Normal};

use super::font;
use super::synth::Design;

/// The held-out writer's variation (its own laws, see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Writer {
    pub height_m: (f64, f64),
    /// Standard deviation of the slant (a shear), radians.
    pub slant_sigma_rad: f64,
    /// Standard deviation of ln(aspect).
    pub aspect_log_sigma: f64,
    /// Per-stroke offset, rotation and scale errors (standard deviations; offset in heights).
    pub stroke_offset: f64,
    pub stroke_rotation_rad: f64,
    pub stroke_scale: f64,
    /// Corner rounding: moving-average window as a fraction of the height (uniform range).
    pub rounding: (f64, f64),
    /// Probability of a hook at a stroke's start and end, and its length in heights.
    pub hook_p: f64,
    pub hook_len: (f64, f64),
    /// Baseline bend: y += bend·(x − x̄)², bend ~ N(0, σ).
    pub bend_sigma: f64,
    pub force_n: (f64, f64),
    /// Fraction of the pressure lost from a stroke's start to its end (uniform range).
    pub fade: (f64, f64),
}

impl Default for Writer {
    fn default() -> Self {
        Self {
            height_m: (0.028, 0.065),
            slant_sigma_rad: 0.16,
            aspect_log_sigma: 0.14,
            stroke_offset: 0.025,
            stroke_rotation_rad: 0.05,
            stroke_scale: 0.05,
            rounding: (0.02, 0.09),
            hook_p: 0.25,
            hook_len: (0.03, 0.08),
            bend_sigma: 0.25,
            force_n: (6.0, 14.0),
            fade: (0.0, 0.35),
        }
    }
}

/// The held-out drawings of class `class` (index into [`font::CLASSES`]): Bézier paths, one
/// string per stroke.
pub(super) fn drawings(class: usize) -> &'static [&'static [&'static str]] {
    match font::CLASSES.get(class).copied().unwrap_or("") {
        "0" => &[
            &[
                "M 0.55 0.92 C 0.3 1.08 0.0 0.85 0.02 0.45 C 0.04 0.05 0.5 -0.08 0.62 0.35 C 0.72 0.72 0.6 0.95 0.42 0.98",
            ],
            &[
                "M 0.3 1.0 C -0.05 0.95 -0.05 0.05 0.3 0.0 C 0.65 0.05 0.65 0.95 0.3 1.0 L 0.38 0.92",
            ],
        ],
        "1" => &[
            &["M 0.0 0.55 L 0.42 1.0 L 0.42 0.0"],
            &["M 0.12 0.82 C 0.2 0.86 0.28 0.93 0.32 1.0 C 0.3 0.66 0.3 0.33 0.28 0.0"],
        ],
        "2" => &[
            &[
                "M 0.05 0.75 C 0.1 1.05 0.65 1.08 0.6 0.7 C 0.55 0.45 0.2 0.25 0.05 0.05 C 0.0 -0.02 0.12 0.12 0.18 0.1 C 0.35 0.02 0.55 0.0 0.72 0.04",
            ],
            &["M 0.08 0.8 C 0.2 1.02 0.62 1.02 0.6 0.72 L 0.02 0.0 L 0.7 0.0"],
        ],
        "3" => &[
            &[
                "M 0.05 0.9 C 0.3 1.06 0.66 0.95 0.55 0.72 C 0.48 0.58 0.3 0.55 0.22 0.54 C 0.5 0.54 0.7 0.4 0.64 0.2 C 0.56 -0.04 0.18 -0.04 0.02 0.12",
            ],
            &[
                "M 0.08 0.86 C 0.25 1.08 0.62 1.0 0.52 0.75 L 0.3 0.55 L 0.5 0.5 C 0.75 0.4 0.68 0.0 0.35 0.0 C 0.2 0.0 0.1 0.05 0.04 0.12",
            ],
        ],
        "4" => &[
            &["M 0.6 0.0 L 0.6 1.0 L 0.0 0.32 L 0.82 0.32"],
            &[
                "M 0.22 1.0 C 0.16 0.8 0.08 0.55 0.05 0.42 L 0.78 0.42",
                "M 0.6 0.75 C 0.6 0.5 0.58 0.25 0.6 0.0",
            ],
        ],
        "5" => &[
            &[
                "M 0.12 1.0 L 0.08 0.55 C 0.35 0.72 0.7 0.6 0.66 0.3 C 0.62 -0.02 0.25 -0.06 0.02 0.12",
                "M 0.1 1.0 C 0.3 1.02 0.5 1.0 0.68 0.98",
            ],
            &[
                "M 0.66 1.0 L 0.14 1.0 C 0.12 0.85 0.1 0.7 0.08 0.56 C 0.4 0.7 0.72 0.52 0.62 0.22 C 0.52 -0.05 0.15 0.0 0.05 0.15",
            ],
        ],
        "6" => &[
            &[
                "M 0.58 0.98 C 0.25 0.85 0.02 0.5 0.05 0.22 C 0.08 -0.05 0.55 -0.05 0.58 0.22 C 0.6 0.48 0.25 0.55 0.08 0.32",
            ],
            &[
                "M 0.5 1.0 L 0.1 0.35 C 0.0 0.1 0.2 -0.02 0.38 0.0 C 0.62 0.04 0.62 0.42 0.36 0.45 C 0.22 0.46 0.14 0.4 0.1 0.33",
            ],
        ],
        "7" => &[
            &["M 0.0 0.94 C 0.2 1.0 0.5 1.0 0.72 0.98 C 0.5 0.7 0.35 0.35 0.3 0.0"],
            &[
                "M 0.02 0.82 L 0.08 1.0 L 0.72 1.0 L 0.28 0.0",
                "M 0.18 0.5 L 0.62 0.52",
            ],
        ],
        "8" => &[
            &[
                "M 0.35 0.55 C 0.05 0.62 0.08 1.0 0.35 1.0 C 0.62 1.0 0.65 0.62 0.35 0.55 C 0.0 0.48 0.02 0.0 0.35 0.0 C 0.7 0.0 0.7 0.48 0.35 0.55",
            ],
            &[
                "M 0.6 0.86 C 0.5 1.05 0.1 1.02 0.12 0.78 C 0.14 0.55 0.62 0.45 0.64 0.22 C 0.66 -0.04 0.08 -0.04 0.08 0.22 C 0.08 0.45 0.58 0.55 0.6 0.86",
            ],
        ],
        "A" => &[
            &[
                "M 0.0 0.0 C 0.15 0.4 0.3 0.85 0.4 1.0 C 0.5 0.85 0.65 0.4 0.8 0.0",
                "M 0.14 0.35 C 0.35 0.4 0.5 0.38 0.68 0.36",
            ],
            &[
                "M 0.05 0.0 L 0.3 1.0 L 0.55 1.0 L 0.8 0.0",
                "M 0.15 0.45 L 0.7 0.45",
            ],
        ],
        "B" => &[
            &[
                "M 0.05 0.0 L 0.05 1.0 C 0.5 1.05 0.62 0.62 0.08 0.55 C 0.75 0.55 0.78 -0.02 0.05 0.0",
            ],
            &[
                "M 0.05 1.0 L 0.05 0.0",
                "M 0.05 1.0 C 0.42 1.02 0.48 0.66 0.1 0.62 C 0.7 0.6 0.72 0.0 0.08 0.0",
            ],
        ],
        "C" => &[
            &[
                "M 0.62 0.82 C 0.62 0.95 0.52 1.0 0.4 1.0 C 0.05 1.0 0.0 0.6 0.02 0.45 C 0.05 0.05 0.45 -0.08 0.7 0.18",
            ],
            &["M 0.72 0.88 C 0.45 1.08 0.0 0.95 0.0 0.5 C 0.0 0.05 0.45 -0.08 0.72 0.12"],
        ],
        "D" => &[
            &["M 0.05 0.0 L 0.05 1.0 C 0.95 1.0 0.95 0.0 0.05 0.0"],
            &[
                "M 0.1 1.0 L 0.1 0.0",
                "M 0.0 0.98 C 0.35 1.0 0.75 0.9 0.75 0.5 C 0.75 0.1 0.35 0.0 0.05 0.02",
            ],
        ],
        "E" => &[
            &[
                "M 0.62 0.88 C 0.45 1.05 0.08 1.0 0.1 0.78 C 0.12 0.6 0.3 0.55 0.42 0.55 C 0.15 0.55 0.0 0.42 0.02 0.25 C 0.05 -0.02 0.5 -0.05 0.68 0.12",
            ],
            &[
                "M 0.62 1.0 L 0.05 1.0 L 0.05 0.0 L 0.65 0.0",
                "M 0.05 0.52 C 0.2 0.54 0.35 0.52 0.48 0.5",
            ],
        ],
        "F" => &[
            &[
                "M 0.1 0.0 L 0.1 1.0 C 0.3 1.02 0.5 0.96 0.65 1.02",
                "M -0.02 0.5 L 0.45 0.52",
            ],
            &[
                "M 0.68 0.95 C 0.5 1.02 0.3 1.0 0.1 0.98",
                "M 0.12 1.0 C 0.14 0.65 0.12 0.3 0.1 0.0",
                "M 0.1 0.48 L 0.5 0.48",
            ],
        ],
        "G" => &[
            &[
                "M 0.7 0.85 C 0.45 1.08 0.0 0.95 0.0 0.5 C 0.0 0.02 0.6 -0.05 0.72 0.3 L 0.72 0.0",
                "M 0.45 0.4 L 0.72 0.4",
            ],
            &[
                "M 0.7 0.88 C 0.4 1.05 0.02 0.92 0.02 0.5 C 0.02 0.02 0.62 -0.04 0.68 0.42 L 0.4 0.42",
            ],
        ],
        "H" => &[
            &[
                "M 0.05 1.0 C 0.05 0.66 0.06 0.33 0.04 0.0",
                "M 0.0 0.5 L 0.75 0.52",
                "M 0.7 1.0 C 0.7 0.66 0.7 0.33 0.72 0.0",
            ],
            &[
                "M 0.05 1.0 L 0.05 0.0",
                "M 0.68 1.0 L 0.68 0.0",
                "M 0.05 0.55 C 0.25 0.48 0.45 0.5 0.68 0.5",
            ],
        ],
        "I" => &[
            &["M 0.25 1.0 C 0.22 0.66 0.24 0.33 0.2 0.0"],
            &[
                "M 0.0 1.0 L 0.5 1.0",
                "M 0.25 1.0 L 0.25 0.0",
                "M 0.0 0.0 L 0.5 0.0",
            ],
        ],
        "Z" => &[
            &[
                "M 0.02 0.96 C 0.25 1.0 0.5 1.02 0.72 1.0 C 0.45 0.7 0.2 0.3 0.0 0.0 C 0.25 0.05 0.5 -0.02 0.75 0.02",
            ],
            &[
                "M 0.0 1.0 L 0.7 1.0 L 0.02 0.0 L 0.74 0.0",
                "M 0.18 0.52 L 0.56 0.48",
            ],
        ],
        _ => &[],
    }
}

/// A parsed path: points along it, sampled every `step` (in box units).
pub(super) fn path_points(path: &str, step: f64) -> Vec<Vector2<f64>> {
    let toks: Vec<&str> = path.split_whitespace().collect();
    let mut out: Vec<Vector2<f64>> = Vec::new();
    let mut i = 0;
    let num = |t: Option<&&str>| t.and_then(|s| s.parse::<f64>().ok()).unwrap_or(0.0);
    let mut cur = Vector2::zeros();
    while i < toks.len() {
        match toks[i] {
            "M" => {
                cur = Vector2::new(num(toks.get(i + 1)), num(toks.get(i + 2)));
                out.push(cur);
                i += 3;
            }
            "L" => {
                let p = Vector2::new(num(toks.get(i + 1)), num(toks.get(i + 2)));
                let n = ((p - cur).norm() / step).ceil().max(1.0) as usize;
                out.extend((1..=n).map(|k| cur + (p - cur) * (k as f64 / n as f64)));
                cur = p;
                i += 3;
            }
            "C" => {
                let c: Vec<f64> = (1..=6).map(|k| num(toks.get(i + k))).collect();
                let (p1, p2, p3) = (
                    Vector2::new(c[0], c[1]),
                    Vector2::new(c[2], c[3]),
                    Vector2::new(c[4], c[5]),
                );
                let chord = (p1 - cur).norm() + (p2 - p1).norm() + (p3 - p2).norm();
                let n = (chord / step).ceil().max(2.0) as usize;
                let p0 = cur;
                out.extend((1..=n).map(|k| {
                    let t = k as f64 / n as f64;
                    let u = 1.0 - t;
                    p0 * (u * u * u)
                        + p1 * (3.0 * u * u * t)
                        + p2 * (3.0 * u * t * t)
                        + p3 * (t * t * t)
                }));
                cur = p3;
                i += 7;
            }
            _ => i += 1,
        }
    }
    out
}

/// Moving average over `window` points (ends kept), which rounds corners like a fast pen.
pub(super) fn round_corners(pts: &[Vector2<f64>], window: usize) -> Vec<Vector2<f64>> {
    if window < 2 || pts.len() < 3 {
        return pts.to_vec();
    }
    let h = window / 2;
    (0..pts.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(h), (i + h).min(pts.len() - 1));
            let h = (i - a).min(b - i);
            let (a, b) = (i - h, i + h);
            pts[a..=b].iter().sum::<Vector2<f64>>() / (b - a + 1) as f64
        })
        .collect()
}

/// The middle of the strokes' bounding box (a symbol is centred on it).
pub(super) fn box_middle(strokes: &[Vec<Vector2<f64>>]) -> Vector2<f64> {
    let (mut lo, mut hi) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
    for p in strokes.iter().flatten() {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo + hi) * 0.5
}

fn gauss(rng: &mut impl Rng, sigma: f64) -> f64 {
    Normal::new(0.0, sigma.max(1e-12))
        .map(|n| n.sample(rng))
        .unwrap_or(0.0)
}

/// A hook: a short curl leaving `end` in the direction `dir` turned by about a right angle.
fn hook(end: Vector2<f64>, dir: Vector2<f64>, len: f64, rng: &mut impl Rng) -> Vec<Vector2<f64>> {
    let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let normal = Vector2::new(-dir.y, dir.x) * side;
    (1..=4)
        .map(|k| {
            let t = k as f64 / 4.0;
            end + (dir * (1.0 - t) * 0.6 + normal * t) * len * t
        })
        .collect()
}

/// Draw class `class` as the held-out writer would: upright (the test rotates it), centred on the
/// origin, in metres, with a writing force per point.
pub fn design(class: usize, w: &Writer, rng: &mut impl Rng) -> Design {
    let forms = drawings(class);
    let form: &[&str] = if forms.is_empty() {
        &["M 0 0 L 0 1"]
    } else {
        forms[rng.random_range(0..forms.len())]
    };
    let step = 0.01;
    let slant = gauss(rng, w.slant_sigma_rad).clamp(-0.5, 0.5).tan();
    let aspect = LogNormal::new(0.0, w.aspect_log_sigma)
        .map(|d| d.sample(rng))
        .unwrap_or(1.0)
        .clamp(0.6, 1.6);
    let bend = gauss(rng, w.bend_sigma);
    let window = (rng.random_range(w.rounding.0..w.rounding.1) / step).round() as usize;
    let height = rng.random_range(w.height_m.0..w.height_m.1);
    let mut strokes: Vec<Vec<Vector2<f64>>> = Vec::new();
    for path in form {
        let mut pts = path_points(path, step);
        if pts.len() < 2 {
            continue;
        }
        // this stroke's own placement error about its centroid
        let c = pts.iter().sum::<Vector2<f64>>() / pts.len() as f64;
        let off = Vector2::new(gauss(rng, w.stroke_offset), gauss(rng, w.stroke_offset));
        let (s, co) = gauss(rng, w.stroke_rotation_rad).sin_cos();
        let k = 1.0 + gauss(rng, w.stroke_scale);
        for p in &mut pts {
            let d = (*p - c) * k;
            *p = c + off + Vector2::new(co * d.x - s * d.y, s * d.x + co * d.y);
        }
        let mut pts = round_corners(&pts, window);
        if rng.random_bool(w.hook_p) {
            let n = pts.len();
            let dir = (pts[n - 1] - pts[n - 2])
                .try_normalize(1e-12)
                .unwrap_or_default();
            let len = rng.random_range(w.hook_len.0..w.hook_len.1);
            let tail = hook(pts[n - 1], dir, len, rng);
            pts.extend(tail);
        }
        if rng.random_bool(w.hook_p) {
            let dir = (pts[0] - pts[1]).try_normalize(1e-12).unwrap_or_default();
            let len = rng.random_range(w.hook_len.0..w.hook_len.1);
            let mut head = hook(pts[0], dir, len, rng);
            head.reverse();
            head.extend(pts);
            pts = head;
        }
        strokes.push(pts);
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
                    let y = p.y + bend * (p.x - xm) * (p.x - xm);
                    Vector2::new((p.x + slant * (y - 0.5)) * aspect, y) * height
                })
                .collect()
        })
        .collect();
    let mid = box_middle(&shaped);
    let strokes = shaped
        .into_iter()
        .map(|s| {
            let force = rng.random_range(w.force_n.0..w.force_n.1);
            let fade = rng.random_range(w.fade.0..w.fade.1);
            let n = s.len().max(2) as f64;
            s.into_iter()
                .enumerate()
                .map(|(i, p)| (p - mid, force * (1.0 - fade * i as f64 / (n - 1.0))))
                .collect()
        })
        .collect();
    Design { class, strokes }
}

/// Checks both held-out writers' tests share.
#[cfg(test)]
pub(super) mod checks {
    use super::*;

    type Drawings = fn(usize) -> &'static [&'static [&'static str]];

    /// At least two forms per class, every path parses into points inside the drawing box.
    pub fn drawings_parse_into_the_box(drawings: Drawings) {
        for (c, name) in font::CLASSES.iter().enumerate() {
            let forms = drawings(c);
            assert!(forms.len() >= 2, "class {name}");
            for form in forms {
                for path in *form {
                    let pts = path_points(path, 0.01);
                    assert!(pts.len() >= 4, "class {name}: {path}");
                    for p in pts {
                        assert!(
                            p.x > -0.15 && p.x < 1.0 && p.y > -0.15 && p.y < 1.15,
                            "class {name}: {p:?} in {path}"
                        );
                    }
                }
            }
        }
    }

    /// Five designs per class: finite, pressed, centred on their box, 1.5–10 cm tall.
    pub fn designs_are_centred_finite_and_of_the_drawn_height(
        mut design: impl FnMut(usize) -> Design,
    ) {
        for c in 0..font::CLASSES.len() {
            for _ in 0..5 {
                let d = design(c);
                let pts: Vec<_> = d.strokes.iter().flatten().collect();
                assert!(
                    pts.iter()
                        .all(|(p, f)| p.x.is_finite() && p.y.is_finite() && *f > 0.0)
                );
                let strokes: Vec<Vec<Vector2<f64>>> = d
                    .strokes
                    .iter()
                    .map(|s| s.iter().map(|(p, _)| *p).collect())
                    .collect();
                assert!(box_middle(&strokes).norm() < 1e-9, "class {c}: not centred");
                let h = pts.iter().map(|(p, _)| p.y).fold(f64::MIN, f64::max)
                    - pts.iter().map(|(p, _)| p.y).fold(f64::MAX, f64::min);
                assert!((0.015..0.1).contains(&h), "class {c}: height {h}");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn every_class_has_drawings_that_parse_into_the_box() {
        checks::drawings_parse_into_the_box(drawings);
    }

    #[test]
    fn designs_are_centred_finite_and_of_the_drawn_height() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let w = Writer::default();
        checks::designs_are_centred_finite_and_of_the_drawn_height(|c| design(c, &w, &mut rng));
    }
}
