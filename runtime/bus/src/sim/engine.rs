//! The simulated bus itself: per-endpoint queues, arbitration, bit timing, faults, delivery.
//!
//! Time is kept in nanoseconds so bitrates that do not divide 1 MHz stay exact enough; the
//! public API speaks microseconds. Nothing here reads the wall clock or unseeded randomness.

use std::cell::RefCell;
use std::collections::{HashMap, VecDeque};
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::config::{ClockMode, FaultConfig, SimBusConfig};
use super::load::LoadMeter;
use crate::bus::{BusStats, ReceivedFrame};
use crate::filter::{CanFilter, passes};
use crate::frame::{CanFrame, CanId, FrameKind};
use crate::timing::{BitTiming, Stuffing};

/// Distinct stream for delays, so loss and delay patterns are independent.
const DELAY_STREAM: u64 = 0x9E37_79B9_7F4A_7C15;

/// The arbitration field as the bus sees it, lower wins: base id, then RTR (standard) or SRR
/// (extended, always recessive), then IDE, then the 18 extension bits and the extended RTR.
/// This puts a standard frame ahead of an extended one with the same base id, and a data frame
/// ahead of a remote frame with the same id, as CAN's bitwise arbitration does.
pub(crate) fn arbitration_key(frame: &CanFrame) -> u32 {
    let rtr = u32::from(frame.kind() == FrameKind::Remote);
    match frame.id() {
        CanId::Standard(id) => (u32::from(id) << 21) | (rtr << 20),
        CanId::Extended(id) => {
            let base = (id >> 18) & 0x7FF;
            (base << 21) | (1 << 20) | (1 << 19) | ((id & 0x3FFFF) << 1) | rtr
        }
    }
}

#[derive(Debug)]
struct Pending {
    frame: CanFrame,
    /// Its [`arbitration_key`], worked out once when it is queued.
    key: u32,
    ready_ns: u64,
    seq: u64,
    /// Its time on the wire, worked out once when it is queued.
    duration_ns: u64,
}

/// Slots of [`FRAME_BITS`].
const FRAME_BITS_SLOTS: usize = 1024;

thread_local! {
    /// Lengths in bits of recent frames under their stuffing rule, for every bus of the
    /// thread: bit stuffing makes a frame's length depend on every bit of it, and buses repeat
    /// the same few frames (polls, status replies, set-points) all the time. One cache for the
    /// hundreds of buses of a large testbed stays in the processor's cache, where one per bus
    /// was evicted between two uses of the bus. A pure function's cache: it changes no result.
    static FRAME_BITS: RefCell<Vec<Option<(CanFrame, Stuffing, u32)>>> =
        RefCell::new(vec![None; FRAME_BITS_SLOTS]);
}

#[derive(Debug)]
struct Port {
    /// False once the endpoint is dropped: it receives nothing, but frames it already queued
    /// still go out, as frames handed to the kernel do when a socket is closed.
    open: bool,
    tx: VecDeque<Pending>,
    rx: VecDeque<ReceivedFrame>,
    /// `rx.len()`, shared with the endpoint, so that an endpoint with nothing waiting sees that
    /// without taking the bus's lock (every tile polls its inbox in every step it runs; most
    /// polls find it empty).
    rx_waiting: Arc<AtomicUsize>,
    filters: Vec<CanFilter>,
    stats: BusStats,
    /// Listed in [`Engine::arrivals`] since they were last taken.
    arrived: bool,
}

impl Port {
    fn publish_rx(&self) {
        self.rx_waiting.store(self.rx.len(), Ordering::Release);
    }
}

/// Bus-wide counters of a simulated bus.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimBusStats {
    /// Current simulated time in microseconds.
    pub now_us: u64,
    /// Frames transmitted on the wire (lost ones included).
    pub frames: u64,
    /// Payload bytes transmitted.
    pub bytes: u64,
    /// Frames destroyed by injected loss.
    pub lost: u64,
    /// Frames dropped because a receiver's queue was full.
    pub overflowed: u64,
    /// Frames waiting to be transmitted.
    pub pending: usize,
    /// Endpoints attached.
    pub endpoints: usize,
    /// Busy time in microseconds.
    pub busy_us: u64,
    /// Average load since time 0 (busy / elapsed).
    pub load: f64,
    /// Highest load in one measurement window.
    pub peak_load: f64,
}

