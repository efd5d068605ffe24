//! Training the networks from data, reproducibly: MNIST digits 0–8 (augmented), synthetic digits
//! and letters from the stroke font ([`super::synth`]), all upright. Mini-batch Adam on the
//! cross-entropy, gradients computed on `threads` threads and summed in a fixed order, so the same
//! seed gives the same weights.

use nalgebra::Vector2;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::ink_frame::{InkFrame, major_axis};
use super::mnist::Digit;
use super::net::{Arch, Cache, Net, Rotated, cross_entropy};
use super::synth::{Variation, design, rotated_training_image, upright_image};
use super::{RecognizeError, font};
use crate::touch::RasterParams;
use crate::touch::raster::{ink_box, normalize_image};

/// How to train.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainConfig {
    pub arch: Arch,
    pub epochs: usize,
    pub batch: usize,
    pub learning_rate: f32,
    pub seed: u64,
    pub threads: usize,
    /// Synthetic upright samples per letter class and per digit class, drawn anew every epoch.
    pub synth_letters_per_class: usize,
    pub synth_digits_per_class: usize,
    /// Use at most this many MNIST digits (all when `None`).
    pub mnist_limit: Option<usize>,
    pub variation: Variation,
    pub raster: RasterParams,
    /// Turn every training image's ink by a uniform random angle (and vary the pen width);
    /// otherwise images stay upright.
    pub rotate: bool,
}

impl TrainConfig {
    pub fn new(arch: Arch) -> Self {
        Self {
            arch,
            epochs: 20,
            batch: 32,
            learning_rate: 3e-3,
            seed: 1,
            threads: 2,
            synth_letters_per_class: 300,
            synth_digits_per_class: 150,
            mnist_limit: None,
            variation: Variation::training(),
            raster: RasterParams::default(),
            rotate: true,
        }
    }
}

/// What one epoch did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpochReport {
    pub epoch: usize,
    pub samples: usize,
    pub mean_loss: f32,
    pub train_accuracy: f32,
}

fn bilinear(src: &[f32], w: usize, h: usize, x: f64, y: f64) -> f32 {
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let get = |xx: f64, yy: f64| {
        if xx < 0.0 || yy < 0.0 || xx >= w as f64 || yy >= h as f64 {
            0.0
        } else {
            src[yy as usize * w + xx as usize]
        }
    };
    get(x0, y0) * (1.0 - fx) * (1.0 - fy)
        + get(x0 + 1.0, y0) * fx * (1.0 - fy)
        + get(x0, y0 + 1.0) * (1.0 - fx) * fy
        + get(x0 + 1.0, y0 + 1.0) * fx * fy
}

/// An augmented MNIST digit: slant, aspect and a little thickness change on a 56 × 56 canvas,
/// then the EMNIST normalization. With `rotate` the ink is turned by a uniform random angle and
/// framed where it lies; without, it stays upright in the square a randomly rotated copy would
/// get (turned back).
pub fn augment_mnist(
    d: &Digit,
    var: &Variation,
    rotate: bool,
    ink_frame: InkFrame,
    rng: &mut impl Rng,
) -> Vec<f32> {
    let n = 56usize;
    let slant = rng.random_range(-var.slant_rad..var.slant_rad).tan();
    let aspect = rng.random_range(var.aspect.0..var.aspect.1);
    let mut angle = rng.random_range(0.0..std::f64::consts::TAU);
    let draw = |angle: f64, rotate: bool| {
        let (s, c) = angle.sin_cos();
        let mut canvas = vec![0f32; n * n];
        for y in 0..n {
            for x in 0..n {
                // destination (x, y) in canvas px → source px, centre to centre (y down: slant
                // uses −y)
                let (mut dx, mut dy) =
                    ((x as f64 + 0.5 - 28.0) / 2.0, (y as f64 + 0.5 - 28.0) / 2.0);
                if rotate {
                    (dx, dy) = (c * dx + s * dy, -s * dx + c * dy);
                }
                let sx = dx / aspect - slant * (-dy);
                canvas[y * n + x] = bilinear(&d.pixels, 28, 28, sx + 14.0 - 0.5, dy + 14.0 - 0.5);
            }
        }
        canvas
    };
    let mut canvas = draw(angle, rotate);
    if rotate && ink_frame == InkFrame::PrincipalAxis {
        // the frame the recognizer would give this digit: its major axis vertical (moments in
        // y-up coordinates; a larger `angle` turns the ink clockwise on the y-down canvas)
        let ink = (0..n * n).map(|i| {
            let (x, y) = ((i % n) as f64, -((i / n) as f64));
            (f64::from(canvas[i]), x, y)
        });
        if let Some(a) = major_axis(ink) {
            angle += a - std::f64::consts::FRAC_PI_2;
            canvas = draw(angle, true);
        }
    }
    let (s, c) = angle.sin_cos();
    if rotate {
        return normalize_image(&canvas, n, n, None, 2.0).to_f32();
    }
    let (mut lo, mut hi) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
    let max = canvas.iter().copied().fold(0f32, f32::max);
    for y in 0..n {
        for x in 0..n {
            if canvas[y * n + x] > 0.1 * max {
                let p = Vector2::new(x as f64 + 0.5 - 28.0, y as f64 + 0.5 - 28.0);
                let q = Vector2::new(c * p.x - s * p.y, s * p.x + c * p.y);
                lo = lo.inf(&q);
                hi = hi.sup(&q);
            }
        }
    }
    if lo.x > hi.x {
        return normalize_image(&canvas, n, n, None, 2.0).to_f32();
    }
    let centre = (lo + hi) * 0.5;
    let back = Vector2::new(c * centre.x + s * centre.y, -s * centre.x + c * centre.y)
        + Vector2::repeat(28.0);
    let side = (hi - lo).max() + 1.0;
    let _ = ink_box;
    normalize_image(&canvas, n, n, Some((back, side)), 2.0).to_f32()
}

