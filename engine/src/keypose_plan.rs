//! Can a proximity-guiding teacher bring an arm to a key pose at all? A search in the teacher's
//! own model (issue 5, kinesthetic key-pose teaching; 001 §5.3, §6.2). `hexskin teach-poses`
//! uses one move of it ([`ArmModel::step`]) to look ahead when its teacher steers a goal point;
//! the search itself (weighted A*) and the analyses behind docs/GRASP.md "Teaching key poses"
//! live in `engine/tests/teach_reachability.rs`, the only place that uses them. World side: the
//! teacher is a simulated person and sees the true geometry.
//!
//! A greedy teacher (always the cell whose expected evasion points most along the remaining joint
//! error) gets stuck: one cell's evasion moves all DoFs of the arm together (the map's row, 001
//! eq. 12–13), so from many postures no single cell reduces the error, although a sequence of them
//! would — bend the elbow first so that the forearm can swing the shoulder yaw, say, then
//! straighten it. This module searches that sequence in the teacher's head: a weighted A* over
//! joint space whose moves are "hover over cell c for one segment", each integrated with the
//! evasion the teacher expects (ground truth geometry: w = −n·J_d / Σ|RᵀJ_d|, normalized), at the
//! speed the teacher would ask for, optionally with a hover point clear of the rest of the
//! robot; cost is simulated time plus a penalty per change of cell (the fingertip's detour), the
//! heuristic the joint-space distance at full speed. The model is kinder than the co-simulation
//! (exactly one cell reacts, no map error, no noise), so what it cannot reach, the teacher in
//! `keypose_teach` cannot either.

use body::Robot;
use nalgebra::{Isometry3, Point3, Vector3};
use world::scene::primitive::Primitive;

/// A cell the teacher may hover over.
#[derive(Debug, Clone)]
pub struct PlanCell {
    /// Global cell index (the world's order).
    pub index: usize,
    pub link: usize,
    pub pose_in_link: Isometry3<f64>,
    /// The cell's proximity gain is negative (001 eq. 14: "negative inverts"): the arm moves
    /// towards what the cell sees, against the evasion.
    pub seeks: bool,
}

/// One move of the teacher: how fast it asks the arm to go, for how long, and what it checks.
#[derive(Debug, Clone, Copy)]
pub struct MoveParams {
    /// Largest joint speed the teacher asks for (rad/s, 2-norm over the arm's DoFs).
    pub max_speed_rad_s: f64,
    pub min_speed_rad_s: f64,
    /// Speed = gain × error along the move (1/s), clamped to the two speeds above.
    pub gain_per_s: f64,
    /// Duration of one move (s) and its integration substeps.
    pub segment_s: f64,
    pub substeps: usize,
    /// Fingertip radius and the hover distance checked for clearance (m).
    pub fingertip_radius_m: f64,
    pub hover_m: f64,
    /// Clearance of the hover point from every other link (m); `None`: not checked.
    pub clear_m: Option<f64>,
    /// Drop moves that go straight away from the goal (prunes detours: faster, less complete).
    pub prune_away: bool,
}

/// One arm as the teacher sees it.
pub struct ArmModel<'a> {
    pub robot: &'a Robot,
    pub cells: Vec<PlanCell>,
    /// The DoFs that move the arm's guided links.
    pub dofs: Vec<usize>,
    pub prims: &'a [Vec<(Isometry3<f64>, Primitive)>],
    /// When not empty the goal is where these points (link, point in the link frame, weight) are
    /// at the target posture, not the target's joint values; errors are then distances divided
    /// by `lever_m` (rad-equivalent).
    pub goal_points: Vec<(usize, Point3<f64>, f64)>,
    pub lever_m: f64,
}

impl ArmModel<'_> {
    /// The evasion the teacher expects when it hovers over `cells[k]` at posture `poses`/`axes`:
    /// the joint direction restricted to the arm's DoFs and normalized (None when the arm's DoFs
    /// hardly move the cell along its normal), and the world hover point at `hover_m` on the
    /// normal. 001 eq. 12–13 (ground truth of the map's weights).
    pub fn evasion(
        &self,
        poses: &[Isometry3<f64>],
        axes: &[body::robot::DofAxis],
        k: usize,
        hover_m: f64,
    ) -> Option<(Vec<f64>, Point3<f64>)> {
        let c = &self.cells[k];
        let pose = poses[c.link] * c.pose_in_link;
        let w = crate::teacher_geometry::evasion_weights(self.robot, axes, c.link, &pose);
        let sign = if c.seeks { -1.0 } else { 1.0 };
        let mut g: Vec<f64> = self.dofs.iter().map(|&d| sign * w[d]).collect();
        let n = g.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n < 0.5 {
            return None;
        }
        g.iter_mut().for_each(|x| *x /= n);
        let normal = pose.rotation * Vector3::z();
        Some((g, Point3::from(pose.translation.vector) + normal * hover_m))
    }

    pub fn error(&self, q: &[f64], target: &[f64]) -> (f64, f64) {
        if !self.goal_points.is_empty() {
            let a = self.robot.link_poses(q);
            let b = self.robot.link_poses(target);
            let mut sq = 0.0;
            let mut max: f64 = 0.0;
            for (l, p, w) in &self.goal_points {
                let dist = (a[*l] * p - b[*l] * p).norm() / self.lever_m;
                sq += w * dist * dist;
                max = max.max(dist);
            }
            return (sq.sqrt(), max);
        }
        let mut sq = 0.0;
        let mut max: f64 = 0.0;
        for &d in &self.dofs {
            let e = target[d] - q[d];
            sq += e * e;
            max = max.max(e.abs());
        }
        (sq.sqrt(), max)
    }

    /// One move: hover over `cells[k]` for a segment, from `q`. None when the hover point is not
    /// clear or the cell's evasion does not help at the start.
    pub fn step(&self, q: &[f64], target: &[f64], k: usize, pp: &MoveParams) -> Option<Vec<f64>> {
        let mut q = q.to_vec();
        let dt = pp.segment_s / pp.substeps as f64;
        let mut poses = Vec::new();
        for s in 0..pp.substeps {
            self.robot.link_poses_into(&q, &mut poses);
            let axes = self.robot.dof_axes_world(&poses);
            let (g, hover) = self.evasion(&poses, &axes, k, pp.hover_m)?;
            if s == 0
                && pp.clear_m.is_some_and(|clear_m| {
                    crate::teacher_geometry::clearance_but(
                        self.prims,
                        &poses,
                        &hover,
                        self.cells[k].link,
                    ) < pp.fingertip_radius_m + clear_m
                })
            {
                return None;
            }
            let along: f64 = if self.goal_points.is_empty() {
                self.dofs
                    .iter()
                    .zip(&g)
                    .map(|(&d, gi)| gi * (target[d] - q[d]))
                    .sum()
            } else {
                self.error(&q, target).0
            };
            if s == 0
                && pp.prune_away
                && self.goal_points.is_empty()
                && along <= -0.5 * pp.max_speed_rad_s * pp.segment_s
            {
                // a move straight away from the goal is never the first of a good plan
                return None;
            }
            let speed = (pp.gain_per_s * along.abs()).clamp(pp.min_speed_rad_s, pp.max_speed_rad_s);
            for (&d, gi) in self.dofs.iter().zip(&g) {
                let l = self.robot.limits(d);
                q[d] = (q[d] + gi * speed * dt).clamp(l.lower_rad, l.upper_rad);
            }
        }
        Some(q)
    }
}
