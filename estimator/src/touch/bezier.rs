//! Piecewise cubic Bézier fit of a polyline (000 eq. 12): each piece minimizes the sum of squared
//! errors (SSE) between the curve and the points; a piece whose SSE exceeds the bound is split at
//! its worst point, which keeps the writer's corners.

use nalgebra::{Matrix2, Point3, Vector3};

/// A cubic Bézier curve in space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubicBezier {
    pub ctrl: [Point3<f64>; 4],
}

impl CubicBezier {
    pub fn eval(&self, u: f64) -> Point3<f64> {
        let [b0, b1, b2, b3] = bernstein(u);
        let c = &self.ctrl;
        Point3::from(c[0].coords * b0 + c[1].coords * b1 + c[2].coords * b2 + c[3].coords * b3)
    }

    fn derivative(&self, u: f64) -> Vector3<f64> {
        let c = &self.ctrl;
        let v = 1.0 - u;
        3.0 * v * v * (c[1] - c[0]) + 6.0 * v * u * (c[2] - c[1]) + 3.0 * u * u * (c[3] - c[2])
    }

    fn second_derivative(&self, u: f64) -> Vector3<f64> {
        let c = &self.ctrl;
        let (c0, c1, c2, c3) = (c[0].coords, c[1].coords, c[2].coords, c[3].coords);
        6.0 * (1.0 - u) * (c2 - 2.0 * c1 + c0) + 6.0 * u * (c3 - 2.0 * c2 + c1)
    }
}

fn bernstein(u: f64) -> [f64; 4] {
    let v = 1.0 - u;
    [v * v * v, 3.0 * v * v * u, 3.0 * v * u * u, u * u * u]
}

/// One fitted piece: the curve, the index of its first point, and the curve parameter of each of
/// its points (`params.len()` points from `start`, the last shared with the next piece).
#[derive(Debug, Clone, PartialEq)]
pub struct BezierPiece {
    pub curve: CubicBezier,
    pub start: usize,
    pub params: Vec<f64>,
    pub sse_m2: f64,
}

/// Fit pieces to `points` so that every piece's SSE is at most `sse_bound_m2` (or the piece is too
/// short to split). At least two points are needed; fewer give no pieces.
pub fn fit_piecewise(points: &[Point3<f64>], sse_bound_m2: f64) -> Vec<BezierPiece> {
    let mut out = Vec::new();
    if points.len() >= 2 {
        fit_range(points, 0, points.len() - 1, sse_bound_m2, &mut out);
    }
    out
}

fn fit_range(points: &[Point3<f64>], a: usize, b: usize, bound: f64, out: &mut Vec<BezierPiece>) {
    let pts = &points[a..=b];
    let (curve, params, sse, worst) = fit_one(pts);
    if sse > bound && b - a >= 6 {
        let split = (a + worst).clamp(a + 3, b - 3);
        fit_range(points, a, split, bound, out);
        fit_range(points, split, b, bound, out);
    } else {
        out.push(BezierPiece {
            curve,
            start: a,
            params,
            sse_m2: sse,
        });
    }
}

