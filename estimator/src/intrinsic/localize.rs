//! Contact localization from the observer residual (000 eq. 10–11).
//!
//! The base sensor collects every interaction; the wrist sensor only those beyond the wrist. The
//! wrench on the structure is split off at the base (eq. 10): τ_surf = τ_b − Adᵀ τ_ee. A touch is
//! a pure force, so its line of action passes through x = −S(f)^# m = f × m / ‖f‖² and runs along
//! f (eq. 11). The contact is where that line enters the surface of the touched link going along
//! the force (the force pushes into the surface). The touched link is the one whose entry point
//! best explains the external joint torques (joints beyond the contact feel nothing). The same
//! is repeated for the wrist wrench on the links beyond the wrist. At most two simultaneous
//! contacts: one on the structure, one beyond the wrist.

use body::dynamics::point_wrench;
use nalgebra::{Isometry3, Point3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use super::IntrinsicError;
use super::geometry::{closest_surface_point, line_entry};
use super::observer::Residual;
use super::sensors::SensorLayout;

/// Where a contact estimate comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactRegion {
    /// On the structure between the base and the wrist sensor (eq. 10).
    Structure,
    /// Beyond the wrist sensor (end effector / tool).
    EndEffector,
}

/// One estimated contact, in world (= base, for a robot at the origin) coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactEstimate {
    /// Name of the touched link.
    pub link: String,
    pub region: ContactRegion,
    /// Contact point on the link surface.
    pub point_m: Vector3<f64>,
    /// Force applied to the robot.
    pub force_n: Vector3<f64>,
    /// Distance from the line of action to the reported point (0 when the line enters the link).
    pub line_miss_m: f64,
}

/// Detection thresholds (000: 2–4 N on the structure, 0.5–2 N beyond the end effector, by robot
/// velocity): the low value at rest, rising linearly to the high value at `speed_high_rad_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LocalizerConfig {
    pub structure_threshold_n: [f64; 2],
    pub end_effector_threshold_n: [f64; 2],
    /// Joint speed (max |q̇|) at which the thresholds reach their high values.
    pub speed_high_rad_s: f64,
    /// How far a line may pass beside a link and still be snapped onto it.
    pub max_line_miss_m: f64,
}

impl Default for LocalizerConfig {
    fn default() -> Self {
        Self {
            structure_threshold_n: [2.0, 4.0],
            end_effector_threshold_n: [0.5, 2.0],
            speed_high_rad_s: 1.0,
            max_line_miss_m: 0.02,
        }
    }
}

impl LocalizerConfig {
    fn threshold(&self, band: [f64; 2], speed_rad_s: f64) -> f64 {
        let s = (speed_rad_s / self.speed_high_rad_s).clamp(0.0, 1.0);
        band[0] + s * (band[1] - band[0])
    }
}

/// Localizes up to two contacts from a residual.
#[derive(Debug, Clone)]
pub struct Localizer {
    layout: SensorLayout,
    pub config: LocalizerConfig,
    structure_links: Vec<usize>,
    end_effector_links: Vec<usize>,
    /// For every link: the DoFs whose joints move it.
    moving_dofs: Vec<Vec<usize>>,
    /// For every DoF: the index of its joint.
    dof_joints: Vec<usize>,
}

impl Localizer {
    pub fn new(layout: &SensorLayout, config: LocalizerConfig) -> Result<Self, IntrinsicError> {
        let ok = |b: [f64; 2]| b[0].is_finite() && b[0] >= 0.0 && b[1] >= b[0];
        let speed_ok = config.speed_high_rad_s.is_finite() && config.speed_high_rad_s > 0.0;
        let valid =
            ok(config.structure_threshold_n) && ok(config.end_effector_threshold_n) && speed_ok;
        if !valid {
            return Err(IntrinsicError::BadParameter(
                "localizer: thresholds must be [low, high] with 0 ≤ low ≤ high and speed_high_rad_s > 0".into(),
            ));
        }
        let robot = &layout.robot;
        let (mut structure_links, mut end_effector_links) = (Vec::new(), Vec::new());
        for (li, l) in robot.links.iter().enumerate() {
            if l.collision.is_empty() || !robot.is_ancestor(layout.base_link, li) {
                continue;
            }
            if layout.beyond_wrist(li) {
                end_effector_links.push(li)
            } else {
                structure_links.push(li)
            }
        }
        let moving_dofs = (0..robot.links.len())
            .map(|li| {
                (0..robot.dof())
                    .filter(|&d| robot.dof_moves_link(d, li))
                    .collect()
            })
            .collect();
        let dof_joints = (0..robot.dof())
            .map(|d| {
                robot
                    .joints
                    .iter()
                    .position(|j| j.dof == Some(d))
                    .unwrap_or(0)
            })
            .collect();
        Ok(Self {
            layout: layout.clone(),
            config,
            structure_links,
            end_effector_links,
            moving_dofs,
            dof_joints,
        })
    }

    /// Links on the structure and beyond the wrist that can be touched.
    pub fn touchable_links(&self) -> (&[usize], &[usize]) {
        (&self.structure_links, &self.end_effector_links)
    }

