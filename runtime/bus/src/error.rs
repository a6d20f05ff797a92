//! The crate's error type. Every Display is one line naming the thing that failed, because the
//! CLI prints it as is and tile programs report it as a fault.

use std::io;

use thiserror::Error;

use crate::candump::{CandumpError, FrameSyntaxError};
use crate::frame::FrameError;

/// Result alias for bus operations.
pub type Result<T, E = BusError> = std::result::Result<T, E>;

/// Everything that can go wrong opening or using a bus.
#[derive(Debug, Error)]
pub enum BusError {
    /// The URI does not parse or names an unknown backend.
    #[error("bad bus URI '{uri}': {reason}")]
    BadUri {
        /// The URI as given.
        uri: String,
        /// What is wrong with it.
        reason: String,
    },
    /// `socketcan://IFACE` where no such network interface exists.
    #[error("socketcan interface '{iface}' does not exist")]
    NoSuchInterface {
        /// Interface name.
        iface: String,
    },
    /// A SocketCAN operation failed.
    #[error("socketcan interface '{iface}': cannot {op}: {reason}")]
    SocketCan {
        /// Interface name.
        iface: String,
        /// What was being done ("open", "send", ...).
        op: &'static str,
        /// The operating system's reason.
        reason: String,
    },
    /// A local address could not be bound.
    #[error("{scheme}: cannot bind {addr}: {reason}")]
    Bind {
        /// `cannelloni` or `cannelloni+tcp`.
        scheme: &'static str,
        /// The address.
        addr: String,
        /// Why ("address in use", ...).
        reason: String,
    },
    /// A host name did not resolve.
    #[error("{scheme}: cannot resolve '{host}': {reason}")]
    Resolve {
        /// `cannelloni` or `cannelloni+tcp`.
        scheme: &'static str,
        /// The host as written.
        host: String,
        /// Why.
        reason: String,
    },
    /// A network operation on a connected or bound socket failed.
    #[error("{scheme}: cannot {op} {peer}: {reason}")]
    Net {
        /// `cannelloni` or `cannelloni+tcp`.
        scheme: &'static str,
        /// What was being done ("send to", "connect to", ...).
        op: &'static str,
        /// The peer or local address.
        peer: String,
        /// Why.
        reason: String,
    },
    /// The TCP peer did not start with `CANNELLONIv1`.
    #[error("cannelloni+tcp: {peer} did not send the CANNELLONIv1 handshake")]
    Handshake {
        /// Peer address.
        peer: String,
    },
    /// The TCP peer closed the connection (client side; a listener waits for the next peer).
    #[error("cannelloni+tcp: {peer} closed the connection")]
    Disconnected {
        /// Peer address.
        peer: String,
    },
    /// A simulated-bus problem (bad configuration, full transmit queue).
    #[error("sim bus '{bus}': {reason}")]
    Sim {
        /// Bus name.
        bus: String,
        /// What went wrong.
        reason: String,
    },
    /// A frame that cannot exist (id or length out of range).
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// A frame written in candump syntax that does not parse.
    #[error(transparent)]
    FrameSyntax(#[from] FrameSyntaxError),
    /// A backbone message that cannot be encoded.
    #[error(transparent)]
    Backbone(#[from] crate::backbone::BackboneError),
    /// A candump log line that does not parse.
    #[error(transparent)]
    Log(#[from] CandumpError),
    /// A file could not be opened or read.
    #[error("cannot {op} '{path}': {reason}")]
    File {
        /// "open", "read", "create" or "write".
        op: &'static str,
        /// The path.
        path: String,
        /// Why.
        reason: String,
    },
    /// A command-line argument out of range.
    #[error("bad {what} '{value}': {reason}")]
    BadArgument {
        /// The argument ("--timeout", ...).
        what: &'static str,
        /// Its value as given.
        value: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// A virtual device that cannot be set up as asked (`ccl bus ckbot-sim`).
    #[error("{0}")]
    Device(String),
    /// Writing output (a trace or CLI output) failed.
    #[error("cannot write {what}: {reason}")]
    Output {
        /// What was being written.
        what: &'static str,
        /// Why.
        reason: String,
    },
}

impl BusError {
    /// The exit status of `ccl bus` for this error: 64 for a bad command line (URI, argument,
    /// frame text), 65 for a log file that does not parse, 66 for an input file that cannot be
    /// opened, 74 for everything the system or the network refused.
    pub fn exit_code(&self) -> i32 {
        match self {
            BusError::BadUri { .. }
            | BusError::BadArgument { .. }
            | BusError::FrameSyntax(_)
            | BusError::Frame(_)
            | BusError::Sim { .. }
            | BusError::Device(_) => 64,
            BusError::Log(_) => 65,
            BusError::File { op: "open", .. } => 66,
            _ => 74,
        }
    }
}

/// A short lowercase reason for an I/O error, without the "(os error N)" suffix, so messages
/// read like `cannot bind 127.0.0.1:20000: address in use`.
pub fn io_reason(e: &io::Error) -> String {
    use io::ErrorKind as K;
    let fixed = match e.kind() {
        K::AddrInUse => "address in use",
        K::AddrNotAvailable => "address not available on this machine",
        K::ConnectionRefused => "connection refused",
        K::ConnectionReset => "connection reset",
        K::PermissionDenied => "permission denied",
        K::TimedOut | K::WouldBlock => "timed out",
        K::NotFound => "not found",
        K::BrokenPipe => "connection closed",
        _ => "",
    };
    if !fixed.is_empty() {
        return fixed.to_string();
    }
    let text = e.to_string();
    let text = match text.find(" (os error") {
        Some(i) => text[..i].to_string(),
        None => text,
    };
    let mut chars = text.chars();
    match chars.next() {
        Some(c) => c.to_lowercase().chain(chars).collect(),
        None => "unknown error".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn io_reasons_are_short_and_lowercase() {
        let e = io::Error::from(io::ErrorKind::AddrInUse);
        assert_eq!(io_reason(&e), "address in use");
        let e = io::Error::from_raw_os_error(97); // EAFNOSUPPORT on Linux
        let r = io_reason(&e);
        assert!(!r.contains("os error"), "{r}");
        assert!(r.starts_with(|c: char| c.is_lowercase()), "{r}");
    }

    #[test]
    fn bind_error_reads_as_one_line() {
        let e =
            BusError::Bind { scheme: "cannelloni", addr: "127.0.0.1:20000".into(), reason: "address in use".into() };
        assert_eq!(e.to_string(), "cannelloni: cannot bind 127.0.0.1:20000: address in use");
    }
}
