//! Synthetic handwriting and synthetic touch trajectories.
//!
//! [`design`] draws a glyph of the stroke font with handwriting-like variation (slant, aspect,
//! size, a smooth wobble, stroke order and direction) as a flat symbol in metres. [`upright_image`]
//! rasterizes it upright for training. [`touch_trajectory`] writes it on a curved surface — a
//! cylinder of an arm-like radius or a strongly convex sphere cap — at a random rotation, with a
//! writing speed that varies, contact forces that ramp up and down, force noise and localization
//! noise, and places the whole scene at a random pose in the base frame: a touch trajectory file.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
use rand::Rng;
use rand_distr::{Distribution, Normal};

use super::font;
use super::ink_frame::{InkFrame, turn};
use crate::touch::raster::{Frame, frame_of, rasterize_in_frame};
use crate::touch::{Flat2d, GreyImage, RasterParams, SurfaceMesh, TouchFile, TouchSample};

/// How much a writer varies: the training generator's writer model. [`Variation::default`] is
/// the first model (print glyphs only; the legacy in-distribution test), [`Variation::training`]
/// the one training draws from, [`Variation::validation`] a set of rules training never uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variation {
    pub height_m: (f64, f64),
    /// Slant drawn uniformly with |slant| in `slant_min_rad..slant_rad`, either sign.
    pub slant_rad: f64,
    pub slant_min_rad: f64,
    /// Aspect drawn uniformly from `aspect`, or (with probability ½) from `aspect_alt` when set.
    pub aspect: (f64, f64),
    pub aspect_alt: Option<(f64, f64)>,
    /// Wobble amplitude as a fraction of the height.
    pub wobble: f64,
    /// Elastic distortion: a displacement field of higher spatial frequency (8–16 per height),
    /// amplitude as a fraction of the height (0 = none).
    pub elastic: f64,
    /// Probability to reverse a stroke and to shuffle the stroke order.
    pub reverse_p: f64,
    pub shuffle_p: f64,
    /// Writing force range.
    pub force_n: (f64, f64),
    /// Glyph families drawn from.
    pub families: &'static [font::Family],
    /// Corner rounding by a moving average over this fraction of the height (0 = none).
    pub rounding: f64,
    /// Probability that the pen stays down from one stroke to the next (a connector is drawn).
    pub join_p: f64,
}

impl Default for Variation {
    fn default() -> Self {
        Self {
            height_m: (0.03, 0.06),
            slant_rad: 0.25,
            slant_min_rad: 0.0,
            aspect: (0.8, 1.2),
            aspect_alt: None,
            wobble: 0.035,
            elastic: 0.0,
            reverse_p: 0.2,
            shuffle_p: 0.2,
            force_n: (6.0, 14.0),
            families: &[font::Family::Print],
            rounding: 0.0,
            join_p: 0.0,
        }
    }
}

impl Variation {
    /// What training draws from: both glyph families, a wider aspect range, elastic distortion.
    pub fn training() -> Self {
        Self {
            aspect: (0.75, 1.3),
            elastic: 0.012,
            families: &[font::Family::Print, font::Family::Varied],
            ..Self::default()
        }
    }

    /// The validation writer: the training glyphs written by rules training never uses —
    /// rounded corners, the pen kept down between strokes, a heavy slant, narrow or wide forms.
    pub fn validation() -> Self {
        Self {
            slant_rad: 0.45,
            slant_min_rad: 0.3,
            aspect: (0.6, 0.75),
            aspect_alt: Some((1.3, 1.45)),
            rounding: 0.06,
            join_p: 0.6,
            ..Self::training()
        }
    }
}

/// A designed flat symbol: strokes of points in metres (y up, centred on the origin), with a
/// writing force per point.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    pub class: usize,
    pub strokes: Vec<Vec<(Vector2<f64>, f64)>>,
}

impl Design {
    pub fn flat(&self) -> Flat2d {
        Flat2d {
            strokes: self.strokes.clone(),
        }
    }
}

