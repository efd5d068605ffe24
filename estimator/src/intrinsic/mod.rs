//! Intrinsic sense of touch without skin (000): the sensor model of a joint-torque and
//! base/wrist force-torque sensing arm, the extended momentum observer (000 eq. 1–9), contact
//! localization from the observer's residual (000 eq. 10–11), skin-based localization on the same
//! arm for comparison, and the touch experiment that compares both.

pub mod error;
pub mod geometry;
pub mod observer;
pub mod sensors;

pub use error::IntrinsicError;
pub use observer::{MomentumObserver, ObserverGain, Residual};
pub use sensors::{
    ContactSource, IntrinsicSensors, Measurement, SensorConfig, SensorLayout, Wrench,
};
