//! A connection from the world to one tile process, and the time limits of talking to it: the
//! step timeout (`--step-timeout`), the ping that tells a live process from a gone one when a
//! new process claims its tile, and the keep-alive ping of a process the world has not talked to
//! for a while.

use super::wire::{self, ToTile, ToWorld};
use std::io::BufReader;
use std::net::TcpStream;
use std::time::{Duration, Instant};

/// How long a tile's process has to answer the world's `Ping` when a new process claims the
/// tile; one that does not is taken for gone and replaced.
pub const PROBE_TIMEOUT: Duration = Duration::from_secs(3);

/// How long the world waits for a tile process's next message in a step or boot (its next
/// binding call, or the end of the step; `--step-timeout SECS`) before it takes the process for
/// gone: 30 s, far above what a process that is there can take (the computation between two
/// messages is bounded by the step's call budget, `--max-step-calls`, about a second's work in a
/// debug build; a boot compiles the program in well under that), and short enough that a hung
/// process stops its tile within half a minute rather than the run for ever.
pub const DEFAULT_STEP_TIMEOUT: u64 = 30;

/// The step timeout of `--step-timeout SECS` (`None`: the default): `None` when 0, no bound.
pub fn step_timeout(secs: Option<u64>) -> Option<Duration> {
    match secs.unwrap_or(DEFAULT_STEP_TIMEOUT) {
        0 => None,
        s => Some(Duration::from_secs(s)),
    }
}

/// Why an exchange failed: the error of `e`, or, when it is a time-out, that the process did
/// not answer within `bound` (`--step-timeout`).
pub(super) fn io_why(e: &std::io::Error, bound: Option<Duration>) -> String {
    match (e.kind(), bound) {
        (std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut, Some(b)) => {
            format!("it did not answer within {} s (--step-timeout); its connection is closed", b.as_secs())
        }
        _ => e.to_string(),
    }
}

/// How long the world lets a connected tile process go without hearing from it before it
/// pings it ([`Connection::keep_alive`]): a tile that sleeps, or waits for the other tiles to
/// join, gets a message at least this often, so that `ccl tile --world-timeout` can tell a
/// world that is gone from one that is only not stepping it.
pub const KEEPALIVE: Duration = Duration::from_secs(5);

/// A connection to a tile process.
pub struct Connection {
    reader: BufReader<TcpStream>,
    writer: TcpStream,
    /// Why its process is known to be gone (a newer process for the tile found this connection
    /// closed or silent): the next exchange fails with it at once.
    pub(super) gone: Option<String>,
    /// The read and write time-outs of the socket are the step timeout (`Some(bound)`), as
    /// [`Connection::arm`] set them; `None`: something else set them since, or nothing did.
    armed: Option<Option<Duration>>,
    /// When the world last wrote to the process (an exchange or a ping).
    last_sent: Instant,
}

/// What a look at an idle connection finds, without waiting.
pub(super) enum Look {
    /// The peer closed it, or it broke: why.
    Gone(String),
    /// Open, nothing to read.
    Quiet,
    /// Something to read (nothing should be, between exchanges).
    Data,
}

impl Connection {
    pub(super) fn new(stream: TcpStream) -> std::io::Result<Connection> {
        stream.set_nodelay(true)?;
        Ok(Connection {
            reader: BufReader::new(stream.try_clone()?),
            writer: stream,
            gone: None,
            armed: None,
            last_sent: Instant::now(),
        })
    }

    /// Bounds every read and write on the connection by `bound` (`None`: no bound), for an
    /// exchange (the socket keeps them: set only when they change).
    pub(super) fn arm(&mut self, bound: Option<Duration>) -> std::io::Result<()> {
        if self.armed != Some(bound) {
            self.writer.set_read_timeout(bound)?;
            self.writer.set_write_timeout(bound)?;
            self.armed = Some(bound);
        }
        Ok(())
    }

    /// Looks at the connection between exchanges (the process on it sends nothing unasked).
    pub(super) fn look(&mut self) -> Look {
        if !self.reader.buffer().is_empty() {
            return Look::Data;
        }
        if let Err(e) = self.writer.set_nonblocking(true) {
            return Look::Gone(e.to_string());
        }
        let seen = self.writer.peek(&mut [0u8; 1]);
        let _ = self.writer.set_nonblocking(false);
        match seen {
            Ok(0) => Look::Gone("the tile process closed the connection".into()),
            Ok(_) => Look::Data,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => Look::Quiet,
            Err(e) => Look::Gone(e.to_string()),
        }
    }

    /// Whether the process on this idle connection is still there (`Ok`), or why it is taken
    /// for gone: the connection is closed or broken, or it does not answer a `Ping` within
    /// [`PROBE_TIMEOUT`].
    pub(super) fn probe(&mut self) -> Result<(), String> {
        if let Look::Gone(why) = self.look() {
            return Err(why);
        }
        self.armed = None;
        let _ = self.writer.set_read_timeout(Some(PROBE_TIMEOUT));
        let _ = self.writer.set_write_timeout(Some(PROBE_TIMEOUT));
        let answer = self.send(&ToTile::Ping).and_then(|()| self.recv());
        let _ = self.writer.set_read_timeout(None);
        match answer {
            Ok(ToWorld::Pong) => Ok(()),
            Ok(_) => Err("protocol error: it did not answer the world's ping with a pong".into()),
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
                Err(format!("it did not answer the world's ping within {} s", PROBE_TIMEOUT.as_secs()))
            }
            Err(e) => Err(e.to_string()),
        }
    }

    pub(super) fn send(&mut self, m: &ToTile) -> std::io::Result<()> {
        self.last_sent = Instant::now();
        wire::send(&mut self.writer, m)
    }

    /// Between exchanges: pings the process if the world wrote nothing to it for
    /// [`KEEPALIVE`] (as of `now`). A process that is gone or does not answer is marked
    /// [`Connection::gone`], so the tile's next exchange reports it lost at once.
    pub(super) fn keep_alive(&mut self, now: Instant) {
        if self.gone.is_some() || now.saturating_duration_since(self.last_sent) < KEEPALIVE {
            return;
        }
        if let Err(why) = self.probe() {
            self.gone = Some(format!("{why} (a keep-alive ping)"));
        }
    }

    pub(super) fn recv(&mut self) -> std::io::Result<ToWorld> {
        wire::recv(&mut self.reader)?.ok_or_else(|| std::io::Error::other("the tile process closed the connection"))
    }

    /// Lets reads wait as long as they must (a welcomed process speaks when it is stepped).
    pub(super) fn unbound_reads(&mut self) {
        let _ = self.writer.set_read_timeout(None);
        self.armed = None;
    }

    /// Bounds writes by `bound` (a process that stopped reading does not hold the world).
    pub(super) fn bound_writes(&mut self, bound: Duration) {
        let _ = self.writer.set_write_timeout(Some(bound));
        self.armed = None;
    }

    /// Shuts the connection down both ways: its process, if it wakes, finds it closed.
    pub(super) fn shutdown(&self) {
        let _ = self.writer.shutdown(std::net::Shutdown::Both);
    }
}
