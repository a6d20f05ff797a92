//! ccl-bus: the CAN bus and device layer of the Factory Floor Testbed runtime.
//!
//! - [`CanBus`]: one endpoint on a bus (send, receive with timeout, filters, statistics), opened
//!   from a URI by [`open_bus`]: `sim://NAME` (in-process simulated bus, see [`sim`]),
//!   `socketcan://IFACE`, `cannelloni://HOST:PORT?bind=HOST:PORT` (UDP) and
//!   `cannelloni+tcp://HOST:PORT[?listen]`.
//! - [`candump`]: the candump log format, trace recording and replay.
//! - [`ckbot`]: the CKBot arm driver and a virtual module.
//! - [`phidget`]: a tile's digital inputs (simulated, or a real board through libphidget22 loaded at run time).
//! - [`backbone`]: tile-to-tile message identifiers and payloads.
//! - [`cli`]: the `ccl bus dump|send|replay` subcommands.
//!
//! Nothing here panics on bad input: malformed frames, datagrams, log lines and URIs come back
//! as errors whose Display is one line naming the culprit.

pub mod backbone;
mod bus;
pub mod candump;
pub mod cannelloni;
pub mod ckbot;
pub mod cli;
mod error;
mod filter;
mod frame;
pub mod phidget;
pub mod sim;
mod socketcan_bus;
pub mod timing;
mod uri;

pub use bus::{BusStats, CanBus, ReceivedFrame, wall_clock_us};
pub use error::{BusError, Result, io_reason};
pub use filter::{CanFilter, passes};
pub use frame::{
    CAN_EFF_FLAG, CAN_ERR_FLAG, CAN_RTR_FLAG, CanFrame, CanId, FrameError, FrameKind, MAX_DATA_LEN, MAX_EXTENDED_ID,
    MAX_STANDARD_ID,
};
pub use sim::{SimBus, SimEndpoint, SimNetwork};
pub use socketcan_bus::SocketCanBus;
pub use uri::{BusUri, open_bus, open_bus_in};
