//! Intrinsic sense of touch without skin (000): the sensor model of a joint-torque and
//! base/wrist force-torque sensing arm, the extended momentum observer (000 eq. 1–9), contact
//! localization from the observer's residual (000 eq. 10–11), skin-based localization on the same
//! arm for comparison, and the touch experiment that compares both.

pub mod error;
pub mod experiment;
pub mod geometry;
pub mod localize;
pub mod model_error;
pub mod observer;
pub mod pipeline;
pub mod sensing;
pub mod sensors;
pub mod skin;
pub mod trajectory;

pub use error::IntrinsicError;
pub use experiment::{Motion, RandomTouches, Report, Touch, random_touches, run_experiment};
pub use localize::{ContactEstimate, ContactRegion, Localizer, LocalizerConfig};
pub use model_error::{ModelError, PROFILES as MODEL_ERROR_PROFILES};
pub use observer::{MomentumObserver, ObserverGain, Residual};
pub use pipeline::{IntrinsicConfig, IntrinsicTouch};
pub use sensing::{TareCalendar, TouchSensing};
pub use sensors::{
    ContactSource, IntrinsicSensors, Measurement, SARA_TORQUE_JOINTS, SensorConfig, SensorLayout,
    Separable, Wrench,
};
pub use skin::{SkinEstimate, SkinModel, SkinSensing};
pub use trajectory::{ContactTracker, TrackerConfig};
#[cfg(test)]
mod tests;
