//! Recording a bus's traffic as a candump log, and replaying a log onto a bus.

use std::io::Write;
use std::time::Duration;

use super::{CandumpWriter, LogEntry};
use crate::bus::{BusStats, CanBus, ReceivedFrame};
use crate::error::{BusError, Result, io_reason};
use crate::filter::CanFilter;
use crate::frame::CanFrame;

/// Wraps a bus and logs every frame sent (at the bus's current time) and received (at its
/// arrival time) in candump format, under the bus's interface name.
///
/// On a simulated bus, sends are logged at the time they are queued. To trace a whole sim bus
/// with exact wire times, wrap a dedicated monitor endpoint (it receives every frame since it
/// sends none) and call [`TraceRecorder::drain`] after each clock advance.
#[derive(Debug)]
pub struct TraceRecorder<B: CanBus, W: Write + Send> {
    bus: B,
    log: CandumpWriter<W>,
    iface: String,
}

impl<B: CanBus, W: Write + Send> TraceRecorder<B, W> {
    /// Records `bus` into `out`, naming the interface as the bus does.
    pub fn new(bus: B, out: W) -> Self {
        let iface = bus.name().to_string();
        Self::with_iface(bus, out, &iface)
    }

    /// Records `bus` into `out` under another interface name (e.g. `can0` for canplayer).
    pub fn with_iface(bus: B, out: W, iface: &str) -> Self {
        TraceRecorder { bus, log: CandumpWriter::new(out), iface: iface.to_string() }
    }

    /// Receives (and logs) every frame available right now; returns how many.
    pub fn drain(&mut self) -> Result<usize> {
        let mut n = 0;
        while self.recv(Some(Duration::ZERO))?.is_some() {
            n += 1;
        }
        Ok(n)
    }

    /// The wrapped bus.
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// The log writer's destination.
    pub fn writer_mut(&mut self) -> &mut W {
        self.log.get_mut()
    }

    /// Flushes the log and returns the bus and the writer.
    pub fn into_parts(mut self) -> Result<(B, W)> {
        self.log.flush().map_err(trace_err)?;
        Ok((self.bus, self.log.into_inner()))
    }

    fn record(&mut self, timestamp_us: u64, frame: &CanFrame) -> Result<()> {
        self.log.write_frame(timestamp_us, &self.iface, frame).map_err(trace_err)
    }
}

fn trace_err(e: std::io::Error) -> BusError {
    BusError::Output { what: "trace", reason: io_reason(&e) }
}

impl<B: CanBus, W: Write + Send> CanBus for TraceRecorder<B, W> {
    fn send(&mut self, frame: &CanFrame) -> Result<()> {
        self.bus.send(frame)?;
        let now = self.bus.now_us();
        self.record(now, frame)
    }

    fn recv(&mut self, timeout: Option<Duration>) -> Result<Option<ReceivedFrame>> {
        let got = self.bus.recv(timeout)?;
        if let Some(r) = &got {
            self.record(r.timestamp_us, &r.frame)?;
        }
        Ok(got)
    }

    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<()> {
        self.bus.set_filters(filters)
    }

    fn stats(&self) -> BusStats {
        self.bus.stats()
    }

    fn name(&self) -> &str {
        self.bus.name()
    }

    fn now_us(&self) -> u64 {
        self.bus.now_us()
    }

    fn flush(&mut self) -> Result<()> {
        self.bus.flush()?;
        self.log.flush().map_err(trace_err)
    }
}

/// How [`replay`] sends a log.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReplayOptions {
    /// Only replay lines of this interface (all lines when `None`).
    pub iface: Option<String>,
    /// Call the wait function with the gap between consecutive timestamps before each frame.
    pub honour_gaps: bool,
}

/// Sends the frames of `entries` onto `bus` in order; returns how many were sent.
///
/// With `honour_gaps`, `wait` is called with each gap first: the CLI passes
/// `std::thread::sleep`, the simulator a function that advances its clock, so replay stays
/// deterministic there. Timestamps going backwards count as no gap.
pub fn replay(
    entries: &[LogEntry],
    bus: &mut dyn CanBus,
    options: &ReplayOptions,
    wait: &mut dyn FnMut(Duration),
) -> Result<usize> {
    let mut last: Option<u64> = None;
    let mut sent = 0;
    for entry in entries {
        if options.iface.as_ref().is_some_and(|i| *i != entry.iface) {
            continue;
        }
        if options.honour_gaps {
            if let Some(prev) = last {
                let gap = entry.timestamp_us.saturating_sub(prev);
                if gap > 0 {
                    wait(Duration::from_micros(gap));
                }
            }
            last = Some(entry.timestamp_us);
        }
        bus.send(&entry.frame)?;
        sent += 1;
    }
    bus.flush()?;
    Ok(sent)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::candump::parse_log;
    use crate::frame::CanId;
    use crate::sim::{SimBus, SimBusConfig};

    #[test]
    fn recorder_logs_sent_and_received_frames() {
        let bus = SimBus::new("arm0", SimBusConfig::default()).unwrap();
        let mut peer = bus.endpoint();
        let mut rec = TraceRecorder::new(bus.endpoint(), Vec::new());
        let out = CanFrame::new(CanId::Standard(0x111), &[1]).unwrap();
        let back = CanFrame::new(CanId::Standard(0x211), &[2, 3]).unwrap();
        rec.send(&out).unwrap();
        peer.send(&back).unwrap();
        bus.advance_to(1_000);
        assert_eq!(rec.drain().unwrap(), 1);
        let (_, log) = rec.into_parts().unwrap();
        let entries = parse_log(std::str::from_utf8(&log).unwrap()).unwrap();
        assert_eq!(entries.len(), 2);
        assert_eq!(entries[0].frame, out);
        assert_eq!(entries[0].timestamp_us, 0);
        assert_eq!(entries[1].frame, back);
        assert!(entries[1].timestamp_us > 0);
        assert!(entries.iter().all(|e| e.iface == "arm0"));
    }

    #[test]
    fn replay_honours_gaps_and_interface_filter() {
        let text = "(10.000000) a 001#01\n(10.000500) b 002#02\n(10.002000) a 003#03\n";
        let entries = parse_log(text).unwrap();
        let bus = SimBus::new("r", SimBusConfig::default()).unwrap();
        let mut tx = bus.endpoint();
        let mut rx = bus.endpoint();
        let mut waits = Vec::new();
        let opts = ReplayOptions { iface: Some("a".into()), honour_gaps: true };
        let sent = replay(&entries, &mut tx, &opts, &mut |d| waits.push(d)).unwrap();
        assert_eq!(sent, 2);
        assert_eq!(waits, vec![Duration::from_micros(2000)]);
        bus.advance_to(10_000);
        let ids: Vec<u32> = std::iter::from_fn(|| rx.recv(None).unwrap()).map(|r| r.frame.id().raw()).collect();
        assert_eq!(ids, vec![1, 3]);
    }
}
