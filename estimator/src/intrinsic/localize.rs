//! Contact localization from the observer residual (000 eq. 10–11).
//!
//! The base sensor collects every interaction; the wrist sensor only those beyond the wrist. The
//! wrench on the structure is split off at the base (eq. 10): τ_surf = τ_b − Adᵀ τ_ee. A touch is
//! a pure force, so its line of action passes through x = −S(f)^# m = f × m / ‖f‖² and runs along
//! f (eq. 11). The contact is where that line enters the surface of the touched link going along
//! the force (the force pushes into the surface). The touched link is the one whose entry point
//! best explains the external joint torques (joints beyond the contact feel nothing). The same
//! is repeated for the wrist wrench on the links beyond the wrist.
//!
//! Two contacts on the structure (our extension, see [`Localizer::localize`]): when no single
//! contact explains the joint torques, the structure wrench is split between a link a and a link b
//! beyond it using the joints between them, which feel only the distal contact. That works when at
//! least four joints lie between the two touched links; closer pairs stay merged (reported as one
//! contact, or not at all). At most three simultaneous contacts: two on the structure, one beyond
//! the wrist.

use std::cell::Cell;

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
    /// Try two contacts on the structure when the best single contact leaves more than this
    /// squared joint-torque mismatch (Nm², summed over the joints); see [`Localizer::localize`].
    /// `None`: never (the structure then carries at most one contact).
    #[serde(default = "default_two_on_structure")]
    pub two_on_structure_nm2: Option<f64>,
    /// Candidate links whose joint-torque mismatch is within this of the best (Nm²) are taken as
    /// equally likely; the first entry of the line of action into the robot wins among them.
    #[serde(default = "default_ambiguity")]
    pub ambiguity_nm2: f64,
}

fn default_ambiguity() -> f64 {
    0.02
}

fn default_two_on_structure() -> Option<f64> {
    Some(0.02)
}