/// Least-squares cubic with fixed end points: chord-length parameters, solve the 2 × 2 normal
/// equations for the inner control points, then two Newton reparameterizations. Returns the
/// curve, parameters, SSE and the index of the worst point.
fn fit_one(pts: &[Point3<f64>]) -> (CubicBezier, Vec<f64>, f64, usize) {
    let n = pts.len();
    let p0 = pts[0];
    let p3 = pts[n - 1];
    let mut u = chord_params(pts);
    let mut curve = CubicBezier {
        ctrl: [p0, p0 + (p3 - p0) / 3.0, p0 + (p3 - p0) * (2.0 / 3.0), p3],
    };
    for iter in 0..20 {
        // model: b0 p0 + b1 c1 + b2 c2 + b3 p3; normal equations for the inner points c1, c2
        let mut a = Matrix2::<f64>::zeros();
        let mut r1 = Vector3::zeros();
        let mut r2 = Vector3::zeros();
        for (p, &ui) in pts.iter().zip(&u) {
            let [b0, b1, b2, b3] = bernstein(ui);
            a[(0, 0)] += b1 * b1;
            a[(0, 1)] += b1 * b2;
            a[(1, 1)] += b2 * b2;
            let target = p.coords - b0 * p0.coords - b3 * p3.coords;
            r1 += b1 * target;
            r2 += b2 * target;
        }
        a[(1, 0)] = a[(0, 1)];
        if a.determinant().abs() > 1e-12
            && let Some(inv) = a.try_inverse()
        {
            curve.ctrl[1] = Point3::from(inv[(0, 0)] * r1 + inv[(0, 1)] * r2);
            curve.ctrl[2] = Point3::from(inv[(1, 0)] * r1 + inv[(1, 1)] * r2);
        }
        if iter < 19 {
            // Newton step on each parameter: minimize |B(u) − p|²
            for (p, ui) in pts
                .iter()
                .zip(u.iter_mut())
                .skip(1)
                .take(n.saturating_sub(2))
            {
                let d = curve.eval(*ui) - p;
                let d1 = curve.derivative(*ui);
                let d2 = curve.second_derivative(*ui);
                let den = d1.dot(&d1) + d.dot(&d2);
                if den.abs() > 1e-15 {
                    *ui = (*ui - d.dot(&d1) / den).clamp(0.0, 1.0);
                }
            }
        }
    }
    let mut sse = 0.0;
    let mut worst = (0, -1.0);
    for (i, (p, &ui)) in pts.iter().zip(&u).enumerate() {
        let e = (curve.eval(ui) - p).norm_squared();
        sse += e;
        if e > worst.1 {
            worst = (i, e);
        }
    }
    (curve, u, sse, worst.0)
}

fn chord_params(pts: &[Point3<f64>]) -> Vec<f64> {
    let mut u = Vec::with_capacity(pts.len());
    let mut acc = 0.0;
    u.push(0.0);
    for w in pts.windows(2) {
        acc += (w[1] - w[0]).norm();
        u.push(acc);
    }
    if acc > 0.0 {
        for x in &mut u {
            *x /= acc;
        }
    } else {
        let n = (pts.len() - 1).max(1) as f64;
        for (i, x) in u.iter_mut().enumerate() {
            *x = i as f64 / n;
        }
    }
    u
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_cubic_exactly() {
        let truth = CubicBezier {
            ctrl: [
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(0.01, 0.03, 0.0),
                Point3::new(0.03, 0.03, 0.005),
                Point3::new(0.04, 0.0, 0.0),
            ],
        };
        let pts: Vec<_> = (0..=40).map(|i| truth.eval(i as f64 / 40.0)).collect();
        let pieces = fit_piecewise(&pts, 4e-7);
        assert_eq!(pieces.len(), 1, "a true cubic needs one piece");
        assert!(pieces[0].sse_m2 < 4e-7, "sse {}", pieces[0].sse_m2);
    }

    #[test]
    fn splits_at_a_corner() {
        // a "V": 20 points down-right, 20 points up-right
        let mut pts = Vec::new();
        for i in 0..=20 {
            pts.push(Point3::new(i as f64 * 0.001, -(i as f64) * 0.001, 0.0));
        }
        for i in 1..=20 {
            pts.push(Point3::new(
                0.02 + i as f64 * 0.001,
                -0.02 + i as f64 * 0.001,
                0.0,
            ));
        }
        let pieces = fit_piecewise(&pts, 1e-7);
        assert!(pieces.len() >= 2);
        assert!(
            pieces
                .iter()
                .all(|p| p.sse_m2 <= 1e-7 || p.params.len() < 7)
        );
        let corner_is_a_boundary = pieces.iter().any(|p| (p.start as i64 - 20).abs() <= 1);
        assert!(
            corner_is_a_boundary,
            "split points: {:?}",
            pieces.iter().map(|p| p.start).collect::<Vec<_>>()
        );
    }
}
