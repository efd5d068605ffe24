//! Link surface geometry for contact localization: where a line of force action enters a link
//! (000 eq. 11, "intersection with the surface S_ic of the involved link"), the closest surface
//! point, inside tests, and area-uniform surface sampling. Works on the body's primitives (box,
//! cylinder, capsule, sphere) and triangle meshes, in the shape's own frame.

use body::Shape;
use nalgebra::{Point3, Vector3};
use rand::Rng;

/// Where an infinite line `origin + α·dir` (unit `dir`) first meets the shape going along `dir`:
/// the entry point of a pushing force. Returns α, or None when the line misses.
pub fn line_entry(shape: &Shape, origin: &Point3<f64>, dir: &Vector3<f64>) -> Option<f64> {
    match shape {
        Shape::Sphere { radius_m } => sphere_entry(&origin.coords, dir, *radius_m),
        Shape::Box { half_extents_m } => slab_entry(origin, dir, half_extents_m),
        Shape::Cylinder { radius_m, length_m } => {
            cylinder_entry(origin, dir, *radius_m, 0.5 * length_m)
        }
        Shape::Capsule { radius_m, length_m } => {
            let h = 0.5 * length_m;
            let side = cylinder_side_entry(origin, dir, *radius_m, h);
            let top = sphere_entry(&(origin.coords - Vector3::new(0.0, 0.0, h)), dir, *radius_m);
            let bottom = sphere_entry(&(origin.coords + Vector3::new(0.0, 0.0, h)), dir, *radius_m);
            [side, top, bottom].into_iter().flatten().reduce(f64::min)
        }
        Shape::Mesh {
            vertices_m,
            triangles,
        } => triangles
            .iter()
            .filter_map(|t| {
                let [a, b, c] = t.map(|i| vertices_m.get(i as usize).copied());
                triangle_hit(origin, dir, &a?, &b?, &c?)
            })
            .reduce(f64::min),
    }
}

fn sphere_entry(o: &Vector3<f64>, d: &Vector3<f64>, r: f64) -> Option<f64> {
    let b = o.dot(d);
    let c = o.norm_squared() - r * r;
    let disc = b * b - c;
    (disc >= 0.0).then(|| -b - disc.sqrt())
}

/// Entry into the infinite cylinder x² + y² ≤ r², restricted to |z| ≤ h.
fn cylinder_side_entry(o: &Point3<f64>, d: &Vector3<f64>, r: f64, h: f64) -> Option<f64> {
    let a = d.x * d.x + d.y * d.y;
    if a < 1e-12 {
        return None;
    }
    let b = o.x * d.x + o.y * d.y;
    let c = o.x * o.x + o.y * o.y - r * r;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let alpha = (-b - disc.sqrt()) / a;
    ((o.z + alpha * d.z).abs() <= h).then_some(alpha)
}

fn cylinder_entry(o: &Point3<f64>, d: &Vector3<f64>, r: f64, h: f64) -> Option<f64> {
    // Intersection of the radial interval and the axial slab.
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let a = d.x * d.x + d.y * d.y;
    let c = o.x * o.x + o.y * o.y - r * r;
    if a < 1e-12 {
        if c > 0.0 {
            return None;
        }
    } else {
        let b = o.x * d.x + o.y * d.y;
        let disc = b * b - a * c;
        if disc < 0.0 {
            return None;
        }
        lo = (-b - disc.sqrt()) / a;
        hi = (-b + disc.sqrt()) / a;
    }
    if d.z.abs() < 1e-12 {
        if o.z.abs() > h {
            return None;
        }
    } else {
        let (t1, t2) = ((-h - o.z) / d.z, (h - o.z) / d.z);
        lo = lo.max(t1.min(t2));
        hi = hi.min(t1.max(t2));
    }
    (lo <= hi && lo.is_finite()).then_some(lo)
}

fn slab_entry(o: &Point3<f64>, d: &Vector3<f64>, half: &Vector3<f64>) -> Option<f64> {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..3 {
        if d[k].abs() < 1e-12 {
            if o[k].abs() > half[k] {
                return None;
            }
        } else {
            let (t1, t2) = ((-half[k] - o[k]) / d[k], (half[k] - o[k]) / d[k]);
            lo = lo.max(t1.min(t2));
            hi = hi.min(t1.max(t2));
        }
    }
    (lo <= hi && lo.is_finite()).then_some(lo)
}

