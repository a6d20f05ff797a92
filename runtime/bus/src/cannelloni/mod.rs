//! CAN over IP in the cannelloni format (bus.md section 3): the pure codec, a UDP endpoint and
//! the TCP variant.

pub mod codec;
mod tcp;
mod udp;

pub use codec::{CodecError, Decoded, decode_datagram, encode_datagram};
pub use tcp::{BadHandshake, CannelloniTcp, StreamState};
pub use udp::{CANNELLONI_IFACE, CannelloniUdp};