fn densify(stroke: &[Vector2<f64>], step: f64) -> Vec<Vector2<f64>> {
    let mut out = vec![stroke[0]];
    for w in stroke.windows(2) {
        let d = (w[1] - w[0]).norm();
        let n = (d / step).ceil().max(1.0) as usize;
        for i in 1..=n {
            out.push(w[0] + (w[1] - w[0]) * (i as f64 / n as f64));
        }
    }
    out
}

/// A random smooth 2D displacement field: a few low-frequency sinusoids.
struct Wobble {
    terms: Vec<(Vector2<f64>, Vector2<f64>, f64)>,
}

impl Wobble {
    fn new(rng: &mut impl Rng, amplitude: f64) -> Self {
        Self::with_frequency(rng, amplitude, 3, -6.0..6.0)
    }
    /// `n` sinusoids with wave numbers (rad per height) drawn from `k` on each axis.
    fn with_frequency(
        rng: &mut impl Rng,
        amplitude: f64,
        n: usize,
        k: std::ops::Range<f64>,
    ) -> Self {
        let terms = (0..n)
            .map(|_| {
                let k = Vector2::new(rng.random_range(k.clone()), rng.random_range(k.clone()));
                let a = Vector2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                    * amplitude
                    / 1.7;
                (k, a, rng.random_range(0.0..std::f64::consts::TAU))
            })
            .collect();
        Self { terms }
    }
    fn at(&self, p: Vector2<f64>) -> Vector2<f64> {
        self.terms
            .iter()
            .map(|(k, a, ph)| a * (k.dot(&p) + ph).sin())
            .sum()
    }
}

/// Moving average over `window` points (ends kept): corners rounded as a fast pen rounds them.
fn round_corners(pts: &[Vector2<f64>], window: usize) -> Vec<Vector2<f64>> {
    if window < 2 || pts.len() < 3 {
        return pts.to_vec();
    }
    (0..pts.len())
        .map(|i| {
            let h = (window / 2).min(i).min(pts.len() - 1 - i);
            pts[i - h..=i + h].iter().sum::<Vector2<f64>>() / (2 * h + 1) as f64
        })
        .collect()
}

/// Keep the pen down between consecutive strokes with probability `p`: each joined pair becomes
/// one stroke with a straight connector, sampled every `step` (the strokes' own spacing).
fn join_strokes(
    strokes: Vec<Vec<Vector2<f64>>>,
    p: f64,
    step: f64,
    rng: &mut impl Rng,
) -> Vec<Vec<Vector2<f64>>> {
    let mut out: Vec<Vec<Vector2<f64>>> = Vec::new();
    for s in strokes {
        match out.last_mut() {
            Some(prev) if rng.random_bool(p) => {
                let from = *prev.last().unwrap_or(&s[0]);
                prev.extend(densify(&[from, s[0]], step).into_iter().skip(1));
                prev.extend(s.into_iter().skip(1));
            }
            _ => out.push(s),
        }
    }
    out
}

