//! Button shapes on a link surface (000 "Virtual buttons", Fig. 8): circles and polygons, taught
//! by touching feature points (circle: centre, then a point of the circumference; polygon: the
//! corners) or made from templates.
//!
//! Points are in the frame of the link the button is placed on, so a button stays where it is
//! on the surface while the link moves.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::ButtonError;

/// How far (m) a contact may lie off the shape's plane and still count as on it (curved links).
pub const SURFACE_TOLERANCE_M: f64 = 0.02;

/// How far (m) outside a shape's outline a contact may lie and still count as inside. A button's
/// outline is taught, and its presses located, from the cells' calibrated positions, which a
/// real skin knows only to its reconstruction's accuracy (2 mm RMS assumed, `hexskin
/// calibrate`); a press on the outline itself — a corner's own cell row — must not depend on
/// which side of it that error falls. 5 mm is 2.5 times the assumed RMS error.
pub const OUTLINE_TOLERANCE_M: f64 = 0.005;

/// A shape on the surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    Circle {
        centre_m: Point3<f64>,
        /// Unit surface normal at the centre.
        normal: Vector3<f64>,
        radius_m: f64,
    },
    Polygon {
        /// Corners in order (either sense).
        corners_m: Vec<Point3<f64>>,
        /// Unit normal of the polygon's plane.
        normal: Vector3<f64>,
    },
}

fn unit(v: Vector3<f64>, what: &str) -> Result<Vector3<f64>, ButtonError> {
    let n = v.norm();
    if !(n.is_finite() && n > 1e-9) {
        return Err(ButtonError::Degenerate {
            what: format!("{what} has no direction"),
        });
    }
    Ok(v / n)
}

fn finite(p: &Point3<f64>, what: &str) -> Result<(), ButtonError> {
    if p.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ButtonError::Degenerate {
            what: format!("{what} is not finite"),
        })
    }
}

