//! `apps` — the robot-side applications: the robot explores its own body, hugs with a tactile
//! state machine, and offers virtual buttons, each over any [`robot::RobotLink`] (the engine's
//! world in this process, or a world in another process over zenoh).
//!
//! What an app knows comes from the link (each tick's [`robot::RobotInput`]) and from files a user
//! writes or the robot learnt (the robot's model, the skin calibration, touch areas, key poses);
//! this crate depends neither on the world nor on the emulated network, so it cannot read their
//! truth (`tests/tests/boundary.rs`). Modules, lowest first: `host` (the skin as the host decodes
//! it, the tick counter), `explore` (the body map), `explored` (its file), `areas`, then the apps `grasp`, `buttons`,
//! `teach_poses`, `teach` (teaching by touching, one logic for every front end) and `localize` (the intrinsic sense of touch and the skin of `sara`) and `symbols` (reading
//! what is written on it).

pub mod areas;
pub mod buttons;
pub mod explore;
pub mod explored;
pub mod grasp;
pub mod host;
pub mod link_surface;
pub mod localize;
pub mod symbols;
pub mod teach;
pub mod teach_poses;
