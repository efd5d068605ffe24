//! The rotation-invariant group CNN of 000 ("Touch recognition with group-equivariant deep
//! learning", after Bekkers et al., ref. 45): a lifting layer that correlates the image with
//! N_θ rotated copies of each filter (ℝ² → SE(2) = ℝ² × S¹), group convolutions over (x, y, θ)
//! whose filters are rotated in space and shifted cyclically in θ, global average pooling over
//! space, and a final projection that keeps, per feature, the best orientation (max over θ).
//! With N_θ = 1 the same code is an ordinary CNN, used as the baseline.
//!
//! Layout of a feature map: [θ][channel][row][col], f32. Input 28 × 28, lifting with "same"
//! padding, 2 × 2 max pooling after the lifting and after every group layer but the last.

use serde::{Deserialize, Serialize};

use super::gemm::{gemm_nn, gemm_nt, gemm_tn};
use crate::touch::IMAGE_SIDE;

/// Shape of a network.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arch {
    /// Number of orientations N_θ (1 = ordinary CNN).
    pub n_theta: usize,
    /// Orientations each group filter spans (≤ N_θ; N_θ = full support).
    pub theta_support: usize,
    /// Lifting layer: kernel side and output channels.
    pub lift_kernel: usize,
    pub lift_channels: usize,
    /// Group layers: (output channels, kernel side) each.
    pub group_layers: Vec<(usize, usize)>,
    /// Number of classes.
    pub classes: usize,
}

