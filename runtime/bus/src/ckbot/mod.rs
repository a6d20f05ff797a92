//! CKBot arm modules on a tile's arm bus (bus.md section 1): frame formats, the host driver,
//! a virtual module for the simulator and tests, and a virtual servo peer for real buses.

mod driver;
pub mod nodes;
pub mod peer;
mod protocol;
mod virtual_module;

use thiserror::Error;

pub use driver::{CkbotDriver, ModuleInfo};
pub use nodes::{Arm, ELEVATOR_NODE, HEARTBEAT_TIMEOUT_US, arm_nodes, tile_nodes};
pub use protocol::{CkbotMessage, FN_HEARTBEAT, FN_POSITION_REPORT, FN_SET_POSITION, SetPoint, can_id};
pub use virtual_module::{ServoReality, VirtualCkbot, VirtualModuleConfig};

use crate::error::BusError;

/// CKBot errors; each Display names the module or value.
#[derive(Debug, Error)]
pub enum CkbotError {
    /// A set-point outside +-90 degrees.
    #[error("CKBot set-point {0} degrees is outside -90..90")]
    PositionRange(f64),
    /// A CKBot frame with a payload that does not decode.
    #[error("bad CKBot frame {0}")]
    BadFrame(String),
    /// Nothing was ever heard from this module.
    #[error("CKBot module 0x{0:02X} is unknown (no heartbeat or position report received)")]
    UnknownModule(u8),
    /// The last frame heard from the module is older than the liveness timeout.
    #[error("CKBot module 0x{node:02X} is dead (silent for {silent_ms} ms: no heartbeat or position report)")]
    DeadModule {
        /// Node id.
        node: u8,
        /// Time since anything was heard from it.
        silent_ms: u64,
    },
    /// A module type string longer than one frame.
    #[error("CKBot module type '{0}' is longer than 8 bytes")]
    ModuleType(String),
    /// A bad virtual-module configuration.
    #[error("virtual CKBot: {0}")]
    Config(String),
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
}
