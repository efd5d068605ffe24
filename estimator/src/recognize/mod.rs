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
pub mod mnist;
pub mod net;
pub mod synth;
pub mod train;
pub mod weights;

use serde::Serialize;
use thiserror::Error;

use crate::touch::{
    GreyImage, LinkSurfaces, RasterParams, SurfaceSource, TouchError, TouchFile, TrajectoryParams,
    UnfoldMethod, UnfoldParams, rasterize, split_symbols, unfold,
};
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

/// A recognized symbol.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recognition {
    pub label: String,
    pub confidence: f32,
    pub top3: Vec<(String, f32)>,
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
        Self {
            net,
            classes,
            trajectory: TrajectoryParams::default(),
            unfold: UnfoldParams::default(),
            raster: RasterParams::default(),
            method: UnfoldMethod::Isomap,
        }
    }

    /// Classify a 28 × 28 image among the classes `charset` allows.
    pub fn classify(&self, image: &GreyImage, charset: Charset) -> Recognition {
        let logits = self.net.logits(&image.to_f32());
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
            top3: order.iter().take(3).map(|&i| (name(i), p[i])).collect(),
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
                Ok(rasterize(&flat, &self.raster)?)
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
