//! Errors of the intrinsic sense of touch: one line, naming the thing that is wrong.

/// Bad input to the sensor model, observer or localization.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntrinsicError {
    /// A contact source, touch or sensor frame names a link the robot does not have.
    #[error("link `{link}` does not exist on robot `{robot}`")]
    UnknownLink { robot: String, link: String },
    /// The robot lacks a declared force-torque sensor frame.
    #[error("robot `{robot}` has no {sensor} force-torque sensor frame `{link}`")]
    MissingFtFrame {
        robot: String,
        sensor: &'static str,
        link: String,
    },
    /// A sensor frame that cannot carry what it must (e.g. a base sensor that does not carry every joint).
    #[error("robot `{robot}`: {what}")]
    BadSensorLayout { robot: String, what: String },
    /// A parameter out of its range (the message names it).
    #[error("{0}")]
    BadParameter(String),
    /// An error of the robot model.
    #[error(transparent)]
    Body(#[from] body::BodyError),
}