impl Arch {
    /// The rotation-invariant network used for recognition.
    pub fn gcnn(classes: usize) -> Self {
        Self {
            n_theta: 8,
            theta_support: 3,
            lift_kernel: 5,
            lift_channels: 8,
            group_layers: vec![(12, 3), (16, 3)],
            classes,
        }
    }
    /// An ordinary CNN with about as many parameters.
    pub fn plain_cnn(classes: usize) -> Self {
        Self {
            n_theta: 1,
            theta_support: 1,
            lift_kernel: 5,
            lift_channels: 12,
            group_layers: vec![(24, 3), (40, 3)],
            classes,
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        if self.n_theta == 0 || self.theta_support == 0 || self.theta_support > self.n_theta {
            return Err(format!(
                "theta_support {} must be in 1..={}",
                self.theta_support, self.n_theta
            ));
        }
        if self.lift_kernel % 2 == 0 || self.group_layers.iter().any(|&(_, k)| k % 2 == 0) {
            return Err("kernel sides must be odd".into());
        }
        if self.group_layers.is_empty()
            || self.group_layers.len() > 2
            || self.classes == 0
            || self.lift_channels == 0
        {
            return Err("need 1 or 2 group layers, ≥ 1 class and ≥ 1 channel".into());
        }
        Ok(())
    }

    fn side_after(&self, layer: usize) -> usize {
        // lifting output pooled once; every group layer but the last pooled again
        let mut s = IMAGE_SIDE / 2;
        for l in 0..layer {
            if l + 1 < self.group_layers.len() {
                s /= 2;
            }
        }
        s
    }

    /// Parameter tensors: (name, shape), in order.
    pub fn tensors(&self) -> Vec<(String, Vec<usize>)> {
        let k = self.lift_kernel;
        let mut v = vec![
            ("lift.weight".to_string(), vec![self.lift_channels, 1, k, k]),
            ("lift.bias".to_string(), vec![self.lift_channels]),
        ];
        let mut c_in = self.lift_channels;
        for (l, &(c, k)) in self.group_layers.iter().enumerate() {
            v.push((
                format!("group{l}.weight"),
                vec![c, self.theta_support, c_in, k, k],
            ));
            v.push((format!("group{l}.bias"), vec![c]));
            c_in = c;
        }
        v.push(("fc.weight".to_string(), vec![self.classes, c_in]));
        v.push(("fc.bias".to_string(), vec![self.classes]));
        v
    }

    pub fn param_count(&self) -> usize {
        self.tensors()
            .iter()
            .map(|(_, s)| s.iter().product::<usize>())
            .sum()
    }

    /// Multiply–accumulate operations of one forward pass.
    pub fn forward_macs(&self) -> usize {
        let n = self.n_theta;
        let k = self.lift_kernel;
        let mut macs = IMAGE_SIDE * IMAGE_SIDE * k * k * self.lift_channels * n;
        let mut c_in = self.lift_channels;
        for (l, &(c, k)) in self.group_layers.iter().enumerate() {
            let s = self.side_after(l);
            macs += s * s * n * self.theta_support * c * c_in * k * k;
            c_in = c;
        }
        macs
    }
}

/// Bilinear rotation of a k × k kernel by `angle` (counter-clockwise, image y down): for each
/// output tap the source taps and weights. Rotations by multiples of 90° are exact permutations.
fn rotation_taps(k: usize, angle: f64) -> Vec<Vec<(usize, f32)>> {
    let c = (k as f64 - 1.0) / 2.0;
    let (s, co) = angle.sin_cos();
    let snap = |v: f64| {
        if (v - v.round()).abs() < 1e-9 {
            v.round()
        } else {
            v
        }
    };
    let mut taps = Vec::with_capacity(k * k);
    for y in 0..k {
        for x in 0..k {
            // source position = R(−angle) · (x, y) in a y-down frame
            let (dx, dy) = (x as f64 - c, y as f64 - c);
            let sx = snap(co * dx - s * dy + c);
            let sy = snap(s * dx + co * dy + c);
            let (x0, y0) = (sx.floor(), sy.floor());
            let (fx, fy) = (sx - x0, sy - y0);
            let mut t = Vec::new();
            for (yy, wy) in [(y0, 1.0 - fy), (y0 + 1.0, fy)] {
                for (xx, wx) in [(x0, 1.0 - fx), (x0 + 1.0, fx)] {
                    let w = wx * wy;
                    if w > 1e-12 && xx >= 0.0 && yy >= 0.0 && (xx as usize) < k && (yy as usize) < k
                    {
                        t.push((yy as usize * k + xx as usize, w as f32));
                    }
                }
            }
            taps.push(t);
        }
    }
    taps
}

fn rotate_kernel(taps: &[Vec<(usize, f32)>], src: &[f32], dst: &mut [f32]) {
    for (d, t) in dst.iter_mut().zip(taps) {
        *d = t.iter().map(|&(i, w)| w * src[i]).sum();
    }
}

fn rotate_kernel_back(taps: &[Vec<(usize, f32)>], grad_dst: &[f32], grad_src: &mut [f32]) {
    for (g, t) in grad_dst.iter().zip(taps) {
        for &(i, w) in t {
            grad_src[i] += w * g;
        }
    }
}

/// im2col with "same" padding: `img` is [c][s][s]; `cols` becomes [c·k²][s·s].
fn im2col(img: &[f32], c: usize, s: usize, k: usize, cols: &mut [f32]) {
    let p = k / 2;
    let hw = s * s;
    for ch in 0..c {
        for ky in 0..k {
            for kx in 0..k {
                let row = &mut cols[((ch * k + ky) * k + kx) * hw..][..hw];
                for y in 0..s {
                    let sy = y as isize + ky as isize - p as isize;
                    let dst = &mut row[y * s..(y + 1) * s];
                    if sy < 0 || sy >= s as isize {
                        dst.fill(0.0);
                        continue;
                    }
                    let src = &img[(ch * s + sy as usize) * s..][..s];
                    for (x, d) in dst.iter_mut().enumerate() {
                        let sx = x as isize + kx as isize - p as isize;
                        *d = if sx >= 0 && sx < s as isize {
                            src[sx as usize]
                        } else {
                            0.0
                        };
                    }
                }
            }
        }
    }
}

/// The adjoint of [`im2col`]: accumulate column gradients back into an image gradient.
fn col2im(cols: &[f32], c: usize, s: usize, k: usize, img: &mut [f32]) {
    let p = k / 2;
    let hw = s * s;
    for ch in 0..c {
        for ky in 0..k {
            for kx in 0..k {
                let row = &cols[((ch * k + ky) * k + kx) * hw..][..hw];
                for y in 0..s {
                    let sy = y as isize + ky as isize - p as isize;
                    if sy < 0 || sy >= s as isize {
                        continue;
                    }
                    let dst = &mut img[(ch * s + sy as usize) * s..][..s];
                    for x in 0..s {
                        let sx = x as isize + kx as isize - p as isize;
                        if sx >= 0 && sx < s as isize {
                            dst[sx as usize] += row[y * s + x];
                        }
                    }
                }
            }
        }
    }
}

/// 2 × 2 max pooling of `maps` maps of side `s`; returns pooled values and argmax indices.
fn max_pool(x: &[f32], maps: usize, s: usize) -> (Vec<f32>, Vec<u32>) {
    let h = s / 2;
    let mut out = vec![0f32; maps * h * h];
    let mut arg = vec![0u32; maps * h * h];
    for m in 0..maps {
        for y in 0..h {
            for xx in 0..h {
                let mut best = (f32::NEG_INFINITY, 0usize);
                for (dy, dx) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    let i = m * s * s + (2 * y + dy) * s + 2 * xx + dx;
                    if x[i] > best.0 {
                        best = (x[i], i);
                    }
                }
                let o = m * h * h + y * h + xx;
                out[o] = best.0;
                arg[o] = best.1 as u32;
            }
        }
    }
    (out, arg)
}

