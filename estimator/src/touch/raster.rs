//! Rasterizing a flat symbol like EMNIST (Cohen et al., ref. 46 of 000): ink drawn with a line
//! width that grows with the contact force ‖f‖, Gaussian blur, crop to the region of interest,
//! centre in a square keeping the aspect ratio, a 2-pixel border, bicubic resize to 28 × 28 and
//! 8-bit grey (0 = background, 255 = ink).

use nalgebra::Vector2;

use super::{Flat2d, TouchError};

/// Side of the output image in pixels.
pub const IMAGE_SIDE: usize = 28;

/// A 28 × 28 grey image, row-major, row 0 at the top.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GreyImage {
    pub pixels: Vec<u8>,
}

impl GreyImage {
    pub fn blank() -> Self {
        Self {
            pixels: vec![0; IMAGE_SIDE * IMAGE_SIDE],
        }
    }
    pub fn get(&self, row: usize, col: usize) -> u8 {
        self.pixels[row * IMAGE_SIDE + col]
    }
    /// Pixels as f32 in 0…1.
    pub fn to_f32(&self) -> Vec<f32> {
        self.pixels.iter().map(|&p| p as f32 / 255.0).collect()
    }
    /// A few lines of ASCII art, for eyes and for debugging.
    pub fn ascii(&self) -> String {
        let mut s = String::new();
        for r in 0..IMAGE_SIDE {
            for c in 0..IMAGE_SIDE {
                s.push(match self.get(r, c) {
                    0..=40 => '.',
                    41..=140 => '+',
                    _ => '#',
                });
            }
            s.push('\n');
        }
        s
    }
}

/// Knobs of the rasterizer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RasterParams {
    /// Working canvas side in pixels (NIST forms were 128 × 128).
    pub canvas_px: usize,
    /// Line width at low and at high force, in canvas pixels.
    pub width_min_px: f64,
    pub width_max_px: f64,
    /// Forces mapped to the minimum and maximum width.
    pub force_low_n: f64,
    pub force_high_n: f64,
    /// Gaussian blur σ in canvas pixels (EMNIST: σ = 1).
    pub blur_sigma_px: f64,
    /// Border around the centred square, in output pixels (EMNIST: 2).
    pub border_px: f64,
}

impl Default for RasterParams {
    fn default() -> Self {
        Self {
            canvas_px: 112,
            width_min_px: 7.0,
            width_max_px: 12.0,
            force_low_n: 4.0,
            force_high_n: 16.0,
            blur_sigma_px: 1.0,
            border_px: 2.0,
        }
    }
}

/// The square a symbol is drawn into: centre and side, in the symbol's own units (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub centre: Vector2<f64>,
    pub side: f64,
}

/// The bounding-box frame of a flat symbol: centre of the box, side = its longer extent.
pub fn frame_of(flat: &Flat2d) -> Option<Frame> {
    let mut lo = Vector2::repeat(f64::MAX);
    let mut hi = Vector2::repeat(f64::MIN);
    for p in flat.points() {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo.x <= hi.x).then(|| Frame {
        centre: (lo + hi) * 0.5,
        side: (hi - lo).max(),
    })
}

/// Rasterize a flat symbol (frame from its bounding box).
pub fn rasterize(flat: &Flat2d, params: &RasterParams) -> Result<GreyImage, TouchError> {
    let frame = frame_of(flat).ok_or(TouchError::EmptyTrajectory)?;
    Ok(rasterize_in_frame(flat, frame, params))
}

/// Rasterize a flat symbol into a given frame (used for training augmentation, where the frame
/// comes from a rotated copy of the symbol).
pub fn rasterize_in_frame(flat: &Flat2d, frame: Frame, params: &RasterParams) -> GreyImage {
    let n = params.canvas_px;
    let margin = 0.5 * params.width_max_px + 3.0 * params.blur_sigma_px + 1.0;
    let side = frame.side.max(1e-9);
    let scale = (n as f64 - 2.0 * margin) / side; // canvas px per metre
    let to_px = |p: &Vector2<f64>| {
        let d = (p - frame.centre) * scale;
        // y up in the symbol, rows down in the image
        Vector2::new(0.5 * n as f64 + d.x, 0.5 * n as f64 - d.y)
    };
    let width = |f: f64| {
        let u =
            ((f - params.force_low_n) / (params.force_high_n - params.force_low_n)).clamp(0.0, 1.0);
        params.width_min_px + u * (params.width_max_px - params.width_min_px)
    };
    let mut canvas = vec![0f32; n * n];
    for stroke in &flat.strokes {
        if stroke.len() == 1 {
            let (p, f) = stroke[0];
            draw_segment(&mut canvas, n, to_px(&p), to_px(&p), width(f), width(f));
        }
        for w in stroke.windows(2) {
            let (a, fa) = w[0];
            let (b, fb) = w[1];
            draw_segment(&mut canvas, n, to_px(&a), to_px(&b), width(fa), width(fb));
        }
    }
    let canvas = gaussian_blur(&canvas, n, n, params.blur_sigma_px);
    // the square: the frame plus the mean line width, centred on the frame's centre
    let ink_side = side * scale
        + 0.5 * (params.width_min_px + params.width_max_px)
        + 2.0 * params.blur_sigma_px;
    let centre = Vector2::new(0.5 * n as f64, 0.5 * n as f64);
    square_resize(&canvas, n, n, centre, ink_side, params.border_px)
}

