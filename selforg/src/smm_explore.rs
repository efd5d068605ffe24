//! Sensory-motor exploration driver (001 §4.3.1): a sans-IO state machine that visits each pose
//! and, in each, plays the windowed sine velocity pattern ω(t) = A·sin(2πft), one period
//! (eq. 6, 9), on one DoF after the other, recording the cells' accelerometers by cell ID.
//!
//! Schedule, from the first poll: for every pose, a raised-cosine move from the previous pose
//! target to this one, a settle (the tile's pose vector is the measured position at its end),
//! then for every DoF: rest, pattern (T = 1/f), rest. Samples are recorded from the rest before
//! to the end of the rest after; the amplitudes (eq. 10) come from `evaluation_span_periods · T`
//! from the start, the sign from eq. 11 or the edge jumps ([`SignMethod`]), the weight from eq. 12.
//!
//! Why not the whole period: with a rectangular window the acceleration 2πfA·cos(2πft) peaks at
//! both ends of the period, so "which of max and min comes first" (eq. 11) would depend on noise.
//! Over the first three quarters the start lobe and the middle lobe are each seen once.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::evaluate::{PatternTiming, SignMethod, evaluate_pattern};
use crate::explore::{
    ExploreError, check_non_negative, check_positions, check_positive, window_index,
};
use crate::motion::{JointVelocityCommand, raised_cosine, sine_pattern, track};
use crate::progress::{Phase, Progress};
use crate::smm::{SensoryMotorMap, Tile};

/// Time-stamped accelerometer samples of one cell (s, m/s² in the cell frame).
type Series = Vec<(f64, Vector3<f64>)>;

/// A named joint-space pose (rad, one value per DoF).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedPose {
    pub name: String,
    pub joints_rad: Vec<f64>,
}

/// Parameters of the sensory-motor exploration (defaults from 001 §4.3.1–4.3.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PatternConfig {
    /// Velocity amplitude A (rad/s); 0.4 in 001.
    pub amplitude_rad_s: f64,
    /// Pattern frequency f (Hz); 2 in 001 (one period T = 0.5 s).
    pub frequency_hz: f64,
    /// Low-pass bandwidth B (Hz); must exceed 10 f.
    pub bandwidth_hz: f64,
    /// Part of the period evaluated, from the pattern start (see the module doc).
    pub evaluation_span_periods: f64,
    /// How the sign of a weight is found.
    pub sign_method: SignMethod,
    /// Rest before each pattern (s).
    pub rest_before_s: f64,
    /// Rest after each pattern (s).
    pub rest_after_s: f64,
    /// Settle time after reaching a pose (s).
    pub pose_settle_s: f64,
    /// Peak velocity of the moves between poses (rad/s).
    pub pose_velocity_rad_s: f64,
    /// Shortest move between poses (s).
    pub min_pose_move_s: f64,
    /// Proportional gain of the position tracking (1/s).
    pub position_gain_per_s: f64,
    /// Velocity limit of every command (rad/s).
    pub max_velocity_rad_s: f64,
    /// A pattern with fewer samples of a cell than this leaves its weight unmeasured (0).
    pub min_samples: usize,
    /// Extra hold after the last pattern for late samples (s).
    pub drain_s: f64,
}

impl Default for PatternConfig {
    fn default() -> Self {
        Self {
            amplitude_rad_s: 0.4,
            frequency_hz: 2.0,
            bandwidth_hz: 25.0,
            evaluation_span_periods: 0.75,
            sign_method: SignMethod::EdgeJump,
            rest_before_s: 0.3,
            rest_after_s: 0.2,
            pose_settle_s: 0.5,
            pose_velocity_rad_s: 0.5,
            min_pose_move_s: 0.5,
            position_gain_per_s: 5.0,
            max_velocity_rad_s: 1.5,
            min_samples: 10,
            drain_s: 0.05,
        }
    }
}

