//! Trajectory generator between key poses (001 §6.2) and its superposition with the tactile
//! reaction.
//!
//! A move goes in joint space from the current pose φ_cur to a named key pose φ_des with at most
//! ω_max on the leading DoF (all DoFs arrive together), slowing down proportionally in the last
//! part, and emits [`TrajectoryEvent::Reached`] once every DoF is within φ_acc. With the stop flag
//! the move then ends; without it, it keeps holding the pose.
//!
//! ω = ω_tactile + ω_trajectory with the tactile reaction dominant (001 §6.2): see [`blend`].

use std::collections::BTreeMap;

use nalgebra::DVector;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Proportional gain (1/s) of the final approach: |ω| = min(ω_max, gain·|error|) on the leading
/// DoF.
pub const APPROACH_GAIN_PER_S: f64 = 2.0;

/// Errors of the trajectory generator.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TrajectoryError {
    #[error("unknown key pose \"{name}\"")]
    UnknownPose { name: String },
    #[error("key pose \"{name}\" has {found} joint values, expected {expected}")]
    PoseLength {
        name: String,
        found: usize,
        expected: usize,
    },
    #[error("current pose has {found} joint values, expected {expected}")]
    CurrentPose { found: usize, expected: usize },
    #[error("move to \"{pose}\": {what} is {value}, expected a finite value > 0")]
    BadParameter {
        pose: String,
        what: &'static str,
        value: f64,
    },
    #[error("key pose \"{name}\" has a non-finite joint value")]
    BadPose { name: String },
}

/// Named key poses (home, open, closed, pulled — 001 Figure 13), one joint value per DoF (rad).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyPoses {
    pub dof_count: usize,
    pub poses: BTreeMap<String, Vec<f64>>,
}

impl KeyPoses {
    pub fn new(
        dof_count: usize,
        poses: BTreeMap<String, Vec<f64>>,
    ) -> Result<Self, TrajectoryError> {
        let p = Self { dof_count, poses };
        p.validate()?;
        Ok(p)
    }

    pub fn validate(&self) -> Result<(), TrajectoryError> {
        for (name, q) in &self.poses {
            if q.len() != self.dof_count {
                return Err(TrajectoryError::PoseLength {
                    name: name.clone(),
                    found: q.len(),
                    expected: self.dof_count,
                });
            }
            if !q.iter().all(|v| v.is_finite()) {
                return Err(TrajectoryError::BadPose { name: name.clone() });
            }
        }
        Ok(())
    }

    pub fn get(&self, name: &str) -> Result<&[f64], TrajectoryError> {
        self.poses
            .get(name)
            .map(Vec::as_slice)
            .ok_or_else(|| TrajectoryError::UnknownPose { name: name.into() })
    }
}

/// A move request: pose name, ω_max, φ_acc and the stop flag (001 §6.2, Table 4 "Pose").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MoveSpec {
    pub pose: String,
    pub omega_max_rad_s: f64,
    pub accuracy_rad: f64,
    #[serde(default = "yes")]
    pub stop: bool,
}

fn yes() -> bool {
    true
}

impl MoveSpec {
    pub fn new(pose: &str, omega_max_rad_s: f64, accuracy_rad: f64) -> Self {
        Self {
            pose: pose.into(),
            omega_max_rad_s,
            accuracy_rad,
            stop: true,
        }
    }

    pub fn validate(&self) -> Result<(), TrajectoryError> {
        for (what, v) in [
            ("omega_max_rad_s", self.omega_max_rad_s),
            ("accuracy_rad", self.accuracy_rad),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(TrajectoryError::BadParameter {
                    pose: self.pose.clone(),
                    what,
                    value: v,
                });
            }
        }
        Ok(())
    }
}

/// Event of the trajectory generator.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum TrajectoryEvent {
    /// Every DoF is within φ_acc of the key pose.
    Reached { pose: String },
}

/// One step's output.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryStep {
    pub omega_rad_s: DVector<f64>,
    pub event: Option<TrajectoryEvent>,
}

/// The generator: at most one active move.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryGenerator {
    poses: KeyPoses,
    active: Option<(MoveSpec, bool)>,
}

impl TrajectoryGenerator {
    pub fn new(poses: KeyPoses) -> Self {
        Self {
            poses,
            active: None,
        }
    }

    pub fn poses(&self) -> &KeyPoses {
        &self.poses
    }

    /// Start a move (replaces the active one).
    pub fn start(&mut self, spec: MoveSpec) -> Result<(), TrajectoryError> {
        spec.validate()?;
        self.poses.get(&spec.pose)?;
        self.active = Some((spec, false));
        Ok(())
    }

    /// Cancel the active move (pain, a state without a pose).
    pub fn cancel(&mut self) {
        self.active = None;
    }

    /// The active move.
    pub fn active(&self) -> Option<&MoveSpec> {
        self.active.as_ref().map(|(s, _)| s)
    }

    /// Velocity command for the current pose, and the reached event the first time every DoF is
    /// within φ_acc.
    pub fn step(&mut self, pose_rad: &[f64]) -> Result<TrajectoryStep, TrajectoryError> {
        let n = self.poses.dof_count;
        if pose_rad.len() != n {
            return Err(TrajectoryError::CurrentPose {
                found: pose_rad.len(),
                expected: n,
            });
        }
        let mut omega = DVector::zeros(n);
        let Some((spec, reached)) = self.active.as_mut() else {
            return Ok(TrajectoryStep {
                omega_rad_s: omega,
                event: None,
            });
        };
        let target = self.poses.get(&spec.pose)?;
        let err = DVector::from_iterator(n, target.iter().zip(pose_rad).map(|(d, c)| d - c));
        let lead = err.amax();
        let mut event = None;
        if lead <= spec.accuracy_rad {
            if !*reached {
                *reached = true;
                event = Some(TrajectoryEvent::Reached {
                    pose: spec.pose.clone(),
                });
            }
            if spec.stop {
                self.active = None;
                return Ok(TrajectoryStep {
                    omega_rad_s: omega,
                    event,
                });
            }
        }
        if lead > 0.0 {
            let speed = spec.omega_max_rad_s.min(APPROACH_GAIN_PER_S * lead);
            omega = err * (speed / lead);
        }
        Ok(TrajectoryStep {
            omega_rad_s: omega,
            event,
        })
    }
}