impl Default for LocalizerConfig {
    fn default() -> Self {
        Self {
            structure_threshold_n: [2.0, 4.0],
            end_effector_threshold_n: [0.5, 2.0],
            speed_high_rad_s: 1.0,
            max_line_miss_m: 0.02,
            two_on_structure_nm2: default_two_on_structure(),
            ambiguity_nm2: default_ambiguity(),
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
    /// The DoFs whose joints have a torque sensor.
    sensed: Vec<usize>,
    /// Two contacts on the structure: the last split found (warm start for the next step).
    warm: Cell<Option<Warm>>,
    /// Steps left before the next full search for a split after one failed.
    cooldown: Cell<u32>,
}

/// The split of the last step: links a and b and the null-space coordinates of w_B.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Warm {
    a: usize,
    b: usize,
    c: [f64; 2],
}

/// Steps between two full searches for a split while none is found (10 ms at 8 kHz).
const SPLIT_COOLDOWN_STEPS: u32 = 80;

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
            sensed: layout.observed_joints(),
            warm: Cell::new(None),
            cooldown: Cell::new(0),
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
            && let Some(c) = self
                .on_links(
                    &wrist_w,
                    &self.end_effector_links,
                    poses,
                    None,
                    ContactRegion::EndEffector,
                )
                .map(|c| c.0)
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
                self.sensed
                    .iter()
                    .map(|&d| {
                        let pred = if self.moving_dofs[link].contains(&d) {
                            dof_twist(d).dot(w)
                        } else {
                            0.0
                        };
                        (tau_left[d] - pred).powi(2)
                    })
                    .sum()
            };
            let single = self.on_links(
                &surf_w,
                &self.structure_links,
                poses,
                Some(&judge),
                ContactRegion::Structure,
            );
            let mismatch = single.as_ref().map_or(f64::INFINITY, |c| c.1);
            if let Some(limit) = self.config.two_on_structure_nm2
                && mismatch > limit
                && let Some((a, b)) =
                    self.two_on_structure(&surf_w, &tau_left, poses, &dof_twist, st_thr, mismatch)
            {
                out.push(a);
                out.push(b);
            } else if let Some((c, _)) = single {
                out.push(c);
            }
        }
        out
    }

    /// Two contacts on the structure, A on link a and B on a link b beyond it (our extension of
    /// 000 eq. 10–11). The joints between a and b feel B alone: with D those joints,
    /// τ_D = T_D w_B (T_D: their twists), so w_B = T_D⁺ τ_D + N c with N the null space of T_D
    /// (6 − |D| dimensions). Both w_B and w_A = w_surf − w_B must be pure forces (f · m = 0, a
    /// touch has no local torque, 000 §"contact location"): two equations for the 6 − |D| unknowns
    /// c, so the split is determined when |D| ≥ 4 joints lie between the two links. Then each
    /// line of action (eq. 11) enters its link. The pair (a, b) and root c that explain the joint
    /// torques and the base wrench best win, if they do clearly better than one contact.
    fn two_on_structure(
        &self,
        surf_w: &Vector6<f64>,
        tau: &[f64],
        poses: &[Isometry3<f64>],
        dof_twist: &dyn Fn(usize) -> Vector6<f64>,
        min_force_n: f64,
        single_mismatch: f64,
    ) -> Option<(ContactEstimate, ContactEstimate)> {
        let warm = self.warm.get();
        if let Some(w) = warm
            && let Some(found) = self.split_pair(
                w.a,
                w.b,
                surf_w,
                tau,
                poses,
                dof_twist,
                min_force_n,
                Some(w.c),
            )
            && found.0 < 0.1 * single_mismatch
        {
            self.warm.set(Some(Warm { c: found.3, ..w }));
            return Some((found.1, found.2));
        }
        self.warm.set(None);
        if self.cooldown.get() > 0 {
            self.cooldown.set(self.cooldown.get() - 1);
            return None;
        }
        let robot = &self.layout.robot;
        // (cost, A, B, c, a, b)
        let mut best: Option<(
            f64,
            ContactEstimate,
            ContactEstimate,
            [f64; 2],
            usize,
            usize,
        )> = None;
        for &a in &self.structure_links {
            for &b in &self.structure_links {
                if a == b || !robot.is_ancestor(a, b) {
                    continue;
                }
                if let Some(f) =
                    self.split_pair(a, b, surf_w, tau, poses, dof_twist, min_force_n, None)
                    && best.as_ref().is_none_or(|x| f.0 < x.0)
                {
                    best = Some((f.0, f.1, f.2, f.3, a, b));
                }
            }
        }
        match best.filter(|b| b.0 < 0.1 * single_mismatch) {
            Some((_, ca, cb, c, a, b)) => {
                self.warm.set(Some(Warm { a, b, c }));
                Some((ca, cb))
            }
            None => {
                self.cooldown.set(SPLIT_COOLDOWN_STEPS);
                None
            }
        }
    }

    /// The best split between links a and b (b beyond a, at least four joints between): (cost,
    /// contact on a, contact on b, null-space coordinates). With `start`, Gauss–Newton runs
    /// from there only.
    #[allow(clippy::too_many_arguments)]
    fn split_pair(
        &self,
        a: usize,
        b: usize,
        surf_w: &Vector6<f64>,
        tau: &[f64],
        poses: &[Isometry3<f64>],
        dof_twist: &dyn Fn(usize) -> Vector6<f64>,
        min_force_n: f64,
        start: Option<[f64; 2]>,
    ) -> Option<(f64, ContactEstimate, ContactEstimate, [f64; 2])> {
        // the sensed joints between a and b: only they see B alone
        let distal: Vec<usize> = self.moving_dofs[b]
            .iter()
            .copied()
            .filter(|&d| !self.moving_dofs[a].contains(&d) && self.layout.observed(d))
            .collect();
        if distal.len() < 4 {
            return None;
        }
        let split = NullSplit::new(&distal, tau, dof_twist)?;
        let mut best: Option<(f64, ContactEstimate, ContactEstimate, [f64; 2])> = None;
        for (w_b, c) in split.pure_force_roots(surf_w, start) {
            let w_a = surf_w - w_b;
            if force_of(&w_a).norm() < min_force_n || force_of(&w_b).norm() < min_force_n {
                continue;
            }
            let on = |w: &Vector6<f64>, l: usize| {
                self.on_links(w, &[l], poses, None, ContactRegion::Structure)
                    .map(|c| c.0)
            };
            let (Some(ca), Some(cb)) = (on(&w_a, a), on(&w_b, b)) else {
                continue;
            };
            // How well the two point forces explain the torques and the base wrench.
            let wa = point_wrench(&ca.point_m, &ca.force_n);
            let wb = point_wrench(&cb.point_m, &cb.force_n);
            let mut cost = (surf_w - wa - wb).norm_squared();
            for (d, t) in tau.iter().enumerate() {
                if !self.layout.observed(d) {
                    continue;
                }
                let mut pred = 0.0;
                if self.moving_dofs[a].contains(&d) {
                    pred += dof_twist(d).dot(&wa);
                }
                if self.moving_dofs[b].contains(&d) {
                    pred += dof_twist(d).dot(&wb);
                }
                cost += (t - pred).powi(2);
            }
            if best.as_ref().is_none_or(|x| cost < x.0) {
                best = Some((cost, ca, cb, c));
            }
        }
        best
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
    ) -> Option<(ContactEstimate, f64)> {
        let f = force_of(w);
        let fnorm = f.norm();
        if fnorm < 1e-9 {
            return None;
        }
        let m = Vector3::new(w[0], w[1], w[2]);
        let x = Point3::from(f.cross(&m) / (fnorm * fnorm));
        let dir = f / fnorm;
        let robot = &self.layout.robot;
        // (score, alpha, link, point, miss) of every link the line enters
        let mut entries: Vec<(f64, f64, usize, Point3<f64>, f64)> = Vec::new();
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
                entries.push((score, a, li, p, 0.0));
            }
        }
        // Links the joint torques cannot tell apart (mismatches within `ambiguity_nm2` of the
        // best: no sensed joint between them, or one whose axis the line passes near): the
        // finger came from outside, so it is where the line first enters the robot.
        let least = entries.iter().map(|e| e.0).fold(f64::INFINITY, f64::min);
        let tie = if judge.is_some() {
            self.config.ambiguity_nm2
        } else {
            0.0
        };
        let best = entries
            .into_iter()
            .filter(|e| e.0 <= least + tie)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let (score, li, p, miss) = match (best, nearest) {
            (Some(b), _) => (b.0, b.2, b.3, b.4),
            (None, Some(n)) if n.0 <= self.config.max_line_miss_m => {
                let score = judge.map_or(n.0, |j| j(n.1, &point_wrench(&n.2.coords, &f)));
                (score, n.1, n.2, n.0)
            }
            _ => return None,
        };
        Some((
            ContactEstimate {
                link: robot.links[li].name.clone(),
                region,
                point_m: p.coords,
                force_n: f,
                line_miss_m: miss,
            },
            score,
        ))
    }
}

