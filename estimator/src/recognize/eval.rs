//! The held-out synthetic test of 000's claim: symbols written on curved parts at any rotation,
//! through the whole touch pipeline, scored per character set with a confusion matrix; and the
//! unfolding study (Isomap versus plane projection on a cylinder and on a sphere cap).
//!
//! The test draws from seed streams that training never uses, at rotations 0–360° that training
//! never shows, on surfaces training never sees.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::synth::{Part, TouchNoise, Variation, design, touch_trajectory};
use super::{Charset, Recognizer, font};
use crate::touch::unfold::{Distortion, distortion, unfold_points};
use crate::touch::{
    GreyImage, NoBuiltinLinks, SurfaceSource, TrajectoryParams, UnfoldMethod, UnfoldParams,
    split_symbols,
};

/// The test set's shape.
#[derive(Debug, Clone, PartialEq)]
pub struct TestConfig {
    pub per_class: usize,
    pub seed: u64,
    pub variation: Variation,
    pub noise: TouchNoise,
    /// Radius range of the parts (cylinders and spheres alternate).
    pub radius_m: (f64, f64),
}

impl Default for TestConfig {
    fn default() -> Self {
        Self {
            per_class: 60,
            seed: 1,
            variation: Variation::default(),
            noise: TouchNoise::default(),
            radius_m: (0.04, 0.06),
        }
    }
}

/// One processed test sample: its image (None when the pipeline refused it), class and part.
#[derive(Debug, Clone)]
pub struct TestSample {
    pub image: Option<GreyImage>,
    pub class: usize,
    pub cylinder: bool,
    pub rotation_deg: f64,
}

fn test_rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed ^ 0x7465_7374_0000_0000)
}

/// Generate and process the test set with the recognizer's pipeline (classes of `charset`).
pub fn test_set(cfg: &TestConfig, charset: Charset, pipeline: &Recognizer) -> Vec<TestSample> {
    let mut rng = test_rng(cfg.seed ^ (charset as u64) << 8);
    let mut out = Vec::new();
    for i in 0..cfg.per_class {
        for class in (0..font::CLASSES.len()).filter(|&c| charset.allows(c)) {
            let cylinder = i % 2 == 0;
            let r = rng.random_range(cfg.radius_m.0..cfg.radius_m.1);
            let part = if cylinder {
                Part::Cylinder { radius_m: r }
            } else {
                Part::Sphere { radius_m: r }
            };
            let d = design(class, &cfg.variation, &mut rng);
            let rotation = rng.random_range(0.0..std::f64::consts::TAU);
            let touch = touch_trajectory(&d, part, rotation, &cfg.noise, &mut rng);
            let image = pipeline
                .images(&touch.file, &NoBuiltinLinks)
                .ok()
                .and_then(|v| v.into_iter().next());
            out.push(TestSample {
                image,
                class,
                cylinder,
                rotation_deg: rotation.to_degrees(),
            });
        }
    }
    out
}

/// Accuracy and confusion matrix of a recognizer on a test set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Score {
    pub charset: Charset,
    pub samples: usize,
    pub correct: usize,
    pub accuracy: f64,
    pub accuracy_cylinder: f64,
    pub accuracy_sphere: f64,
    /// Samples the pipeline refused (counted as wrong).
    pub refused: usize,
    pub labels: Vec<String>,
    /// confusion[true][predicted], in the order of `labels`.
    pub confusion: Vec<Vec<u32>>,
}

pub fn score(rec: &Recognizer, set: &[TestSample], charset: Charset) -> Score {
    let classes: Vec<usize> = (0..font::CLASSES.len())
        .filter(|&c| charset.allows(c))
        .collect();
    let pos = |c: usize| classes.iter().position(|&x| x == c);
    let mut confusion = vec![vec![0u32; classes.len()]; classes.len()];
    let (mut correct, mut refused) = (0, 0);
    let (mut cyl, mut cyl_ok, mut sph, mut sph_ok) = (0, 0, 0, 0);
    for s in set {
        let Some(t) = pos(s.class) else { continue };
        let ok = match &s.image {
            Some(img) => {
                let r = rec.classify(img, charset);
                if let Some(p) = pos(r.class) {
                    confusion[t][p] += 1;
                }
                r.class == s.class
            }
            None => {
                refused += 1;
                false
            }
        };
        correct += usize::from(ok);
        if s.cylinder {
            cyl += 1;
            cyl_ok += usize::from(ok);
        } else {
            sph += 1;
            sph_ok += usize::from(ok);
        }
    }
    let frac = |a: usize, b: usize| if b > 0 { a as f64 / b as f64 } else { 0.0 };
    Score {
        charset,
        samples: set.len(),
        correct,
        accuracy: frac(correct, set.len()),
        accuracy_cylinder: frac(cyl_ok, cyl),
        accuracy_sphere: frac(sph_ok, sph),
        refused,
        labels: classes
            .iter()
            .map(|&c| font::CLASSES[c].to_string())
            .collect(),
        confusion,
    }
}

