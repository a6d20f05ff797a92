//! The crate's one error type.
//!
//! Every fallible operation returns [`ArmError`]; nothing in the crate panics on bad input
//! (NaN, out-of-range angles, unreachable targets, impossible plans). Messages are one line so
//! the CLI can print them after `error:` unchanged.

use thiserror::Error;

/// Everything that can go wrong in kinematics, planning, streaming and the CLI.
///
/// The type is `Clone` (no `std::io::Error` inside) so that a [`crate::PlanCache`] can remember
/// failed plans as well as successful ones.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ArmError {
    /// An input number is NaN or infinite.
    #[error("{what} is not a finite number ({value})")]
    NotFinite {
        /// Which input (for example "joint 2" or "target x").
        what: String,
        /// The offending value.
        value: f64,
    },
    /// A joint angle lies outside the joint's configured range.
    #[error("joint {joint} ({name}) = {value} deg is outside its range {min}..{max} deg")]
    JointOutOfRange {
        /// 1-based joint number (1 yaw, 2 shoulder, 3 elbow, 4 wrist).
        joint: usize,
        /// The joint's name.
        name: &'static str,
        /// The requested angle in degrees.
        value: f64,
        /// Lower limit in degrees.
        min: f64,
        /// Upper limit in degrees.
        max: f64,
    },
    /// No joint configuration puts the tip at the requested point.
    #[error("target ({x:.4}, {y:.4}, {z:.4}) m with pitch {pitch} deg is unreachable: {reason}")]
    Unreachable {
        /// Target x in metres.
        x: f64,
        /// Target y in metres.
        y: f64,
        /// Target z in metres.
        z: f64,
        /// Requested gripper pitch in degrees.
        pitch: f64,
        /// Why (too far, too close, a joint limit).
        reason: String,
    },
    /// A configuration needs more static torque than the servos can give.
    #[error("{which} needs {torque:.4} N m at joint {joint} ({name}), above the limit {limit} N m")]
    TorqueLimit {
        /// Which configuration (for example "start" or "goal").
        which: &'static str,
        /// 1-based joint number.
        joint: usize,
        /// The joint's name.
        name: &'static str,
        /// Absolute static torque in N m.
        torque: f64,
        /// The configured limit in N m.
        limit: f64,
    },
    /// The planner found no path that respects the joint range and the torque limit.
    #[error("no path from {from:?} to {to:?} stays within the joint range and torque limit")]
    NoPath {
        /// Start configuration in degrees.
        from: [f64; 4],
        /// Goal configuration in degrees.
        to: [f64; 4],
    },
    /// A configuration struct (arm model, planner options, tile geometry) is inconsistent.
    #[error("invalid configuration: {0}")]
    InvalidConfig(String),
    /// A command-line or function argument is malformed.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// Writing the CLI output failed.
    #[error("cannot write output: {0}")]
    Output(String),
}

impl ArmError {
    /// The process exit code the `ccl` binary should use: 74 (EX_IOERR) when the output could
    /// not be written, 64 (EX_USAGE) for malformed arguments, 65 (EX_DATAERR) for everything
    /// else (unreachable targets, impossible plans, torque or joint limits).
    pub fn exit_code(&self) -> i32 {
        match self {
            ArmError::Output(_) => 74,
            ArmError::InvalidArgument(_) => 64,
            _ => 65,
        }
    }
}

/// Returns `Err(NotFinite)` unless `value` is finite; `what` names the input in the message.
pub(crate) fn finite(what: &str, value: f64) -> Result<f64, ArmError> {
    if value.is_finite() { Ok(value) } else { Err(ArmError::NotFinite { what: what.to_string(), value }) }
}