impl PatternConfig {
    fn validate(&self) -> Result<(), ExploreError> {
        check_positive("amplitude_rad_s", self.amplitude_rad_s)?;
        check_positive("frequency_hz", self.frequency_hz)?;
        check_positive("bandwidth_hz", self.bandwidth_hz)?;
        if self.bandwidth_hz <= 10.0 * self.frequency_hz {
            return Err(ExploreError::BadConfig {
                field: "bandwidth_hz",
                value: self.bandwidth_hz,
                reason: "must exceed 10 × frequency_hz (001 §4.3.2)",
            });
        }
        check_positive("evaluation_span_periods", self.evaluation_span_periods)?;
        if self.evaluation_span_periods > 1.0 {
            return Err(ExploreError::BadConfig {
                field: "evaluation_span_periods",
                value: self.evaluation_span_periods,
                reason: "must be <= 1 (one period is played)",
            });
        }
        check_non_negative("rest_before_s", self.rest_before_s)?;
        check_non_negative("rest_after_s", self.rest_after_s)?;
        check_non_negative("pose_settle_s", self.pose_settle_s)?;
        check_positive("pose_velocity_rad_s", self.pose_velocity_rad_s)?;
        check_non_negative("min_pose_move_s", self.min_pose_move_s)?;
        check_non_negative("position_gain_per_s", self.position_gain_per_s)?;
        check_positive("max_velocity_rad_s", self.max_velocity_rad_s)?;
        check_non_negative("drain_s", self.drain_s)?;
        Ok(())
    }

    /// Time spent in one pose after arriving: settle + D·(rest + T + rest) (s).
    pub fn per_pose_s(&self, dof_count: usize) -> f64 {
        self.pose_settle_s
            + dof_count as f64 * (self.rest_before_s + 1.0 / self.frequency_hz + self.rest_after_s)
    }
}

#[derive(Debug, Clone)]
struct PosePlan {
    from_rad: Vec<f64>,
    move_start_s: f64,
    move_s: f64,
    /// End of the settle: the pose vector is taken at the first poll at or after it.
    settled_s: f64,
    /// Start of the pattern of every DoF.
    pattern_start_s: Vec<f64>,
}

/// Sans-IO driver of the sensory-motor exploration (001 §4.3.1); commands are joint velocities.
#[derive(Debug, Clone)]
pub struct SmmExplorer {
    config: PatternConfig,
    dof_count: usize,
    poses: Vec<NamedPose>,
    plans: Vec<PosePlan>,
    measured_pose_rad: Vec<Option<Vec<f64>>>,
    /// Evaluation windows, index p·D + d.
    windows: Vec<(f64, f64)>,
    series: Vec<BTreeMap<u16, Series>>,
    last_poll_s: Option<f64>,
    end_s: f64,
}

/// What the sensory-motor exploration found.
#[derive(Debug, Clone, PartialEq)]
pub struct SmmResult {
    /// The raw map (eq. 12 weights), one tile per pose.
    pub map: SensoryMotorMap,
    /// (tile, cell, DoF) whose weight could not be measured and was left at 0.
    pub unmeasured: Vec<(String, u16, usize)>,
    /// Simulated duration of the schedule (s).
    pub duration_s: f64,
}

impl SmmExplorer {
    /// A new explorer over `poses` (e.g. home, open, closed, pulled) for `dof_count` DoFs.
    pub fn new(
        config: PatternConfig,
        dof_count: usize,
        poses: Vec<NamedPose>,
    ) -> Result<Self, ExploreError> {
        config.validate()?;
        if dof_count == 0 {
            return Err(ExploreError::NoDofs);
        }
        if poses.is_empty() {
            return Err(ExploreError::BadPose {
                name: String::new(),
                reason: "at least one pose is needed".into(),
            });
        }
        for (i, p) in poses.iter().enumerate() {
            let bad = |reason: String| ExploreError::BadPose {
                name: p.name.clone(),
                reason,
            };
            if p.name.is_empty() || poses[..i].iter().any(|q| q.name == p.name) {
                return Err(bad("pose names must be non-empty and unique".into()));
            }
            if p.joints_rad.len() != dof_count {
                return Err(bad(format!(
                    "{} joint values, expected {dof_count}",
                    p.joints_rad.len()
                )));
            }
            if !p.joints_rad.iter().all(|v| v.is_finite()) {
                return Err(bad("a joint value is not finite".into()));
            }
        }
        let n = poses.len();
        Ok(Self {
            config,
            dof_count,
            measured_pose_rad: vec![None; n],
            poses,
            plans: Vec::new(),
            windows: Vec::new(),
            series: Vec::new(),
            last_poll_s: None,
            end_s: f64::INFINITY,
        })
    }

