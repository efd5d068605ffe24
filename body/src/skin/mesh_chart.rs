//! Cells on a triangle mesh: the surface seen from one box direction, tiled with the lattice.
//!
//! A mesh has no parametrisation to lay a lattice on, so each of the six directions ±x, ±y, ±z of
//! the geometry frame gets a *chart*: the lattice lies in the plane across the direction `n`, and
//! each lattice point is projected along −n onto the outermost surface below it (a ray from
//! outside). The chart owns a triangle only if `n` is, of the six, the direction the triangle
//! faces most (its normal flipped towards `n`, so the winding of the file does not matter); a
//! point whose outermost triangle another chart owns lands nowhere here. The six charts therefore
//! split the surface by orientation, and no surface tilts more than 54.7° from the plane of its
//! chart (the corner of the cube; 45° on the side of a link-like shape). The lattice is stretched
//! by 1 / cos(tilt) across the tilt, which is why neighbours farther apart than
//! [`super::MAX_WIRE_M`] are not wired.
//!
//! A point *lands* only when the cell fits: six support points on a ring of
//! [`SUPPORT_RADIUS_M`] around it each hit the surface, no more than [`MAX_STEP_M`] above or
//! below the centre (a slope of 60°). This keeps cells off edges, thin fins and small features:
//! a link too small or too thin for a cell gets none, and is listed as uncovered. The cell sits
//! [`super::MOUNT_HEIGHT_M`] above the hit along the mean normal of the seven hits.
//!
//! A bin grid over the chart plane (cells of about one pitch) keeps each ray to the triangles
//! whose shadow covers its bin, so a chart costs time in proportion to its points and the
//! triangles under them.

use nalgebra::{Point3, Vector3};

use super::{CELL_PITCH_M, FORCE_SENSOR_RADIUS_M, Face};

/// Radius of the ring of support points: where the cell's three force sensors sit, which must
/// rest on the surface.
pub const SUPPORT_RADIUS_M: f64 = FORCE_SENSOR_RADIUS_M;
/// Largest height difference between a support point and the centre: a 60° slope at the ring.
pub const MAX_STEP_M: f64 = SUPPORT_RADIUS_M * 1.732_050_807_568_877_2;
/// Most bins along one side of the grid.
const MAX_BINS_PER_SIDE: usize = 512;

/// A triangle in the chart's frame: corners in the plane, heights along n, its outward normal
/// (flipped to face n) in the geometry frame, and whether this chart owns it.
struct Tri {
    corners: [[f64; 2]; 3],
    heights: [f64; 3],
    normal: Vector3<f64>,
    owned: bool,
}

/// Where a lattice point lands: the surface point under it and the surface normal (geometry frame).
#[derive(Debug, Clone, Copy)]
pub struct Landing {
    pub surface: Vector3<f64>,
    pub normal: Vector3<f64>,
}

/// One chart of a mesh (see the module doc).
pub struct Chart {
    n: Vector3<f64>,
    u: Vector3<f64>,
    v: Vector3<f64>,
    tris: Vec<Tri>,
    min: [f64; 2],
    max: [f64; 2],
    bin_m: f64,
    side: [usize; 2],
    bins: Vec<Vec<u32>>,
}

impl Chart {
    /// The chart of `face` (lattice +q along the face's in-plane axis) over a mesh.
    pub fn new(vertices: &[Point3<f64>], triangles: &[[u32; 3]], face: Face) -> Chart {
        let (n, u) = face.axes();
        let v = n.cross(&u);
        let axes: Vec<Vector3<f64>> = Face::ALL.iter().map(|f| f.axes().0).collect();
        let mut tris = Vec::new();
        for t in triangles {
            let Some([a, b, c]) = corners(vertices, t) else {
                continue;
            };
            let raw = (b - a).cross(&(c - a));
            let along = raw.dot(&n);
            if raw.norm() < 1e-15 || along.abs() < 1e-9 * raw.norm() {
                continue; // degenerate, or edge-on to this chart's rays
            }
            let normal = raw.normalize() * along.signum();
            let best = (0..axes.len())
                .max_by(|&i, &j| {
                    normal
                        .dot(&axes[i])
                        .total_cmp(&normal.dot(&axes[j]))
                        .then(j.cmp(&i))
                })
                .expect("six axes");
            let pts = [a, b, c];
            tris.push(Tri {
                corners: pts.map(|p| [p.coords.dot(&u), p.coords.dot(&v)]),
                heights: pts.map(|p| p.coords.dot(&n)),
                normal,
                owned: axes[best] == n,
            });
        }
        let mut min = [f64::INFINITY; 2];
        let mut max = [f64::NEG_INFINITY; 2];
        for t in &tris {
            for c in &t.corners {
                for k in 0..2 {
                    min[k] = min[k].min(c[k]);
                    max[k] = max[k].max(c[k]);
                }
            }
        }
        if tris.is_empty() {
            min = [0.0; 2];
            max = [0.0; 2];
        }
        let extent = (max[0] - min[0]).max(max[1] - min[1]);
        let bin_m = CELL_PITCH_M.max(extent / MAX_BINS_PER_SIDE as f64);
        let side = [0, 1]
            .map(|k| (((max[k] - min[k]) / bin_m).floor() as usize + 1).min(MAX_BINS_PER_SIDE + 1));
        let mut chart = Chart {
            n,
            u,
            v,
            tris,
            min,
            max,
            bin_m,
            side,
            bins: vec![Vec::new(); side[0] * side[1]],
        };
        for (i, t) in chart.tris.iter().enumerate() {
            let lo = [0, 1].map(|k| t.corners.iter().map(|c| c[k]).fold(f64::INFINITY, f64::min));
            let hi = [0, 1].map(|k| {
                t.corners
                    .iter()
                    .map(|c| c[k])
                    .fold(f64::NEG_INFINITY, f64::max)
            });
            let (b0, b1) = (chart.bin_of(lo), chart.bin_of(hi));
            for by in b0[1]..=b1[1] {
                for bx in b0[0]..=b1[0] {
                    chart.bins[by * side[0] + bx].push(i as u32);
                }
            }
        }
        chart
    }

