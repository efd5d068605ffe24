//! Skin-based contact localization on the same arm, for comparison with the intrinsic method.
//!
//! The arm is covered with the body's skin mounting (`body::skin`): hexagonal cells on the link
//! surfaces, each with three normal force sensors (001 Table 1: 12 bit, 0–10 N, saturating). A
//! touch is a finger pad (centre plus six points 5 mm around it, each carrying a seventh of the
//! normal force); a pad point that lands on a cell's hexagon loads that cell's three sensors by the
//! lever rule (`body::skin::split_on_sensors`); a pad point in a gap between cells or on bare
//! surface is not felt. The skin knows its cell poses (a calibrated skin) and estimates a contact
//! as the force-weighted centroid of the loaded sensor points, projected onto the link surface,
//! with the summed normal force along the mean inward cell normal (the skin senses normal force
//! only).

use body::Robot;
use body::dynamics::PointForce;
use body::skin::{SkinLayout, inside_hexagon, split_on_sensors};
use nalgebra::{Isometry3, Point3, Vector3};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use super::IntrinsicError;
use super::geometry::closest_surface_point;

/// Electrical properties of the skin's force sensors and the estimator's thresholds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SkinSensing {
    /// Full scale of one force sensor (001 Table 1: 10 N); readings saturate there.
    pub range_n: f64,
    /// ADC resolution over 0..range (001 Table 1: 12 bit).
    pub bits: u32,
    /// White noise per reading (σ).
    pub noise_n: f64,
    /// A sensor counts as loaded above this reading.
    pub sensor_threshold_n: f64,
    /// Finger pad radius (pad points at this distance around the centre).
    pub pad_radius_m: f64,
    /// Loaded sensors farther apart than this belong to different contacts.
    pub cluster_radius_m: f64,
}

impl Default for SkinSensing {
    fn default() -> Self {
        Self {
            range_n: 10.0,
            bits: 12,
            noise_n: 0.01,
            sensor_threshold_n: 0.06,
            pad_radius_m: 0.005,
            cluster_radius_m: 0.06,
        }
    }
}

/// One skin contact estimate (world coordinates).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkinEstimate {
    pub link: String,
    pub point_m: Vector3<f64>,
    pub force_n: Vector3<f64>,
    /// How many force sensors saturated.
    pub saturated: usize,
}

#[derive(Debug, Clone)]
struct Cell {
    link: usize,
    pose_in_link: Isometry3<f64>,
    points: [Point3<f64>; 3],
}

/// The skin of one robot: cells grouped by link, sensing parameters and a noise source.
#[derive(Debug, Clone)]
pub struct SkinModel {
    robot: Robot,
    cells: Vec<Cell>,
    by_link: Vec<Vec<usize>>,
    pub sensing: SkinSensing,
}

impl SkinModel {
    pub fn new(
        robot: &Robot,
        layout: &SkinLayout,
        sensing: SkinSensing,
    ) -> Result<Self, IntrinsicError> {
        if !(sensing.range_n > 0.0 && (2..=24).contains(&sensing.bits) && sensing.noise_n >= 0.0) {
            return Err(IntrinsicError::BadParameter(
                "skin sensing: range_n > 0, bits in 2..=24, noise_n ≥ 0".into(),
            ));
        }
        let mut by_link = vec![Vec::new(); robot.links.len()];
        let mut cells = Vec::new();
        for c in layout.cells() {
            if c.link >= robot.links.len() {
                return Err(IntrinsicError::BadParameter(format!(
                    "skin cell on link #{} of robot `{}`, which has {} links",
                    c.link,
                    robot.name,
                    robot.links.len()
                )));
            }
            by_link[c.link].push(cells.len());
            cells.push(Cell {
                link: c.link,
                pose_in_link: c.pose_in_link,
                points: c.force_points_m,
            });
        }
        Ok(Self {
            robot: robot.clone(),
            cells,
            by_link,
            sensing,
        })
    }

    pub fn cell_count(&self) -> usize {
        self.cells.len()
    }

    /// Readings of every sensor (three per cell) for the contacts at link poses `poses`.
    pub fn readings(
        &self,
        poses: &[Isometry3<f64>],
        contacts: &[PointForce],
        rng: &mut ChaCha8Rng,
    ) -> Vec<[f64; 3]> {
        let mut load = vec![[0.0; 3]; self.cells.len()];
        let r = self.sensing.pad_radius_m;
        let pad: [(f64, f64); 7] = std::array::from_fn(|k| {
            if k == 0 {
                (0.0, 0.0)
            } else {
                let a = std::f64::consts::FRAC_PI_3 * (k - 1) as f64;
                (r * a.cos(), r * a.sin())
            }
        });
        for c in contacts {
            let Some(cells) = self.by_link.get(c.link) else {
                continue;
            };
            for &(dx, dy) in &pad {
                for &ci in cells {
                    let cell = &self.cells[ci];
                    let frame = poses[cell.link] * cell.pose_in_link;
                    let local = frame.inverse_transform_point(&Point3::from(c.point_m));
                    let (x, y) = (local.x + dx, local.y + dy);
                    if local.z.abs() > 0.015 || !inside_hexagon(x, y) {
                        continue;
                    }
                    let normal = frame.rotation * Vector3::z();
                    let f_n = (-c.force_n.dot(&normal)).max(0.0) / pad.len() as f64;
                    let parts = split_on_sensors(x, y, f_n);
                    for k in 0..3 {
                        load[ci][k] += parts[k];
                    }
                    break;
                }
            }
        }
        let noise = Normal::new(0.0, self.sensing.noise_n)
            .unwrap_or_else(|_| Normal::new(0.0, 0.0).expect("valid"));
        let lsb = self.sensing.range_n / (2f64.powi(self.sensing.bits as i32) - 1.0);
        load.iter()
            .map(|l| {
                l.map(|v| {
                    let noisy = (v + noise.sample(rng)).clamp(0.0, self.sensing.range_n);
                    (noisy / lsb).round() * lsb
                })
            })
            .collect()
    }

