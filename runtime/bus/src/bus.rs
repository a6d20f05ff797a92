//! The bus interface every backend implements, received-frame timestamps and statistics.

use std::time::{Duration, SystemTime, UNIX_EPOCH};

use crate::error::Result;
use crate::filter::CanFilter;
use crate::frame::CanFrame;

/// A frame as received, with the time it arrived in the backend's timebase (microseconds):
/// simulated time since the start of the run for `sim://`, wall-clock time since the Unix epoch
/// for the real backends. Either way it is what the candump log's seconds field shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReceivedFrame {
    /// Arrival time in microseconds (see the type's documentation for the timebase).
    pub timestamp_us: u64,
    /// The frame.
    pub frame: CanFrame,
}

/// Counters of one endpoint, plus the load of the bus it sees.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BusStats {
    /// Frames accepted for transmission.
    pub tx_frames: u64,
    /// Frames handed to the caller by `recv`.
    pub rx_frames: u64,
    /// Payload bytes sent.
    pub tx_bytes: u64,
    /// Payload bytes received.
    pub rx_bytes: u64,
    /// Send or receive operations that failed.
    pub errors: u64,
    /// Error frames received (bus errors the controller reported: SocketCAN delivers them
    /// because the backend sets an error filter; cannelloni carries them with the error flag).
    pub error_frames: u64,
    /// Datagrams or stream records that could not be decoded and were dropped (cannelloni).
    pub malformed: u64,
    /// Frames lost: dropped by injected faults (sim) or by a full receive queue.
    pub dropped: u64,
    /// Time the bus was busy transmitting, in microseconds (sim: exact; real backends: estimated
    /// from the frames this endpoint saw at the nominal 1 Mbit/s).
    pub busy_us: u64,
    /// Time over which `busy_us` was accumulated, in microseconds.
    pub elapsed_us: u64,
    /// Highest load seen in one measurement window (0.0-1.0); zero where not measured.
    pub peak_load: f64,
}

impl BusStats {
    /// Average bus load: busy time over elapsed time (0.0 when no time has passed).
    pub fn load(&self) -> f64 {
        if self.elapsed_us == 0 { 0.0 } else { self.busy_us as f64 / self.elapsed_us as f64 }
    }
}

/// One endpoint on a CAN bus: send frames, receive the frames other nodes send, filter them.
///
/// Like a CAN controller, an endpoint never receives the frames it sent itself.
pub trait CanBus: Send {
    /// Queues or transmits one frame.
    fn send(&mut self, frame: &CanFrame) -> Result<()>;

    /// Receives the next frame that passes the filters.
    ///
    /// `Some(d)` waits at most `d` (`Duration::ZERO` polls); `None` waits until a frame arrives
    /// or until the backend knows none can arrive (a simulated bus returns at once then, since
    /// only its owner can advance time). Returns `Ok(None)` when nothing arrived.
    fn recv(&mut self, timeout: Option<Duration>) -> Result<Option<ReceivedFrame>>;

    /// Replaces the receive filters; an empty list receives everything (see [`CanFilter`]).
    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<()>;

    /// This endpoint's counters.
    fn stats(&self) -> BusStats;

    /// The interface name shown in candump logs: the sim bus name, the SocketCAN interface,
    /// or `cannelloni0`.
    fn name(&self) -> &str;

    /// The current time in this backend's timebase (see [`ReceivedFrame`]).
    fn now_us(&self) -> u64;

    /// Waits until queued frames are handed to the transport (e.g. a TCP listener waiting for
    /// its peer). Most backends transmit in `send` and have nothing to do.
    fn flush(&mut self) -> Result<()> {
        Ok(())
    }

    /// Hands `each`, in order, every frame [`CanBus::recv`] with `Duration::ZERO` would
    /// return one after the other until it returns none (a backend may take them all at once;
    /// `each` must not use the bus); on an error, `each` has had the frames before it.
    fn recv_available(&mut self, each: &mut dyn FnMut(ReceivedFrame)) -> Result<()> {
        while let Some(f) = self.recv(Some(Duration::ZERO))? {
            each(f);
        }
        Ok(())
    }
}