/// Distance from `p` to the closed outline through `pts` (plane coordinates).
fn distance_to_outline(p: (f64, f64), pts: &[(f64, f64)]) -> f64 {
    let mut best = f64::INFINITY;
    for i in 0..pts.len() {
        let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
        let (ex, ey) = (b.0 - a.0, b.1 - a.1);
        let len2 = ex * ex + ey * ey;
        let t = if len2 > 0.0 {
            (((p.0 - a.0) * ex + (p.1 - a.1) * ey) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (dx, dy) = (p.0 - a.0 - t * ex, p.1 - a.1 - t * ey);
        best = best.min((dx * dx + dy * dy).sqrt());
    }
    best
}

/// An orthonormal basis (u, v) of the plane with normal `n`.
fn plane_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = n.cross(&a).normalize();
    (u, n.cross(&u))
}

impl Shape {
    /// Circle template.
    pub fn circle(
        centre_m: Point3<f64>,
        normal: Vector3<f64>,
        radius_m: f64,
    ) -> Result<Self, ButtonError> {
        finite(&centre_m, "circle centre")?;
        if !(radius_m.is_finite() && radius_m > 0.0) {
            return Err(ButtonError::Degenerate {
                what: format!("circle radius {radius_m} m"),
            });
        }
        Ok(Shape::Circle {
            centre_m,
            normal: unit(normal, "circle normal")?,
            radius_m,
        })
    }

    /// Circle taught by touching its centre, then a point on its circumference.
    pub fn circle_from_points(
        centre_m: Point3<f64>,
        rim_m: Point3<f64>,
        normal: Vector3<f64>,
    ) -> Result<Self, ButtonError> {
        let n = unit(normal, "circle normal")?;
        let d = rim_m - centre_m;
        // radius measured in the plane of the surface
        let radius = (d - n * d.dot(&n)).norm();
        Self::circle(centre_m, n, radius)
    }

    /// Rectangle template: centre, normal, the direction of the width, width and height.
    pub fn rectangle(
        centre_m: Point3<f64>,
        normal: Vector3<f64>,
        width_dir: Vector3<f64>,
        width_m: f64,
        height_m: f64,
    ) -> Result<Self, ButtonError> {
        finite(&centre_m, "rectangle centre")?;
        let n = unit(normal, "rectangle normal")?;
        let u = unit(
            width_dir - n * width_dir.dot(&n),
            "rectangle width direction",
        )?;
        let v = n.cross(&u);
        if !(width_m > 0.0 && height_m > 0.0 && width_m.is_finite() && height_m.is_finite()) {
            return Err(ButtonError::Degenerate {
                what: format!("rectangle {width_m} m × {height_m} m"),
            });
        }
        let (hw, hh) = (width_m / 2.0, height_m / 2.0);
        let corners = [(-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh)]
            .iter()
            .map(|&(a, b)| centre_m + u * a + v * b)
            .collect();
        Self::polygon(corners, Some(n))
    }

    /// Polygon taught by touching its corners in order. The plane normal is Newell's normal of
    /// the corners, turned to agree with `surface_normal` when given.
    pub fn polygon(
        corners_m: Vec<Point3<f64>>,
        surface_normal: Option<Vector3<f64>>,
    ) -> Result<Self, ButtonError> {
        if corners_m.len() < 3 {
            return Err(ButtonError::TooFewCorners {
                found: corners_m.len(),
            });
        }
        for c in &corners_m {
            finite(c, "polygon corner")?;
        }
        let mut newell = Vector3::zeros();
        for (i, a) in corners_m.iter().enumerate() {
            let b = corners_m[(i + 1) % corners_m.len()];
            newell += a.coords.cross(&b.coords);
        }
        // |Newell| = twice the area; below 1 mm² the corners are collinear
        if newell.norm() < 2e-6 {
            return Err(ButtonError::Degenerate {
                what: "polygon corners are collinear".into(),
            });
        }
        let mut normal = newell.normalize();
        if surface_normal.is_some_and(|s| s.dot(&normal) < 0.0) {
            normal = -normal;
        }
        Ok(Shape::Polygon { corners_m, normal })
    }

    /// Is a point (link frame) on the shape: within [`SURFACE_TOLERANCE_M`] of its plane and
    /// inside its outline.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        match self {
            Shape::Circle {
                centre_m,
                normal,
                radius_m,
            } => {
                let d = p - centre_m;
                let off = d.dot(normal);
                off.abs() <= SURFACE_TOLERANCE_M
                    && (d - normal * off).norm() <= *radius_m + OUTLINE_TOLERANCE_M
            }
            Shape::Polygon { corners_m, normal } => {
                let o = corners_m[0];
                let d = p - o;
                if d.dot(normal).abs() > SURFACE_TOLERANCE_M {
                    return false;
                }
                let (u, v) = plane_basis(normal);
                let flat = |q: &Point3<f64>| {
                    let e = q - o;
                    (e.dot(&u), e.dot(&v))
                };
                let (x, y) = flat(p);
                let pts: Vec<(f64, f64)> = corners_m.iter().map(flat).collect();
                // even-odd ray casting
                let mut inside = false;
                let mut j = pts.len() - 1;
                for i in 0..pts.len() {
                    let (xi, yi) = pts[i];
                    let (xj, yj) = pts[j];
                    if (yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi {
                        inside = !inside;
                    }
                    j = i;
                }
                inside || distance_to_outline((x, y), &pts) <= OUTLINE_TOLERANCE_M
            }
        }
    }

    /// The shape moved by `offset_m` (drag and drop).
    pub fn translated(&self, offset_m: &Vector3<f64>) -> Shape {
        match self {
            Shape::Circle {
                centre_m,
                normal,
                radius_m,
            } => Shape::Circle {
                centre_m: centre_m + offset_m,
                normal: *normal,
                radius_m: *radius_m,
            },
            Shape::Polygon { corners_m, normal } => Shape::Polygon {
                corners_m: corners_m.iter().map(|c| c + offset_m).collect(),
                normal: *normal,
            },
        }
    }

    /// Centre (circle) or corner mean (polygon).
    pub fn centre(&self) -> Point3<f64> {
        match self {
            Shape::Circle { centre_m, .. } => *centre_m,
            Shape::Polygon { corners_m, .. } => Point3::from(
                corners_m.iter().map(|c| c.coords).sum::<Vector3<f64>>() / corners_m.len() as f64,
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taught_circle_radius_is_in_the_surface_plane() {
        let s = Shape::circle_from_points(
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.03, 0.0, 0.01),
            Vector3::z(),
        )
        .unwrap();
        assert!(s.contains(&Point3::new(0.0, 0.029, 0.0)));
        // the outline tolerance: 4 mm outside counts, 6 mm does not
        assert!(s.contains(&Point3::new(0.0, 0.034, 0.0)));
        assert!(!s.contains(&Point3::new(0.0, 0.036, 0.0)));
        assert!(!s.contains(&Point3::new(0.0, 0.0, 0.05)), "off the surface");
    }

    #[test]
    fn polygon_contains_by_outline() {
        // an L-shaped hexagon
        let c = [
            (0.0, 0.0),
            (0.04, 0.0),
            (0.04, 0.02),
            (0.02, 0.02),
            (0.02, 0.04),
            (0.0, 0.04),
        ];
        let s = Shape::polygon(
            c.iter().map(|&(x, y)| Point3::new(x, y, 0.0)).collect(),
            Some(Vector3::z()),
        )
        .unwrap();
        assert!(s.contains(&Point3::new(0.01, 0.03, 0.0)));
        assert!(s.contains(&Point3::new(0.03, 0.01, 0.0)));
        assert!(!s.contains(&Point3::new(0.03, 0.03, 0.0)));
        // the outline tolerance: 4 mm outside an edge counts, 6 mm does not
        assert!(s.contains(&Point3::new(0.01, -0.004, 0.0)));
        assert!(!s.contains(&Point3::new(0.01, -0.006, 0.0)));
        assert!(
            !s.contains(&Point3::new(0.045, 0.025, 0.0)),
            "{OUTLINE_TOLERANCE_M} m off a corner"
        );
        let r = Shape::rectangle(Point3::origin(), Vector3::x(), Vector3::y(), 0.1, 0.02).unwrap();
        assert!(r.contains(&Point3::new(0.0, 0.045, 0.005)));
        assert!(!r.contains(&Point3::new(0.0, 0.0, 0.015)));
    }

    #[test]
    fn degenerate_shapes_are_errors() {
        let p = |x| Point3::new(x, 0.0, 0.0);
        assert!(matches!(
            Shape::polygon(vec![p(0.0), p(0.1)], None),
            Err(ButtonError::TooFewCorners { found: 2 })
        ));
        assert!(Shape::polygon(vec![p(0.0), p(0.1), p(0.2)], None).is_err());
        assert!(Shape::circle_from_points(p(0.0), p(0.0), Vector3::z()).is_err());
        assert!(Shape::circle(p(0.0), Vector3::zeros(), 0.1).is_err());
    }
}
