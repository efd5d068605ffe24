//! The frame a symbol's ink is drawn in before the network sees it.
//!
//! The group CNN is exactly invariant to quarter turns of its input image (its filters turn by
//! exact permutations; 45° turns are ring shifts of the taps, close but not exact), so rotations
//! between the lattice angles must come from somewhere else. [`InkFrame::PrincipalAxis`] turns
//! the unfolded ink so that its principal axis (the major axis of the ink's second moments,
//! weighted by stroke length) is vertical. Writing the same symbol at another angle turns its
//! moments with it, so the turned ink is the same up to a half turn (the axis has no sign), or a
//! quarter turn when the two moments are equal; the network is exactly invariant to both. The
//! recognizer is then invariant to every angle, up to the rasterizer's pixels. Near-round symbols
//! (equal moments) get an arbitrary but consistent frame; training sees the same frames, since it
//! turns its images the same way.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::touch::Flat2d;

/// How the ink is turned before rasterizing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InkFrame {
    /// As unfolded (the first networks: the net's own invariance only).
    #[default]
    AsWritten,
    /// The principal axis vertical.
    PrincipalAxis,
}

impl InkFrame {
    /// The ink in this frame.
    pub fn apply(self, flat: &Flat2d) -> Flat2d {
        match (self, principal_angle(flat)) {
            (InkFrame::PrincipalAxis, Some(a)) => turn(flat, std::f64::consts::FRAC_PI_2 - a),
            _ => flat.clone(),
        }
    }
}

/// Angle of the major axis of second moments over `(weight, x, y)` samples, in (−π/2, π/2];
/// `None` without weight.
pub fn major_axis(samples: impl Iterator<Item = (f64, f64, f64)>) -> Option<f64> {
    let (mut w, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (m, x, y) in samples {
        w += m;
        sx += m * x;
        sy += m * y;
        sxx += m * x * x;
        syy += m * y * y;
        sxy += m * x * y;
    }
    if w <= 0.0 {
        return None;
    }
    let (mx, my) = (sx / w, sy / w);
    let cxx = sxx / w - mx * mx;
    let cyy = syy / w - my * my;
    let cxy = sxy / w - mx * my;
    Some(0.5 * (2.0 * cxy).atan2(cxx - cyy))
}

/// The principal angle of a flat symbol's ink: every stroke segment weighs its length, at its
/// midpoint (so writing speed, which sets the sample spacing, does not weigh in).
pub fn principal_angle(flat: &Flat2d) -> Option<f64> {
    major_axis(flat.strokes.iter().flat_map(|s| {
        s.windows(2).map(|w| {
            let (a, b) = (w[0].0, w[1].0);
            let m = (a + b) * 0.5;
            ((b - a).norm(), m.x, m.y)
        })
    }))
}

/// The symbol turned by `angle` (radians, counter-clockwise) about the origin.
pub fn turn(flat: &Flat2d, angle: f64) -> Flat2d {
    let (s, c) = angle.sin_cos();
    Flat2d {
        strokes: flat
            .strokes
            .iter()
            .map(|st| {
                st.iter()
                    .map(|&(p, f)| (Vector2::new(c * p.x - s * p.y, s * p.x + c * p.y), f))
                    .collect()
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ell() -> Flat2d {
        // an L: long stem, short foot, so the moments are unequal
        let pts = [(0.0, 1.0), (0.0, 0.0), (0.4, 0.0)];
        Flat2d {
            strokes: vec![
                pts.iter()
                    .map(|&(x, y)| (Vector2::new(x, y), 8.0))
                    .collect(),
            ],
        }
    }

    #[test]
    fn the_frame_turns_with_the_ink_up_to_a_half_turn() {
        let base = InkFrame::PrincipalAxis.apply(&ell());
        for deg in [10.0f64, 22.5, 45.0, 67.5, 100.0, 200.0, 333.0] {
            let framed = InkFrame::PrincipalAxis.apply(&turn(&ell(), deg.to_radians()));
            let same = |flip: f64| {
                let t = turn(&base, flip);
                t.points()
                    .zip(framed.points())
                    .all(|(a, b)| (a - b).norm() < 1e-9)
            };
            assert!(same(0.0) || same(std::f64::consts::PI), "{deg}°");
        }
    }

    #[test]
    fn the_major_axis_ends_vertical() {
        let framed = InkFrame::PrincipalAxis.apply(&turn(&ell(), 0.7));
        let a = principal_angle(&framed).unwrap();
        assert!((a.abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-9, "{a}");
        assert_eq!(InkFrame::AsWritten.apply(&ell()), ell());
    }
}
