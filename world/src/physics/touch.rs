//! Scripted touches: a fingertip pressing a point of a link with a force profile, possibly moving.

use nalgebra::{Point3, Vector3};

use crate::scene::{TouchConfig, TouchKey};
use body::BodyError;

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

fn non_negative(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

/// A touch ready to run: keys checked, every key with its point.
#[derive(Debug, Clone, PartialEq)]
pub struct Touch {
    pub name: String,
    pub link: usize,
    pub keys: Vec<(TouchKey, Point3<f64>)>,
    pub radius_m: f64,
    pub finger_radius_m: f64,
    pub direction: Option<Vector3<f64>>,
}

/// State of a touch at one instant (link frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TouchSample {
    pub force_n: f64,
    pub point_m: Point3<f64>,
    pub gap_m: f64,
}

impl Touch {
    pub fn new(index: usize, c: &TouchConfig, link: usize) -> Result<Self, BodyError> {
        let name = c.name.clone().unwrap_or_else(|| format!("touch {index}"));
        let what = format!("touch `{name}`");
        if c.keys.is_empty() {
            return Err(BodyError::Invalid(format!(
                "{what}: needs at least one key"
            )));
        }
        let mut keys = Vec::with_capacity(c.keys.len());
        let mut last: Option<Point3<f64>> = None;
        for (i, k) in c.keys.iter().enumerate() {
            if i > 0 && k.t_s.partial_cmp(&c.keys[i - 1].t_s) != Some(std::cmp::Ordering::Greater) {
                return Err(BodyError::Invalid(format!(
                    "{what}: key times must increase (key {i})"
                )));
            }
            if !non_negative(k.force_n) || !non_negative(k.gap_m) {
                return Err(BodyError::Invalid(format!(
                    "{what}: key {i} needs force_n ≥ 0 and gap_m ≥ 0"
                )));
            }
            let p = match (k.point_m, last) {
                (Some(p), _) => Point3::from(p),
                (None, Some(p)) => p,
                (None, None) => {
                    return Err(BodyError::Invalid(format!(
                        "{what}: the first key needs `point_m`"
                    )));
                }
            };
            last = Some(p);
            keys.push((*k, p));
        }
        if !positive(c.radius_m) || !positive(c.finger_radius_m) {
            return Err(BodyError::Invalid(format!(
                "{what}: radius_m and finger_radius_m must be > 0"
            )));
        }
        let direction = match c.direction {
            Some(d) => {
                let v = Vector3::from(d);
                if !v.norm().is_finite() || v.norm() <= 1e-9 {
                    return Err(BodyError::Invalid(format!(
                        "{what}: direction must not be zero"
                    )));
                }
                Some(v.normalize())
            }
            None => None,
        };
        Ok(Self {
            name,
            link,
            keys,
            radius_m: c.radius_m,
            finger_radius_m: c.finger_radius_m,
            direction,
        })
    }

    /// The touch at time `t_s`: interpolated linearly between keys; before the first key and after
    /// the last it does not press (force 0) and the finger is away.
    pub fn sample(&self, t_s: f64) -> Option<TouchSample> {
        let first = &self.keys[0];
        let last = &self.keys[self.keys.len() - 1];
        if t_s < first.0.t_s || t_s > last.0.t_s {
            return None;
        }
        let i = self.keys.iter().rposition(|k| k.0.t_s <= t_s).unwrap_or(0);
        let (a, pa) = &self.keys[i];
        let Some((b, pb)) = self.keys.get(i + 1) else {
            return Some(TouchSample {
                force_n: a.force_n,
                point_m: *pa,
                gap_m: a.gap_m,
            });
        };
        let s = (t_s - a.t_s) / (b.t_s - a.t_s);
        Some(TouchSample {
            force_n: a.force_n + s * (b.force_n - a.force_n),
            point_m: Point3::from(pa.coords.lerp(&pb.coords, s)),
            gap_m: a.gap_m + s * (b.gap_m - a.gap_m),
        })
    }
}
