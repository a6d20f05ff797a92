//! CAN over UDP in the cannelloni format: one DATA datagram per sent frame.
//!
//! Datagrams are accepted from any source; if no remote was configured, the source of the first
//! datagram becomes the remote, so a node can be the "server" of a point-to-point link.

use std::collections::VecDeque;
use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use super::codec::{MAX_DATAGRAM, decode_datagram, encode_datagram};
use crate::bus::{BusStats, CanBus, ReceivedFrame, WallStats, deadline, remaining, wall_clock_us};
use crate::error::{BusError, Result, io_reason};
use crate::filter::{CanFilter, passes};
use crate::frame::CanFrame;

const SCHEME: &str = "cannelloni";

/// Interface name shown in candump logs for cannelloni links.
pub const CANNELLONI_IFACE: &str = "cannelloni0";

/// A cannelloni UDP endpoint.
#[derive(Debug)]
pub struct CannelloniUdp {
    socket: UdpSocket,
    local: SocketAddr,
    remote: Option<SocketAddr>,
    seq: u8,
    pending: VecDeque<ReceivedFrame>,
    filters: Vec<CanFilter>,
    stats: WallStats,
}

impl CannelloniUdp {
    /// Binds `bind` (port 0 picks a free one) and sends to `remote` (learned from the first
    /// datagram received when `None`).
    pub fn open(remote: Option<SocketAddr>, bind: SocketAddr) -> Result<Self> {
        let socket = UdpSocket::bind(bind).map_err(|e| BusError::Bind {
            scheme: SCHEME,
            addr: bind.to_string(),
            reason: io_reason(&e),
        })?;
        let local = socket.local_addr().map_err(|e| BusError::Net {
            scheme: SCHEME,
            op: "query",
            peer: bind.to_string(),
            reason: io_reason(&e),
        })?;
        Ok(CannelloniUdp {
            socket,
            local,
            remote,
            seq: 0,
            pending: VecDeque::new(),
            filters: Vec::new(),
            stats: WallStats::new(),
        })
    }

    /// The bound local address (with the port the OS chose for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// Where frames are sent, if known.
    pub fn remote(&self) -> Option<SocketAddr> {
        self.remote
    }

    /// Changes where frames are sent.
    pub fn set_remote(&mut self, remote: SocketAddr) {
        self.remote = Some(remote);
    }

    fn recv_datagram(&mut self, wait: Option<Duration>) -> io::Result<Option<usize>> {
        let mut buf = [0u8; MAX_DATAGRAM + 64];
        match wait {
            Some(d) if d.is_zero() => self.socket.set_nonblocking(true)?,
            other => {
                self.socket.set_nonblocking(false)?;
                self.socket.set_read_timeout(other)?;
            }
        }
        let (n, src) = match self.socket.recv_from(&mut buf) {
            Ok(v) => v,
            Err(e) if matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut) => {
                return Ok(None);
            }
            Err(e) => return Err(e),
        };
        if self.remote.is_none() {
            self.remote = Some(src);
        }
        let decoded = decode_datagram(&buf[..n]);
        if decoded.error.is_some() {
            self.stats.stats.malformed += 1;
        }
        let now = wall_clock_us();
        for frame in decoded.frames {
            if passes(&self.filters, &frame) {
                self.pending.push_back(ReceivedFrame { timestamp_us: now, frame });
            }
        }
        Ok(Some(n))
    }
}

impl CanBus for CannelloniUdp {
    fn send(&mut self, frame: &CanFrame) -> Result<()> {
        let Some(remote) = self.remote else {
            self.stats.stats.errors += 1;
            return Err(BusError::Net {
                scheme: SCHEME,
                op: "send from",
                peer: self.local.to_string(),
                reason: "no remote address configured or learned yet".to_string(),
            });
        };
        // One frame always fits a datagram.
        let datagram = encode_datagram(self.seq, std::slice::from_ref(frame)).unwrap_or_default();
        self.seq = self.seq.wrapping_add(1);
        match self.socket.send_to(&datagram, remote) {
            Ok(_) => {
                self.stats.sent(frame);
                Ok(())
            }
            Err(e) => {
                self.stats.stats.errors += 1;
                Err(BusError::Net { scheme: SCHEME, op: "send to", peer: remote.to_string(), reason: io_reason(&e) })
            }
        }
    }

    fn recv(&mut self, timeout: Option<Duration>) -> Result<Option<ReceivedFrame>> {
        let until = deadline(timeout);
        loop {
            if let Some(r) = self.pending.pop_front() {
                self.stats.received(&r.frame);
                return Ok(Some(r));
            }
            let wait = remaining(until);
            match self.recv_datagram(wait) {
                Ok(Some(_)) => {}
                Ok(None) => return Ok(None),
                // An ICMP "port unreachable" from an earlier send shows up here; it says nothing
                // about incoming traffic, so count it and keep listening.
                Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => {
                    self.stats.stats.errors += 1;
                }
                Err(e) => {
                    self.stats.stats.errors += 1;
                    return Err(BusError::Net {
                        scheme: SCHEME,
                        op: "receive on",
                        peer: self.local.to_string(),
                        reason: io_reason(&e),
                    });
                }
            }
        }
    }

    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<()> {
        self.filters = filters.to_vec();
        Ok(())
    }

    fn stats(&self) -> BusStats {
        self.stats.snapshot()
    }

    fn name(&self) -> &str {
        CANNELLONI_IFACE
    }

    fn now_us(&self) -> u64 {
        wall_clock_us()
    }
}
