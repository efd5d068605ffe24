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
use super::ink_frame::InkFrame;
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
    /// How the head becomes invariant (files without the field: [`Head::MaxFeature`]).
    #[serde(default)]
    pub head: Head,
    /// The frame the ink is turned into before rasterizing: part of what the network was trained
    /// on, so the recognizer takes it from here (files without the field: as written).
    #[serde(default, skip_serializing_if = "is_as_written")]
    pub ink_frame: InkFrame,
}

fn is_as_written(f: &InkFrame) -> bool {
    *f == InkFrame::AsWritten
}

/// The final projection over orientations (000: "a final projection that takes the best
/// orientation"). Both are invariant to the rotations of the group.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Head {
    /// Every feature takes its own best orientation, then one linear layer: relative orientations
    /// between features are lost (an H turned by 22° has two "legs at 22°" like an A).
    #[default]
    MaxFeature,
    /// The linear layer is applied at every orientation and every class takes its best one: the
    /// evidence for a class comes from one consistent frame.
    MaxLogit,
}

impl Arch {
    /// The rotation-invariant network used for recognition.
    pub fn gcnn(classes: usize) -> Self {
        Self {
            n_theta: 8,
            theta_support: 3,
            lift_kernel: 5,
            lift_channels: 8,
            group_layers: vec![(12, 3), (16, 3), (24, 3)],
            classes,
            head: Head::MaxLogit,
            ink_frame: InkFrame::PrincipalAxis,
        }
    }
    /// An ordinary CNN with about as many parameters.
    pub fn plain_cnn(classes: usize) -> Self {
        Self {
            n_theta: 1,
            theta_support: 1,
            lift_kernel: 5,
            lift_channels: 12,
            group_layers: vec![(24, 3), (32, 3), (32, 3)],
            classes,
            head: Head::MaxFeature,
            ink_frame: InkFrame::PrincipalAxis,
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        if self.n_theta == 0 || self.theta_support == 0 || self.theta_support > self.n_theta {
            return Err(format!(
                "theta_support {} must be in 1..={}",
                self.theta_support, self.n_theta
            ));
        }
        if self.lift_kernel.is_multiple_of(2) || self.group_layers.iter().any(|&(_, k)| k % 2 == 0)
        {
            return Err("kernel sides must be odd".into());
        }
        if self.group_layers.is_empty()
            || self.group_layers.len() > 3
            || self.classes == 0
            || self.lift_channels == 0
        {
            return Err("need 1 to 3 group layers, ≥ 1 class and ≥ 1 channel".into());
        }
        Ok(())
    }

    /// Whether group layer `l`, working on maps of side `s`, is followed by a 2 × 2 max pool:
    /// every layer but the last, as long as the maps stay at least 7 × 7 (so a third layer works
    /// on 7 × 7 maps like the second, widening the receptive field without losing resolution).
    fn pooled_after(&self, l: usize, s: usize) -> bool {
        l + 1 < self.group_layers.len() && s / 2 >= 7
    }

    /// Side of the input maps of group layer `layer` (the lifting output is pooled once).
    fn side_after(&self, layer: usize) -> usize {
        let mut s = IMAGE_SIDE / 2;
        for l in 0..layer {
            if self.pooled_after(l, s) {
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
    let eighths = angle / std::f64::consts::FRAC_PI_4;
    if k % 2 == 1 && (eighths - eighths.round()).abs() < 1e-9 {
        return ring_shift_taps(k, eighths.round() as i64);
    }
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

/// Rotation of an odd k × k kernel by `eighths` × 45° as a permutation: each square ring of taps
/// (radius r, 8r taps) is shifted cyclically by r taps per 45°. Multiples of 90° are the exact
/// rotations (same permutation as [`rotation_taps`] gives); at odd multiples of 45° the kernel is
/// moved, not blurred — bilinear interpolation at 45° smears a 3 × 3 kernel over its centre and
/// clips its corners, so upright-trained filters at 45° would not match the ones at 0°.
fn ring_shift_taps(k: usize, eighths: i64) -> Vec<Vec<(usize, f32)>> {
    let c = (k / 2) as i64;
    let ring = |r: i64| -> Vec<(i64, i64)> {
        // clockwise in the y-down frame, from the top-left corner
        let mut v = Vec::with_capacity(8 * r as usize);
        v.extend((-r..r).map(|x| (x, -r)));
        v.extend((-r..r).map(|y| (r, y)));
        v.extend((-r + 1..=r).rev().map(|x| (x, r)));
        v.extend((-r + 1..=r).rev().map(|y| (-r, y)));
        v
    };
    let idx = |(x, y): (i64, i64)| ((y + c) * k as i64 + (x + c)) as usize;
    let mut taps = vec![Vec::new(); k * k];
    taps[idx((0, 0))] = vec![(idx((0, 0)), 1.0)];
    for r in 1..=c {
        let pts = ring(r);
        let len = pts.len() as i64;
        for (i, &p) in pts.iter().enumerate() {
            let src = pts[(i as i64 + r * eighths).rem_euclid(len) as usize];
            taps[idx(p)] = vec![(idx(src), 1.0)];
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

/// 2 × 2 max pooling of `maps` maps of side `s` into `out`, with the argmax indices in `arg`.
fn max_pool(x: &[f32], maps: usize, s: usize, out: &mut Vec<f32>, arg: &mut Vec<u32>) {
    let h = s / 2;
    out.resize(maps * h * h, 0.0);
    arg.resize(maps * h * h, 0);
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
}

/// A network: its shape, its parameters (one flat vector in the order of [`Arch::tensors`]) and
/// the precomputed filter rotations.
#[derive(Debug, Clone)]
pub struct Net {
    pub arch: Arch,
    pub params: Vec<f32>,
    lift_taps: Vec<Taps>,
    group_taps: Vec<Vec<Taps>>,
}

/// For each output tap of a rotated kernel, its source taps and weights.
type Taps = Vec<Vec<(usize, f32)>>;

/// The filters of a network turned to all N_θ orientations, laid out as the matrices the
/// convolutions multiply with. Rotating costs as much as a sizeable part of a forward pass, so it
/// is done once per set of parameters — once per mini-batch in training, once per loaded network
/// in inference — not once per image. The same shape holds the gradient with respect to the
/// rotated filters, which is turned back ([`Net::unrotate_grad`]) once per mini-batch too: the
/// back-rotation is linear, so summing first and turning back once gives the same gradient.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rotated {
    /// Lifting filters: [θ][channel][k²].
    pub lift: Vec<f32>,
    /// Group filters of layer l: [θ_out][c_out][dθ][c_in][k²]; row (θ_out, c_out) of this matrix
    /// multiplies the im2col columns of the input orientations θ_out − ⌊t/2⌋ … θ_out + ⌊t/2⌋.
    pub group: Vec<Vec<f32>>,
}

/// What the forward pass keeps for the backward pass, and the scratch space of both; reusing one
/// `Cache` for many images allocates nothing after the first.
#[derive(Debug, Clone, Default)]
pub struct Cache {
    lift_cols: Vec<f32>,
    lift_pre: Vec<f32>,
    lift_arg: Vec<u32>,
    /// im2col columns of each group layer's input, for N_θ + t − 1 orientations (cyclically
    /// extended so that the t input orientations of every output orientation are contiguous).
    layer_in_cols: Vec<Vec<f32>>,
    layer_out: Vec<Vec<f32>>,
    layer_arg: Vec<Vec<u32>>,
    pooled: Vec<f32>,
    best_theta: Vec<u32>,
    features: Vec<f32>,
    // scratch
    x: Vec<f32>,
    dx: Vec<f32>,
    dcols: Vec<f32>,
    din: Vec<f32>,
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

    /// Input channels of group layer `l`.
    fn c_in(&self, l: usize) -> usize {
        if l == 0 {
            self.arch.lift_channels
        } else {
            self.arch.group_layers[l - 1].0
        }
    }

    /// A zero [`Rotated`] of this network's shape (to accumulate gradients in).
    pub fn rotated_zeros(&self) -> Rotated {
        let a = &self.arch;
        let n = a.n_theta;
        Rotated {
            lift: vec![0.0; n * a.lift_channels * a.lift_kernel * a.lift_kernel],
            group: a
                .group_layers
                .iter()
                .enumerate()
                .map(|(l, &(c_out, k))| {
                    vec![0.0; n * c_out * a.theta_support * self.c_in(l) * k * k]
                })
                .collect(),
        }
    }

    /// The filters turned to every orientation (000's lifting and group filters, "Touch
    /// recognition with group-equivariant deep learning": the kernel for orientation θ_r is the
    /// base kernel rotated by θ_r = 2πr/N_θ; a group filter is also shifted cyclically in θ).
    pub fn rotated(&self) -> Rotated {
        let a = &self.arch;
        let n = a.n_theta;
        let offs = self.offsets();
        let mut rot = self.rotated_zeros();
        let kk = a.lift_kernel * a.lift_kernel;
        let c1 = a.lift_channels;
        let (wo, _) = offs[0];
        for r in 0..n {
            for c in 0..c1 {
                rotate_kernel(
                    &self.lift_taps[r],
                    &self.params[wo + c * kk..][..kk],
                    &mut rot.lift[(r * c1 + c) * kk..][..kk],
                );
            }
        }
        let t = a.theta_support;
        for (l, &(c_out, k)) in a.group_layers.iter().enumerate() {
            let kk = k * k;
            let c_in = self.c_in(l);
            let block = c_in * kk;
            let (wo, _) = offs[2 + 2 * l];
            let g = &mut rot.group[l];
            for r in 0..n {
                for co in 0..c_out {
                    for d in 0..t {
                        for ci in 0..c_in {
                            let src = &self.params[wo + ((co * t + d) * c_in + ci) * kk..][..kk];
                            let dst = &mut g[((r * c_out + co) * t + d) * block + ci * kk..][..kk];
                            rotate_kernel(&self.group_taps[l][r], src, dst);
                        }
                    }
                }
            }
        }
        rot
    }

    /// Add the gradient with respect to the rotated filters, turned back, to `grad` (the adjoint
    /// of [`Net::rotated`]).
    pub fn unrotate_grad(&self, grad_rot: &Rotated, grad: &mut [f32]) {
        let a = &self.arch;
        let n = a.n_theta;
        let offs = self.offsets();
        let kk = a.lift_kernel * a.lift_kernel;
        let c1 = a.lift_channels;
        let (wo, _) = offs[0];
        for r in 0..n {
            for c in 0..c1 {
                rotate_kernel_back(
                    &self.lift_taps[r],
                    &grad_rot.lift[(r * c1 + c) * kk..][..kk],
                    &mut grad[wo + c * kk..][..kk],
                );
            }
        }
        let t = a.theta_support;
        for (l, &(c_out, k)) in a.group_layers.iter().enumerate() {
            let kk = k * k;
            let c_in = self.c_in(l);
            let block = c_in * kk;
            let (wo, _) = offs[2 + 2 * l];
            let g = &grad_rot.group[l];
            for r in 0..n {
                for co in 0..c_out {
                    for d in 0..t {
                        for ci in 0..c_in {
                            let src = &g[((r * c_out + co) * t + d) * block + ci * kk..][..kk];
                            let dst = &mut grad[wo + ((co * t + d) * c_in + ci) * kk..][..kk];
                            rotate_kernel_back(&self.group_taps[l][r], src, dst);
                        }
                    }
                }
            }
        }
    }

    /// Class scores (logits) of a 28 × 28 image with values in 0…1.
    pub fn logits(&self, image: &[f32]) -> Vec<f32> {
        let mut cache = Cache::default();
        self.forward(image, &mut cache)
    }

    /// Forward pass, filling `cache` (rotates the filters first; see [`Net::forward_with`]).
    pub fn forward(&self, image: &[f32], cache: &mut Cache) -> Vec<f32> {
        self.forward_with(&self.rotated(), image, cache)
    }

    /// Forward pass with filters rotated beforehand by [`Net::rotated`] (from the current
    /// parameters), filling `cache`.
    pub fn forward_with(&self, rot: &Rotated, image: &[f32], cache: &mut Cache) -> Vec<f32> {
        let a = &self.arch;
        let n = a.n_theta;
        let offs = self.offsets();
        let s0 = IMAGE_SIDE;
        let hw0 = s0 * s0;
        // lifting (000: correlation of the image with N_θ rotated filters, ℝ² → SE(2)):
        // [θ·c × k²] · [k² × 28²]
        let k = a.lift_kernel;
        let kk = k * k;
        let (bo, _) = offs[1];
        let c1 = a.lift_channels;
        cache.lift_cols.resize(kk * hw0, 0.0);
        im2col(image, 1, s0, k, &mut cache.lift_cols);
        let pre = &mut cache.lift_pre;
        pre.resize(n * c1 * hw0, 0.0);
        for r in 0..n {
            for c in 0..c1 {
                pre[(r * c1 + c) * hw0..][..hw0].fill(self.params[bo + c]);
            }
        }
        gemm_nn(n * c1, kk, hw0, &rot.lift, &cache.lift_cols, pre);
        pre.iter_mut().for_each(|v| *v = v.max(0.0));
        max_pool(pre, n * c1, s0, &mut cache.x, &mut cache.lift_arg);
        let nl = a.group_layers.len();
        cache.layer_in_cols.resize(nl, Vec::new());
        cache.layer_out.resize(nl, Vec::new());
        cache.layer_arg.resize(nl, Vec::new());
        // group layers (000: group correlation over (x, y, θ) with filters rotated in space and
        // shifted in θ): per output orientation one product [c_out × t·c_in·k²] · [t·c_in·k² × s²]
        let mut c_in = c1;
        let mut s = s0 / 2;
        let t = a.theta_support;
        let half = t / 2;
        let ne = n + t - 1;
        for (l, &(c_out, k)) in a.group_layers.iter().enumerate() {
            let kk = k * k;
            let hw = s * s;
            let (bo, _) = offs[3 + 2 * l];
            let block = c_in * kk; // columns of one input orientation
            let bl = block * hw;
            let cols = &mut cache.layer_in_cols[l];
            cols.resize(ne * bl, 0.0);
            for o in 0..n {
                im2col(
                    &cache.x[o * c_in * hw..][..c_in * hw],
                    c_in,
                    s,
                    k,
                    &mut cols[(o + half) * bl..][..bl],
                );
            }
            // the cyclic extension: slot e holds orientation (e − ⌊t/2⌋) mod N_θ
            for e in (0..half).chain(n + half..ne) {
                let src = (e + n - half) % n + half;
                cols.copy_within(src * bl..(src + 1) * bl, e * bl);
            }
            let out = &mut cache.layer_out[l];
            out.resize(n * c_out * hw, 0.0);
            let wr = c_out * t * block;
            for r in 0..n {
                let o = &mut out[r * c_out * hw..][..c_out * hw];
                for co in 0..c_out {
                    o[co * hw..][..hw].fill(self.params[bo + co]);
                }
                gemm_nn(
                    c_out,
                    t * block,
                    hw,
                    &rot.group[l][r * wr..][..wr],
                    &cols[r * bl..][..t * bl],
                    o,
                );
            }
            out.iter_mut().for_each(|v| *v = v.max(0.0));
            if a.pooled_after(l, s) {
                max_pool(out, n * c_out, s, &mut cache.x, &mut cache.layer_arg[l]);
                s /= 2;
            } else {
                cache.layer_arg[l].clear();
                if l + 1 < nl {
                    cache.x.clear();
                    cache.x.extend_from_slice(out);
                }
            }
            c_in = c_out;
        }
        // global average over space, then the best orientation per feature
        let hw = s * s;
        let x = &cache.layer_out[nl - 1];
        cache.pooled.clear();
        cache
            .pooled
            .extend((0..n * c_in).map(|i| x[i * hw..(i + 1) * hw].iter().sum::<f32>() / hw as f32));
        let pooled = &cache.pooled;
        let (fw, _) = offs[2 + 2 * nl];
        let (fb, _) = offs[3 + 2 * nl];
        let score = |j: usize, v: &[f32]| {
            self.params[fb + j]
                + (0..c_in)
                    .map(|c| self.params[fw + j * c_in + c] * v[c])
                    .sum::<f32>()
        };
        cache.best_theta.clear();
        match a.head {
            Head::MaxFeature => {
                cache.features.clear();
                cache.features.resize(c_in, f32::NEG_INFINITY);
                cache.best_theta.resize(c_in, 0);
                let (feat, best) = (&mut cache.features, &mut cache.best_theta);
                for r in 0..n {
                    for c in 0..c_in {
                        if pooled[r * c_in + c] > feat[c] {
                            feat[c] = pooled[r * c_in + c];
                            best[c] = r as u32;
                        }
                    }
                }
                (0..a.classes).map(|j| score(j, feat)).collect()
            }
            Head::MaxLogit => (0..a.classes)
                .map(|j| {
                    let mut best = (f32::NEG_INFINITY, 0u32);
                    for r in 0..n {
                        let z = score(j, &pooled[r * c_in..][..c_in]);
                        if z > best.0 {
                            best = (z, r as u32);
                        }
                    }
                    cache.best_theta.push(best.1);
                    best.0
                })
                .collect(),
        }
    }

    /// Backward pass: add ∂loss/∂params to `grad` given ∂loss/∂logits (rotates the filters and
    /// turns the gradient back itself; training uses [`Net::backward_with`]).
    pub fn backward(&self, cache: &mut Cache, dlogits: &[f32], grad: &mut [f32]) {
        let rot = self.rotated();
        let mut grad_rot = self.rotated_zeros();
        self.backward_with(&rot, cache, dlogits, grad, &mut grad_rot);
        self.unrotate_grad(&grad_rot, grad);
    }

    /// Backward pass after [`Net::forward_with`] with the same `rot`: adds the gradients of the
    /// biases and the head to `grad` and those of the rotated filters to `grad_rot`.
    pub fn backward_with(
        &self,
        rot: &Rotated,
        cache: &mut Cache,
        dlogits: &[f32],
        grad: &mut [f32],
        grad_rot: &mut Rotated,
    ) {
        let a = &self.arch;
        let n = a.n_theta;
        let offs = self.offsets();
        let nl = a.group_layers.len();
        let c_last = a.group_layers[nl - 1].0;
        let (fw, _) = offs[2 + 2 * nl];
        let (fb, _) = offs[3 + 2 * nl];
        // gradient w.r.t. the pooled features [θ][c]
        let mut dpooled = vec![0f32; n * c_last];
        for (j, &g) in dlogits.iter().enumerate() {
            grad[fb + j] += g;
            for c in 0..c_last {
                let (r, v) = match a.head {
                    Head::MaxFeature => (cache.best_theta[c] as usize, cache.features[c]),
                    Head::MaxLogit => {
                        let r = cache.best_theta[j] as usize;
                        (r, cache.pooled[r * c_last + c])
                    }
                };
                grad[fw + j * c_last + c] += g * v;
                dpooled[r * c_last + c] += g * self.params[fw + j * c_last + c];
            }
        }
        // sizes per layer
        let sides: Vec<usize> = (0..nl).map(|l| a.side_after(l)).collect();
        let s_last = sides[nl - 1];
        let hw = s_last * s_last;
        // gradient at the output of the last layer (post-ReLU)
        let mut dx = std::mem::take(&mut cache.dx);
        dx.clear();
        dx.resize(n * c_last * hw, 0.0);
        for (i, &g) in dpooled.iter().enumerate() {
            if g != 0.0 {
                dx[i * hw..][..hw].fill(g / hw as f32);
            }
        }
        let t = a.theta_support;
        let half = t / 2;
        let ne = n + t - 1;
        let mut up = std::mem::take(&mut cache.x);
        for l in (0..nl).rev() {
            let (c_out, k) = a.group_layers[l];
            let c_in = self.c_in(l);
            let s = sides[l];
            let hw = s * s;
            let kk = k * k;
            let block = c_in * kk;
            let bl = block * hw;
            // dx is the gradient w.r.t. this layer's post-ReLU output: apply the ReLU mask
            for (g, o) in dx.iter_mut().zip(&cache.layer_out[l]) {
                if *o <= 0.0 {
                    *g = 0.0;
                }
            }
            let (bo, _) = offs[3 + 2 * l];
            let rl = &rot.group[l];
            let cols = &cache.layer_in_cols[l];
            let drot = &mut grad_rot.group[l];
            let dcols = &mut cache.dcols;
            dcols.clear();
            dcols.resize(ne * bl, 0.0);
            let wr = c_out * t * block;
            for r in 0..n {
                let g = &dx[r * c_out * hw..][..c_out * hw];
                for co in 0..c_out {
                    grad[bo + co] += g[co * hw..][..hw].iter().sum::<f32>();
                }
                gemm_nt(
                    c_out,
                    t * block,
                    hw,
                    g,
                    &cols[r * bl..][..t * bl],
                    &mut drot[r * wr..][..wr],
                );
                gemm_tn(
                    t * block,
                    hw,
                    c_out,
                    &rl[r * wr..][..wr],
                    g,
                    &mut dcols[r * bl..][..t * bl],
                );
            }
            // gradient w.r.t. this layer's input (pooled output of the layer below)
            let din = &mut cache.din;
            din.clear();
            din.resize(n * c_in * hw, 0.0);
            for e in 0..ne {
                let o = (e + n - half) % n;
                col2im(
                    &dcols[e * bl..][..bl],
                    c_in,
                    s,
                    k,
                    &mut din[o * c_in * hw..][..c_in * hw],
                );
            }
            // un-pool into the layer below (or pass straight on where there was no pooling)
            let (below_len, arg) = if l == 0 {
                (
                    n * a.lift_channels * IMAGE_SIDE * IMAGE_SIDE,
                    &cache.lift_arg,
                )
            } else {
                (cache.layer_out[l - 1].len(), &cache.layer_arg[l - 1])
            };
            if l > 0 && !a.pooled_after(l - 1, sides[l - 1]) {
                std::mem::swap(&mut dx, din);
                continue;
            }
            up.clear();
            up.resize(below_len, 0.0);
            for (g, &i) in din.iter().zip(arg.iter()) {
                up[i as usize] += g;
            }
            std::mem::swap(&mut dx, &mut up);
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
        let (bo, _) = offs[1];
        for r in 0..n {
            for c in 0..c1 {
                grad[bo + c] += dx[(r * c1 + c) * hw0..][..hw0].iter().sum::<f32>();
            }
        }
        gemm_nt(n * c1, kk, hw0, &dx, &cache.lift_cols, &mut grad_rot.lift);
        cache.dx = dx;
        cache.x = up;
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

    fn tiny(n_theta: usize, t: usize, layers: usize) -> Arch {
        Arch {
            n_theta,
            theta_support: t,
            lift_kernel: 3,
            lift_channels: 2,
            group_layers: [(3, 3), (2, 3), (2, 3)][..layers].to_vec(),
            classes: 3,
            head: if layers == 3 {
                Head::MaxLogit
            } else {
                Head::MaxFeature
            },
            ink_frame: InkFrame::AsWritten,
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
    fn ring_shift_matches_exact_quarter_turns_and_is_a_cyclic_group() {
        for k in [3, 5] {
            for q in 0..4i64 {
                let ring = ring_shift_taps(k, 2 * q);
                // the bilinear rotation, bypassing the ring shift with a tiny offset-free angle path
                let bil = bilinear_taps_for_test(k, q as f64 * std::f64::consts::FRAC_PI_2);
                assert_eq!(ring, bil, "k {k} quarter turns {q}");
            }
            let src: Vec<f32> = (0..k * k).map(|i| i as f32).collect();
            let mut cur = src.clone();
            let one = ring_shift_taps(k, 1);
            for _ in 0..8 {
                let mut next = vec![0.0; k * k];
                rotate_kernel(&one, &cur, &mut next);
                cur = next;
            }
            assert_eq!(cur, src, "eight 45° steps are the identity");
        }
    }

    fn bilinear_taps_for_test(k: usize, angle: f64) -> Vec<Vec<(usize, f32)>> {
        // rotation_taps takes the ring shift at multiples of 45°; recompute bilinearly here
        let c = (k as f64 - 1.0) / 2.0;
        let (s, co) = angle.sin_cos();
        let mut taps = Vec::new();
        for y in 0..k {
            for x in 0..k {
                let (dx, dy) = (x as f64 - c, y as f64 - c);
                let sx = (co * dx - s * dy + c).round() as usize;
                let sy = (s * dx + co * dy + c).round() as usize;
                taps.push(vec![(sy * k + sx, 1.0)]);
            }
        }
        taps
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
            head: Head::MaxFeature,
            ink_frame: InkFrame::AsWritten,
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
        // two group layers, and three (the third without pooling before it)
        for (n, t, layers) in [(4, 3, 2), (1, 1, 2), (4, 3, 3)] {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
            let mut net = Net::init(tiny(n, t, layers), &mut rng);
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
            net.backward(&mut cache, &dl, &mut grad);
            let loss_at = |net: &Net| cross_entropy(&net.logits(&img), label).0 as f64;
            let mut checked = 0;
            let mut bad = Vec::new();
            for i in (0..net.params.len()).step_by(3) {
                let h = 2e-3f32;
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