/// A network: its shape, its parameters (one flat vector in the order of [`Arch::tensors`]) and
/// the precomputed filter rotations.
#[derive(Debug, Clone)]
pub struct Net {
    pub arch: Arch,
    pub params: Vec<f32>,
    lift_taps: Vec<Vec<Vec<(usize, f32)>>>,
    group_taps: Vec<Vec<Vec<Vec<(usize, f32)>>>>,
}

/// What the forward pass keeps for the backward pass.
#[derive(Debug, Clone, Default)]
pub struct Cache {
    lift_cols: Vec<f32>,
    lift_pre: Vec<f32>,
    lift_arg: Vec<u32>,
    layer_in_cols: Vec<Vec<f32>>,
    layer_out: Vec<Vec<f32>>,
    layer_arg: Vec<Vec<u32>>,
    rotated: Vec<Vec<f32>>,
    pooled: Vec<f32>,
    best_theta: Vec<u32>,
    features: Vec<f32>,
}

impl Net {
    /// A network with zero parameters (fill them from a file or with [`Net::init`]).
    pub fn zeros(arch: Arch) -> Self {
        let n = arch.param_count();
        let angle = |r: usize| 2.0 * std::f64::consts::PI * r as f64 / arch.n_theta as f64;
        let lift_taps = (0..arch.n_theta)
            .map(|r| rotation_taps(arch.lift_kernel, angle(r)))
            .collect();
        let group_taps = arch
            .group_layers
            .iter()
            .map(|&(_, k)| {
                (0..arch.n_theta)
                    .map(|r| rotation_taps(k, angle(r)))
                    .collect()
            })
            .collect();
        Self {
            arch,
            params: vec![0.0; n],
            lift_taps,
            group_taps,
        }
    }

    /// He-normal initial weights, zero biases, from `rng`.
    pub fn init(arch: Arch, rng: &mut impl rand::Rng) -> Self {
        use rand_distr::{Distribution, Normal};
        let mut net = Self::zeros(arch);
        let mut off = 0;
        for (name, shape) in net.arch.tensors() {
            let len: usize = shape.iter().product();
            if name.ends_with("weight") {
                let fan_in: usize = shape[1..].iter().product();
                let std = (2.0 / fan_in as f64).sqrt();
                let normal =
                    Normal::new(0.0, std).unwrap_or_else(|_| Normal::new(0.0, 0.1).expect("valid"));
                for p in &mut net.params[off..off + len] {
                    *p = normal.sample(rng) as f32;
                }
            }
            off += len;
        }
        net
    }

