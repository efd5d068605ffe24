//! `engine` — the world's side of the robot/world line: scenario files, the co-simulation (world
//! physics, the cells' sans-IO firmware on the discrete-event network, the host), the co-simulation
//! as a [`robot::RobotLink`] ([`link`]), skin calibration export, and the truth that reports are
//! judged by. It does no I/O of its own beyond reading the files it is given — no zenoh, MCAP or
//! terminal (`tests/tests/boundary.rs`).
//!
//! Modules, lowest first — each uses only those before it (`tests/tests/layers.rs`): `observe`
//! (what a run emits), `teach_config` and `scenario` (the file), `cosim`, `torque_sensor`,
//! `link` (the co-simulation as a `RobotLink`), `calibrate`, then the apps' engine sides:
//! `grasp`, `buttons`, `localize` (the touch experiment of `hexskin localize`), `writer` (the writer of the
//! recognition demo), and the simulated teacher (`teacher_geometry`, `keypose_plan`,
//! `keypose_teach`).

pub mod buttons;
pub mod calibrate;
pub mod catalogue;
pub mod cosim;
pub mod grasp;
pub mod keypose_plan;
pub mod keypose_teach;
pub mod link;
pub mod live;
pub mod live_link;
pub mod localize;
pub mod observe;
pub mod scenario;
pub mod teach_config;
pub mod teacher_geometry;
pub mod torque_sensor;
pub mod urdf_files;
pub mod writer;

pub use files::CliError;