/// The samples of one epoch, in a shuffled order: (image, class).
pub fn epoch_samples(cfg: &TrainConfig, mnist: &[Digit], epoch: usize) -> Vec<(Vec<f32>, usize)> {
    let mut rng = ChaCha8Rng::seed_from_u64(
        cfg.seed ^ 0x7472_6169_6e00 ^ (epoch as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
    );
    let mut out = Vec::new();
    let limit = cfg.mnist_limit.unwrap_or(usize::MAX);
    for d in mnist
        .iter()
        .filter(|d| (d.label as usize) < font::FIRST_LETTER)
        .take(limit)
    {
        out.push((
            augment_mnist(d, &cfg.variation, cfg.rotate, cfg.arch.ink_frame, &mut rng),
            d.label as usize,
        ));
    }
    for class in 0..font::CLASSES.len() {
        let n = if class < font::FIRST_LETTER {
            cfg.synth_digits_per_class
        } else {
            cfg.synth_letters_per_class
        };
        for _ in 0..n {
            let d = design(class, &cfg.variation, &mut rng);
            let img = if cfg.rotate {
                rotated_training_image(&d, &cfg.raster, cfg.arch.ink_frame, &mut rng)
            } else {
                upright_image(&d, &cfg.raster, &mut rng)
            };
            out.push((img.to_f32(), class));
        }
    }
    out.shuffle(&mut rng);
    out
}

struct Adam {
    m: Vec<f32>,
    v: Vec<f32>,
    t: i32,
}

impl Adam {
    fn step(&mut self, params: &mut [f32], grad: &[f32], lr: f32) {
        let (b1, b2, eps) = (0.9f32, 0.999f32, 1e-8f32);
        self.t += 1;
        let c1 = 1.0 - b1.powi(self.t);
        let c2 = 1.0 - b2.powi(self.t);
        for i in 0..params.len() {
            self.m[i] = b1 * self.m[i] + (1.0 - b1) * grad[i];
            self.v[i] = b2 * self.v[i] + (1.0 - b2) * grad[i] * grad[i];
            params[i] -= lr * (self.m[i] / c1) / ((self.v[i] / c2).sqrt() + eps);
        }
    }
}

/// One training thread's gradient accumulators and scratch space, kept across mini-batches.
struct Worker {
    cache: Cache,
    grad: Vec<f32>,
    grad_rot: Rotated,
    loss: f64,
    correct: usize,
}

impl Worker {
    fn new(net: &Net) -> Self {
        Self {
            cache: Cache::default(),
            grad: vec![0.0; net.params.len()],
            grad_rot: net.rotated_zeros(),
            loss: 0.0,
            correct: 0,
        }
    }
    fn reset(&mut self) {
        self.grad.fill(0.0);
        self.grad_rot.lift.fill(0.0);
        self.grad_rot.group.iter_mut().for_each(|g| g.fill(0.0));
        self.loss = 0.0;
        self.correct = 0;
    }
}

/// Train a network; `on_epoch` hears after every epoch (and may print progress).
pub fn train(
    cfg: &TrainConfig,
    mnist: &[Digit],
    on_epoch: &mut dyn FnMut(&EpochReport),
) -> Result<Net, RecognizeError> {
    cfg.arch.validate().map_err(RecognizeError::Weights)?;
    if cfg.arch.classes != font::CLASSES.len() {
        return Err(RecognizeError::Weights(format!(
            "the network must have {} classes",
            font::CLASSES.len()
        )));
    }
    if cfg.epochs == 0 || cfg.batch == 0 {
        return Err(RecognizeError::Data(
            "epochs and batch must be at least 1".into(),
        ));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut net = Net::init(cfg.arch.clone(), &mut rng);
    let np = net.params.len();
    let mut adam = Adam {
        m: vec![0.0; np],
        v: vec![0.0; np],
        t: 0,
    };
    let threads = cfg.threads.max(1);
    let mut workers: Vec<Worker> = (0..threads).map(|_| Worker::new(&net)).collect();
    let first = epoch_samples(cfg, mnist, 0);
    let steps_per_epoch = first.len().div_ceil(cfg.batch);
    let total_steps = (steps_per_epoch * cfg.epochs).max(1);
    let mut step = 0usize;
    let mut samples = Some(first);
    for epoch in 0..cfg.epochs {
        let data = samples
            .take()
            .unwrap_or_else(|| epoch_samples(cfg, mnist, epoch));
        let (mut loss_sum, mut correct) = (0f64, 0usize);
        for batch in data.chunks(cfg.batch) {
            // the filters are turned once per mini-batch, shared by the threads
            let rot = net.rotated();
            let per = batch.len().div_ceil(threads);
            std::thread::scope(|scope| {
                for (chunk, w) in batch.chunks(per).zip(workers.iter_mut()) {
                    let (net, rot) = (&net, &rot);
                    scope.spawn(move || {
                        for (img, label) in chunk {
                            let logits = net.forward_with(rot, img, &mut w.cache);
                            let best = (0..logits.len())
                                .max_by(|&a, &b| logits[a].total_cmp(&logits[b]))
                                .unwrap_or(0);
                            w.correct += usize::from(best == *label);
                            let (l, dl) = cross_entropy(&logits, *label);
                            w.loss += l as f64;
                            net.backward_with(rot, &mut w.cache, &dl, &mut w.grad, &mut w.grad_rot);
                        }
                    });
                }
            });
            // sum in thread order (deterministic for a given thread count), then turn back once
            let mut grad = vec![0f32; np];
            let mut grad_rot = net.rotated_zeros();
            for w in &mut workers {
                for (a, b) in grad.iter_mut().zip(&w.grad) {
                    *a += b;
                }
                for (a, b) in grad_rot.lift.iter_mut().zip(&w.grad_rot.lift) {
                    *a += b;
                }
                for (ga, gb) in grad_rot.group.iter_mut().zip(&w.grad_rot.group) {
                    for (a, b) in ga.iter_mut().zip(gb) {
                        *a += b;
                    }
                }
                loss_sum += w.loss;
                correct += w.correct;
                w.reset();
            }
            net.unrotate_grad(&grad_rot, &mut grad);
            let scale = 1.0 / batch.len() as f32;
            grad.iter_mut().for_each(|g| *g *= scale);
            let progress = step as f32 / total_steps as f32;
            let lr = cfg.learning_rate
                * (0.05 + 0.95 * 0.5 * (1.0 + (std::f32::consts::PI * progress).cos()));
            adam.step(&mut net.params, &grad, lr);
            step += 1;
        }
        on_epoch(&EpochReport {
            epoch: epoch + 1,
            samples: data.len(),
            mean_loss: (loss_sum / data.len().max(1) as f64) as f32,
            train_accuracy: correct as f32 / data.len().max(1) as f32,
        });
    }
    Ok(net)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_mnist_digit_in_the_principal_frame_has_its_major_axis_vertical() {
        // a slanted bar: its axis is well defined
        let mut pixels = vec![0f32; 784];
        for i in 4..24 {
            for w in 0..3 {
                pixels[i * 28 + 8 + i / 2 + w] = 1.0;
            }
        }
        let d = Digit { label: 1, pixels };
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for _ in 0..5 {
            let img = augment_mnist(
                &d,
                &Variation::training(),
                true,
                InkFrame::PrincipalAxis,
                &mut rng,
            );
            let ink = (0..784).map(|i| (f64::from(img[i]), (i % 28) as f64, -((i / 28) as f64)));
            let a = major_axis(ink).unwrap();
            assert!(
                (a.abs() - std::f64::consts::FRAC_PI_2).abs() < 0.05,
                "axis at {a} rad"
            );
        }
    }

    #[test]
    fn a_short_training_lowers_the_loss_and_is_reproducible() {
        let arch = Arch {
            n_theta: 4,
            theta_support: 3,
            lift_kernel: 3,
            lift_channels: 3,
            group_layers: vec![(4, 3), (6, 3)],
            classes: 19,
            head: crate::recognize::net::Head::MaxLogit,
            ink_frame: InkFrame::PrincipalAxis,
        };
        let mut cfg = TrainConfig::new(arch);
        cfg.epochs = 3;
        cfg.synth_letters_per_class = 6;
        cfg.synth_digits_per_class = 6;
        cfg.batch = 16;
        cfg.learning_rate = 1e-2;
        let mut losses = Vec::new();
        let a = train(&cfg, &[], &mut |r| losses.push(r.mean_loss)).unwrap();
        assert!(losses[2] < losses[0], "loss did not fall: {losses:?}");
        let b = train(&cfg, &[], &mut |_| {}).unwrap();
        assert_eq!(a.params, b.params, "same seed, same weights");
    }
}
