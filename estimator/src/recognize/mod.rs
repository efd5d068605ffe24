//! Symbol recognition (000, "Touch recognition with group-equivariant deep learning"): from a
//! touch trajectory file to a label. The pipeline: strokes and symbols ([`crate::touch`]),
//! smoothing, Isomap unfolding, EMNIST-like rasterizing, then the rotation-invariant group CNN
//! ([`net`]), whose committed weights are built into the crate (no download at run time).
//!
//! Classes: digits 0–8 and letters A–I and Z ([`font::CLASSES`]); a [`Charset`] restricts the
//! answer to digits or letters, as 000 scores them as separate sets.

pub mod eval;
pub mod font;
pub mod gemm;
pub mod heldout;
pub mod heldout_b;
pub mod ink_frame;
pub mod mnist;
pub mod net;
pub mod synth;
pub mod train;
pub mod weights;

use serde::Serialize;
use thiserror::Error;

use crate::touch::{
    Flat2d, GreyImage, LinkSurfaces, RasterParams, SurfaceSource, TouchError, TouchFile,
    TrajectoryParams, UnfoldMethod, UnfoldParams, rasterize, split_symbols, unfold,
};
use ink_frame::InkFrame;
use net::Net;

/// The committed weights of the group CNN.
pub const GCNN_WEIGHTS: &[u8] = include_bytes!("../../weights/gcnn.safetensors");
/// The committed weights of the ordinary CNN baseline.
pub const CNN_WEIGHTS: &[u8] = include_bytes!("../../weights/cnn.safetensors");

/// What can go wrong in recognition.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RecognizeError {
    #[error(transparent)]
    Touch(#[from] TouchError),
    #[error("weights: {0}")]
    Weights(String),
    #[error("training data: {0}")]
    Data(String),
}

/// Which answers are allowed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Charset {
    Digits,
    Letters,
    All,
}

impl Charset {
    pub fn allows(&self, class: usize) -> bool {
        match self {
            Charset::Digits => class < font::FIRST_LETTER,
            Charset::Letters => (font::FIRST_LETTER..font::CLASSES.len()).contains(&class),
            Charset::All => class < font::CLASSES.len(),
        }
    }
}

impl std::str::FromStr for Charset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "digits" => Ok(Charset::Digits),
            "letters" => Ok(Charset::Letters),
            "all" => Ok(Charset::All),
            _ => Err(format!("unknown charset `{s}` (digits, letters or all)")),
        }
    }
}

/// One candidate answer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    pub label: String,
    pub confidence: f32,
}

/// A recognized symbol: the best label, its probability among the allowed classes, and the three
/// best candidates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recognition {
    pub label: String,
    pub confidence: f32,
    pub top3: Vec<Candidate>,
    #[serde(skip)]
    pub class: usize,
}

/// The whole recognition pipeline with its parameters.
#[derive(Debug, Clone)]
pub struct Recognizer {
    pub net: Net,
    pub classes: Vec<String>,
    pub trajectory: TrajectoryParams,
    pub unfold: UnfoldParams,
    pub raster: RasterParams,
    pub method: UnfoldMethod,
    /// How the ink is turned before rasterizing: the network's (`Arch::ink_frame`), which it
    /// was trained on.
    pub ink_frame: InkFrame,
    /// The filters of `net` turned to every orientation, and the parameters they were turned
    /// from (if `net.params` changed since, [`Recognizer::classify`] turns them afresh).
    rotated: net::Rotated,
    rotated_from: Vec<f32>,
}

thread_local! {
    /// Scratch space of the forward pass, reused by every classification on this thread.
    static FORWARD_CACHE: std::cell::RefCell<net::Cache> = std::cell::RefCell::new(net::Cache::default());
}

impl Recognizer {
    /// The built-in group CNN.
    pub fn builtin() -> Result<Self, RecognizeError> {
        Self::from_safetensors(GCNN_WEIGHTS)
    }

    /// The built-in ordinary CNN (the baseline).
    pub fn builtin_plain() -> Result<Self, RecognizeError> {
        Self::from_safetensors(CNN_WEIGHTS)
    }

    pub fn from_safetensors(bytes: &[u8]) -> Result<Self, RecognizeError> {
        let (net, classes, _) = weights::from_safetensors(bytes)?;
        Ok(Self::new(net, classes))
    }

    pub fn new(net: Net, classes: Vec<String>) -> Self {
        let ink_frame = net.arch.ink_frame;
        Self {
            rotated: net.rotated(),
            rotated_from: net.params.clone(),
            net,
            classes,
            trajectory: TrajectoryParams::default(),
            unfold: UnfoldParams::default(),
            raster: RasterParams::default(),
            method: UnfoldMethod::Isomap,
            ink_frame,
        }
    }

    /// The network's input image of an unfolded symbol: turned into the ink frame, rasterized.
    pub fn image_of(&self, flat: &Flat2d) -> Result<GreyImage, TouchError> {
        rasterize(&self.ink_frame.apply(flat), &self.raster)
    }

