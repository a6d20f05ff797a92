//! The `--trace` log: every frame of every bus as a candump line, held back one tick and
//! written in time order across the buses (to a sink as the run goes, or kept).

use super::Simulation;
use crate::config::TICK_US;
use ccl_bus::{CanBus, candump};
use std::io::Write as _;

impl Simulation {
    /// Writes the trace's lines to `sink` as the run makes them, instead of keeping them.
    pub fn stream_trace(&mut self, sink: Box<dyn std::io::Write>) {
        self.trace_sink = Some(sink);
    }

    /// Writes what is left of the trace and flushes the sink; the first error writing it.
    pub fn finish_trace(&mut self) -> Result<(), std::io::Error> {
        if self.trace_sink.is_some() {
            self.write_trace_before(u64::MAX);
        }
        if let Some(s) = self.trace_sink.as_mut()
            && let Err(e) = s.flush()
            && self.trace_error.is_none()
        {
            self.trace_error = Some(e);
        }
        self.trace_error.take().map_or(Ok(()), Err)
    }

    /// Writes to the sink, in time order, the held frames earlier than `before_us` (stable:
    /// frames of one microsecond keep the order they were recorded in, which is deterministic).
    fn write_trace_before(&mut self, before_us: u64) {
        let Some(s) = self.trace_sink.as_mut() else { return };
        self.trace.sort_by_key(|(ts, _)| *ts);
        let n = self.trace.partition_point(|(ts, _)| *ts < before_us);
        for (_, line) in self.trace.drain(..n) {
            if self.trace_error.is_none()
                && let Err(e) = writeln!(s, "{line}")
            {
                self.trace_error = Some(e);
            }
        }
    }

    pub(super) fn drain_trace(&mut self, end_us: u64) {
        for (iface, m) in &mut self.backbone_monitors {
            while let Ok(Some(rx)) = m.recv(Some(std::time::Duration::ZERO)) {
                let ts = rx.timestamp_us;
                self.trace.push((ts, candump::format_line(trace_time(ts), iface, &rx.frame)));
            }
        }
        for (slot, ab) in self.arm_buses.iter().enumerate() {
            let mut ab = ab.lock();
            let id = self.ctxs[slot].id;
            if let Some(m) = ab.monitor.as_mut() {
                let iface = format!("arm{id}");
                while let Ok(Some(rx)) = m.recv(Some(std::time::Duration::ZERO)) {
                    let ts = rx.timestamp_us;
                    self.trace.push((ts, candump::format_line(trace_time(ts), &iface, &rx.frame)));
                }
            }
        }
        // A frame of this tick may still come from a bus drained above in the next drain
        // (delivered at the tick's boundary): hold the last tick's frames back.
        self.write_trace_before(end_us.saturating_sub(TICK_US));
    }

    /// The `--trace` log: every frame of every bus as a candump line, in time order across
    /// the buses (frames of one microsecond in the order backbone, then arm buses by tile).
    pub fn trace_text(&self) -> String {
        let mut lines: Vec<&(u64, String)> = self.trace.iter().collect();
        // Stable: equal times keep the order they were recorded in, which is deterministic.
        lines.sort_by_key(|(ts, _)| *ts);
        let mut s = String::with_capacity(lines.iter().map(|(_, l)| l.len() + 1).sum());
        for (_, l) in lines {
            s.push_str(l);
            s.push('\n');
        }
        s
    }
}

/// The candump timestamp of simulated time `us`: counted from [`TRACE_EPOCH_US`], as real
/// candump logs count from the Unix epoch (`log2asc` takes a first frame in second 0 for "no
/// start time yet" and prints its header again for every frame of that second).
fn trace_time(us: u64) -> u64 {
    us.saturating_add(TRACE_EPOCH_US)
}

/// Where the trace's clock starts: 2000-01-01 00:00:00 UTC (946,684,800 s after the Unix
/// epoch), so a trace line's simulated time is its timestamp minus 946684800 seconds.
pub const TRACE_EPOCH_US: u64 = 946_684_800_000_000;
