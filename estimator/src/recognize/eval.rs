//! Scoring the recognizer on writing it was not trained on, split by writer model, never by
//! random stream ([`WriterSet`]): the validation writer (training's glyphs written by rules
//! training never uses) for every choice of architecture or training; the first held-out writer
//! ([`super::heldout`], the first round's test) for choices too, since its results guided the
//! second round; and writer B ([`super::heldout_b`], its own glyphs and writer model) for the
//! figures reported against the paper's. The old in-distribution test ([`WriterSet::Legacy`])
//! stays for comparison, labelled as such.
//!
//! Each symbol goes through the whole touch pipeline: written on a cylinder or a sphere cap at a
//! random rotation, with touch noise, then split, smoothed, unfolded and rasterized. The rotation
//! curve ([`rotation_curve`]) turns the same flat designs through 0–345° in 15° steps and skips
//! the surface (the unfolding fixes no orientation, so the pipeline's angle is random anyway).
//! Also here: the unfolding study (Isomap versus plane projection on a cylinder and a sphere cap).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::heldout::{self, Writer};
use super::heldout_b::{self, WriterB};
use super::ink_frame::turn;
use super::synth::{Design, Part, TouchNoise, Variation, design, touch_trajectory};
use super::{Charset, Recognizer, font};
use crate::touch::unfold::{Distortion, distortion, unfold_points};
use crate::touch::{
    GreyImage, NoBuiltinLinks, SurfaceSource, TrajectoryParams, UnfoldMethod, UnfoldParams,
    split_symbols,
};

/// Whose writing a test set holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum WriterSet {
    /// The first test: the print glyphs with the first writer model, the family training draws
    /// from (only the random stream differs). In distribution.
    Legacy,
    /// Training's glyphs written by [`Variation::validation`]'s rules: for choosing.
    Validation,
    /// The first held-out writer ([`heldout`]): the first round's test, for choosing since.
    #[serde(rename = "heldout-a")]
    HeldOutA,
    /// Writer B ([`heldout_b`]): for reporting.
    Test,
}

impl WriterSet {
    /// A design of `class` by this set's writer.
    pub fn design(self, class: usize, rng: &mut impl Rng) -> Design {
        match self {
            WriterSet::Legacy => design(class, &Variation::default(), rng),
            WriterSet::Validation => design(class, &Variation::validation(), rng),
            WriterSet::HeldOutA => heldout::design(class, &Writer::default(), rng),
            WriterSet::Test => heldout_b::design(class, &WriterB::default(), rng),
        }
    }
    fn stream(self) -> u64 {
        match self {
            WriterSet::Legacy => 0,
            WriterSet::Validation => 0x7661_6c69_6400_0000,
            WriterSet::HeldOutA => 0x6865_6c64_0000_0000,
            WriterSet::Test => 0x7772_6974_6572_4200,
        }
    }
}

impl std::str::FromStr for WriterSet {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "legacy" => Ok(WriterSet::Legacy),
            "validation" => Ok(WriterSet::Validation),
            "heldout-a" => Ok(WriterSet::HeldOutA),
            "test" => Ok(WriterSet::Test),
            _ => Err(format!(
                "unknown writer set `{s}` (validation, heldout-a, test or legacy)"
            )),
        }
    }
}

/// The test set's shape.
#[derive(Debug, Clone, PartialEq)]
pub struct TestConfig {
    pub per_class: usize,
    pub seed: u64,
    pub set: WriterSet,
    /// The legacy set's writer (the others have their own).
    pub variation: Variation,
    pub noise: TouchNoise,
    /// Radius range of the parts (cylinders and spheres alternate).
    pub radius_m: (f64, f64),
    /// Threads that run the pipeline (the set does not depend on it).
    pub threads: usize,
}