    /// Offsets of the parameter tensors in `params`.
    pub fn offsets(&self) -> Vec<(usize, usize)> {
        let mut off = 0;
        self.arch
            .tensors()
            .iter()
            .map(|(_, s)| {
                let len: usize = s.iter().product();
                off += len;
                (off - len, len)
            })
            .collect()
    }

    /// Class scores (logits) of a 28 × 28 image with values in 0…1.
    pub fn logits(&self, image: &[f32]) -> Vec<f32> {
        let mut cache = Cache::default();
        self.forward(image, &mut cache)
    }

    /// Forward pass, filling `cache`.
    pub fn forward(&self, image: &[f32], cache: &mut Cache) -> Vec<f32> {
        let a = &self.arch;
        let n = a.n_theta;
        let offs = self.offsets();
        let s0 = IMAGE_SIDE;
        let hw0 = s0 * s0;
        // lifting: rotated filters stacked as [θ][c][k²]
        let k = a.lift_kernel;
        let kk = k * k;
        let (wo, _) = offs[0];
        let (bo, _) = offs[1];
        let c1 = a.lift_channels;
        let mut rot = vec![0f32; n * c1 * kk];
        for r in 0..n {
            for c in 0..c1 {
                rotate_kernel(
                    &self.lift_taps[r],
                    &self.params[wo + c * kk..][..kk],
                    &mut rot[(r * c1 + c) * kk..][..kk],
                );
            }
        }
        cache.lift_cols.resize(kk * hw0, 0.0);
        im2col(image, 1, s0, k, &mut cache.lift_cols);
        let mut pre = vec![0f32; n * c1 * hw0];
        for r in 0..n {
            for c in 0..c1 {
                pre[(r * c1 + c) * hw0..][..hw0].fill(self.params[bo + c]);
            }
        }
        gemm_nn(n * c1, kk, hw0, &rot, &cache.lift_cols, &mut pre);
        pre.iter_mut().for_each(|v| *v = v.max(0.0));
        let (mut x, arg) = max_pool(&pre, n * c1, s0);
        cache.lift_pre = pre;
        cache.lift_arg = arg;
        cache.rotated = vec![rot];
        cache.layer_in_cols.clear();
        cache.layer_out.clear();
        cache.layer_arg.clear();
        // group layers
        let mut c_in = c1;
        let mut s = s0 / 2;
        let nl = a.group_layers.len();
        for (l, &(c_out, k)) in a.group_layers.iter().enumerate() {
            let kk = k * k;
            let hw = s * s;
            let t = a.theta_support;
            let (wo, _) = offs[2 + 2 * l];
            let (bo, _) = offs[3 + 2 * l];
            let block = c_in * kk; // columns of one input orientation
            // rotated weights [θo][dθ][c_out][c_in·k²]
            let mut rot = vec![0f32; n * t * c_out * block];
            for r in 0..n {
                for co in 0..c_out {
                    for d in 0..t {
                        for ci in 0..c_in {
                            let src = &self.params[wo + ((co * t + d) * c_in + ci) * kk..][..kk];
                            let dst =
                                &mut rot[((r * t + d) * c_out + co) * block + ci * kk..][..kk];
                            rotate_kernel(&self.group_taps[l][r], src, dst);
                        }
                    }
                }
            }
            let mut cols = vec![0f32; n * block * hw];
            for r in 0..n {
                im2col(
                    &x[r * c_in * hw..][..c_in * hw],
                    c_in,
                    s,
                    k,
                    &mut cols[r * block * hw..][..block * hw],
                );
            }
            let mut out = vec![0f32; n * c_out * hw];
            for r in 0..n {
                let o = &mut out[r * c_out * hw..][..c_out * hw];
                for co in 0..c_out {
                    o[co * hw..][..hw].fill(self.params[bo + co]);
                }
                for d in 0..t {
                    let ri = (r + d + n - t / 2) % n;
                    gemm_nn(
                        c_out,
                        block,
                        hw,
                        &rot[(r * t + d) * c_out * block..][..c_out * block],
                        &cols[ri * block * hw..][..block * hw],
                        o,
                    );
                }
            }
            out.iter_mut().for_each(|v| *v = v.max(0.0));
            cache.rotated.push(rot);
            cache.layer_in_cols.push(cols);
            if l + 1 < nl {
                let (p, arg) = max_pool(&out, n * c_out, s);
                cache.layer_out.push(out);
                cache.layer_arg.push(arg);
                x = p;
                s /= 2;
            } else {
                cache.layer_out.push(out.clone());
                cache.layer_arg.push(Vec::new());
                x = out;
            }
            c_in = c_out;
        }
        // global average over space, then the best orientation per feature
        let hw = s * s;
        let mut pooled = vec![0f32; n * c_in];
        for (i, p) in pooled.iter_mut().enumerate() {
            *p = x[i * hw..(i + 1) * hw].iter().sum::<f32>() / hw as f32;
        }
        let mut feat = vec![f32::NEG_INFINITY; c_in];
        let mut best = vec![0u32; c_in];
        for r in 0..n {
            for c in 0..c_in {
                if pooled[r * c_in + c] > feat[c] {
                    feat[c] = pooled[r * c_in + c];
                    best[c] = r as u32;
                }
            }
        }
        let (fw, _) = offs[2 + 2 * nl];
        let (fb, _) = offs[3 + 2 * nl];
        let logits = (0..a.classes)
            .map(|j| {
                self.params[fb + j]
                    + (0..c_in)
                        .map(|c| self.params[fw + j * c_in + c] * feat[c])
                        .sum::<f32>()
            })
            .collect();
        cache.pooled = pooled;
        cache.best_theta = best;
        cache.features = feat;
        logits
    }