/// Draw class `class` with variation, upright, centred on the origin, in metres.
pub fn design(class: usize, var: &Variation, rng: &mut impl Rng) -> Design {
    let variants: Vec<font::Glyph> = var
        .families
        .iter()
        .flat_map(|&f| font::family_variants(f, class))
        .collect();
    let glyph = if variants.is_empty() {
        vec![vec![Vector2::zeros(), Vector2::new(0.0, 1.0)]]
    } else {
        variants[rng.random_range(0..variants.len())].clone()
    };
    let height = rng.random_range(var.height_m.0..var.height_m.1);
    let aspect_range = match var.aspect_alt {
        Some(alt) if rng.random_bool(0.5) => alt,
        _ => var.aspect,
    };
    let aspect = rng.random_range(aspect_range.0..aspect_range.1);
    let slant = if var.slant_min_rad > 0.0 {
        let m = rng.random_range(var.slant_min_rad..var.slant_rad);
        if rng.random_bool(0.5) { m } else { -m }
    } else {
        rng.random_range(-var.slant_rad..var.slant_rad)
    };
    let wobble = Wobble::new(rng, var.wobble);
    let elastic =
        (var.elastic > 0.0).then(|| Wobble::with_frequency(rng, var.elastic, 6, -16.0..16.0));
    let force = rng.random_range(var.force_n.0..var.force_n.1);
    let force_wave: (f64, f64, f64) = (
        rng.random_range(0.0..0.2),
        rng.random_range(2.0..8.0),
        rng.random_range(0.0..6.3),
    );
    let mut strokes: Vec<Vec<Vector2<f64>>> = glyph
        .iter()
        .map(|s| {
            densify(s, 0.02)
                .into_iter()
                .map(|p| {
                    let e = elastic.as_ref().map_or(Vector2::zeros(), |e| e.at(p));
                    let q = p + wobble.at(p) + e;
                    Vector2::new((q.x + slant.tan() * (q.y - 0.5)) * aspect, q.y) * height
                })
                .collect()
        })
        .collect();
    for s in &mut strokes {
        if rng.random_bool(var.reverse_p) {
            s.reverse();
        }
    }
    if strokes.len() > 1 && rng.random_bool(var.shuffle_p) {
        let i = rng.random_range(0..strokes.len());
        let j = rng.random_range(0..strokes.len());
        strokes.swap(i, j);
    }
    if var.join_p > 0.0 {
        // the glyphs were densified every 0.02 of the height before scaling to metres
        strokes = join_strokes(strokes, var.join_p, 0.02 * height, rng);
    }
    if var.rounding > 0.0 {
        // densified every 0.02 of the height before scaling
        let window = (var.rounding / 0.02).round() as usize;
        strokes = strokes.iter().map(|s| round_corners(s, window)).collect();
    }
    // centre on the bounding box
    let (mut lo, mut hi) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
    for p in strokes.iter().flatten() {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let c = (lo + hi) * 0.5;
    let mut s_acc = 0.0;
    let strokes = strokes
        .into_iter()
        .map(|s| {
            s.into_iter()
                .map(|p| {
                    s_acc += 0.001;
                    let f = force
                        * (1.0 + force_wave.0 * (force_wave.1 * s_acc * 20.0 + force_wave.2).sin());
                    (p - c, f)
                })
                .collect()
        })
        .collect();
    Design { class, strokes }
}

fn rotate(p: Vector2<f64>, a: f64) -> Vector2<f64> {
    let (s, c) = a.sin_cos();
    Vector2::new(c * p.x - s * p.y, s * p.x + c * p.y)
}

/// An upright training image of a design. The square it is drawn into is the one a copy of the
/// symbol rotated by a random angle would get (then turned back), so that the network sees the
/// scales and offsets that rotated symbols will have — while the ink itself stays upright.
pub fn upright_image(d: &Design, raster: &RasterParams, rng: &mut impl Rng) -> GreyImage {
    let flat = d.flat();
    let angle = rng.random_range(0.0..std::f64::consts::TAU);
    let turned = Flat2d {
        strokes: flat
            .strokes
            .iter()
            .map(|s| s.iter().map(|&(p, f)| (rotate(p, angle), f)).collect())
            .collect(),
    };
    let frame = frame_of(&turned).unwrap_or(Frame {
        centre: Vector2::zeros(),
        side: 0.01,
    });
    let frame = Frame {
        centre: rotate(frame.centre, -angle),
        side: frame.side,
    };
    rasterize_in_frame(&flat, frame, raster)
}

/// A design turned by `angle_rad` in its plane and rasterized in its own frame, as the touch
/// pipeline frames a symbol written at that angle.
pub fn rotated_image(d: &Design, angle_rad: f64, raster: &RasterParams) -> GreyImage {
    let turned = turn(&d.flat(), angle_rad);
    let frame = frame_of(&turned).unwrap_or(Frame {
        centre: Vector2::zeros(),
        side: 0.01,
    });
    rasterize_in_frame(&turned, frame, raster)
}

/// A training image with its ink turned by a uniform random angle, then into `ink_frame`, with a
/// random pen width (the widths of `raster` scaled by 0.7–1.3).
pub fn rotated_training_image(
    d: &Design,
    raster: &RasterParams,
    ink_frame: InkFrame,
    rng: &mut impl Rng,
) -> GreyImage {
    let angle = rng.random_range(0.0..std::f64::consts::TAU);
    let k = rng.random_range(0.7..1.3);
    let raster = RasterParams {
        width_min_px: raster.width_min_px * k,
        width_max_px: raster.width_max_px * k,
        ..*raster
    };
    let framed = ink_frame.apply(&turn(&d.flat(), angle));
    let frame = frame_of(&framed).unwrap_or(Frame {
        centre: Vector2::zeros(),
        side: 0.01,
    });
    rasterize_in_frame(&framed, frame, &raster)
}

/// The curved part a symbol is written on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Part {
    /// A cylinder of this radius (an arm link), axis along z.
    Cylinder { radius_m: f64 },
    /// A sphere of this radius (a strongly convex part), written around its north pole.
    Sphere { radius_m: f64 },
}

