//! The cannelloni TCP variant: `CANNELLONIv1` from each side, then back-to-back frames.
//!
//! A client connects at open. A listener binds at open and accepts its peer lazily (from `send`,
//! `recv` or `flush`), buffering frames sent before a peer connects; when the peer goes away it
//! waits for the next one. The client reports a closed connection as an error.

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::time::{Duration, Instant};

use super::codec::{FrameDecode, TCP_HANDSHAKE, decode_frame, encode_frame};
use super::udp::CANNELLONI_IFACE;
use crate::bus::{BusStats, CanBus, ReceivedFrame, WallStats, deadline, remaining, wall_clock_us};
use crate::error::{BusError, Result, io_reason};
use crate::filter::{CanFilter, passes};
use crate::frame::CanFrame;

const SCHEME: &str = "cannelloni+tcp";
/// How long `open` waits for a TCP connection to be established.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);
/// How long a blocked write may take before the peer is considered gone.
const WRITE_TIMEOUT: Duration = Duration::from_secs(5);
/// How long `flush` waits for a listener's peer to connect.
const FLUSH_TIMEOUT: Duration = Duration::from_secs(10);
/// Frames a listener holds while no peer is connected.
const OUTBOX_LIMIT: usize = 1024;
/// Polling interval while waiting for a peer to connect.
const ACCEPT_POLL: Duration = Duration::from_millis(5);

#[derive(Debug)]
struct Conn {
    stream: TcpStream,
    peer: SocketAddr,
    rx: Vec<u8>,
    stream_state: StreamState,
}

#[derive(Debug)]
enum Role {
    Client { peer: SocketAddr },
    Listener { listener: TcpListener },
}

/// A cannelloni TCP endpoint (client or listener).
#[derive(Debug)]
pub struct CannelloniTcp {
    role: Role,
    local: SocketAddr,
    conn: Option<Conn>,
    outbox: VecDeque<CanFrame>,
    pending: VecDeque<ReceivedFrame>,
    filters: Vec<CanFilter>,
    stats: WallStats,
}

fn net(op: &'static str, peer: impl ToString, e: &io::Error) -> BusError {
    BusError::Net { scheme: SCHEME, op, peer: peer.to_string(), reason: io_reason(e) }
}

impl CannelloniTcp {
    /// Connects to `peer` and sends the handshake.
    pub fn connect(peer: SocketAddr) -> Result<Self> {
        let stream = TcpStream::connect_timeout(&peer, CONNECT_TIMEOUT).map_err(|e| net("connect to", peer, &e))?;
        let local = stream.local_addr().map_err(|e| net("connect to", peer, &e))?;
        let mut bus = CannelloniTcp {
            role: Role::Client { peer },
            local,
            conn: None,
            outbox: VecDeque::new(),
            pending: VecDeque::new(),
            filters: Vec::new(),
            stats: WallStats::new(),
        };
        bus.start(stream, peer)?;
        Ok(bus)
    }

    /// Binds `addr` (port 0 picks a free one) and waits for peers lazily.
    pub fn listen(addr: SocketAddr) -> Result<Self> {
        let bind_err = |e: io::Error| BusError::Bind { scheme: SCHEME, addr: addr.to_string(), reason: io_reason(&e) };
        let listener = TcpListener::bind(addr).map_err(bind_err)?;
        listener.set_nonblocking(true).map_err(bind_err)?;
        let local = listener.local_addr().map_err(bind_err)?;
        Ok(CannelloniTcp {
            role: Role::Listener { listener },
            local,
            conn: None,
            outbox: VecDeque::new(),
            pending: VecDeque::new(),
            filters: Vec::new(),
            stats: WallStats::new(),
        })
    }

    /// The local address (the listening address for a listener).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// Whether a peer is connected.
    pub fn is_connected(&self) -> bool {
        self.conn.is_some()
    }