/// Normalize an arbitrary grey image (e.g. an MNIST digit, values 0…1) the EMNIST way: crop to the
/// ink, centre in a square, border, resize. `frame` overrides the square (centre and side in
/// source pixels, x right, y down).
pub fn normalize_image(
    src: &[f32],
    w: usize,
    h: usize,
    frame: Option<(Vector2<f64>, f64)>,
    border_px: f64,
) -> GreyImage {
    let (centre, side) = match frame {
        Some(f) => f,
        None => match ink_box(src, w, h) {
            Some((lo, hi)) => ((lo + hi) * 0.5, (hi - lo).max()),
            None => return GreyImage::blank(),
        },
    };
    square_resize(src, w, h, centre, side, border_px)
}

/// Bounding box of pixels above 10 % of the maximum, as pixel-edge coordinates (x right, y down).
pub fn ink_box(src: &[f32], w: usize, h: usize) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let max = src.iter().copied().fold(0f32, f32::max);
    if max <= 0.0 {
        return None;
    }
    let mut lo = Vector2::repeat(f64::MAX);
    let mut hi = Vector2::repeat(f64::MIN);
    for y in 0..h {
        for x in 0..w {
            if src[y * w + x] > 0.1 * max {
                lo = lo.inf(&Vector2::new(x as f64, y as f64));
                hi = hi.sup(&Vector2::new(x as f64 + 1.0, y as f64 + 1.0));
            }
        }
    }
    Some((lo, hi))
}

fn draw_segment(canvas: &mut [f32], n: usize, a: Vector2<f64>, b: Vector2<f64>, wa: f64, wb: f64) {
    let r = 0.5 * wa.max(wb) + 1.0;
    let x0 = (a.x.min(b.x) - r).floor().max(0.0) as usize;
    let x1 = ((a.x.max(b.x) + r).ceil().max(0.0) as usize).min(n);
    let y0 = (a.y.min(b.y) - r).floor().max(0.0) as usize;
    let y1 = ((a.y.max(b.y) + r).ceil().max(0.0) as usize).min(n);
    let ab = b - a;
    let len2 = ab.norm_squared();
    for y in y0..y1 {
        for x in x0..x1 {
            let p = Vector2::new(x as f64 + 0.5, y as f64 + 0.5);
            let u = if len2 > 0.0 {
                ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (p - (a + ab * u)).norm();
            let half = 0.5 * (wa + (wb - wa) * u);
            let v = (half - d + 0.5).clamp(0.0, 1.0) as f32;
            let c = &mut canvas[y * n + x];
            if v > *c {
                *c = v;
            }
        }
    }
}

/// Separable Gaussian blur with zero outside the image.
pub fn gaussian_blur(src: &[f32], w: usize, h: usize, sigma: f64) -> Vec<f32> {
    if sigma <= 0.0 {
        return src.to_vec();
    }
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let sum: f32 = k.iter().sum();
    let k: Vec<f32> = k.iter().map(|v| v / sum).collect();
    let mut tmp = vec![0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (j, kv) in k.iter().enumerate() {
                let xx = x as isize + j as isize - r;
                if xx >= 0 && (xx as usize) < w {
                    acc += kv * src[y * w + xx as usize];
                }
            }
            tmp[y * w + x] = acc;
        }
    }
    let mut out = vec![0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (j, kv) in k.iter().enumerate() {
                let yy = y as isize + j as isize - r;
                if yy >= 0 && (yy as usize) < h {
                    acc += kv * tmp[yy as usize * w + x];
                }
            }
            out[y * w + x] = acc;
        }
    }
    out
}

/// Keys cubic convolution kernel (a = −0.5), the "bicubic" of image libraries.
fn cubic(x: f64) -> f64 {
    let a = -0.5;
    let x = x.abs();
    if x < 1.0 {
        ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0
    } else if x < 2.0 {
        (((x - 5.0) * x + 8.0) * x - 4.0) * a
    } else {
        0.0
    }
}

/// Weights of a bicubic resampling of `len_out` samples from a window [start, start + extent) of
/// a source axis (pixel-edge coordinates), antialiased when shrinking.
fn axis_weights(start: f64, extent: f64, len_out: usize, len_src: usize) -> Vec<Vec<(usize, f32)>> {
    let step = extent / len_out as f64;
    let support = step.max(1.0);
    (0..len_out)
        .map(|o| {
            let c = start + (o as f64 + 0.5) * step; // centre in edge coordinates
            let lo = (c - 2.0 * support).floor() as isize;
            let hi = (c + 2.0 * support).ceil() as isize;
            let mut ws: Vec<(usize, f64)> = Vec::new();
            let mut total = 0.0;
            for i in lo..=hi {
                let w = cubic((i as f64 + 0.5 - c) / support);
                if w == 0.0 {
                    continue;
                }
                total += w;
                if i >= 0 && (i as usize) < len_src {
                    ws.push((i as usize, w));
                }
            }
            let total = if total.abs() > 1e-12 { total } else { 1.0 };
            ws.into_iter()
                .map(|(i, w)| (i, (w / total) as f32))
                .collect()
        })
        .collect()
}

