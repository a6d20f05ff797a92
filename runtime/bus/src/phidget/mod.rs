//! A tile's digital inputs (bus.md section 5): contact switches in the cradles and the
//! elevator's limit switches, read through a Phidget InterfaceKit.
//!
//! Input `i` is cradle position `i + 1` (inputs 0-12), input 13 the elevator's top limit
//! switch, input 14 its bottom limit switch. The simulator uses [`SimulatedBoard`]; the real
//! board, [`PhidgetBoard`], loads libphidget22 when it is opened (a USB InterfaceKit, or a VINT
//! device on a hub port).

mod dynamic;
mod sim;

use thiserror::Error;

pub use dynamic::{LIBRARY_ENV, LIBRARY_NAMES, PhidgetAddress, PhidgetBoard};
pub use sim::SimulatedBoard;

/// Cradle positions on a tile (inputs 0-12).
pub const CRADLE_POSITIONS: u8 = 13;
/// Input of the elevator's top limit switch.
pub const ELEVATOR_TOP_INPUT: usize = 13;
/// Input of the elevator's bottom limit switch.
pub const ELEVATOR_BOTTOM_INPUT: usize = 14;
/// Inputs a tile's board has (an InterfaceKit 16/16/16).
pub const TILE_INPUT_COUNT: usize = 16;

/// The input wired to cradle position `pos` (1-13).
pub fn cradle_input(pos: u8) -> Option<usize> {
    (1..=CRADLE_POSITIONS).contains(&pos).then(|| usize::from(pos - 1))
}

/// Errors reading digital inputs; each names the input or device.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum PhidgetError {
    /// An input index beyond the board.
    #[error("digital input {index} does not exist (the board has {count})")]
    NoSuchInput {
        /// Requested input.
        index: usize,
        /// Inputs on the board.
        count: usize,
    },
    /// libphidget22 could not be loaded (or lacks a function).
    #[error("cannot load libphidget22 (tried {tried}): {reason}; install it or set CCL_PHIDGET_LIB to its path")]
    Library {
        /// The files or names tried.
        tried: String,
        /// The dynamic loader's reason for the last one.
        reason: String,
    },
    /// No device attached within the open timeout.
    #[error("Phidget digital input ({address}, channel {channel}): no device attached within {timeout_ms} ms")]
    Timeout {
        /// The device.
        address: PhidgetAddress,
        /// Channel index.
        channel: usize,
        /// How long it waited.
        timeout_ms: u128,
    },
    /// Another libphidget22 failure.
    #[error("Phidget digital input ({address}, channel {channel}): cannot {op}: {reason}")]
    Device {
        /// The device.
        address: PhidgetAddress,
        /// Channel index.
        channel: usize,
        /// What was being done.
        op: &'static str,
        /// libphidget22's reason.
        reason: String,
    },
}

/// A tile's digital inputs.
pub trait DigitalInputs: Send {
    /// Number of inputs.
    fn count(&self) -> usize;
    /// The state of input `index` (true = switch closed).
    fn read(&self, index: usize) -> Result<bool, PhidgetError>;
}

impl<D: DigitalInputs + ?Sized> DigitalInputs for Box<D> {
    fn count(&self) -> usize {
        (**self).count()
    }
    fn read(&self, index: usize) -> Result<bool, PhidgetError> {
        (**self).read(index)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cradle_positions_map_to_inputs() {
        assert_eq!(cradle_input(1), Some(0));
        assert_eq!(cradle_input(13), Some(12));
        assert_eq!(cradle_input(0), None);
        assert_eq!(cradle_input(14), None);
    }
}