impl Part {
    /// The surface point and outward normal at flat coordinates (u, v): an isometric wrap for the
    /// cylinder, the exponential map at the pole for the sphere.
    pub fn map(&self, q: Vector2<f64>) -> (Point3<f64>, Vector3<f64>) {
        match *self {
            Part::Cylinder { radius_m: r } => {
                let a = q.x / r;
                (
                    Point3::new(r * a.cos(), r * a.sin(), q.y),
                    Vector3::new(a.cos(), a.sin(), 0.0),
                )
            }
            Part::Sphere { radius_m: r } => {
                let rho = q.norm();
                let alpha = rho / r;
                let dir = if rho > 1e-12 {
                    q / rho
                } else {
                    Vector2::new(1.0, 0.0)
                };
                let n = Vector3::new(alpha.sin() * dir.x, alpha.sin() * dir.y, alpha.cos());
                (Point3::from(n * r), n)
            }
        }
    }

    /// A triangle mesh of the part over flat coordinates in [lo, hi], spacing `step_m`.
    pub fn mesh(&self, lo: Vector2<f64>, hi: Vector2<f64>, step_m: f64) -> SurfaceMesh {
        let nx = (((hi.x - lo.x) / step_m).ceil() as usize).max(1) + 1;
        let ny = (((hi.y - lo.y) / step_m).ceil() as usize).max(1) + 1;
        let mut vertices = Vec::with_capacity(nx * ny);
        for i in 0..nx {
            for j in 0..ny {
                let q = Vector2::new(
                    lo.x + (hi.x - lo.x) * i as f64 / (nx - 1) as f64,
                    lo.y + (hi.y - lo.y) * j as f64 / (ny - 1) as f64,
                );
                let (p, _) = self.map(q);
                vertices.push([p.x, p.y, p.z]);
            }
        }
        let mut triangles = Vec::new();
        for i in 0..nx - 1 {
            for j in 0..ny - 1 {
                let v = i * ny + j;
                triangles.push([v, v + ny, v + 1]);
                triangles.push([v + 1, v + ny, v + ny + 1]);
            }
        }
        SurfaceMesh {
            vertices,
            triangles,
        }
    }
}

/// Noise and timing of a synthetic touch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TouchNoise {
    /// Sample rate of the trajectory (the estimator runs at 8 kHz; files are often decimated).
    pub rate_hz: f64,
    pub speed_m_s: (f64, f64),
    /// Standard deviation of the white localization noise (per axis) and of a slowly varying
    /// localization bias.
    pub localization_m: f64,
    pub bias_m: f64,
    /// Standard deviation of the force noise (per axis).
    pub force_n: f64,
    /// Friction coefficient range (tangential force along the motion).
    pub friction: (f64, f64),
}

impl Default for TouchNoise {
    fn default() -> Self {
        Self {
            rate_hz: 500.0,
            speed_m_s: (0.05, 0.15),
            localization_m: 0.0008,
            bias_m: 0.0005,
            force_n: 0.3,
            friction: (0.05, 0.3),
        }
    }
}

impl TouchNoise {
    /// No noise at all (for measuring the unfolding alone).
    pub fn clean() -> Self {
        Self {
            localization_m: 0.0,
            bias_m: 0.0,
            force_n: 0.0,
            ..Self::default()
        }
    }
}

