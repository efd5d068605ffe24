//! The robot's side of the touch experiment: what the arm makes of its own sensors.
//!
//! [`TouchSensing`] is handed the robot's model (its kinematics and dynamics as its files give
//! them, model errors included, and the sensors it has), the skin's layout (each cell's pose in
//! its link, as a design file gives it) and, every sensor step, one [`Measurement`] — the joint
//! torques, both F/T wrenches and the link-side encoders — and on the skin's sampling steps the
//! cells' force readings. It never sees where the arm really is or what touches it: the skin's
//! contacts are placed with the model's link poses at the encoders' reading.
//!
//! Its calendar is the robot's own: it tares its intrinsic sensors at rest from
//! [`TARE_S`]`[0]` to [`TARE_S`]`[1]` (000: a tare at rest, as on the robot), and counts time by
//! the measurements' clock.

use body::Robot;
use body::skin::SkinLayout;

use super::IntrinsicError;
use super::experiment::{ExperimentConfig, TARE_S};
use super::localize::ContactEstimate;
use super::pipeline::IntrinsicTouch;
use super::sensors::{Measurement, SensorLayout};
use super::skin::{SkinEstimate, SkinModel};
use super::trajectory::ContactTracker;
use crate::touch::TouchFile;

/// The intrinsic estimator and the skin's localizer of one arm, on the robot's own model.
pub struct TouchSensing {
    intrinsic: IntrinsicTouch,
    skin: SkinModel,
    model: Robot,
    tracker: Option<ContactTracker>,
    tare: TareCalendar,
}

/// The robot's tare: at rest from [`TARE_S`]`[0]` to [`TARE_S`]`[1]` by the measurements' clock.
#[derive(Debug, Clone, Copy)]
pub struct TareCalendar {
    dt_s: f64,
    taring: bool,
}

impl TareCalendar {
    /// For sensors sampled every `dt_s`.
    pub fn new(dt_s: f64) -> Self {
        Self {
            dt_s,
            taring: false,
        }
    }

    /// Begin or end the tare of `intrinsic` when the sample at `t_s` is due for it.
    pub fn apply(&mut self, intrinsic: &mut IntrinsicTouch, t_s: f64) {
        let half = 0.5 * self.dt_s;
        if !self.taring && (t_s - TARE_S[0]).abs() < half {
            intrinsic.observer.begin_tare();
            self.taring = true;
        }
        if self.taring && (t_s - TARE_S[1]).abs() < half {
            intrinsic.observer.end_tare();
            self.taring = false;
        }
    }
}

impl TouchSensing {
    /// `model`: the robot as it knows itself and the sensors it has; `skin`: the cells' poses in
    /// their links; `config`: the sensor rate, the estimator's and the skin's settings.
    pub fn new(
        model: &SensorLayout,
        skin: &SkinLayout,
        config: &ExperimentConfig,
    ) -> Result<Self, IntrinsicError> {
        Ok(Self {
            intrinsic: IntrinsicTouch::with_layout(
                model,
                config.intrinsic,
                config.sensors.rate_hz,
            )?,
            skin: SkinModel::new(&model.robot, skin, config.skin)?,
            model: model.robot.clone(),
            tracker: config
                .record_trajectories
                .then(|| ContactTracker::new(config.tracker)),
            tare: TareCalendar::new(config.sensors.dt_s()),
        })
    }

    /// The robot's model.
    pub fn model(&self) -> &Robot {
        &self.model
    }

    /// Skin cells (the readings' length).
    pub fn cell_count(&self) -> usize {
        self.skin.cell_count()
    }

    /// One sensor step: the tare at its time, then the intrinsic contact estimates.
    pub fn intrinsic(&mut self, m: &Measurement) -> Vec<ContactEstimate> {
        self.tare.apply(&mut self.intrinsic, m.t_s);
        let est = self.intrinsic.step(m);
        if let Some(t) = self.tracker.as_mut() {
            t.push(m.t_s, &est);
        }
        est
    }

    /// The skin's contacts from every cell's three force readings, placed by the model's link
    /// poses at the encoders' reading `encoders_rad`.
    pub fn skin(&self, encoders_rad: &[f64], readings: &[[f64; 3]]) -> Vec<SkinEstimate> {
        let poses = self.model.link_poses(encoders_rad);
        self.skin.localize(&poses, readings)
    }

    /// The intrinsic estimates as touch trajectories (empty unless the config records them).
    pub fn finish(self) -> Vec<TouchFile> {
        self.tracker.map(ContactTracker::finish).unwrap_or_default()
    }
}