    fn plan(&mut self, now_s: f64, joint_positions_rad: &[f64]) {
        let c = &self.config;
        let period_s = 1.0 / c.frequency_hz;
        let mut t = now_s;
        let mut from = joint_positions_rad.to_vec();
        for pose in &self.poses {
            let distance = from
                .iter()
                .zip(&pose.joints_rad)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            // Raised cosine: peak velocity 2Δ/T.
            let move_s = (2.0 * distance / c.pose_velocity_rad_s).max(c.min_pose_move_s);
            let settled_s = t + move_s + c.pose_settle_s;
            let mut pattern_start_s = Vec::with_capacity(self.dof_count);
            let mut u = settled_s;
            for _ in 0..self.dof_count {
                let start = u + c.rest_before_s;
                pattern_start_s.push(start);
                u = start + period_s + c.rest_after_s;
                self.windows.push((start - c.rest_before_s, u));
            }
            self.plans.push(PosePlan {
                from_rad: from.clone(),
                move_start_s: t,
                move_s,
                settled_s,
                pattern_start_s,
            });
            from = pose.joints_rad.clone();
            t = u;
        }
        self.series = vec![BTreeMap::new(); self.windows.len()];
        self.end_s = t + c.drain_s;
    }

    /// Duration of the schedule once started (s).
    pub fn duration_s(&self) -> Option<f64> {
        self.plans.first().map(|p| self.end_s - p.move_start_s)
    }

    /// Next joint velocity command; the first call starts the schedule. `None` once it is over.
    pub fn poll_command(
        &mut self,
        now_s: f64,
        joint_positions_rad: &[f64],
    ) -> Result<Option<JointVelocityCommand>, ExploreError> {
        check_positions(joint_positions_rad, self.dof_count)?;
        if let Some(previous_s) = self.last_poll_s
            && now_s < previous_s
        {
            return Err(ExploreError::TimeWentBack { now_s, previous_s });
        }
        self.last_poll_s = Some(now_s);
        if self.plans.is_empty() {
            self.plan(now_s, joint_positions_rad);
        }
        if now_s >= self.end_s {
            return Ok(None);
        }
        // The pose being visited: the last one whose move has started.
        let p = self
            .plans
            .partition_point(|plan| plan.move_start_s <= now_s)
            .saturating_sub(1);
        let plan = &self.plans[p];
        let target = &self.poses[p].joints_rad;
        if now_s >= plan.settled_s && self.measured_pose_rad[p].is_none() {
            self.measured_pose_rad[p] = Some(joint_positions_rad.to_vec());
        }
        let c = &self.config;
        let mut reference = vec![0.0; self.dof_count];
        let mut feedforward = vec![0.0; self.dof_count];
        for d in 0..self.dof_count {
            let (offset, v) = raised_cosine(
                target[d] - plan.from_rad[d],
                plan.move_s,
                now_s - plan.move_start_s,
            );
            let (po, pv) = sine_pattern(
                c.amplitude_rad_s,
                c.frequency_hz,
                now_s - plan.pattern_start_s[d],
            );
            reference[d] = plan.from_rad[d] + offset + po;
            feedforward[d] = v + pv;
        }
        let velocities_rad_s = (0..self.dof_count)
            .map(|d| {
                track(
                    reference[d],
                    feedforward[d],
                    joint_positions_rad[d],
                    c.position_gain_per_s,
                    c.max_velocity_rad_s,
                )
            })
            .collect();
        Ok(Some(JointVelocityCommand { velocities_rad_s }))
    }