    /// Backward pass: add ∂loss/∂params to `grad` given ∂loss/∂logits.
    pub fn backward(&self, cache: &Cache, dlogits: &[f32], grad: &mut [f32]) {
        let a = &self.arch;
        let n = a.n_theta;
        let offs = self.offsets();
        let nl = a.group_layers.len();
        let c_last = a.group_layers[nl - 1].0;
        let (fw, _) = offs[2 + 2 * nl];
        let (fb, _) = offs[3 + 2 * nl];
        let mut dfeat = vec![0f32; c_last];
        for (j, &g) in dlogits.iter().enumerate() {
            grad[fb + j] += g;
            for c in 0..c_last {
                grad[fw + j * c_last + c] += g * cache.features[c];
                dfeat[c] += g * self.params[fw + j * c_last + c];
            }
        }
        // sizes per layer
        let mut sides = vec![IMAGE_SIDE / 2];
        for l in 0..nl {
            let s = sides[l];
            sides.push(if l + 1 < nl { s / 2 } else { s });
        }
        let s_last = sides[nl - 1];
        let hw = s_last * s_last;
        // gradient at the output of the last layer (post-ReLU)
        let mut dx = vec![0f32; n * c_last * hw];
        for c in 0..c_last {
            let r = cache.best_theta[c] as usize;
            let g = dfeat[c] / hw as f32;
            if cache.pooled[r * c_last + c] > 0.0 || g != 0.0 {
                dx[(r * c_last + c) * hw..][..hw].fill(g);
            }
        }
        for l in (0..nl).rev() {
            let (c_out, k) = a.group_layers[l];
            let c_in = if l == 0 {
                a.lift_channels
            } else {
                a.group_layers[l - 1].0
            };
            let s = sides[l];
            let hw = s * s;
            let kk = k * k;
            let t = a.theta_support;
            let block = c_in * kk;
            // dx is the gradient w.r.t. this layer's post-ReLU output: apply the ReLU mask
            let mut dpre = dx;
            for (g, o) in dpre.iter_mut().zip(&cache.layer_out[l]) {
                if *o <= 0.0 {
                    *g = 0.0;
                }
            }
            let (wo, _) = offs[2 + 2 * l];
            let (bo, _) = offs[3 + 2 * l];
            let rot = &cache.rotated[l + 1];
            let cols = &cache.layer_in_cols[l];
            let mut drot = vec![0f32; rot.len()];
            let mut dcols = vec![0f32; cols.len()];
            for r in 0..n {
                let g = &dpre[r * c_out * hw..][..c_out * hw];
                for co in 0..c_out {
                    grad[bo + co] += g[co * hw..][..hw].iter().sum::<f32>();
                }
                for d in 0..t {
                    let ri = (r + d + n - t / 2) % n;
                    let wi = (r * t + d) * c_out * block;
                    gemm_nt(
                        c_out,
                        block,
                        hw,
                        g,
                        &cols[ri * block * hw..][..block * hw],
                        &mut drot[wi..][..c_out * block],
                    );
                    gemm_tn(
                        block,
                        hw,
                        c_out,
                        &rot[wi..][..c_out * block],
                        g,
                        &mut dcols[ri * block * hw..][..block * hw],
                    );
                }
            }
            for r in 0..n {
                for co in 0..c_out {
                    for d in 0..t {
                        for ci in 0..c_in {
                            let gsrc = &drot[((r * t + d) * c_out + co) * block + ci * kk..][..kk];
                            let dst = &mut grad[wo + ((co * t + d) * c_in + ci) * kk..][..kk];
                            rotate_kernel_back(&self.group_taps[l][r], gsrc, dst);
                        }
                    }
                }
            }
            // gradient w.r.t. this layer's input (pooled output of the layer below)
            let mut din = vec![0f32; n * c_in * hw];
            for r in 0..n {
                col2im(
                    &dcols[r * block * hw..][..block * hw],
                    c_in,
                    s,
                    k,
                    &mut din[r * c_in * hw..][..c_in * hw],
                );
            }
            // un-pool into the layer below
            let (below_len, arg) = if l == 0 {
                (
                    n * a.lift_channels * IMAGE_SIDE * IMAGE_SIDE,
                    &cache.lift_arg,
                )
            } else {
                (cache.layer_out[l - 1].len(), &cache.layer_arg[l - 1])
            };
            let mut up = vec![0f32; below_len];
            for (g, &i) in din.iter().zip(arg.iter()) {
                up[i as usize] += g;
            }
            dx = up;
        }
        // lifting layer: dx is w.r.t. its post-ReLU output [θ][c][28²]
        let c1 = a.lift_channels;
        let k = a.lift_kernel;
        let kk = k * k;
        let hw0 = IMAGE_SIDE * IMAGE_SIDE;
        for (g, o) in dx.iter_mut().zip(&cache.lift_pre) {
            if *o <= 0.0 {
                *g = 0.0;
            }
        }
        let (wo, _) = offs[0];
        let (bo, _) = offs[1];
        for r in 0..n {
            for c in 0..c1 {
                grad[bo + c] += dx[(r * c1 + c) * hw0..][..hw0].iter().sum::<f32>();
            }
        }
        let mut drot = vec![0f32; n * c1 * kk];
        gemm_nt(n * c1, kk, hw0, &dx, &cache.lift_cols, &mut drot);
        for r in 0..n {
            for c in 0..c1 {
                rotate_kernel_back(
                    &self.lift_taps[r],
                    &drot[(r * c1 + c) * kk..][..kk],
                    &mut grad[wo + c * kk..][..kk],
                );
            }
        }
    }
}

