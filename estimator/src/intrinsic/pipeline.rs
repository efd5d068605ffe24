//! The intrinsic sense of touch as one step: observer (000 eq. 9) then localization (eq. 10–11),
//! with a tare of the sensor offsets while the robot is untouched.
//!
//! Lag compensation (our addition): the residual is a first-order filter of the external forces,
//! so on a moving robot it describes the contact as it was about 1/K_o ago. With
//! `lag_compensation` the line of action is intersected with the links where they were 1/K_o ago
//! (joint positions kept in a ring buffer) and the contact point is carried to the links' current
//! pose.

use std::collections::VecDeque;

use body::Robot;
use body::builtin::sara::FtSensorFrames;
use body::dynamics::Kinematics;
use serde::{Deserialize, Serialize};

use super::IntrinsicError;
use super::localize::{ContactEstimate, Localizer, LocalizerConfig};
use super::observer::{MomentumObserver, ObserverGain, Residual};
use super::sensors::{Measurement, SensorLayout};

/// Parameters of the intrinsic estimator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IntrinsicConfig {
    pub gain: ObserverGain,
    pub localizer: LocalizerConfig,
    /// Localize against the link poses of 1/K_o ago (see the module doc).
    pub lag_compensation: bool,
    /// Follow sensor drift while nothing is detected, with this time constant (s); `None`: the
    /// start-up tare only. See [`IntrinsicTouch::step`].
    #[serde(default = "default_drift_tracking")]
    pub drift_tracking_s: Option<f64>,
}

fn default_drift_tracking() -> Option<f64> {
    Some(2.0)
}

impl Default for IntrinsicConfig {
    fn default() -> Self {
        Self {
            gain: ObserverGain::default(),
            localizer: LocalizerConfig::default(),
            lag_compensation: true,
            drift_tracking_s: default_drift_tracking(),
        }
    }
}

/// Observer + localizer for one robot.
#[derive(Debug, Clone)]
pub struct IntrinsicTouch {
    pub observer: MomentumObserver,
    pub localizer: Localizer,
    last: Residual,
    /// Joint positions of the last `delay_steps + 1` steps (lag compensation), newest last.
    history: VecDeque<Vec<f64>>,
    delay_steps: usize,
    /// dt / drift-tracking time constant; 0: off.
    drift_share: f64,
    /// The most the offsets move per step (joints, base, wrist coordinates).
    drift_step: [f64; 5],
    /// Steps since the last contact estimate, and how many must pass before drift is tracked.
    quiet_steps: usize,
    quiet_needed: usize,
}

/// How long nothing must be detected before drift is tracked again (s).
const QUIET_S: f64 = 0.05;
/// The fastest drift the offsets follow, per second (joints N·m; base force N, torque N·m; wrist
/// force, torque): ten times the `typical` profile's warm-up at its start (σ / 300 s), so that a
/// light touch of 0.5 s nobody detects moves them by 0.005 N at the base and 0.0015 N·m.
const DRIFT_RATE_PER_S: [f64; 5] = [0.0017, 0.01, 0.0033, 0.0017, 0.00033];

impl IntrinsicTouch {
    /// Check the F/T frames against the robot and build the estimator for sensors sampled at
    /// `rate_hz`, with a torque sensor in every joint.
    pub fn new(
        robot: &Robot,
        frames: &FtSensorFrames,
        config: IntrinsicConfig,
        rate_hz: f64,
    ) -> Result<Self, IntrinsicError> {
        Self::with_layout(&SensorLayout::new(robot, frames)?, config, rate_hz)
    }

    /// The estimator for the sensors of `layout` sampled at `rate_hz`.
    pub fn with_layout(
        layout: &SensorLayout,
        config: IntrinsicConfig,
        rate_hz: f64,
    ) -> Result<Self, IntrinsicError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(IntrinsicError::BadParameter(format!(
                "sensor rate must be positive, not {rate_hz} Hz"
            )));
        }
        Ok(Self {
            observer: MomentumObserver::new(layout, config.gain, 1.0 / rate_hz)?,
            localizer: Localizer::new(layout, config.localizer)?,
            last: Residual::default(),
            history: VecDeque::new(),
            delay_steps: if config.lag_compensation {
                (rate_hz / config.gain.base_per_s).round() as usize
            } else {
                0
            },
            drift_share: config
                .drift_tracking_s
                .filter(|t| t.is_finite() && *t > 0.0)
                .map_or(0.0, |t| 1.0 / (t * rate_hz)),
            drift_step: DRIFT_RATE_PER_S.map(|r| r / rate_hz),
            quiet_steps: 0,
            quiet_needed: (QUIET_S * rate_hz).ceil() as usize,
        })
    }

    /// One sensor sample in, the contact estimates of this step out. While nothing has been
    /// detected for 50 ms (the residual has settled after a touch), the subtracted sensor
    /// offsets follow the residual slowly (`drift_tracking_s`): drift and warm-up that the
    /// start-up tare cannot know. A touch lifts the residual past the detection threshold within
    /// about 1/K_o, during which the offsets take up well under 1 % of it.
    pub fn step(&mut self, m: &Measurement) -> Vec<ContactEstimate> {
        let est = self.estimate(m);
        self.quiet_steps = if est.is_empty() {
            self.quiet_steps + 1
        } else {
            0
        };
        if self.drift_share > 0.0 && self.quiet_steps >= self.quiet_needed {
            self.observer
                .track_offsets(self.drift_share, self.drift_step);
        }
        est
    }

    fn estimate(&mut self, m: &Measurement) -> Vec<ContactEstimate> {
        self.last = self.observer.step(m);
        let speed = m.qd_rad_s.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if self.delay_steps == 0 {
            return self.localizer.localize(
                &self.last,
                self.observer.poses(),
                self.observer.joint_twists(),
                speed,
            );
        }
        if self.history.len() > self.delay_steps {
            self.history.pop_front();
        }
        self.history.push_back(m.q_rad.clone());
        let q_then = &self.history[0];
        if speed == 0.0 || q_then == &m.q_rad {
            return self.localizer.localize(
                &self.last,
                self.observer.poses(),
                self.observer.joint_twists(),
                speed,
            );
        }
        let robot = self.observer.robot();
        let zeros = vec![0.0; robot.dof()];
        let then = Kinematics::new(robot, q_then, &zeros);
        let mut est = self
            .localizer
            .localize(&self.last, &then.poses, &then.joint_twists, speed);
        let now = self.observer.poses();
        for e in &mut est {
            if let Some(li) = robot.link_index(&e.link) {
                let p = now[li]
                    * then.poses[li].inverse_transform_point(&nalgebra::Point3::from(e.point_m));
                e.point_m = p.coords;
            }
        }
        est
    }

    /// The residual of the last step.
    pub fn residual(&self) -> &Residual {
        &self.last
    }
}