    /// What the schedule is doing at the last poll.
    pub fn progress(&self) -> Progress {
        let (Some(first), Some(now)) = (self.plans.first(), self.last_poll_s) else {
            return Progress::new("smm", 0.0, 0.0);
        };
        let total_s = self.end_s - first.move_start_s;
        let mut progress = Progress::new("smm", now - first.move_start_s, total_s);
        if now >= self.end_s - self.config.drain_s {
            progress.phase = Phase::Done;
            return progress;
        }
        let p = self
            .plans
            .partition_point(|plan| plan.move_start_s <= now)
            .saturating_sub(1);
        let plan = &self.plans[p];
        progress.run_or_pose = Some(p);
        progress.pose = Some(self.poses[p].name.clone());
        let period_s = 1.0 / self.config.frequency_hz;
        progress.phase = if now < plan.move_start_s + plan.move_s {
            Phase::PoseMove
        } else if now < plan.settled_s {
            Phase::PoseSettle
        } else {
            let d = plan
                .pattern_start_s
                .iter()
                .rposition(|&s| s - self.config.rest_before_s <= now)
                .unwrap_or(0);
            progress.dof = Some(d);
            let tau = now - plan.pattern_start_s[d];
            if (0.0..period_s).contains(&tau) {
                Phase::Pattern
            } else {
                Phase::Rest
            }
        };
        progress
    }

    /// Take one accelerometer sample (cell frame, m/s²) stamped with its measurement time.
    /// Returns whether it fell into an evaluation window.
    pub fn handle_sample(
        &mut self,
        time_s: f64,
        cell_id: u16,
        accel_cell_frame_mps2: Vector3<f64>,
    ) -> Result<bool, ExploreError> {
        if !time_s.is_finite() || !accel_cell_frame_mps2.iter().all(|v| v.is_finite()) {
            return Err(ExploreError::NonFiniteSample { cell_id, time_s });
        }
        let Some(k) = window_index(&self.windows, time_s) else {
            return Ok(false);
        };
        self.series[k]
            .entry(cell_id)
            .or_default()
            .push((time_s, accel_cell_frame_mps2));
        Ok(true)
    }

    /// True once the schedule (drain included) is over.
    pub fn is_done(&self) -> bool {
        self.last_poll_s.is_some_and(|t| t >= self.end_s)
    }