/// A synthetic touch trajectory and what generated it.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticTouch {
    pub file: TouchFile,
    pub class: usize,
    pub rotation_rad: f64,
    /// For every sample, the intended flat position (rotated design, metres).
    pub intended: Vec<Vector2<f64>>,
}

/// Write `design` on `part`, rotated by `rotation_rad`, with noise, placed at a random pose.
pub fn touch_trajectory(
    d: &Design,
    part: Part,
    rotation_rad: f64,
    noise: &TouchNoise,
    rng: &mut impl Rng,
) -> SyntheticTouch {
    let dt = 1.0 / noise.rate_hz;
    let speed = rng.random_range(noise.speed_m_s.0..noise.speed_m_s.1);
    let mu = rng.random_range(noise.friction.0..noise.friction.1);
    let gauss = |rng: &mut dyn rand::RngCore, s: f64| {
        if s > 0.0 {
            Normal::new(0.0, s).map(|n| n.sample(rng)).unwrap_or(0.0)
        } else {
            0.0
        }
    };
    let strokes: Vec<Vec<(Vector2<f64>, f64)>> = d
        .strokes
        .iter()
        .map(|s| {
            s.iter()
                .map(|&(p, f)| (rotate(p, rotation_rad), f))
                .collect()
        })
        .collect();
    let mut samples = Vec::new();
    let mut intended = Vec::new();
    let mut t = 0.0;
    let bias_phase: (f64, f64, f64) = (
        rng.random_range(0.0..6.3),
        rng.random_range(0.0..6.3),
        rng.random_range(0.0..6.3),
    );
    let push = |t: f64,
                q: Vector2<f64>,
                force: f64,
                dir: Vector2<f64>,
                rng: &mut dyn rand::RngCore,
                samples: &mut Vec<TouchSample>,
                intended: &mut Vec<Vector2<f64>>| {
        let (p, n) = part.map(q);
        let (p2, _) = part.map(q + dir * 1e-4);
        let tangent = (p2 - p).try_normalize(1e-12).unwrap_or_else(Vector3::zeros);
        let bias = Vector3::new(
            (3.0 * t + bias_phase.0).sin(),
            (2.3 * t + bias_phase.1).sin(),
            (2.7 * t + bias_phase.2).sin(),
        ) * noise.bias_m;
        let noisy = p
            + bias
            + Vector3::new(
                gauss(rng, noise.localization_m),
                gauss(rng, noise.localization_m),
                gauss(rng, noise.localization_m),
            );
        let f = -n * force
            + tangent * (mu * force)
            + Vector3::new(
                gauss(rng, noise.force_n),
                gauss(rng, noise.force_n),
                gauss(rng, noise.force_n),
            );
        samples.push(TouchSample {
            t,
            p: noisy.into(),
            f: f.into(),
        });
        intended.push(q);
    };
    let ramp_s = 0.03;
    for (si, s) in strokes.iter().enumerate() {
        if s.is_empty() {
            continue;
        }
        // pen down: force ramps up at the first point
        let f0 = s[0].1;
        let first_dir = if s.len() > 1 {
            (s[1].0 - s[0].0).try_normalize(1e-12).unwrap_or_default()
        } else {
            Vector2::zeros()
        };
        let mut k = 0.0;
        while k < ramp_s {
            push(
                t,
                s[0].0,
                f0 * k / ramp_s,
                first_dir,
                rng,
                &mut samples,
                &mut intended,
            );
            t += dt;
            k += dt;
        }
        // move along the stroke with a varying speed
        let wave: (f64, f64, f64) = (
            rng.random_range(0.0..0.35),
            rng.random_range(0.5..3.0),
            rng.random_range(0.0..6.3),
        );
        let mut seg = 0;
        let mut u = 0.0; // position within segment seg, metres
        let mut travelled = 0.0;
        loop {
            let (a, fa) = s[seg];
            let Some(&(b, fb)) = s.get(seg + 1) else {
                break;
            };
            let len = (b - a).norm();
            if u >= len {
                u -= len;
                seg += 1;
                continue;
            }
            let w = if len > 0.0 { u / len } else { 0.0 };
            let dir = (b - a).try_normalize(1e-12).unwrap_or_default();
            push(
                t,
                a + (b - a) * w,
                fa + (fb - fa) * w,
                dir,
                rng,
                &mut samples,
                &mut intended,
            );
            let v = speed * (1.0 + wave.0 * (wave.1 * travelled * 60.0 + wave.2).sin());
            u += v * dt;
            travelled += v * dt;
            t += dt;
        }
        // pen up: force ramps down at the last point
        let (last, fl) = s[s.len() - 1];
        let mut k = 0.0;
        while k < ramp_s {
            push(
                t,
                last,
                fl * (1.0 - k / ramp_s),
                Vector2::zeros(),
                rng,
                &mut samples,
                &mut intended,
            );
            t += dt;
            k += dt;
        }
        // travel in the air to the next stroke with a weak force
        if let Some(next) = strokes.get(si + 1).and_then(|n| n.first()) {
            let gap = rng.random_range(0.12..0.35);
            let steps = (gap / dt).ceil() as usize;
            for i in 0..steps {
                let q = last + (next.0 - last) * (i as f64 / steps as f64);
                push(
                    t,
                    q,
                    rng.random_range(0.0..1.5),
                    Vector2::zeros(),
                    rng,
                    &mut samples,
                    &mut intended,
                );
                t += dt;
            }
        }
    }
    // the touched region's mesh
    let (mut lo, mut hi) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
    for s in &strokes {
        for (p, _) in s {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
    }
    let margin = Vector2::repeat(0.012);
    let mesh = part.mesh(lo - margin, hi + margin, 0.003);
    // a random pose of the part in the base frame
    let axis = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    let rot = UnitQuaternion::from_scaled_axis(
        axis.try_normalize(1e-9).unwrap_or(Vector3::z())
            * rng.random_range(0.0..std::f64::consts::PI),
    );
    let pose = Isometry3::from_parts(
        Translation3::new(
            rng.random_range(-0.5..0.5),
            rng.random_range(-0.5..0.5),
            rng.random_range(0.2..0.9),
        ),
        rot,
    );
    for s in &mut samples {
        s.p = (pose * Point3::from(s.p)).into();
        s.f = (pose.rotation * Vector3::from(s.f)).into();
    }
    let vertices = mesh
        .vertices
        .iter()
        .map(|v| (pose * Point3::from(*v)).into())
        .collect();
    let file = TouchFile {
        frame: "base".into(),
        samples,
        surface: Some(SurfaceMesh {
            vertices,
            triangles: mesh.triangles,
        }),
        link: None,
    };
    SyntheticTouch {
        file,
        class: d.class,
        rotation_rad,
        intended,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_touch_file_is_valid_and_deterministic() {
        let make = || {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
            let d = design(9, &Variation::default(), &mut rng);
            touch_trajectory(
                &d,
                Part::Cylinder { radius_m: 0.05 },
                1.0,
                &TouchNoise::default(),
                &mut rng,
            )
        };
        let a = make();
        a.file.validate().unwrap();
        assert_eq!(a, make());
        assert_eq!(a.intended.len(), a.file.samples.len());
        let strong = a
            .file
            .samples
            .iter()
            .filter(|s| Vector3::from(s.f).norm() > 5.0)
            .count();
        assert!(strong > 50, "{strong} samples above the stroke threshold");
    }

    #[test]
    fn surface_points_lie_on_the_part() {
        for part in [
            Part::Cylinder { radius_m: 0.05 },
            Part::Sphere { radius_m: 0.045 },
        ] {
            let m = part.mesh(Vector2::new(-0.03, -0.03), Vector2::new(0.03, 0.03), 0.003);
            m.validate().unwrap();
            for v in &m.vertices {
                let p = Vector3::from(*v);
                let r = match part {
                    Part::Cylinder { .. } => (p.x * p.x + p.y * p.y).sqrt(),
                    Part::Sphere { .. } => p.norm(),
                };
                let want = match part {
                    Part::Cylinder { radius_m } | Part::Sphere { radius_m } => radius_m,
                };
                assert!((r - want).abs() < 1e-9);
            }
        }
    }
}