impl Default for TestConfig {
    fn default() -> Self {
        Self {
            per_class: 60,
            seed: 1,
            set: WriterSet::Legacy,
            variation: Variation::default(),
            noise: TouchNoise::default(),
            radius_m: (0.04, 0.06),
            threads: 1,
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

/// Write `d` on a part, at a random rotation, and run it through the recognizer's pipeline.
fn through_pipeline(
    cfg: &TestConfig,
    d: &Design,
    cylinder: bool,
    pipeline: &Recognizer,
    rng: &mut ChaCha8Rng,
) -> TestSample {
    let r = rng.random_range(cfg.radius_m.0..cfg.radius_m.1);
    let part = if cylinder {
        Part::Cylinder { radius_m: r }
    } else {
        Part::Sphere { radius_m: r }
    };
    let rotation = rng.random_range(0.0..std::f64::consts::TAU);
    let touch = touch_trajectory(d, part, rotation, &cfg.noise, rng);
    let image = pipeline
        .images(&touch.file, &NoBuiltinLinks)
        .ok()
        .and_then(|v| v.into_iter().next());
    TestSample {
        image,
        class: d.class,
        cylinder,
        rotation_deg: rotation.to_degrees(),
    }
}

/// Generate and process the test set with the recognizer's pipeline (classes of `charset`).
pub fn test_set(cfg: &TestConfig, charset: Charset, pipeline: &Recognizer) -> Vec<TestSample> {
    if cfg.set == WriterSet::Legacy {
        return legacy_set(cfg, charset, pipeline);
    }
    // one stream per symbol, so the set is the same for any thread count
    let jobs: Vec<(usize, usize)> = (0..cfg.per_class)
        .flat_map(|i| {
            (0..font::CLASSES.len())
                .filter(|&c| charset.allows(c))
                .map(move |c| (i, c))
        })
        .collect();
    let run = |&(i, class): &(usize, usize)| {
        let mut rng = ChaCha8Rng::seed_from_u64(
            cfg.seed
                ^ cfg.set.stream()
                ^ ((i as u64) << 8 | class as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        let d = cfg.set.design(class, &mut rng);
        through_pipeline(cfg, &d, i % 2 == 0, pipeline, &mut rng)
    };
    let threads = cfg.threads.max(1);
    let per = jobs.len().div_ceil(threads).max(1);
    std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .chunks(per)
            .map(|chunk| scope.spawn(move || chunk.iter().map(run).collect::<Vec<_>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    })
}

/// The first test's stream, kept as it was (one sequential stream).
fn legacy_set(cfg: &TestConfig, charset: Charset, pipeline: &Recognizer) -> Vec<TestSample> {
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
    /// The true class among the three best answers.
    pub top3_accuracy: f64,
    pub accuracy_cylinder: f64,
    pub accuracy_sphere: f64,
    /// Samples the pipeline refused (counted as wrong).
    pub refused: usize,
    pub labels: Vec<String>,
    /// Accuracy per class, in the order of `labels`.
    pub per_class: Vec<f64>,
    /// confusion[true][predicted], in the order of `labels`.
    pub confusion: Vec<Vec<u32>>,
}

/// Score the samples of `set` whose class `charset` allows.
pub fn score(rec: &Recognizer, set: &[TestSample], charset: Charset) -> Score {
    let classes: Vec<usize> = (0..font::CLASSES.len())
        .filter(|&c| charset.allows(c))
        .collect();
    let pos = |c: usize| classes.iter().position(|&x| x == c);
    let mut confusion = vec![vec![0u32; classes.len()]; classes.len()];
    let mut class_n = vec![0usize; classes.len()];
    let (mut n, mut correct, mut top3, mut refused) = (0, 0, 0, 0);
    let (mut cyl, mut cyl_ok, mut sph, mut sph_ok) = (0, 0, 0, 0);
    for s in set {
        let Some(t) = pos(s.class) else { continue };
        n += 1;
        class_n[t] += 1;
        let ok = match &s.image {
            Some(img) => {
                let r = rec.classify(img, charset);
                if let Some(p) = pos(r.class) {
                    confusion[t][p] += 1;
                }
                let label = &font::CLASSES[s.class];
                top3 += usize::from(r.top3.iter().any(|c| c.label == *label));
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
    // refused samples count against their class, as they do in `accuracy`
    let per_class = (0..classes.len())
        .map(|i| frac(confusion[i][i] as usize, class_n[i]))
        .collect();
    Score {
        charset,
        samples: n,
        correct,
        accuracy: frac(correct, n),
        top3_accuracy: frac(top3, n),
        accuracy_cylinder: frac(cyl_ok, cyl),
        accuracy_sphere: frac(sph_ok, sph),
        refused,
        labels: classes
            .iter()
            .map(|&c| font::CLASSES[c].to_string())
            .collect(),
        per_class,
        confusion,
    }
}

/// Accuracy at one rotation angle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AngleRow {
    pub angle_deg: f64,
    pub samples: usize,
    pub accuracy: f64,
}

/// Accuracy against rotation angle, 0–345° in 15° steps: `per_class` designs per class of the
/// set's writer, each turned to every angle and rasterized as the recognizer does (no surface).
pub fn rotation_curve(
    rec: &Recognizer,
    set: WriterSet,
    charset: Charset,
    per_class: usize,
    seed: u64,
) -> Vec<AngleRow> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ set.stream() ^ 0x726f_7461_7465);
    let designs: Vec<Design> = (0..per_class)
        .flat_map(|_| (0..font::CLASSES.len()).filter(|&c| charset.allows(c)))
        .collect::<Vec<_>>()
        .into_iter()
        .map(|c| set.design(c, &mut rng))
        .collect();
    (0..24)
        .map(|k| {
            let angle = 15.0 * k as f64;
            let ok = designs
                .iter()
                .filter(|d| {
                    let turned = turn(&d.flat(), angle.to_radians());
                    rec.image_of(&turned)
                        .is_ok_and(|img| rec.classify(&img, charset).class == d.class)
                })
                .count();
            AngleRow {
                angle_deg: angle,
                samples: designs.len(),
                accuracy: ok as f64 / designs.len().max(1) as f64,
            }
        })
        .collect()
}

/// The pairs `charset` confuses most, both directions summed: (a, b, count), largest first.
pub fn confused_pairs(score: &Score, top: usize) -> Vec<(String, String, u32)> {
    let n = score.labels.len();
    let mut pairs: Vec<(String, String, u32)> = (0..n)
        .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
        .map(|(i, j)| {
            (
                score.labels[i].clone(),
                score.labels[j].clone(),
                score.confusion[i][j] + score.confusion[j][i],
            )
        })
        .filter(|p| p.2 > 0)
        .collect();
    pairs.sort_by(|a, b| b.2.cmp(&a.2).then(a.0.cmp(&b.0)));
    pairs.truncate(top);
    pairs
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
