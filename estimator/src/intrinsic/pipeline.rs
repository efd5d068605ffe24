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
}

impl Default for IntrinsicConfig {
    fn default() -> Self {
        Self {
            gain: ObserverGain::default(),
            localizer: LocalizerConfig::default(),
            lag_compensation: true,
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
}

impl IntrinsicTouch {
    /// Check the F/T frames against the robot and build the estimator for sensors sampled at `rate_hz`.
    pub fn new(
        robot: &Robot,
        frames: &FtSensorFrames,
        config: IntrinsicConfig,
        rate_hz: f64,
    ) -> Result<Self, IntrinsicError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(IntrinsicError::BadParameter(format!(
                "sensor rate must be positive, not {rate_hz} Hz"
            )));
        }
        let layout = SensorLayout::new(robot, frames)?;
        Ok(Self {
            observer: MomentumObserver::new(&layout, config.gain, 1.0 / rate_hz)?,
            localizer: Localizer::new(&layout, config.localizer)?,
            last: Residual::default(),
            history: VecDeque::new(),
            delay_steps: if config.lag_compensation {
                (rate_hz / config.gain.base_per_s).round() as usize
            } else {
                0
            },
        })
    }

    /// One sensor sample in, the contact estimates of this step out.
    pub fn step(&mut self, m: &Measurement) -> Vec<ContactEstimate> {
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