impl<B: CanBus + ?Sized> CanBus for Box<B> {
    fn send(&mut self, frame: &CanFrame) -> Result<()> {
        (**self).send(frame)
    }
    fn recv(&mut self, timeout: Option<Duration>) -> Result<Option<ReceivedFrame>> {
        (**self).recv(timeout)
    }
    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<()> {
        (**self).set_filters(filters)
    }
    fn stats(&self) -> BusStats {
        (**self).stats()
    }
    fn name(&self) -> &str {
        (**self).name()
    }
    fn now_us(&self) -> u64 {
        (**self).now_us()
    }
    fn flush(&mut self) -> Result<()> {
        (**self).flush()
    }
    fn recv_available(&mut self, each: &mut dyn FnMut(ReceivedFrame)) -> Result<()> {
        (**self).recv_available(each)
    }
}

/// Wall-clock microseconds since the Unix epoch, the timebase of the real backends.
pub fn wall_clock_us() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| u64::try_from(d.as_micros()).unwrap_or(u64::MAX)).unwrap_or(0)
}

/// Statistics bookkeeping shared by the real backends, which can only estimate bus load from
/// the frames they see.
#[derive(Debug, Clone)]
pub(crate) struct WallStats {
    pub stats: BusStats,
    opened_us: u64,
}

impl WallStats {
    pub fn new() -> Self {
        WallStats { stats: BusStats::default(), opened_us: wall_clock_us() }
    }

    pub fn sent(&mut self, frame: &CanFrame) {
        self.stats.tx_frames += 1;
        self.stats.tx_bytes += frame.payload_len() as u64;
        self.stats.busy_us += nominal_us(frame);
    }

    pub fn received(&mut self, frame: &CanFrame) {
        self.stats.rx_frames += 1;
        self.stats.rx_bytes += frame.payload_len() as u64;
        self.stats.busy_us += nominal_us(frame);
        if frame.is_error() {
            self.stats.error_frames += 1;
        }
    }

    pub fn snapshot(&self) -> BusStats {
        BusStats { elapsed_us: wall_clock_us().saturating_sub(self.opened_us), ..self.stats }
    }
}

fn nominal_us(frame: &CanFrame) -> u64 {
    crate::timing::BitTiming::default().frame_duration_ns(frame) / 1000
}

/// A deadline for `recv` loops on the real backends.
pub(crate) fn deadline(timeout: Option<Duration>) -> Option<std::time::Instant> {
    timeout.map(|d| {
        std::time::Instant::now()
            .checked_add(d)
            .unwrap_or_else(|| std::time::Instant::now() + Duration::from_secs(86_400 * 365))
    })
}

/// Time left until `deadline` (`None` = wait forever; `Some(ZERO)` = expired).
pub(crate) fn remaining(deadline: Option<std::time::Instant>) -> Option<Duration> {
    deadline.map(|d| d.saturating_duration_since(std::time::Instant::now()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn load_is_busy_over_elapsed() {
        let s = BusStats { busy_us: 250, elapsed_us: 1000, ..BusStats::default() };
        assert!((s.load() - 0.25).abs() < 1e-12);
        assert_eq!(BusStats::default().load(), 0.0);
    }

    #[test]
    fn error_frames_are_counted_apart_from_failed_operations() {
        let mut w = WallStats::new();
        w.received(&CanFrame::new(crate::frame::CanId::Standard(0x123), &[1]).unwrap());
        // CAN_ERR_BUSOFF (0x40): the controller went bus-off.
        w.received(&CanFrame::error(0x40, &[0; 8]).unwrap());
        let s = w.snapshot();
        assert_eq!((s.rx_frames, s.error_frames, s.errors), (2, 1, 0));
    }
}