    /// Classify a 28 × 28 image among the classes `charset` allows.
    pub fn classify(&self, image: &GreyImage, charset: Charset) -> Recognition {
        let fresh;
        let rot = if self.rotated_from == self.net.params {
            &self.rotated
        } else {
            fresh = self.net.rotated();
            &fresh
        };
        let logits = FORWARD_CACHE.with(|c| {
            self.net
                .forward_with(rot, &image.to_f32(), &mut c.borrow_mut())
        });
        let allowed: Vec<usize> = (0..logits.len()).filter(|&c| charset.allows(c)).collect();
        let sub: Vec<f32> = allowed.iter().map(|&c| logits[c]).collect();
        let p = net::softmax(&sub);
        let mut order: Vec<usize> = (0..allowed.len()).collect();
        order.sort_by(|&a, &b| p[b].total_cmp(&p[a]).then(a.cmp(&b)));
        let name = |i: usize| {
            self.classes
                .get(allowed[i])
                .cloned()
                .unwrap_or_else(|| allowed[i].to_string())
        };
        let best = order.first().copied().unwrap_or(0);
        Recognition {
            label: name(best),
            confidence: p.get(best).copied().unwrap_or(0.0),
            top3: order
                .iter()
                .take(3)
                .map(|&i| Candidate {
                    label: name(i),
                    confidence: p[i],
                })
                .collect(),
            class: allowed.get(best).copied().unwrap_or(0),
        }
    }

    /// The images of the symbols in a touch file (one per symbol, in writing order).
    pub fn images(
        &self,
        file: &TouchFile,
        links: &dyn LinkSurfaces,
    ) -> Result<Vec<GreyImage>, RecognizeError> {
        file.validate()?;
        let surface = SurfaceSource::resolve(file, links)?;
        let symbols = split_symbols(&file.samples, &self.trajectory)?;
        symbols
            .iter()
            .map(|s| {
                let smooth = s.smoothed(&self.trajectory);
                let flat = unfold(&smooth, &surface, self.method, &self.unfold)?;
                Ok(self.image_of(&flat)?)
            })
            .collect()
    }

    /// Recognize every symbol of a touch file.
    pub fn recognize(
        &self,
        file: &TouchFile,
        links: &dyn LinkSurfaces,
        charset: Charset,
    ) -> Result<Vec<Recognition>, RecognizeError> {
        Ok(self
            .images(file, links)?
            .iter()
            .map(|img| self.classify(img, charset))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recognize::eval::{TestConfig, score, test_set};

    #[test]
    fn committed_weights_load_and_read_rotated_symbols_on_curved_parts() {
        let gcnn = Recognizer::builtin().expect("committed group CNN weights");
        let cnn = Recognizer::builtin_plain().expect("committed plain CNN weights");
        assert_eq!(gcnn.classes.len(), font::CLASSES.len());
        assert_eq!(cnn.net.arch.n_theta, 1);
        // a small held-out test, with its own seed: rotated, noisy, on cylinders and spheres
        let cfg = TestConfig {
            per_class: 2,
            seed: 77,
            ..TestConfig::default()
        };
        for cs in [Charset::Digits, Charset::Letters] {
            let set = test_set(&cfg, cs, &gcnn);
            let s = score(&gcnn, &set, cs);
            // a regression guard for the committed weights (chance is about 0.11); the accuracy
            // figures against the paper's are measured on the full test set (docs/RECOGNITION.md)
            assert!(
                s.accuracy >= 0.5,
                "{cs:?}: {:.2} of {} correct; confusion {:?}",
                s.accuracy,
                s.samples,
                s.confusion
            );
        }
    }

    #[test]
    fn symbols_turned_between_the_lattice_angles_read_as_upright() {
        use crate::recognize::eval::WriterSet;
        use crate::recognize::ink_frame::turn;
        use rand::SeedableRng;
        let rec = Recognizer::builtin().expect("committed group CNN weights");
        // one symbol per class by the first held-out writer (seed fixed before the weights were
        // trained)
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(22);
        let mut differ = Vec::new();
        for class in 0..font::CLASSES.len() {
            let d = WriterSet::HeldOutA.design(class, &mut rng);
            let cs = if class < font::FIRST_LETTER {
                Charset::Digits
            } else {
                Charset::Letters
            };
            let read = |deg: f64| {
                let img = rec
                    .image_of(&turn(&d.flat(), deg.to_radians()))
                    .expect("ink");
                rec.classify(&img, cs).label
            };
            let upright = read(0.0);
            for deg in [22.5, 67.5] {
                let turned = read(deg);
                if turned != upright {
                    differ.push(format!(
                        "{}: upright {upright}, {deg}° {turned}",
                        font::CLASSES[class]
                    ));
                }
            }
        }
        assert!(differ.is_empty(), "{differ:?}");
    }

    #[test]
    fn charset_restricts_the_answer() {
        let rec = Recognizer::new(
            net::Net::zeros(net::Arch::gcnn(19)),
            font::CLASSES.iter().map(|s| s.to_string()).collect(),
        );
        let img = GreyImage::blank();
        assert!(Charset::Digits.allows(rec.classify(&img, Charset::Digits).class));
        let l = rec.classify(&img, Charset::Letters);
        assert!(Charset::Letters.allows(l.class) && l.top3.len() == 3);
        assert!("nope".parse::<Charset>().is_err());
    }
}