/// Hashes a CAN id (with its flags) for [`Engine::receivers`]: the ids are few and
/// distinct, so one multiplication spreads them well enough.
#[derive(Default)]
struct IdHasher(u64);

impl Hasher for IdHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0 << 8 | u64::from(*b)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    fn write_u32(&mut self, id: u32) {
        self.0 = u64::from(id).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

/// The state behind one `SimBus` handle.
#[derive(Debug)]
pub(crate) struct Engine {
    config: SimBusConfig,
    timing: BitTiming,
    loss_rng: Pcg64Mcg,
    delay_rng: Pcg64Mcg,
    now_ns: u64,
    free_at_ns: u64,
    next_seq: u64,
    ports: Vec<Option<Port>>,
    /// The ports with frames waiting to be sent, in no particular order: arbitration looks
    /// at these only (a backbone has a hundred ports, of which a few have anything to send).
    queued: Vec<usize>,
    load: LoadMeter,
    wire: SimBusStats,
    /// When watched ([`Engine::watch_arrivals`]): the ports that received a frame since the
    /// arrivals were last taken, each once, so that a simulator with hundreds of nodes looks
    /// only at those instead of asking every node whether something came.
    arrivals: Option<Vec<usize>>,
    /// Per CAN id with its flags (what acceptance filters look at), the open ports whose
    /// filters pass it, ascending: a frame is handed to those without asking every port's
    /// filters (a backbone segment has sixty ports and its frames repeat a few hundred ids).
    /// Emptied whenever a port or its filters change.
    receivers: HashMap<u32, Box<[u32]>, BuildHasherDefault<IdHasher>>,
    /// The next transmission as last worked out, while nothing was queued or sent since: a
    /// bus advanced tick by tick finds at every tick that its next frame ends after the tick,
    /// and would work it out again at the next.
    next: Option<(usize, u64, u64)>,
}

impl Engine {
    pub fn new(config: SimBusConfig) -> Result<Self, String> {
        let timing = config.validate()?;
        Ok(Engine {
            timing,
            loss_rng: Pcg64Mcg::seed_from_u64(config.seed),
            delay_rng: Pcg64Mcg::seed_from_u64(config.seed ^ DELAY_STREAM),
            now_ns: 0,
            free_at_ns: 0,
            next_seq: 0,
            ports: Vec::new(),
            queued: Vec::new(),
            load: LoadMeter::new(config.load_window_us.saturating_mul(1000)),
            wire: SimBusStats::default(),
            arrivals: None,
            next: None,
            receivers: HashMap::default(),
            config,
        })
    }

    pub fn config(&self) -> SimBusConfig {
        self.config
    }

    pub fn clock(&self) -> ClockMode {
        self.config.clock
    }

    pub fn set_faults(&mut self, faults: FaultConfig) -> Result<(), String> {
        faults.validate()?;
        self.config.faults = faults;
        Ok(())
    }

    pub fn now_us(&self) -> u64 {
        self.now_ns / 1000
    }

    /// Attaches a new endpoint; returns its index and the count of frames waiting for it
    /// (kept by the engine, read by the endpoint without the lock).
    pub fn attach(&mut self) -> (usize, Arc<AtomicUsize>) {
        let rx_waiting = Arc::new(AtomicUsize::new(0));
        self.receivers.clear();
        self.ports.push(Some(Port {
            open: true,
            tx: VecDeque::new(),
            rx: VecDeque::new(),
            rx_waiting: rx_waiting.clone(),
            filters: Vec::new(),
            stats: BusStats::default(),
            arrived: false,
        }));
        (self.ports.len() - 1, rx_waiting)
    }

    /// Lists from now on the ports that receive frames (see [`Engine::take_arrivals`]).
    pub fn watch_arrivals(&mut self) {
        self.arrivals.get_or_insert_with(Vec::new);
    }

    /// Appends to `out` every port that received a frame since the last call (since
    /// [`Engine::watch_arrivals`] the first time), each once, in the order of their first
    /// frame.
    pub fn take_arrivals(&mut self, out: &mut Vec<usize>) {
        let Some(a) = self.arrivals.as_mut() else { return };
        for &i in a.iter() {
            if let Some(Some(p)) = self.ports.get_mut(i) {
                p.arrived = false;
            }
        }
        out.append(a);
    }