/// The affine set of wrenches that explain the torques of a set of joints: w0 + N c.
struct NullSplit {
    w0: Vector6<f64>,
    null: Vec<Vector6<f64>>,
}

impl NullSplit {
    fn new(dofs: &[usize], tau: &[f64], twist: &dyn Fn(usize) -> Vector6<f64>) -> Option<Self> {
        let mut tt = nalgebra::Matrix6::<f64>::zeros();
        let mut tty = Vector6::<f64>::zeros();
        for &d in dofs {
            let t = twist(d);
            tt += t * t.transpose();
            tty += t * tau[d];
        }
        let eig = tt.symmetric_eigen();
        let top = eig.eigenvalues.amax();
        if top <= 0.0 {
            return None;
        }
        let (mut w0, mut null) = (Vector6::zeros(), Vec::new());
        for i in 0..6 {
            let v: Vector6<f64> = eig.eigenvectors.column(i).into();
            let l = eig.eigenvalues[i];
            if l > 1e-9 * top {
                w0 += v * (v.dot(&tty) / l);
            } else {
                null.push(v);
            }
        }
        // A singular configuration: the joints do not pin down |D| directions of the wrench.
        (null.len() + dofs.len() == 6 || (dofs.len() >= 6 && null.is_empty()))
            .then_some(Self { w0, null })
    }