/// Mean distortion of one unfolding method on one kind of part.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DistortionRow {
    pub part: String,
    pub method: String,
    pub symbols: usize,
    pub stroke_length_error: f64,
    pub angle_error_deg: f64,
    pub scale: f64,
}

/// Write `n` noise-free symbols on a cylinder of `cylinder_r` and a sphere of `sphere_r`, unfold
/// the ink samples with both methods and compare with the intended flat symbol.
pub fn distortion_study(n: usize, seed: u64, cylinder_r: f64, sphere_r: f64) -> Vec<DistortionRow> {
    let mut rows = Vec::new();
    let params = TrajectoryParams::default();
    let uparams = UnfoldParams::default();
    for (name, part) in [
        (
            format!("cylinder r = {} mm", cylinder_r * 1e3),
            Part::Cylinder {
                radius_m: cylinder_r,
            },
        ),
        (
            format!("sphere r = {} mm", sphere_r * 1e3),
            Part::Sphere { radius_m: sphere_r },
        ),
    ] {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6469_7374);
        let mut acc = [(
            Distortion {
                stroke_length_error: 0.0,
                angle_error_deg: 0.0,
                scale: 0.0,
            },
            0usize,
        ); 2];
        for i in 0..n {
            let class = i % font::CLASSES.len();
            let var = Variation {
                height_m: (0.045, 0.06),
                ..Variation::default()
            };
            let d = design(class, &var, &mut rng);
            let rot = rng.random_range(0.0..std::f64::consts::TAU);
            let touch = touch_trajectory(&d, part, rot, &TouchNoise::clean(), &mut rng);
            // the ink samples, grouped in strokes as the splitter sees them
            let Ok(symbols) = split_symbols(&touch.file.samples, &params) else {
                continue;
            };
            let ink: Vec<usize> = touch
                .file
                .samples
                .iter()
                .enumerate()
                .filter(|(_, s)| nalgebra::Vector3::from(s.f).norm() >= params.stroke_force_n)
                .map(|(i, _)| i)
                .collect();
            let pts: Vec<_> = ink
                .iter()
                .map(|&i| touch.file.samples[i].point_m())
                .collect();
            let intended: Vec<_> = ink.iter().map(|&i| touch.intended[i]).collect();
            let lens: Vec<usize> = symbols
                .iter()
                .flat_map(|s| s.strokes.iter().map(|st| st.points.len()))
                .collect();
            let normal = symbols[0].outward_normal;
            let surface = SurfaceSource::Mesh(std::borrow::Cow::Borrowed(
                touch.file.surface.as_ref().expect("generated with a mesh"),
            ));
            for (k, method) in [UnfoldMethod::Isomap, UnfoldMethod::PlaneProjection]
                .into_iter()
                .enumerate()
            {
                if let Ok(flat) = unfold_points(&pts, &lens, normal, &surface, method, &uparams) {
                    let dd = distortion(&intended, &flat, &lens);
                    acc[k].0.stroke_length_error += dd.stroke_length_error;
                    acc[k].0.angle_error_deg += dd.angle_error_deg;
                    acc[k].0.scale += dd.scale;
                    acc[k].1 += 1;
                }
            }
        }
        for (k, method) in ["isomap", "plane projection"].iter().enumerate() {
            let m = acc[k].1.max(1) as f64;
            rows.push(DistortionRow {
                part: name.clone(),
                method: method.to_string(),
                symbols: acc[k].1,
                stroke_length_error: acc[k].0.stroke_length_error / m,
                angle_error_deg: acc[k].0.angle_error_deg / m,
                scale: acc[k].0.scale / m,
            });
        }
    }
    rows
}