    /// Detaches an endpoint. Its queued frames are still transmitted; the slot is freed once
    /// they are.
    pub fn detach(&mut self, port: usize) {
        self.receivers.clear();
        self.next = None;
        if let Some(slot) = self.ports.get_mut(port) {
            match slot {
                Some(p) if !p.tx.is_empty() => {
                    p.open = false;
                    p.rx.clear();
                    p.publish_rx();
                }
                _ => *slot = None,
            }
        }
    }

    fn port(&mut self, port: usize) -> Option<&mut Port> {
        self.ports.get_mut(port).and_then(Option::as_mut)
    }

    /// Queues a frame from `port` at the current time (plus any injected delay).
    pub fn send(&mut self, port: usize, frame: &CanFrame) -> Result<(), String> {
        let limit = self.config.tx_queue_limit;
        let max_delay = self.config.faults.max_extra_delay_us;
        let delay_us = if max_delay > 0 { self.delay_rng.random_range(0..=max_delay) } else { 0 };
        let ready_ns = self.now_ns.saturating_add(delay_us.saturating_mul(1000));
        let seq = self.next_seq;
        let duration_ns = self.duration_ns(frame);
        let p = self.ports.get_mut(port).and_then(Option::as_mut).ok_or_else(|| "endpoint is detached".to_string())?;
        self.next = None;
        if p.tx.len() >= limit {
            p.stats.errors += 1;
            return Err(format!("transmit queue full ({limit} frames)"));
        }
        if p.tx.is_empty() {
            self.queued.push(port);
        }
        p.tx.push_back(Pending { frame: *frame, key: arbitration_key(frame), ready_ns, seq, duration_ns });
        p.stats.tx_frames += 1;
        p.stats.tx_bytes += frame.payload_len() as u64;
        self.next_seq += 1;
        Ok(())
    }

    pub fn set_filters(&mut self, port: usize, filters: &[CanFilter]) {
        self.receivers.clear();
        if let Some(p) = self.port(port) {
            p.filters = filters.to_vec();
        }
    }

    /// Frames `port` queued that are not on the wire yet.
    pub fn tx_pending(&self, port: usize) -> usize {
        match self.ports.get(port) {
            Some(Some(p)) => p.tx.len(),
            _ => 0,
        }
    }

    pub fn has_rx(&self, port: usize) -> bool {
        matches!(self.ports.get(port), Some(Some(p)) if !p.rx.is_empty())
    }

    pub fn pop_rx(&mut self, port: usize) -> Option<ReceivedFrame> {
        let p = self.port(port)?;
        let f = p.rx.pop_front()?;
        p.publish_rx();
        p.stats.rx_frames += 1;
        p.stats.rx_bytes += f.frame.payload_len() as u64;
        if f.frame.is_error() {
            p.stats.errors += 1;
        }
        Some(f)
    }

    /// The next transmission: (port, start, end), without performing it.
    fn next_transmission(&self) -> Option<(usize, u64, u64)> {
        let head = |i: usize| self.ports.get(i).and_then(Option::as_ref).and_then(|p| p.tx.front());
        // The transmission starts when the bus is free and the first frame is ready; of the
        // frames ready by then, the lowest key, then the oldest frame, then the lowest port
        // wins (the order of `queued` does not matter). In one pass: a frame is ready at the
        // start exactly when its ready time, the bus's free time at the earliest, is the
        // least of all.
        let (start, _, _, winner) = self
            .queued
            .iter()
            .filter_map(|&i| Some((i, head(i)?)))
            .map(|(i, h)| (self.free_at_ns.max(h.ready_ns), h.key, h.seq, i))
            .min()?;
        let end = start.saturating_add(head(winner)?.duration_ns);
        Some((winner, start, end))
    }

    /// `frame`'s time on the wire, its length from [`FRAME_BITS`] when it was sent recently.
    fn duration_ns(&mut self, frame: &CanFrame) -> u64 {
        let mut key = u64::from(frame.id().raw()) ^ ((frame.payload_len() as u64) << 32);
        for (k, b) in frame.data().iter().enumerate() {
            key ^= u64::from(*b) << (8 * (k % 8));
        }
        let slot = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 54) as usize % FRAME_BITS_SLOTS;
        let stuffing = self.timing.stuffing();
        let bits = FRAME_BITS.with_borrow_mut(|cache| match cache[slot] {
            Some((f, s, bits)) if s == stuffing && f == *frame => bits,
            _ => {
                let bits = self.timing.frame_bits(frame);
                cache[slot] = Some((*frame, stuffing, bits));
                bits
            }
        });
        self.timing.bits_duration_ns(bits)
    }