    fn at(&self, c: &[f64]) -> Vector6<f64> {
        self.null
            .iter()
            .zip(c)
            .fold(self.w0, |w, (n, ci)| w + n * *ci)
    }

    /// Wrenches w_B of the set with both w_B and `total − w_B` (nearly) pure forces: the roots of
    /// the two pitch equations f·m = 0, found by Gauss–Newton from a grid of starts.
    fn pure_force_roots(
        &self,
        total: &Vector6<f64>,
        start: Option<[f64; 2]>,
    ) -> Vec<(Vector6<f64>, [f64; 2])> {
        let pitch = |w: &Vector6<f64>| {
            let f = force_of(w);
            let m = Vector3::new(w[0], w[1], w[2]);
            f.dot(&m) / f.norm().max(0.1)
        };
        let residual = |c: &[f64]| {
            let wb = self.at(c);
            [pitch(&wb), pitch(&(total - wb))]
        };
        let n = self.null.len();
        if n == 0 {
            return vec![(self.w0, [0.0; 2])];
        }
        let scale = force_of(total).norm().max(1.0);
        let grid = [-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0];
        let mut starts: Vec<Vec<f64>> = Vec::new();
        if let Some(c) = start {
            starts.push(c[..n].to_vec());
        } else if n == 1 {
            starts.extend(grid.iter().map(|g| vec![g * scale]));
        } else {
            for g in grid {
                for h in grid {
                    starts.push(vec![g * scale, h * scale]);
                }
            }
        }
        let mut roots: Vec<(Vector6<f64>, [f64; 2])> = Vec::new();
        for mut c in starts {
            for _ in 0..30 {
                let r = residual(&c);
                // Numerical Jacobian (2 × n).
                let mut j = [[0.0; 2]; 2];
                for k in 0..n {
                    let mut cp = c.clone();
                    let h = 1e-6 * scale;
                    cp[k] += h;
                    let rp = residual(&cp);
                    j[0][k] = (rp[0] - r[0]) / h;
                    j[1][k] = (rp[1] - r[1]) / h;
                }
                let step: Vec<f64> = if n == 1 {
                    let jj = j[0][0] * j[0][0] + j[1][0] * j[1][0];
                    if jj < 1e-18 {
                        break;
                    }
                    vec![-(j[0][0] * r[0] + j[1][0] * r[1]) / jj]
                } else {
                    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
                    if det.abs() < 1e-18 {
                        break;
                    }
                    vec![
                        -(j[1][1] * r[0] - j[0][1] * r[1]) / det,
                        -(-j[1][0] * r[0] + j[0][0] * r[1]) / det,
                    ]
                };
                for (ci, s) in c.iter_mut().zip(&step) {
                    *ci += s.clamp(-scale, scale);
                }
                if step.iter().map(|s| s.abs()).fold(0.0, f64::max) < 1e-9 * scale {
                    break;
                }
            }
            let r = residual(&c);
            if r[0].hypot(r[1]) < 0.05 {
                let w = self.at(&c);
                if roots.iter().all(|x| (x.0 - w).norm() > 1e-3 * scale) {
                    let mut cc = [0.0; 2];
                    cc[..n].copy_from_slice(&c);
                    roots.push((w, cc));
                }
            }
        }
        roots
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
