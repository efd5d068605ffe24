//! `estimator` — the intrinsic sense of touch (000).
//!
//! Sensor model (joint torques, base and wrist force-torque), momentum observer, contact
//! localization, touch trajectories, unfolding and symbol recognition.

pub mod intrinsic;
pub mod recognize;
pub mod touch;
