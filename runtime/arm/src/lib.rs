//! `ccl-arm`: kinematics, static torques and torque-minimising path planning for the arms of
//! the Factory Floor Testbed (issue 8), built on nalgebra.
//!
//! - [`config`]: the arm model ([`ArmModel`], every constant configurable), payloads, arm ids.
//! - [`kinematics`]: forward and inverse kinematics, the Jacobian, static gravity torques.
//! - [`planner`]: a planner minimising `integral sum(tau^2) ds` under the torque limit, and a
//!   cache for repeated motions.
//! - [`geometry`]: one tile's geometry and the joint configuration for each target (feeder,
//!   cradles 1-13, hand-over points).
//! - [`stream`]: 60 Hz set-points and CKBot set-position frames for a planned path, and motion
//!   durations.
//! - [`cli`]: the `ccl arm` subcommands.
//!
//! Angles are degrees, lengths metres, torques N m. Nothing panics on bad input; every
//! failure is an [`ArmError`]. The equations and the planner are described in
//! `docs/kinematics.md`.

#![warn(missing_docs)]

pub mod cli;
pub mod config;
pub mod error;
pub mod geometry;
pub mod kinematics;
pub mod planner;
pub mod stream;

pub use config::{ArmId, ArmModel, Payload};
pub use error::ArmError;
pub use geometry::{Target, TargetPoint, TileGeometry};
pub use planner::{Plan, PlanCache, PlanMethod, Planner, PlannerOptions};
pub use stream::{FrameData, SetPoint, StreamConfig};
