//! Convex primitives in their own frame: signed distance, ray casting, extent. Cylinders and
//! capsules run along z and are centred at the origin.

use nalgebra::{Isometry3, Point3, Vector3};

/// A convex solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Primitive {
    Box { half_extents_m: Vector3<f64> },
    Cylinder { radius_m: f64, half_length_m: f64 },
    Sphere { radius_m: f64 },
    Capsule { radius_m: f64, half_length_m: f64 },
}

/// Entry and exit of a ray through a slab `lo ≤ o + t·d ≤ hi` along one axis.
fn slab(o: f64, d: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
    if d.abs() < 1e-15 {
        return (o >= lo && o <= hi).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let (a, b) = ((lo - o) / d, (hi - o) / d);
    Some((a.min(b), a.max(b)))
}

/// Entry and exit of a ray through the infinite cylinder x² + y² ≤ r².
fn tube(o: &Point3<f64>, d: &Vector3<f64>, r: f64) -> Option<(f64, f64)> {
    let a = d.x * d.x + d.y * d.y;
    let c = o.x * o.x + o.y * o.y - r * r;
    if a < 1e-15 {
        return (c <= 0.0).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let b = o.x * d.x + o.y * d.y;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    Some(((-b - s) / a, (-b + s) / a))
}

fn ball(o: &Vector3<f64>, d: &Vector3<f64>, r: f64) -> Option<(f64, f64)> {
    let b = o.dot(d);
    let c = o.norm_squared() - r * r;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    Some((-b - s, -b + s))
}

fn meet(a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> Option<(f64, f64)> {
    let (a, b) = (a?, b?);
    let lo = a.0.max(b.0);
    let hi = a.1.min(b.1);
    (lo <= hi).then_some((lo, hi))
}

/// First non-negative parameter of an interval (0 if the origin is inside).
fn first_hit(iv: Option<(f64, f64)>, t_max: f64) -> Option<f64> {
    let (lo, hi) = iv?;
    if hi < 0.0 {
        return None;
    }
    let t = lo.max(0.0);
    (t <= t_max).then_some(t)
}

impl Primitive {
    /// Signed distance from a point (negative inside).
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        match *self {
            Primitive::Sphere { radius_m } => p.coords.norm() - radius_m,
            Primitive::Box { half_extents_m } => {
                let q = p.coords.abs() - half_extents_m;
                q.sup(&Vector3::zeros()).norm() + q.max().min(0.0)
            }
            Primitive::Cylinder {
                radius_m,
                half_length_m,
            } => {
                let dx = (p.x * p.x + p.y * p.y).sqrt() - radius_m;
                let dz = p.z.abs() - half_length_m;
                let outside = (dx.max(0.0).powi(2) + dz.max(0.0).powi(2)).sqrt();
                outside + dx.max(dz).min(0.0)
            }
            Primitive::Capsule {
                radius_m,
                half_length_m,
            } => {
                let z = p.z.clamp(-half_length_m, half_length_m);
                (p.coords - Vector3::new(0.0, 0.0, z)).norm() - radius_m
            }
        }
    }

    /// Distance along the unit ray `o + t·d` to the surface, within `t_max` (0 when `o` is inside).
    pub fn ray_cast(&self, o: &Point3<f64>, d: &Vector3<f64>, t_max: f64) -> Option<f64> {
        match *self {
            Primitive::Sphere { radius_m } => first_hit(ball(&o.coords, d, radius_m), t_max),
            Primitive::Box { half_extents_m: h } => {
                let iv = meet(
                    meet(slab(o.x, d.x, -h.x, h.x), slab(o.y, d.y, -h.y, h.y)),
                    slab(o.z, d.z, -h.z, h.z),
                );
                first_hit(iv, t_max)
            }
            Primitive::Cylinder {
                radius_m,
                half_length_m,
            } => first_hit(
                meet(
                    tube(o, d, radius_m),
                    slab(o.z, d.z, -half_length_m, half_length_m),
                ),
                t_max,
            ),
            Primitive::Capsule {
                radius_m,
                half_length_m,
            } => {
                let body = first_hit(
                    meet(
                        tube(o, d, radius_m),
                        slab(o.z, d.z, -half_length_m, half_length_m),
                    ),
                    t_max,
                );
                let ends = [half_length_m, -half_length_m].map(|z| {
                    first_hit(
                        ball(&(o.coords - Vector3::new(0.0, 0.0, z)), d, radius_m),
                        t_max,
                    )
                });
                [body, ends[0], ends[1]]
                    .into_iter()
                    .flatten()
                    .min_by(f64::total_cmp)
            }
        }
    }

    /// Radius of a sphere about the origin that holds the primitive.
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            Primitive::Sphere { radius_m } => radius_m,
            Primitive::Box { half_extents_m } => half_extents_m.norm(),
            Primitive::Cylinder {
                radius_m,
                half_length_m,
            } => (radius_m * radius_m + half_length_m * half_length_m).sqrt(),
            Primitive::Capsule {
                radius_m,
                half_length_m,
            } => radius_m + half_length_m,
        }
    }

    /// Lowest world z of the primitive placed at `pose`.
    pub fn lowest_z(&self, pose: &Isometry3<f64>) -> f64 {
        let c = pose.translation.vector.z;
        let axis_z = |i: usize| pose.rotation.to_rotation_matrix().matrix()[(2, i)];
        match *self {
            Primitive::Sphere { radius_m } => c - radius_m,
            Primitive::Box { half_extents_m: h } => {
                c - (axis_z(0).abs() * h.x + axis_z(1).abs() * h.y + axis_z(2).abs() * h.z)
            }
            Primitive::Cylinder {
                radius_m,
                half_length_m,
            } => {
                let az = axis_z(2);
                c - (az.abs() * half_length_m + radius_m * (1.0 - az * az).max(0.0).sqrt())
            }
            Primitive::Capsule {
                radius_m,
                half_length_m,
            } => c - (axis_z(2).abs() * half_length_m + radius_m),
        }
    }

    /// Outward surface normal near `p` (gradient of the signed distance, central differences).
    pub fn normal(&self, p: &Point3<f64>) -> Vector3<f64> {
        let e = 1e-6;
        let g = Vector3::new(
            self.signed_distance(&(p + Vector3::x() * e))
                - self.signed_distance(&(p - Vector3::x() * e)),
            self.signed_distance(&(p + Vector3::y() * e))
                - self.signed_distance(&(p - Vector3::y() * e)),
            self.signed_distance(&(p + Vector3::z() * e))
                - self.signed_distance(&(p - Vector3::z() * e)),
        );
        let n = g.norm();
        if n > 1e-12 { g / n } else { Vector3::z() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_and_distance_agree_on_each_primitive() {
        let prims = [
            Primitive::Sphere { radius_m: 0.1 },
            Primitive::Box {
                half_extents_m: Vector3::new(0.1, 0.2, 0.3),
            },
            Primitive::Cylinder {
                radius_m: 0.1,
                half_length_m: 0.2,
            },
            Primitive::Capsule {
                radius_m: 0.1,
                half_length_m: 0.2,
            },
        ];
        let o = Point3::new(0.5, 0.03, 0.02);
        let d = -Vector3::x();
        for p in prims {
            let t = p.ray_cast(&o, &d, 1.0).expect("ray hits");
            let hit = o + d * t;
            assert!(
                p.signed_distance(&hit).abs() < 1e-9,
                "{p:?}: hit at {t} has distance {}",
                p.signed_distance(&hit)
            );
            assert!(p.signed_distance(&(o + d * (t * 0.99))) > 0.0);
            assert_eq!(
                p.ray_cast(&o, &Vector3::x(), 1.0),
                None,
                "{p:?}: ray pointing away must miss"
            );
            assert_eq!(
                p.ray_cast(&Point3::origin(), &d, 1.0),
                Some(0.0),
                "{p:?}: inside reads 0"
            );
        }
    }
}