    /// When the next frame would finish, if nothing else were sent first (microseconds).
    pub fn next_completion_us(&self) -> Option<u64> {
        self.next_transmission().map(|(_, _, end)| end.div_ceil(1000))
    }

    /// Transmits the next frame if it completes by `limit_ns`; returns its end time.
    fn step(&mut self, limit_ns: Option<u64>) -> Option<u64> {
        let (winner, start, end) = match self.next.take() {
            Some(next) => next,
            None => self.next_transmission()?,
        };
        if limit_ns.is_some_and(|l| end > l) {
            self.next = Some((winner, start, end));
            return None;
        }
        let sender = self.ports[winner].as_mut()?;
        let pending = sender.tx.pop_front()?;
        if sender.tx.is_empty() {
            if !sender.open {
                self.ports[winner] = None;
                self.receivers.clear();
            }
            if let Some(at) = self.queued.iter().position(|&i| i == winner) {
                self.queued.swap_remove(at);
            }
        }
        let frame = pending.frame;
        self.free_at_ns = end;
        self.load.add_busy(start, end);
        self.wire.frames += 1;
        self.wire.bytes += frame.payload_len() as u64;
        let p = self.config.faults.loss_probability;
        if p > 0.0 && self.loss_rng.random_bool(p) {
            self.wire.lost += 1;
            if let Some(sender) = self.port(winner) {
                sender.stats.dropped += 1;
            }
            return Some(end);
        }
        let received = ReceivedFrame { timestamp_us: end / 1000, frame };
        let limit = self.config.rx_queue_limit;
        let Engine { ports, receivers, arrivals, wire, .. } = self;
        let to = receivers.entry(frame.canid()).or_insert_with(|| {
            let open = ports.iter().enumerate().filter_map(|(i, slot)| slot.as_ref().map(|p| (i, p)));
            open.filter(|(_, p)| p.open && passes(&p.filters, &frame)).map(|(i, _)| i as u32).collect()
        });
        for &i in to.iter() {
            let i = i as usize;
            let Some(Some(port)) = ports.get_mut(i) else { continue };
            if i == winner {
                continue;
            }
            if port.rx.len() >= limit {
                port.stats.dropped += 1;
                wire.overflowed += 1;
            } else {
                port.rx.push_back(received);
                port.publish_rx();
                if let Some(a) = arrivals.as_mut()
                    && !port.arrived
                {
                    port.arrived = true;
                    a.push(i);
                }
            }
        }
        Some(end)
    }

    /// Delivers every frame whose transmission completes by `t_us`, then sets the clock to
    /// `t_us`. Going backwards is a no-op. Returns the number of frames transmitted.
    pub fn advance_to(&mut self, t_us: u64) -> usize {
        let t_ns = t_us.saturating_mul(1000);
        if t_ns < self.now_ns {
            return 0;
        }
        let mut n = 0;
        while self.step(Some(t_ns)).is_some() {
            n += 1;
        }
        self.now_ns = t_ns;
        self.load.advance_to(t_ns);
        n
    }

    /// Transmits everything queued, moving the clock to the end of the last frame.
    pub fn run_until_idle(&mut self) -> usize {
        let mut n = 0;
        while let Some(end) = self.step(None) {
            self.now_ns = self.now_ns.max(end);
            n += 1;
        }
        self.load.advance_to(self.now_ns);
        n
    }

    /// On-demand clock: transmits frames until one is waiting for `port`, within `timeout_us`
    /// of simulated time (frames already due now always go out); if none arrives, the timeout
    /// elapses. `None` waits until the bus is idle.
    pub fn recv_on_demand(&mut self, port: usize, timeout_us: Option<u64>) -> Option<ReceivedFrame> {
        let deadline = timeout_us.map(|t| self.now_ns.saturating_add(t.saturating_mul(1000)));
        while !self.has_rx(port) {
            let Some((_, start, end)) = self.next_transmission() else {
                break;
            };
            if start > self.now_ns && deadline.is_some_and(|d| end > d) {
                break;
            }
            self.step(None);
            self.now_ns = self.now_ns.max(end);
        }
        if !self.has_rx(port)
            && let Some(d) = deadline
        {
            self.now_ns = self.now_ns.max(d);
        }
        self.load.advance_to(self.now_ns);
        self.pop_rx(port)
    }

