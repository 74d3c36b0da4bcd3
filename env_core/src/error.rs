//! One error type for the whole core, so that the Python layer can map each
//! variant to the right exception with a message that names the problem.

use thiserror::Error;

/// Everything that can go wrong in the simulator core.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// The robot description could not be read or does not describe a Panda-like arm.
    #[error("robot description {path}: {reason}")]
    RobotDescription { path: String, reason: String },

    /// An action that cannot be interpreted (wrong length, NaN, zero quaternion...).
    #[error("invalid action: {0}")]
    InvalidAction(String),

    /// A user argument out of its documented domain.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),

    /// An arm name other than "left" / "right".
    #[error("unknown arm '{0}' (valid arms: 'left', 'right')")]
    UnknownArm(String),

    /// A task name that is not one of the four benchmark tasks.
    #[error("unknown task '{name}' (valid tasks: {valid})")]
    UnknownTask { name: String, valid: String },

    /// Inverse kinematics found no joint configuration for the requested pose.
    #[error("inverse kinematics failed: {0}")]
    IkFailed(String),
}

pub type Result<T> = std::result::Result<T, SimError>;
