//! `robot` — the robot's side of the line between robot and world.
//!
//! A controller (an app of `hexskin`, or a user's own, in-process or in another process over
//! zenoh) sees the world only through [`RobotLink`]: once per control tick it sends a
//! [`RobotCommand`] and receives a [`RobotInput`] — what the host decoded from the skin (samples
//! and tactile events by cell ID, the host's view of the network), the joint encoders, and the
//! force sensors this robot really has. Besides its sensors a robot knows only files a user could
//! write or the robot could learn: its kinematic model (`body`), the explored map
//! (`selforg`), and the skin calibration ([`SkinCalibration`], cell ID → link and pose in the
//! link, with the error a real 3D reconstruction has).
//!
//! # Calling contract
//!
//! ```text
//! let info = link.start(Stage::Scene)?;    // dof, joint names, control period, sensors
//! let mut input = link.exchange(&RobotCommand::hold(0, info.dof))?;  // period 0
//! loop {
//!     let cmd = controller.step(&input);    // robot-side logic, no world state; tick + 1
//!     input = link.exchange(&cmd)?;         // the world runs one control period
//! }
//! ```
//!
//! - `start` begins a stage ([`Stage::Alone`]: the robot by itself, for self-exploration;
//!   [`Stage::Scene`]: the scenario's world); each stage has its own clock and ticks from zero.
//! - `exchange` applies `cmd` for exactly one control period ([`RobotInfo::tick_ns`]) and returns
//!   everything sensed during that period, in time order, batched: a 1 kHz skin sample stream on a
//!   200 Hz controller arrives as five samples per cell per tick.
//! - A command's `tick` numbers the period it drives: 0 for the first, then one more each time;
//!   the input it returns carries the same tick. A link refuses any other number (it is how a
//!   remote world tells a late or repeated command from the next one).
//! - Nothing of the world's state crosses the link: no link or cell poses, no contact forces, no
//!   object positions. Ground truth is the engine's, for reports and recordings only.
//!
//! # Invariant
//!
//! This crate, and every crate that builds a controller on it (`control`, `selforg`,
//! `estimator`), depends neither on `world` (the simulated world) nor on `network` (the
//! simulated skin network). The top-level `tests` crate checks it with `cargo metadata`.

pub mod calibration;
pub mod command;
pub mod input;
pub mod link;
pub mod output;

pub use calibration::{CalibrationError, CellCalibration, SkinCalibration};
pub use command::{JointTarget, OperatorRequest, RobotCommand};
pub use input::{
    CellNeighbors, CellSample, EncoderSample, Encoders, HostStatus, RobotInput, SkinInput,
    StateChange, TactileEvent, TopologySnapshot, TorqueSample, WrenchSample,
};
pub use link::{LinkError, RobotInfo, RobotLink, Stage};
pub use output::RobotOutput;