/// Softmax of logits.
pub fn softmax(logits: &[f32]) -> Vec<f32> {
    let m = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let e: Vec<f32> = logits.iter().map(|v| (v - m).exp()).collect();
    let s: f32 = e.iter().sum();
    e.iter().map(|v| v / s).collect()
}

/// Cross-entropy loss and its gradient w.r.t. the logits.
pub fn cross_entropy(logits: &[f32], label: usize) -> (f32, Vec<f32>) {
    let mut p = softmax(logits);
    let loss = -(p[label].max(1e-12)).ln();
    p[label] -= 1.0;
    (loss, p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn tiny(n_theta: usize, t: usize) -> Arch {
        Arch {
            n_theta,
            theta_support: t,
            lift_kernel: 3,
            lift_channels: 2,
            group_layers: vec![(3, 3), (2, 3)],
            classes: 3,
        }
    }

    fn image(seed: u64) -> Vec<f32> {
        use rand::Rng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut img = vec![0f32; 28 * 28];
        for y in 6..22 {
            for x in 8..20 {
                img[y * 28 + x] = rng.random_range(0.0..1.0);
            }
        }
        img
    }

    fn rot90(img: &[f32]) -> Vec<f32> {
        // counter-clockwise on screen: new(y, x) = old(x, 27 − y)
        let mut out = vec![0f32; 28 * 28];
        for y in 0..28 {
            for x in 0..28 {
                out[y * 28 + x] = img[x * 28 + (27 - y)];
            }
        }
        out
    }

    #[test]
    fn output_is_invariant_to_quarter_turns() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let net = Net::init(Arch::gcnn(5), &mut rng);
        let img = image(2);
        let a = net.logits(&img);
        let mut r = img.clone();
        for _ in 0..3 {
            r = rot90(&r);
            let b = net.logits(&r);
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() < 1e-4 * (1.0 + x.abs()), "{a:?} vs {b:?}");
            }
        }
        // the ordinary CNN is not invariant: a real check that the test can fail
        let plain = Net::init(Arch::plain_cnn(5), &mut rng);
        let (a, b) = (plain.logits(&img), plain.logits(&rot90(&img)));
        assert!(
            a.iter().zip(&b).any(|(x, y)| (x - y).abs() > 1e-3),
            "{a:?} vs {b:?}"
        );
    }

    #[test]
    fn lifting_layer_is_equivariant_to_quarter_turns() {
        // rotating the input rotates every orientation map and shifts θ by N_θ / 4
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let arch = Arch {
            n_theta: 8,
            theta_support: 3,
            lift_kernel: 5,
            lift_channels: 2,
            group_layers: vec![(2, 3)],
            classes: 2,
        };
        let net = Net::init(arch, &mut rng);
        let img = image(6);
        let mut c0 = Cache::default();
        let mut c1 = Cache::default();
        net.forward(&img, &mut c0);
        net.forward(&rot90(&img), &mut c1);
        let hw = 28 * 28;
        for r in 0..8 {
            for c in 0..2 {
                let m0 = &c0.lift_pre[((r * 2) + c) * hw..][..hw];
                let m1 = &c1.lift_pre[((((r + 2) % 8) * 2) + c) * hw..][..hw];
                let m0r = rot90(m0);
                for (x, y) in m0r.iter().zip(m1) {
                    assert!((x - y).abs() < 1e-5, "θ {r} channel {c}: {x} vs {y}");
                }
            }
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        for (n, t) in [(4, 3), (1, 1)] {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
            let mut net = Net::init(tiny(n, t), &mut rng);
            // small positive biases keep most ReLUs away from their kink
            let offs = net.offsets();
            for &(o, len) in offs.iter().skip(1).step_by(2) {
                net.params[o..o + len].iter_mut().for_each(|b| *b = 0.05);
            }
            let img = image(8);
            let label = 1;
            let mut cache = Cache::default();
            let logits = net.forward(&img, &mut cache);
            let (_, dl) = cross_entropy(&logits, label);
            let mut grad = vec![0f32; net.params.len()];
            net.backward(&cache, &dl, &mut grad);
            let loss_at = |net: &Net| cross_entropy(&net.logits(&img), label).0 as f64;
            let mut checked = 0;
            let mut bad = Vec::new();
            for i in (0..net.params.len()).step_by(3) {
                let h = 1e-2f32;
                let mut plus = net.clone();
                plus.params[i] += h;
                let mut minus = net.clone();
                minus.params[i] -= h;
                let num = (loss_at(&plus) - loss_at(&minus)) / (2.0 * h as f64);
                let ana = grad[i] as f64;
                if (num - ana).abs() > 2e-3 + 0.05 * num.abs().max(ana.abs()) {
                    bad.push((i, num, ana));
                }
                checked += 1;
            }
            assert!(
                bad.len() * 20 <= checked,
                "N_θ {n}: {} of {checked} gradients off: {:?}",
                bad.len(),
                &bad[..bad.len().min(8)]
            );
        }
    }
}