    /// Evaluate every pattern (eq. 10–12) into a raw map, one tile per pose.
    pub fn finish(&self) -> Result<SmmResult, ExploreError> {
        if !self.is_done() {
            let remaining_s = match self.last_poll_s {
                Some(t) if self.end_s.is_finite() => self.end_s - t,
                _ => f64::INFINITY,
            };
            return Err(ExploreError::NotDone { remaining_s });
        }
        let mut ids: Vec<u16> = self.series.iter().flat_map(|s| s.keys().copied()).collect();
        ids.sort_unstable();
        ids.dedup();
        let d_count = self.dof_count;
        let mut unmeasured = Vec::new();
        let mut tiles = Vec::with_capacity(self.poses.len());
        for (p, pose) in self.poses.iter().enumerate() {
            let mut weights = vec![vec![0.0; d_count]; ids.len()];
            for (d, &start_s) in self.plans[p].pattern_start_s.iter().enumerate() {
                let series = &self.series[p * d_count + d];
                let timing = PatternTiming {
                    start_s,
                    period_s: 1.0 / self.config.frequency_hz,
                    evaluation_span_periods: self.config.evaluation_span_periods,
                    rest_before_s: self.config.rest_before_s,
                    rest_after_s: self.config.rest_after_s,
                };
                for (row, &id) in ids.iter().enumerate() {
                    let response = series.get(&id).and_then(|s| {
                        evaluate_pattern(
                            s,
                            &timing,
                            self.config.bandwidth_hz,
                            self.config.sign_method,
                            self.config.min_samples,
                        )
                    });
                    match response {
                        Some(r) => weights[row][d] = r.weight_z,
                        None => unmeasured.push((pose.name.clone(), id, d)),
                    }
                }
            }
            tiles.push(Tile {
                name: pose.name.clone(),
                pose_rad: self.measured_pose_rad[p]
                    .clone()
                    .unwrap_or_else(|| pose.joints_rad.clone()),
                weights,
            });
        }
        let map = SensoryMotorMap::new(d_count, ids, tiles).map_err(|e| ExploreError::BadPose {
            name: String::new(),
            reason: e.to_string(),
        })?;
        Ok(SmmResult {
            map,
            unmeasured,
            duration_s: self.duration_s().unwrap_or(0.0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(name: &str, q: &[f64]) -> NamedPose {
        NamedPose {
            name: name.into(),
            joints_rad: q.to_vec(),
        }
    }

    #[test]
    fn bad_configs_and_poses_are_typed_errors() {
        let c = PatternConfig {
            bandwidth_hz: 15.0,
            ..Default::default()
        };
        let e = SmmExplorer::new(c, 1, vec![pose("home", &[0.0])]).unwrap_err();
        assert!(e.to_string().contains("bandwidth_hz"), "{e}");
        let c = PatternConfig::default;
        let e = SmmExplorer::new(c(), 2, vec![pose("home", &[0.0])]).unwrap_err();
        assert!(e.to_string().contains("'home'"), "{e}");
        let e = SmmExplorer::new(c(), 1, vec![pose("a", &[0.0]), pose("a", &[1.0])]).unwrap_err();
        assert!(matches!(e, ExploreError::BadPose { .. }));
        assert!(SmmExplorer::new(c(), 1, vec![]).is_err());
        assert!(SmmExplorer::new(c(), 1, vec![pose("n", &[f64::NAN])]).is_err());
    }

    #[test]
    fn the_schedule_visits_each_pose_and_plays_one_period_per_dof() {
        let c = PatternConfig::default();
        let poses = vec![pose("home", &[0.0, 0.0]), pose("open", &[0.5, -0.25])];
        let mut x = SmmExplorer::new(c.clone(), 2, poses).unwrap();
        let dt = 0.001;
        let mut q = vec![0.0, 0.0];
        let mut t = 0.0;
        let mut peak_dof1: f64 = 0.0;
        let mut in_open = None;
        let mut phases: Vec<(Phase, Option<String>, Option<usize>)> = Vec::new();
        while let Some(cmd) = x.poll_command(t, &q).unwrap() {
            for (qi, v) in q.iter_mut().zip(&cmd.velocities_rad_s) {
                *qi += v * dt;
            }
            t += dt;
            let p = x.progress();
            let key = (p.phase, p.pose.clone(), p.dof);
            if phases.last() != Some(&key) {
                phases.push(key);
            }
            let p1 = &x.plans[1];
            if t > p1.settled_s && t < p1.pattern_start_s[0] {
                in_open = Some(q.clone());
            }
            if t > p1.pattern_start_s[1] && t < p1.pattern_start_s[1] + 0.5 {
                peak_dof1 = peak_dof1.max(q[1] + 0.25);
            }
        }
        let open = in_open.unwrap();
        let pattern_count = phases.iter().filter(|p| p.0 == Phase::Pattern).count();
        assert_eq!(pattern_count, 4, "{phases:?}");
        assert_eq!(phases.iter().filter(|p| p.0 == Phase::PoseMove).count(), 2);
        assert_eq!(phases.last().map(|p| p.0), Some(Phase::Done));
        assert!(phases.contains(&(Phase::Pattern, Some("open".into()), Some(1))));
        assert!(
            (open[0] - 0.5).abs() < 1e-3 && (open[1] + 0.25).abs() < 1e-3,
            "{open:?}"
        );
        // eq. 5: the pattern's peak displacement is 2A/(2πf).
        let expected = 2.0 * 0.4 / (std::f64::consts::TAU * 2.0);
        assert!((peak_dof1 - expected).abs() < 2e-3, "{peak_dof1}");
        // Back at the pose after the pattern.
        assert!((q[1] + 0.25).abs() < 1e-3, "{q:?}");
        let per_pose = c.per_pose_s(2);
        let moves = 0.5 + 2.0 * 0.5 / 0.5;
        assert!((x.duration_s().unwrap() - (2.0 * per_pose + moves + c.drain_s)).abs() < 1e-9);
        // No samples: every weight is unmeasured, the map still has both tiles.
        let r = x.finish().unwrap();
        assert_eq!(r.map.tiles.len(), 2);
        assert!(r.map.cell_ids.is_empty());
    }
}