    /// The chart plane's bounds of the mesh's shadow: `(min, max)` along (u, v).
    pub fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        (self.min, self.max)
    }

    /// The chart's in-plane axes and direction, in the geometry frame: (n, u, v).
    pub fn axes(&self) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        (self.n, self.u, self.v)
    }

    fn bin_of(&self, p: [f64; 2]) -> [usize; 2] {
        [0, 1].map(|k| {
            (((p[k] - self.min[k]) / self.bin_m).floor().max(0.0) as usize).min(self.side[k] - 1)
        })
    }

    /// The outermost triangle over plane point `p`: its height along n and its index.
    fn hit(&self, p: [f64; 2]) -> Option<(f64, usize)> {
        if (0..2).any(|k| p[k] < self.min[k] || p[k] > self.max[k]) {
            return None;
        }
        let b = self.bin_of(p);
        let mut best: Option<(f64, usize)> = None;
        for &i in &self.bins[b[1] * self.side[0] + b[0]] {
            let t = &self.tris[i as usize];
            // a tie (a point on an edge two facets share) goes to the first triangle of the
            // file, so the layout does not depend on the winding
            if let Some(h) = height_at(t, p)
                && best.is_none_or(|(bh, _)| h > bh + 1e-12)
            {
                best = Some((h, i as usize));
            }
        }
        best
    }

    /// Where a cell centred over plane point `(x, y)` lands, if it fits (module doc).
    pub fn land(&self, x: f64, y: f64) -> Option<Landing> {
        let (h0, t0) = self.hit([x, y])?;
        if !self.tris[t0].owned {
            return None;
        }
        let mut normal = self.tris[t0].normal;
        for k in 0..6 {
            let a = std::f64::consts::FRAC_PI_6 + std::f64::consts::FRAC_PI_3 * f64::from(k);
            let p = [
                x + SUPPORT_RADIUS_M * a.cos(),
                y + SUPPORT_RADIUS_M * a.sin(),
            ];
            let (h, t) = self.hit(p)?;
            if (h - h0).abs() > MAX_STEP_M {
                return None;
            }
            normal += self.tris[t].normal;
        }
        Some(Landing {
            surface: self.u * x + self.v * y + self.n * h0,
            normal: normal.normalize(),
        })
    }
}

fn corners(vertices: &[Point3<f64>], t: &[u32; 3]) -> Option<[Point3<f64>; 3]> {
    Some([
        *vertices.get(t[0] as usize)?,
        *vertices.get(t[1] as usize)?,
        *vertices.get(t[2] as usize)?,
    ])
}

/// The height of triangle `t` over plane point `p`, if `p` is inside its shadow.
fn height_at(t: &Tri, p: [f64; 2]) -> Option<f64> {
    let [a, b, c] = t.corners;
    let cross = |o: [f64; 2], s: [f64; 2], e: [f64; 2]| {
        (s[0] - o[0]) * (e[1] - o[1]) - (s[1] - o[1]) * (e[0] - o[0])
    };
    let area = cross(a, b, c);
    if area.abs() < 1e-18 {
        return None;
    }
    let l0 = cross(b, c, p) / area;
    let l1 = cross(c, a, p) / area;
    let l2 = 1.0 - l0 - l1;
    let eps = -1e-12;
    (l0 >= eps && l1 >= eps && l2 >= eps)
        .then(|| l0 * t.heights[0] + l1 * t.heights[1] + l2 * t.heights[2])
}