/// ω = ω_tactile + s_d·ω_trajectory per DoF d, s_d = max(0, 1 − |ω_tactile,d| / ω_max): the
/// trajectory term is scaled down on every DoF where the tactile term is active and vanishes
/// where the tactile reaction reaches the move's ω_max, so tactile reactions dominate (001 §6.2).
/// The sum is then clipped to ±`omega_limit_rad_s` per DoF.
pub fn blend(
    tactile_rad_s: &DVector<f64>,
    trajectory_rad_s: &DVector<f64>,
    omega_max_rad_s: f64,
    omega_limit_rad_s: f64,
) -> DVector<f64> {
    DVector::from_iterator(
        tactile_rad_s.len(),
        tactile_rad_s
            .iter()
            .zip(trajectory_rad_s.iter())
            .map(|(&t, &j)| {
                let s = if omega_max_rad_s > 0.0 {
                    (1.0 - t.abs() / omega_max_rad_s).max(0.0)
                } else {
                    0.0
                };
                (t + s * j).clamp(-omega_limit_rad_s, omega_limit_rad_s)
            }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poses() -> KeyPoses {
        KeyPoses::new(
            2,
            BTreeMap::from([
                ("home".to_string(), vec![0.0, 0.0]),
                ("open".to_string(), vec![1.0, -0.5]),
            ]),
        )
        .unwrap()
    }

    #[test]
    fn move_respects_omega_max_and_reports_reached_once() {
        let mut g = TrajectoryGenerator::new(poses());
        g.start(MoveSpec::new("open", 0.4, 0.01)).unwrap();
        let (mut q, dt) = (vec![0.0, 0.0], 0.005);
        let mut events = 0;
        let mut t = 0.0;
        while t < 10.0 {
            let s = g.step(&q).unwrap();
            assert!(s.omega_rad_s.amax() <= 0.4 + 1e-12);
            // synchronized: the joint-space direction is the pose difference
            assert!((s.omega_rad_s[0] + 2.0 * s.omega_rad_s[1]).abs() < 1e-9);
            events += s.event.is_some() as u32;
            q[0] += s.omega_rad_s[0] * dt;
            q[1] += s.omega_rad_s[1] * dt;
            t += dt;
        }
        assert_eq!(events, 1);
        assert!((q[0] - 1.0).abs() <= 0.01 && (q[1] + 0.5).abs() <= 0.01);
        assert!(g.active().is_none(), "stop flag ends the move");
        // at 0.4 rad/s the 1 rad lead takes at least 2.5 s: not reached earlier
        let mut g = TrajectoryGenerator::new(poses());
        g.start(MoveSpec::new("open", 0.4, 0.01)).unwrap();
        let mut q = vec![0.0, 0.0];
        for _ in 0..(2.4 / dt) as usize {
            let s = g.step(&q).unwrap();
            assert!(s.event.is_none());
            q[0] += s.omega_rad_s[0] * dt;
            q[1] += s.omega_rad_s[1] * dt;
        }
    }

    #[test]
    fn without_stop_flag_the_pose_is_held() {
        let mut g = TrajectoryGenerator::new(poses());
        let mut m = MoveSpec::new("home", 0.4, 0.01);
        m.stop = false;
        g.start(m).unwrap();
        let s = g.step(&[0.005, 0.0]).unwrap();
        assert!(s.event.is_some());
        assert!(s.omega_rad_s[0] < 0.0, "keeps servoing to the pose");
        assert!(g.step(&[0.02, 0.0]).unwrap().event.is_none());
        assert!(g.active().is_some());
    }

    #[test]
    fn bad_requests_are_errors() {
        let mut g = TrajectoryGenerator::new(poses());
        let e = g.start(MoveSpec::new("pulled", 0.4, 0.01)).unwrap_err();
        assert_eq!(e.to_string(), "unknown key pose \"pulled\"");
        assert!(g.start(MoveSpec::new("open", -1.0, 0.01)).is_err());
        g.start(MoveSpec::new("open", 0.4, 0.01)).unwrap();
        assert!(g.step(&[0.0]).is_err());
        assert!(KeyPoses::new(3, poses().poses).is_err());
    }

    #[test]
    fn tactile_term_dominates_the_trajectory() {
        let traj = DVector::from_vec(vec![0.4, 0.4, 0.4]);
        let tact = DVector::from_vec(vec![0.0, -0.2, -0.6]);
        let w = blend(&tact, &traj, 0.4, 1.0);
        assert!(
            (w[0] - 0.4).abs() < 1e-12,
            "untouched DoF follows the trajectory"
        );
        assert!((w[1] - (-0.2 + 0.5 * 0.4)).abs() < 1e-12);
        assert!((w[2] + 0.6).abs() < 1e-12, "trajectory suppressed");
        let w = blend(
            &DVector::from_vec(vec![3.0]),
            &DVector::from_vec(vec![0.0]),
            0.4,
            1.0,
        );
        assert_eq!(w[0], 1.0);
    }
}
