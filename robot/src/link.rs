//! The world as the robot side reaches it: [`RobotLink`].

use serde::{Deserialize, Serialize};

use crate::{RobotCommand, RobotInput, RobotOutput};

/// What the robot side is told once, before the first tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotInfo {
    /// The robot's name (`hrp2-upper`, `sara`, a URDF's robot name).
    pub robot: String,
    pub dof: usize,
    pub joint_names: Vec<String>,
    /// The control period: one exchange runs the world this long (ns).
    pub tick_ns: u64,
    /// The force sensors this robot has (`joint_torque`, or a force-torque sensor's name).
    pub force_sensors: Vec<String>,
}

/// Why an exchange failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinkError {
    /// The command does not fit the robot (wrong length, wrong tick, not finite).
    #[error("bad command: {0}")]
    BadCommand(String),
    /// The world failed or could not be reached.
    #[error("{0}")]
    World(String),
    /// The stage has run its course (a scripted experiment is over): the controller stops here.
    #[error("the stage has ended")]
    Ended,
}

/// Which world a stage runs in. A robot first learns its body alone, then meets the scene: the
/// two are separate runs of the scenario, each with its own clock from zero and its own ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// The robot alone: the scenario's robot and skin without objects, humans or touches (the
    /// self-exploration of 001 §4).
    Alone,
    /// The scenario's world as its file describes it.
    Scene,
}

/// The world, seen from the robot side. Implemented in-process by the engine's co-simulation
/// (`hexskin`'s `EngineWorld`) and over zenoh (`hexskin grasp --world EP`); a controller written
/// against it runs on either.
pub trait RobotLink {
    /// Start `stage` (a fresh world, clock and tick count from zero) and describe the robot.
    fn start(&mut self, stage: Stage) -> Result<RobotInfo, LinkError>;

    /// Apply `cmd` for one control period of the current stage; return what the robot sensed
    /// during it.
    fn exchange(&mut self, cmd: &RobotCommand) -> Result<RobotInput, LinkError>;

    /// Tell the run's recording and bus about the robot side (a grasp state, a reaction going
    /// active, a button press, an estimated contact). The default drops it.
    fn publish(&mut self, _output: &RobotOutput) -> Result<(), LinkError> {
        Ok(())
    }
}

/// Checks every link applies to a command before it acts on it.
pub fn check_command(
    info: &RobotInfo,
    expected_tick: u64,
    cmd: &RobotCommand,
) -> Result<(), LinkError> {
    if cmd.tick != expected_tick {
        return Err(LinkError::BadCommand(format!(
            "command for tick {}, expected tick {expected_tick}",
            cmd.tick
        )));
    }
    if cmd.dof() != info.dof {
        return Err(LinkError::BadCommand(format!(
            "{} joint targets for a robot with {} DoF",
            cmd.dof(),
            info.dof
        )));
    }
    if !cmd.is_finite() {
        return Err(LinkError::BadCommand("a joint target is not finite".into()));
    }
    Ok(())
}