    fn start(&mut self, stream: TcpStream, peer: SocketAddr) -> Result<()> {
        let setup = |s: &TcpStream| -> io::Result<()> {
            s.set_nonblocking(false)?;
            s.set_nodelay(true)?;
            s.set_write_timeout(Some(WRITE_TIMEOUT))?;
            (&*s).write_all(TCP_HANDSHAKE)
        };
        setup(&stream).map_err(|e| net("send the handshake to", peer, &e))?;
        self.conn = Some(Conn { stream, peer, rx: Vec::new(), stream_state: StreamState::default() });
        while let Some(f) = self.outbox.pop_front() {
            self.write_frame(&f)?;
        }
        Ok(())
    }

    /// Listener only: accepts a peer if one is waiting, polling until `until`.
    fn accept_until(&mut self, until: Option<Instant>) -> Result<bool> {
        loop {
            let accepted = match &self.role {
                Role::Client { .. } => return Ok(self.conn.is_some()),
                Role::Listener { listener } => listener.accept(),
            };
            match accepted {
                Ok((stream, peer)) => {
                    self.start(stream, peer)?;
                    return Ok(true);
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
                Err(e) => {
                    self.stats.stats.errors += 1;
                    return Err(net("accept on", self.local, &e));
                }
            }
            match remaining(until) {
                Some(left) if left.is_zero() => return Ok(false),
                Some(left) => std::thread::sleep(left.min(ACCEPT_POLL)),
                None => std::thread::sleep(ACCEPT_POLL),
            }
        }
    }

    /// The connection went away: a listener waits for the next peer, a client reports it.
    fn lost(&mut self) -> Result<()> {
        self.conn = None;
        match &self.role {
            Role::Client { peer } => Err(BusError::Disconnected { peer: peer.to_string() }),
            Role::Listener { .. } => Ok(()),
        }
    }

    fn write_frame(&mut self, frame: &CanFrame) -> Result<()> {
        let Some(conn) = &mut self.conn else {
            return self.hold(frame);
        };
        let mut bytes = Vec::with_capacity(13);
        encode_frame(frame, &mut bytes);
        let written = conn.stream.set_nonblocking(false).and_then(|()| (&conn.stream).write_all(&bytes));
        match written {
            Ok(()) => {
                self.stats.sent(frame);
                Ok(())
            }
            Err(e) => {
                self.stats.stats.errors += 1;
                let peer = conn.peer;
                self.conn = None;
                match &self.role {
                    Role::Listener { .. } => self.hold(frame),
                    Role::Client { .. } => Err(net("send to", peer, &e)),
                }
            }
        }
    }

    fn hold(&mut self, frame: &CanFrame) -> Result<()> {
        if let Role::Client { peer } = &self.role {
            return Err(BusError::Disconnected { peer: peer.to_string() });
        }
        if self.outbox.len() >= OUTBOX_LIMIT {
            self.stats.stats.errors += 1;
            return Err(BusError::Net {
                scheme: SCHEME,
                op: "queue for",
                peer: self.local.to_string(),
                reason: format!("no peer connected and {OUTBOX_LIMIT} frames already waiting"),
            });
        }
        self.outbox.push_back(*frame);
        Ok(())
    }

    /// Reads what the peer sent within `wait`; returns false on timeout.
    fn read_some(&mut self, wait: Option<Duration>) -> Result<bool> {
        let Some(conn) = &mut self.conn else {
            return Ok(false);
        };
        let mut buf = [0u8; 4096];
        let prepared = match wait {
            Some(d) if d.is_zero() => conn.stream.set_nonblocking(true),
            other => conn.stream.set_nonblocking(false).and_then(|()| conn.stream.set_read_timeout(other)),
        };
        let peer = conn.peer;
        let read = prepared.and_then(|()| conn.stream.read(&mut buf));
        match read {
            Ok(0) => {
                self.lost()?;
                Ok(true)
            }
            Ok(n) => {
                conn.rx.extend_from_slice(&buf[..n]);
                self.parse()?;
                Ok(true)
            }
            Err(e) if matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut) => Ok(false),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => Ok(true),
            Err(e) => {
                self.stats.stats.errors += 1;
                self.conn = None;
                match self.role {
                    Role::Listener { .. } => Ok(true),
                    Role::Client { .. } => Err(net("receive from", peer, &e)),
                }
            }
        }
    }