    /// Estimate the contacts from a residual, at the link poses and joint twists of the step
    /// (from [`super::MomentumObserver::poses`] and `joint_twists`), with `speed_rad_s` = max |q̇|.
    pub fn localize(
        &self,
        residual: &Residual,
        poses: &[Isometry3<f64>],
        joint_twists: &[Vector6<f64>],
        speed_rad_s: f64,
    ) -> Vec<ContactEstimate> {
        let robot = &self.layout.robot;
        let base_w = residual.base.to_world(&poses[self.layout.base_link]);
        let wrist_w = residual.wrist.to_world(&poses[self.layout.wrist_link]);
        // 000 eq. 10: the structure's share of the base wrench.
        let surf_w = base_w - wrist_w;
        let mut out = Vec::with_capacity(2);
        // Joint torques explained by the wrist wrench (every joint is before the wrist).
        let mut tau_left: Vec<f64> = residual.joints_nm.clone();
        let dof_twist = |d: usize| joint_twists[self.dof_joints[d]];
        let ee_thr = self
            .config
            .threshold(self.config.end_effector_threshold_n, speed_rad_s);
        if force_of(&wrist_w).norm() >= ee_thr
            && let Some(c) = self.on_links(
                &wrist_w,
                &self.end_effector_links,
                poses,
                None,
                ContactRegion::EndEffector,
            )
        {
            for (d, t) in tau_left.iter_mut().enumerate() {
                *t -= dof_twist(d).dot(&wrist_w);
            }
            out.push(c);
        }
        let st_thr = self
            .config
            .threshold(self.config.structure_threshold_n, speed_rad_s);
        if force_of(&surf_w).norm() >= st_thr {
            let judge = |link: usize, w: &Vector6<f64>| -> f64 {
                (0..robot.dof())
                    .map(|d| {
                        let pred = if self.moving_dofs[link].contains(&d) {
                            dof_twist(d).dot(w)
                        } else {
                            0.0
                        };
                        (tau_left[d] - pred).powi(2)
                    })
                    .sum()
            };
            if let Some(c) = self.on_links(
                &surf_w,
                &self.structure_links,
                poses,
                Some(&judge),
                ContactRegion::Structure,
            ) {
                out.push(c);
            }
        }
        out
    }

    /// Line of action of `w` (000 eq. 11) against the surfaces of `links`; with `judge`, the
    /// candidate link with the smallest joint-torque mismatch wins, else the first entry.
    fn on_links(
        &self,
        w: &Vector6<f64>,
        links: &[usize],
        poses: &[Isometry3<f64>],
        judge: Option<&Judge<'_>>,
        region: ContactRegion,
    ) -> Option<ContactEstimate> {
        let f = force_of(w);
        let fnorm = f.norm();
        if fnorm < 1e-9 {
            return None;
        }
        let m = Vector3::new(w[0], w[1], w[2]);
        let x = Point3::from(f.cross(&m) / (fnorm * fnorm));
        let dir = f / fnorm;
        let robot = &self.layout.robot;
        // (score, alpha, link, point, miss)
        let mut best: Option<(f64, f64, usize, Point3<f64>, f64)> = None;
        let mut nearest: Option<(f64, usize, Point3<f64>)> = None;
        for &li in links {
            let mut entry: Option<f64> = None;
            for g in &robot.links[li].collision {
                let frame = poses[li] * g.origin;
                let o = frame.inverse_transform_point(&x);
                let d = frame.inverse_transform_vector(&dir);
                if let Some(a) = line_entry(&g.shape, &o, &d) {
                    entry = Some(entry.map_or(a, |e: f64| e.min(a)));
                } else {
                    // Near miss: the surface point closest to the line's closest approach.
                    let axis_point = frame.translation.vector;
                    let a = (axis_point - x.coords).dot(&dir);
                    let on_line = x + dir * a;
                    let (s, _) =
                        closest_surface_point(&g.shape, &frame.inverse_transform_point(&on_line));
                    let s_world = frame * s;
                    let miss = line_distance(&x, &dir, &s_world);
                    if nearest.is_none_or(|n| miss < n.0) {
                        nearest = Some((miss, li, s_world));
                    }
                }
            }
            if let Some(a) = entry {
                let p = x + dir * a;
                let score = judge.map_or(a, |j| j(li, &point_wrench(&p.coords, &f)));
                if best.is_none_or(|b| score < b.0) {
                    best = Some((score, a, li, p, 0.0));
                }
            }
        }
        let (li, p, miss) = match (best, nearest) {
            (Some(b), _) => (b.2, b.3, b.4),
            (None, Some(n)) if n.0 <= self.config.max_line_miss_m => (n.1, n.2, n.0),
            _ => return None,
        };
        Some(ContactEstimate {
            link: robot.links[li].name.clone(),
            region,
            point_m: p.coords,
            force_n: f,
            line_miss_m: miss,
        })
    }
}

/// Scores a candidate (link, pure-force wrench at the entry point): lower is better.
type Judge<'a> = dyn Fn(usize, &Vector6<f64>) -> f64 + 'a;

fn force_of(w: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(w[3], w[4], w[5])
}

fn line_distance(x: &Point3<f64>, dir: &Vector3<f64>, p: &Point3<f64>) -> f64 {
    let d = p - x;
    (d - dir * d.dot(dir)).norm()
}