    /// Contacts from the readings: loaded sensors clustered by link and distance, each cluster's
    /// force-weighted centroid projected onto its link's surface.
    pub fn localize(&self, poses: &[Isometry3<f64>], readings: &[[f64; 3]]) -> Vec<SkinEstimate> {
        struct Loaded {
            link: usize,
            point: Point3<f64>,
            normal: Vector3<f64>,
            value: f64,
        }
        let mut loaded: Vec<Loaded> = Vec::new();
        for (cell, r) in self.cells.iter().zip(readings) {
            let frame = poses[cell.link] * cell.pose_in_link;
            for (point, &value) in cell.points.iter().zip(r) {
                if value > self.sensing.sensor_threshold_n {
                    loaded.push(Loaded {
                        link: cell.link,
                        point: frame * point,
                        normal: frame.rotation * Vector3::z(),
                        value,
                    });
                }
            }
        }
        loaded.sort_by(|a, b| b.value.total_cmp(&a.value));
        let mut clusters: Vec<Vec<usize>> = Vec::new();
        for (i, l) in loaded.iter().enumerate() {
            let home = clusters.iter_mut().find(|c| {
                let seed = &loaded[c[0]];
                seed.link == l.link
                    && (seed.point - l.point).norm() <= self.sensing.cluster_radius_m
            });
            match home {
                Some(c) => c.push(i),
                None => clusters.push(vec![i]),
            }
        }
        let full = self.sensing.range_n * (1.0 - 1e-9);
        clusters
            .iter()
            .map(|c| {
                let total: f64 = c.iter().map(|&i| loaded[i].value).sum();
                let centroid = c.iter().fold(Vector3::zeros(), |acc, &i| {
                    acc + loaded[i].point.coords * loaded[i].value
                }) / total;
                let normal = c
                    .iter()
                    .fold(Vector3::zeros(), |acc, &i| {
                        acc + loaded[i].normal * loaded[i].value
                    })
                    .normalize();
                let link = loaded[c[0]].link;
                let point =
                    project_on_link(&self.robot, link, &poses[link], &Point3::from(centroid));
                SkinEstimate {
                    link: self.robot.links[link].name.clone(),
                    point_m: point.coords,
                    force_n: -normal * total,
                    saturated: c.iter().filter(|&&i| loaded[i].value >= full).count(),
                }
            })
            .collect()
    }
}

/// The closest point on any of the link's collision surfaces (world coordinates).
pub fn project_on_link(
    robot: &Robot,
    link: usize,
    pose: &Isometry3<f64>,
    p: &Point3<f64>,
) -> Point3<f64> {
    robot.links[link]
        .collision
        .iter()
        .map(|g| {
            let frame = pose * g.origin;
            frame * closest_surface_point(&g.shape, &frame.inverse_transform_point(p)).0
        })
        .min_by(|a, b| (a - p).norm().total_cmp(&(b - p).norm()))
        .unwrap_or(*p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use body::builtin::sara::{HOME_Q_RAD, sara};
    use body::skin::default_skin;
    use rand::SeedableRng;

    /// A touch in the middle of a cell is found within a few millimetres, with its normal force;
    /// a touch beyond the sensor range saturates the skin.
    #[test]
    fn skin_finds_a_touch_on_a_cell_and_saturates_above_its_range() {
        let robot = sara().unwrap();
        let layout = default_skin(&robot).unwrap();
        let skin = SkinModel::new(&robot, &layout, SkinSensing::default()).unwrap();
        assert!(skin.cell_count() > 50, "{} cells", skin.cell_count());
        let poses = robot.link_poses(&HOME_Q_RAD);
        let link = robot.link_index("sara/link3").unwrap();
        let cell = layout.cells().find(|c| c.link == link).unwrap();
        let frame = poses[link] * cell.pose_in_link;
        let normal = frame.rotation * Vector3::z();
        let on_cell = frame * Point3::new(0.002, -0.003, 0.0);
        let p = project_on_link(&robot, link, &poses[link], &on_cell);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for (f, expect_saturated) in [(2.0, false), (60.0, true)] {
            let touch = PointForce {
                link,
                point_m: p.coords,
                force_n: -normal * f,
            };
            let est = skin.localize(&poses, &skin.readings(&poses, &[touch], &mut rng));
            assert_eq!(est.len(), 1, "{est:?}");
            let e = &est[0];
            assert_eq!(e.link, "sara/link3");
            assert!(
                (e.point_m - p.coords).norm() < 0.004,
                "error {}",
                (e.point_m - p.coords).norm()
            );
            assert_eq!(e.saturated > 0, expect_saturated);
            if expect_saturated {
                assert!(
                    e.force_n.norm() < 0.6 * f,
                    "saturated skin reads {}",
                    e.force_n.norm()
                );
            } else {
                assert!(
                    (e.force_n.norm() - f).abs() < 0.05,
                    "reads {}",
                    e.force_n.norm()
                );
            }
        }
        let none = skin.localize(&poses, &skin.readings(&poses, &[], &mut rng));
        assert!(
            none.is_empty(),
            "noise alone must not be a contact: {none:?}"
        );
    }
}
