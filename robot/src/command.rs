//! What the robot side answers each control tick ([`RobotCommand`]).

use serde::{Deserialize, Serialize};

/// Joint targets for the next control period, in DoF order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum JointTarget {
    /// Joint velocities (rad/s), held for the period.
    VelocityRadS(Vec<f64>),
    /// Joint positions (rad), reached by the robot's own joint servo within its limits.
    PositionRad(Vec<f64>),
}

/// A request to the person who operates the robot, as a real experiment has one: 001 §4.2.1
/// lays the robot down to see the DoFs whose motion gravity does not show standing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum OperatorRequest {
    /// Lay the robot on its back.
    LayDown,
    /// Stand it up again.
    StandUp,
}

/// The robot side's answer to one [`crate::RobotInput`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotCommand {
    /// The control period this command drives: 0 first, then one more per exchange.
    pub tick: u64,
    pub target: JointTarget,
    /// Done by the operator before the period starts.
    pub operator: Option<OperatorRequest>,
}

impl RobotCommand {
    /// Zero joint velocities for tick `tick`.
    pub fn hold(tick: u64, dof: usize) -> Self {
        Self::velocity(tick, vec![0.0; dof])
    }

    /// Joint velocities for tick `tick`.
    pub fn velocity(tick: u64, v_rad_s: Vec<f64>) -> Self {
        Self {
            tick,
            target: JointTarget::VelocityRadS(v_rad_s),
            operator: None,
        }
    }

    /// The number of joints the command names.
    pub fn dof(&self) -> usize {
        match &self.target {
            JointTarget::VelocityRadS(v) | JointTarget::PositionRad(v) => v.len(),
        }
    }

    /// Every number finite (a remote controller's command is checked before it is applied).
    pub fn is_finite(&self) -> bool {
        match &self.target {
            JointTarget::VelocityRadS(v) | JointTarget::PositionRad(v) => {
                v.iter().all(|x| x.is_finite())
            }
        }
    }
}
