//! `control` — tactile events become behaviour (001 §5–6, 000, 002–004).
//!
//! Reaction primitives, touch areas, the trajectory generator, the grasp state machine, the
//! reaction to the external joint torque, virtual buttons and sliders, and teaching motions by
//! touching.

pub mod areas;
pub mod buttons;
pub mod grasp;
pub mod joint_torque;
pub mod reaction;
pub mod teach;
pub mod trajectory;