/// Cut the square (`centre`, `side`, source pixels) plus a border, resize to 28 × 28, scale the
/// maximum to 255.
fn square_resize(
    src: &[f32],
    w: usize,
    h: usize,
    centre: Vector2<f64>,
    side: f64,
    border_px: f64,
) -> GreyImage {
    let inner = IMAGE_SIDE as f64 - 2.0 * border_px;
    let side = side.max(1e-6);
    let extent = side * IMAGE_SIDE as f64 / inner;
    let x0 = centre.x - 0.5 * extent;
    let y0 = centre.y - 0.5 * extent;
    let wx = axis_weights(x0, extent, IMAGE_SIDE, w);
    let wy = axis_weights(y0, extent, IMAGE_SIDE, h);
    let mut tmp = vec![0f32; h * IMAGE_SIDE];
    for y in 0..h {
        for (ox, ws) in wx.iter().enumerate() {
            tmp[y * IMAGE_SIDE + ox] = ws.iter().map(|&(i, wt)| wt * src[y * w + i]).sum();
        }
    }
    let mut out = vec![0f32; IMAGE_SIDE * IMAGE_SIDE];
    for (oy, ws) in wy.iter().enumerate() {
        for ox in 0..IMAGE_SIDE {
            out[oy * IMAGE_SIDE + ox] = ws
                .iter()
                .map(|&(i, wt)| wt * tmp[i * IMAGE_SIDE + ox])
                .sum();
        }
    }
    let max = out.iter().copied().fold(0f32, f32::max);
    let k = if max > 0.0 { 255.0 / max } else { 0.0 };
    GreyImage {
        pixels: out
            .iter()
            .map(|v| (v * k).round().clamp(0.0, 255.0) as u8)
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bar(x0: f64, y0: f64, x1: f64, y1: f64, f: f64) -> Vec<(Vector2<f64>, f64)> {
        (0..=20)
            .map(|i| {
                let u = i as f64 / 20.0;
                (Vector2::new(x0 + (x1 - x0) * u, y0 + (y1 - y0) * u), f)
            })
            .collect()
    }

    #[test]
    fn a_vertical_bar_is_centred_and_fills_the_height() {
        let flat = Flat2d {
            strokes: vec![bar(0.0, 0.0, 0.0, 0.04, 8.0)],
        };
        let img = rasterize(&flat, &RasterParams::default()).unwrap();
        let col_mass: Vec<u32> = (0..IMAGE_SIDE)
            .map(|c| (0..IMAGE_SIDE).map(|r| img.get(r, c) as u32).sum())
            .collect();
        let (peak, _) = col_mass
            .iter()
            .enumerate()
            .max_by_key(|(_, m)| **m)
            .unwrap();
        assert!(
            (13..=14).contains(&peak),
            "peak column {peak}\n{}",
            img.ascii()
        );
        assert!(
            img.get(0, 14) < 30 && img.get(27, 14) < 30,
            "border must stay dark\n{}",
            img.ascii()
        );
        assert!(
            img.get(4, 14) > 100 && img.get(23, 14) > 100,
            "ink must reach near the border\n{}",
            img.ascii()
        );
        assert_eq!(img.pixels.iter().copied().max(), Some(255));
    }

    #[test]
    fn more_force_gives_more_ink() {
        let p = RasterParams::default();
        let cross = |f| Flat2d {
            strokes: vec![bar(0.0, 0.0, 0.0, 0.04, f), bar(-0.02, 0.02, 0.02, 0.02, f)],
        };
        let ink = |img: GreyImage| img.pixels.iter().map(|&v| v as u64).sum::<u64>();
        assert!(
            ink(rasterize(&cross(14.0), &p).unwrap()) > ink(rasterize(&cross(4.0), &p).unwrap())
        );
    }

    #[test]
    fn mnist_like_image_is_recentred() {
        // a 6 × 6 block in the corner of a 28 × 28 image ends up centred
        let mut src = vec![0f32; 28 * 28];
        for y in 2..8 {
            for x in 2..8 {
                src[y * 28 + x] = 1.0;
            }
        }
        let img = normalize_image(&src, 28, 28, None, 2.0);
        assert!(img.get(14, 14) > 200);
        assert!(img.get(0, 0) < 30 && img.get(1, 27) < 30);
    }

    #[test]
    fn empty_symbol_is_an_error() {
        assert!(rasterize(&Flat2d::default(), &RasterParams::default()).is_err());
    }
}