    /// Counters of one endpoint, with the bus's load figures.
    pub fn port_stats(&self, port: usize) -> BusStats {
        let base = match self.ports.get(port) {
            Some(Some(p)) => p.stats,
            _ => BusStats::default(),
        };
        BusStats { busy_us: self.load.busy_ns() / 1000, elapsed_us: self.now_us(), peak_load: self.load.peak(), ..base }
    }

    /// Bus-wide counters.
    pub fn stats(&self) -> SimBusStats {
        let busy_ns = self.load.busy_ns();
        SimBusStats {
            now_us: self.now_us(),
            pending: self.ports.iter().flatten().map(|p| p.tx.len()).sum(),
            endpoints: self.ports.iter().flatten().filter(|p| p.open).count(),
            busy_us: busy_ns / 1000,
            load: if self.now_ns == 0 { 0.0 } else { busy_ns as f64 / self.now_ns as f64 },
            peak_load: self.load.peak(),
            ..self.wire
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn std_frame(id: u16) -> CanFrame {
        CanFrame::new(CanId::Standard(id), &[]).unwrap()
    }

    #[test]
    fn arbitration_key_orders_like_can() {
        let s = std_frame(0x100);
        let s_rtr = CanFrame::remote(CanId::Standard(0x100), 0).unwrap();
        let e_same_base = CanFrame::new(CanId::Extended(0x0400_0000), &[]).unwrap();
        let e_lower_base = CanFrame::new(CanId::Extended(0x03FF_FFFF), &[]).unwrap();
        assert!(arbitration_key(&s) < arbitration_key(&s_rtr));
        assert!(arbitration_key(&s_rtr) < arbitration_key(&e_same_base));
        assert!(arbitration_key(&e_lower_base) < arbitration_key(&s));
        assert!(arbitration_key(&std_frame(0x0FF)) < arbitration_key(&s));
    }

    #[test]
    fn a_frame_in_progress_is_not_delivered_early() {
        let mut e = Engine::new(SimBusConfig::default()).unwrap();
        let (a, _) = e.attach();
        let (b, waiting) = e.attach();
        e.send(a, &std_frame(0x10)).unwrap();
        let d = e.next_completion_us().unwrap();
        assert_eq!(e.advance_to(d - 1), 0);
        assert!(!e.has_rx(b));
        assert_eq!(waiting.load(Ordering::Acquire), 0);
        assert_eq!(e.advance_to(d), 1);
        assert_eq!(waiting.load(Ordering::Acquire), 1, "the endpoint sees the delivered frame");
        assert_eq!(e.pop_rx(b).unwrap().timestamp_us, d);
        assert_eq!(waiting.load(Ordering::Acquire), 0);
        // Own frames are never received.
        assert!(e.pop_rx(a).is_none());
    }

    #[test]
    fn arrivals_list_each_receiving_port_once_until_taken() {
        let mut e = Engine::new(SimBusConfig::default()).unwrap();
        let (a, _) = e.attach();
        let (b, _) = e.attach();
        let (c, _) = e.attach();
        // c takes only id 0x20.
        e.set_filters(c, &[CanFilter::new(0x20, 0x7FF)]);
        let mut out = Vec::new();
        e.send(a, &std_frame(0x10)).unwrap();
        e.run_until_idle();
        e.take_arrivals(&mut out);
        assert!(out.is_empty(), "nothing is listed before the bus is watched");
        e.watch_arrivals();
        e.send(a, &std_frame(0x10)).unwrap();
        e.send(a, &std_frame(0x11)).unwrap();
        e.send(b, &std_frame(0x20)).unwrap();
        e.run_until_idle();
        e.take_arrivals(&mut out);
        assert_eq!(out, vec![b, a, c], "each port once, in the order of its first frame");
        out.clear();
        e.take_arrivals(&mut out);
        assert!(out.is_empty());
        e.send(b, &std_frame(0x20)).unwrap();
        e.run_until_idle();
        e.take_arrivals(&mut out);
        assert_eq!(out, vec![a, c]);
    }
}