    /// Checks the handshake, then moves every complete frame from the buffer to `pending`. A
    /// listener's peer that does not open with the handshake is dropped (counted as malformed)
    /// and the listener waits for the next one; a client reports it.
    fn parse(&mut self) -> Result<()> {
        let Some(conn) = &mut self.conn else {
            return Ok(());
        };
        let now = wall_clock_us();
        let filters = &self.filters;
        let pending = &mut self.pending;
        let fed = conn.stream_state.take(&mut conn.rx, |frame| {
            if passes(filters, &frame) {
                pending.push_back(ReceivedFrame { timestamp_us: now, frame });
            }
        });
        match fed {
            Ok(malformed) => {
                self.stats.stats.malformed += malformed;
                Ok(())
            }
            Err(BadHandshake) => {
                self.stats.stats.malformed += 1;
                let peer = conn.peer.to_string();
                self.conn = None;
                match self.role {
                    Role::Listener { .. } => Ok(()),
                    Role::Client { .. } => Err(BusError::Handshake { peer }),
                }
            }
        }
    }
}

/// The peer did not open with `CANNELLONIv1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BadHandshake;

/// What a cannelloni TCP stream has shown so far: the handshake, then back-to-back frames.
#[derive(Debug, Clone, Default)]
pub struct StreamState {
    handshake_seen: bool,
}

impl StreamState {
    /// Takes what can be read from the front of `rx` (the bytes received and not used yet):
    /// the handshake, then each complete frame, handed to `frame`; a partial frame stays in
    /// `rx`. Returns how many frames were unusable (skipped), or [`BadHandshake`].
    pub fn take(
        &mut self,
        rx: &mut Vec<u8>,
        mut frame: impl FnMut(CanFrame),
    ) -> std::result::Result<u64, BadHandshake> {
        if !self.handshake_seen {
            let have = rx.len().min(TCP_HANDSHAKE.len());
            if rx[..have] != TCP_HANDSHAKE[..have] {
                return Err(BadHandshake);
            }
            if have < TCP_HANDSHAKE.len() {
                return Ok(0);
            }
            self.handshake_seen = true;
            rx.drain(..TCP_HANDSHAKE.len());
        }
        let mut at = 0;
        let mut malformed = 0;
        loop {
            match decode_frame(&rx[at..]) {
                FrameDecode::Incomplete => break,
                FrameDecode::Frame(f, used) => {
                    at += used;
                    frame(f);
                }
                FrameDecode::Skip(used, _) => {
                    at += used;
                    malformed += 1;
                }
            }
        }
        rx.drain(..at);
        Ok(malformed)
    }
}

impl CanBus for CannelloniTcp {
    fn send(&mut self, frame: &CanFrame) -> Result<()> {
        if self.conn.is_none() {
            self.accept_until(Some(Instant::now()))?;
        }
        self.write_frame(frame)
    }

    fn recv(&mut self, timeout: Option<Duration>) -> Result<Option<ReceivedFrame>> {
        let until = deadline(timeout);
        loop {
            if let Some(r) = self.pending.pop_front() {
                self.stats.received(&r.frame);
                return Ok(Some(r));
            }
            if self.conn.is_none() {
                if let Role::Client { peer } = &self.role {
                    return Err(BusError::Disconnected { peer: peer.to_string() });
                }
                if !self.accept_until(until)? {
                    return Ok(None);
                }
            }
            let wait = remaining(until);
            if !self.read_some(wait)? && self.pending.is_empty() {
                return Ok(None);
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

    /// A listener with frames waiting for a peer waits up to 10 s for one to connect.
    fn flush(&mut self) -> Result<()> {
        if self.outbox.is_empty() {
            return Ok(());
        }
        if !self.accept_until(deadline(Some(FLUSH_TIMEOUT)))? {
            return Err(BusError::Net {
                scheme: SCHEME,
                op: "deliver frames from",
                peer: self.local.to_string(),
                reason: format!("no peer connected within {} s", FLUSH_TIMEOUT.as_secs()),
            });
        }
        Ok(())
    }
}