/// Möller–Trumbore line–triangle intersection (both sides, any α).
fn triangle_hit(
    o: &Point3<f64>,
    d: &Vector3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let p = d.cross(&e2);
    let det = e1.dot(&p);
    if det.abs() < 1e-15 {
        return None;
    }
    let s = o - a;
    let u = s.dot(&p) / det;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = s.cross(&e1);
    let v = d.dot(&qv) / det;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(&qv) / det)
}

/// The closest point on the shape's surface to `p` and the outward normal there.
pub fn closest_surface_point(shape: &Shape, p: &Point3<f64>) -> (Point3<f64>, Vector3<f64>) {
    match shape {
        Shape::Sphere { radius_m } => {
            let n = unit_or(&p.coords, Vector3::z());
            (Point3::from(n * *radius_m), n)
        }
        Shape::Capsule { radius_m, length_m } => {
            let h = 0.5 * length_m;
            let axis = Vector3::new(0.0, 0.0, p.z.clamp(-h, h));
            let n = unit_or(&(p.coords - axis), Vector3::x());
            (Point3::from(axis + n * *radius_m), n)
        }
        Shape::Cylinder { radius_m, length_m } => {
            let h = 0.5 * length_m;
            let radial = Vector3::new(p.x, p.y, 0.0);
            let rn = radial.norm();
            let radial_dir = unit_or(&radial, Vector3::x());
            // Candidates: the side and the two caps.
            let side = Point3::new(
                radial_dir.x * radius_m,
                radial_dir.y * radius_m,
                p.z.clamp(-h, h),
            );
            let cap_r = rn.min(*radius_m);
            let top = Point3::new(radial_dir.x * cap_r, radial_dir.y * cap_r, h);
            let bottom = Point3::new(radial_dir.x * cap_r, radial_dir.y * cap_r, -h);
            let cands = [
                (side, radial_dir),
                (top, Vector3::z()),
                (bottom, -Vector3::z()),
            ];
            cands
                .into_iter()
                .min_by(|a, b| (a.0 - p).norm().total_cmp(&(b.0 - p).norm()))
                .unwrap_or((side, radial_dir))
        }
        Shape::Box { half_extents_m } => {
            let inside = (0..3).all(|k| p[k].abs() <= half_extents_m[k]);
            if inside {
                // Push out through the nearest face.
                let k = (0..3)
                    .min_by(|&a, &b| {
                        (half_extents_m[a] - p[a].abs())
                            .total_cmp(&(half_extents_m[b] - p[b].abs()))
                    })
                    .unwrap_or(0);
                let mut q = *p;
                let s = if p[k] >= 0.0 { 1.0 } else { -1.0 };
                q[k] = s * half_extents_m[k];
                let mut n = Vector3::zeros();
                n[k] = s;
                (q, n)
            } else {
                let q = Point3::new(
                    p.x.clamp(-half_extents_m.x, half_extents_m.x),
                    p.y.clamp(-half_extents_m.y, half_extents_m.y),
                    p.z.clamp(-half_extents_m.z, half_extents_m.z),
                );
                (q, unit_or(&(p - q), Vector3::z()))
            }
        }
        Shape::Mesh {
            vertices_m,
            triangles,
        } => {
            let mut best = (Point3::origin(), Vector3::z(), f64::INFINITY);
            for t in triangles {
                let [a, b, c] = t.map(|i| vertices_m.get(i as usize).copied());
                let (Some(a), Some(b), Some(c)) = (a, b, c) else {
                    continue;
                };
                let q = closest_on_triangle(p, &a, &b, &c);
                let d = (q - p).norm();
                if d < best.2 {
                    best = (q, unit_or(&(b - a).cross(&(c - a)), Vector3::z()), d);
                }
            }
            (best.0, best.1)
        }
    }
}

fn unit_or(v: &Vector3<f64>, fallback: Vector3<f64>) -> Vector3<f64> {
    let n = v.norm();
    if n > 1e-12 { v / n } else { fallback }
}

/// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection §5.1.5).
fn closest_on_triangle(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> Point3<f64> {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return *c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// Is `p` inside the shape, shrunk by `margin_m` (a mesh counts as having no inside)?
pub fn contains(shape: &Shape, p: &Point3<f64>, margin_m: f64) -> bool {
    match shape {
        Shape::Sphere { radius_m } => p.coords.norm() < radius_m - margin_m,
        Shape::Capsule { radius_m, length_m } => {
            let h = 0.5 * length_m;
            let axis = Vector3::new(0.0, 0.0, p.z.clamp(-h, h));
            (p.coords - axis).norm() < radius_m - margin_m
        }
        Shape::Cylinder { radius_m, length_m } => {
            (p.x * p.x + p.y * p.y).sqrt() < radius_m - margin_m
                && p.z.abs() < 0.5 * length_m - margin_m
        }
        Shape::Box { half_extents_m } => (0..3).all(|k| p[k].abs() < half_extents_m[k] - margin_m),
        Shape::Mesh { .. } => false,
    }
}

/// Surface area of the shape.
pub fn area(shape: &Shape) -> f64 {
    use std::f64::consts::PI;
    match shape {
        Shape::Sphere { radius_m } => 4.0 * PI * radius_m * radius_m,
        Shape::Capsule { radius_m, length_m } => {
            2.0 * PI * radius_m * length_m + 4.0 * PI * radius_m * radius_m
        }
        Shape::Cylinder { radius_m, length_m } => {
            2.0 * PI * radius_m * length_m + 2.0 * PI * radius_m * radius_m
        }
        Shape::Box { half_extents_m: h } => 8.0 * (h.x * h.y + h.y * h.z + h.x * h.z),
        Shape::Mesh {
            vertices_m,
            triangles,
        } => triangles.iter().map(|t| triangle_area(vertices_m, t)).sum(),
    }
}

fn triangle_area(v: &[Point3<f64>], t: &[u32; 3]) -> f64 {
    match (
        v.get(t[0] as usize),
        v.get(t[1] as usize),
        v.get(t[2] as usize),
    ) {
        (Some(a), Some(b), Some(c)) => 0.5 * (b - a).cross(&(c - a)).norm(),
        _ => 0.0,
    }
}

/// A point drawn uniformly over the shape's surface, with its outward normal.
pub fn sample_surface<R: Rng>(shape: &Shape, rng: &mut R) -> (Point3<f64>, Vector3<f64>) {
    use std::f64::consts::PI;
    let sphere_dir = |rng: &mut R| {
        let z: f64 = rng.random_range(-1.0..1.0);
        let phi: f64 = rng.random_range(0.0..2.0 * PI);
        let s = (1.0 - z * z).sqrt();
        Vector3::new(s * phi.cos(), s * phi.sin(), z)
    };
    match shape {
        Shape::Sphere { radius_m } => {
            let n = sphere_dir(rng);
            (Point3::from(n * *radius_m), n)
        }
        Shape::Capsule { radius_m, length_m } => {
            let side = 2.0 * PI * radius_m * length_m;
            let caps = 4.0 * PI * radius_m * radius_m;
            if rng.random_range(0.0..side + caps) < side {
                let phi: f64 = rng.random_range(0.0..2.0 * PI);
                let z = rng.random_range(-0.5..0.5) * length_m;
                let n = Vector3::new(phi.cos(), phi.sin(), 0.0);
                (Point3::new(n.x * radius_m, n.y * radius_m, z), n)
            } else {
                let n = sphere_dir(rng);
                let c = Vector3::new(0.0, 0.0, 0.5 * length_m * n.z.signum());
                (Point3::from(c + n * *radius_m), n)
            }
        }
        Shape::Cylinder { radius_m, length_m } => {
            let side = 2.0 * PI * radius_m * length_m;
            let caps = 2.0 * PI * radius_m * radius_m;
            let phi: f64 = rng.random_range(0.0..2.0 * PI);
            if rng.random_range(0.0..side + caps) < side {
                let z = rng.random_range(-0.5..0.5) * length_m;
                let n = Vector3::new(phi.cos(), phi.sin(), 0.0);
                (Point3::new(n.x * radius_m, n.y * radius_m, z), n)
            } else {
                let r = radius_m * rng.random_range(0.0f64..1.0).sqrt();
                let s: f64 = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                (
                    Point3::new(r * phi.cos(), r * phi.sin(), s * 0.5 * length_m),
                    Vector3::new(0.0, 0.0, s),
                )
            }
        }
        Shape::Box { half_extents_m: h } => {
            let faces = [
                h.y * h.z,
                h.y * h.z,
                h.x * h.z,
                h.x * h.z,
                h.x * h.y,
                h.x * h.y,
            ];
            let total: f64 = faces.iter().sum();
            let mut pick = rng.random_range(0.0..total);
            let mut f = 0;
            while f < 5 && pick >= faces[f] {
                pick -= faces[f];
                f += 1;
            }
            let k = f / 2;
            let s = if f % 2 == 0 { 1.0 } else { -1.0 };
            let mut p = Point3::new(
                rng.random_range(-h.x..=h.x),
                rng.random_range(-h.y..=h.y),
                rng.random_range(-h.z..=h.z),
            );
            p[k] = s * h[k];
            let mut n = Vector3::zeros();
            n[k] = s;
            (p, n)
        }
        Shape::Mesh {
            vertices_m,
            triangles,
        } => {
            let total = area(shape);
            let mut pick = rng.random_range(0.0..total.max(1e-300));
            for t in triangles {
                let a = triangle_area(vertices_m, t);
                if pick < a || std::ptr::eq(t, triangles.last().unwrap_or(t)) {
                    let [a, b, c] = t.map(|i| vertices_m[i as usize]);
                    let (mut u, mut v): (f64, f64) =
                        (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
                    if u + v > 1.0 {
                        (u, v) = (1.0 - u, 1.0 - v);
                    }
                    let p = a + (b - a) * u + (c - a) * v;
                    return (p, unit_or(&(b - a).cross(&(c - a)), Vector3::z()));
                }
                pick -= a;
            }
            (Point3::origin(), Vector3::z())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn shapes() -> Vec<Shape> {
        let cube = Shape::Box {
            half_extents_m: Vector3::new(0.05, 0.05, 0.05),
        };
        // The same cube as a closed outward mesh.
        let v: Vec<Point3<f64>> = (0..8)
            .map(|i| {
                Point3::new(
                    if i & 1 == 1 { 0.05 } else { -0.05 },
                    if i & 2 == 2 { 0.05 } else { -0.05 },
                    if i & 4 == 4 { 0.05 } else { -0.05 },
                )
            })
            .collect();
        let tris = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        vec![
            Shape::Sphere { radius_m: 0.06 },
            Shape::Capsule {
                radius_m: 0.05,
                length_m: 0.2,
            },
            Shape::Cylinder {
                radius_m: 0.05,
                length_m: 0.1,
            },
            cube,
            Shape::Mesh {
                vertices_m: v,
                triangles: tris,
            },
        ]
    }

    /// A pushing line through a sampled surface point along the inward normal (tilted) enters the
    /// shape exactly at that point.
    #[test]
    fn line_entry_recovers_sampled_surface_points() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for shape in shapes() {
            for _ in 0..200 {
                let (p, n) = sample_surface(&shape, &mut rng);
                let tilt = Vector3::new(
                    rng.random_range(-0.3..0.3),
                    rng.random_range(-0.3..0.3),
                    rng.random_range(-0.3..0.3),
                );
                let d = (-n + tilt).normalize();
                if d.dot(&n) > -0.5 {
                    continue;
                }
                let origin = p - d * 0.37;
                let alpha = line_entry(&shape, &origin, &d).expect("line must hit");
                let hit = origin + d * alpha;
                assert!((hit - p).norm() < 1e-9, "{shape:?}: {hit} vs {p}");
                let (q, qn) = closest_surface_point(&shape, &p);
                assert!((q - p).norm() < 1e-9, "{shape:?}: closest {q} vs {p}");
                assert!(
                    qn.dot(&n) > 0.99
                        || matches!(
                            shape,
                            Shape::Box { .. } | Shape::Mesh { .. } | Shape::Cylinder { .. }
                        )
                );
            }
        }
    }

    #[test]
    fn lines_that_miss_give_none_and_inside_points_are_inside() {
        for shape in shapes() {
            assert_eq!(
                line_entry(&shape, &Point3::new(0.5, 0.5, 0.0), &Vector3::z()),
                None,
                "{shape:?}"
            );
            assert!(line_entry(&shape, &Point3::new(0.0, 0.0, 1.0), &-Vector3::z()).is_some());
            if !matches!(shape, Shape::Mesh { .. }) {
                assert!(contains(&shape, &Point3::new(0.0, 0.01, 0.01), 0.001));
                assert!(!contains(&shape, &Point3::new(0.3, 0.0, 0.0), 0.0));
            }
            assert!(area(&shape) > 0.0);
        }
    }
}
