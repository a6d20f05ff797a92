//! A virtual servo peer: the CKBot modules of a tile on one real bus endpoint (cannelloni,
//! SocketCAN), answering a host in real time like the real servos do, optionally with lag,
//! noise and frame loss ([`ServoReality`]). `ccl bus ckbot-sim` runs one, so a hardware-in-the-
//! loop run can be tried against "hardware" without any.
//!
//! The modules are [`VirtualCkbot`]s, each on a [`HubPort`] of one shared endpoint: the peer
//! reads the endpoint, hands every frame to the ports whose filters pass it, and ticks the
//! modules with the endpoint's clock.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use super::virtual_module::{ServoReality, VirtualCkbot, VirtualModuleConfig};
use super::{CkbotError, nodes};
use crate::bus::{BusStats, CanBus, ReceivedFrame};
use crate::error::Result;
use crate::filter::{CanFilter, passes};
use crate::frame::CanFrame;

/// How often the peer services its modules (the servo loop runs at 60 Hz inside them).
const SERVICE_PERIOD: Duration = Duration::from_millis(2);

struct HubInner {
    bus: Box<dyn CanBus>,
    ports: Vec<(Vec<CanFilter>, VecDeque<ReceivedFrame>)>,
    send_errors: u64,
}

/// One endpoint shared by several nodes: every port sends through it and receives what it
/// reads that passes the port's filters. Like any CAN node, a port never receives its own
/// frames, nor (here) those of the other ports.
#[derive(Clone)]
pub struct Hub {
    inner: Arc<Mutex<HubInner>>,
    name: String,
}

impl Hub {
    /// A hub over `bus`.
    pub fn new(bus: Box<dyn CanBus>) -> Hub {
        let name = bus.name().to_string();
        Hub { inner: Arc::new(Mutex::new(HubInner { bus, ports: Vec::new(), send_errors: 0 })), name }
    }

    fn lock(&self) -> MutexGuard<'_, HubInner> {
        // Queues of frames stay consistent across a panic elsewhere; keep going.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A new port.
    pub fn port(&self) -> HubPort {
        let mut h = self.lock();
        h.ports.push((Vec::new(), VecDeque::new()));
        HubPort { hub: self.clone(), index: h.ports.len() - 1 }
    }

    /// Reads what the endpoint has within `wait` (the first read waits, the rest poll) and
    /// hands it to the ports; returns how many frames were read.
    pub fn pump(&self, wait: Duration) -> Result<usize> {
        let mut h = self.lock();
        let mut n = 0;
        let mut timeout = wait;
        while let Some(rx) = h.bus.recv(Some(timeout))? {
            timeout = Duration::ZERO;
            n += 1;
            for (filters, queue) in &mut h.ports {
                if passes(filters, &rx.frame) {
                    queue.push_back(rx);
                }
            }
        }
        Ok(n)
    }

    /// The shared endpoint's counters.
    pub fn stats(&self) -> BusStats {
        self.lock().bus.stats()
    }

    /// Sends that failed.
    pub fn send_errors(&self) -> u64 {
        self.lock().send_errors
    }

    /// The shared endpoint's clock.
    pub fn now_us(&self) -> u64 {
        self.lock().bus.now_us()
    }
}

impl std::fmt::Debug for Hub {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hub").field("name", &self.name).finish()
    }
}

/// One node's view of a [`Hub`].
#[derive(Debug)]
pub struct HubPort {
    hub: Hub,
    index: usize,
}

impl CanBus for HubPort {
    /// Sends through the shared endpoint. A failure (say, no host listening yet) is counted
    /// and not returned: like a CAN frame nobody acknowledged, it is simply not received, and
    /// the module goes on.
    fn send(&mut self, frame: &CanFrame) -> Result<()> {
        let mut h = self.hub.lock();
        if h.bus.send(frame).is_err() {
            h.send_errors += 1;
        }
        Ok(())
    }

    /// Returns a frame the hub already read for this port; never waits (the hub's owner pumps).
    fn recv(&mut self, _timeout: Option<Duration>) -> Result<Option<ReceivedFrame>> {
        Ok(self.hub.lock().ports.get_mut(self.index).and_then(|(_, q)| q.pop_front()))
    }

    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<()> {
        if let Some((f, _)) = self.hub.lock().ports.get_mut(self.index) {
            *f = filters.to_vec();
        }
        Ok(())
    }

    fn stats(&self) -> BusStats {
        self.hub.stats()
    }

    fn name(&self) -> &str {
        &self.hub.name
    }

    fn now_us(&self) -> u64 {
        self.hub.now_us()
    }
}

/// What a [`ServoPeer`] simulates.
#[derive(Debug, Clone, PartialEq)]
pub struct PeerConfig {
    /// The modules (default: every module of a tile, [`nodes::tile_nodes`]).
    pub nodes: Vec<u8>,
    /// Speed limit of every servo, degrees per second.
    pub speed_deg_per_s: f64,
    /// Lag, noise and loss of every module (each module draws its own stream from the seed).
    pub reality: ServoReality,
}

impl Default for PeerConfig {
    fn default() -> Self {
        PeerConfig { nodes: nodes::tile_nodes(), speed_deg_per_s: 120.0, reality: ServoReality::default() }
    }
}

/// What a peer did, for its closing line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PeerReport {
    /// Frames read from the bus.
    pub received: u64,
    /// Frames the modules sent.
    pub sent: u64,
    /// Frames the modules lost on purpose (sent and received).
    pub lost: u64,
    /// Sends the endpoint refused (counted, not fatal).
    pub send_errors: u64,
}

/// Virtual CKBot modules answering on one bus endpoint in real time.
pub struct ServoPeer {
    hub: Hub,
    modules: Vec<VirtualCkbot<HubPort>>,
    received: u64,
}

impl ServoPeer {
    /// The modules of `config` on `bus`.
    pub fn new(bus: Box<dyn CanBus>, config: &PeerConfig) -> std::result::Result<ServoPeer, CkbotError> {
        let hub = Hub::new(bus);
        let mut modules = Vec::new();
        for &node in &config.nodes {
            let mc = VirtualModuleConfig {
                speed_deg_per_s: config.speed_deg_per_s,
                reality: config.reality.clone(),
                ..VirtualModuleConfig::new(node)
            };
            modules.push(VirtualCkbot::new(hub.port(), mc)?);
        }
        Ok(ServoPeer { hub, modules, received: 0 })
    }

    /// Reads the bus and services the modules once, waiting at most `wait` for frames.
    pub fn service(&mut self, wait: Duration) -> std::result::Result<(), CkbotError> {
        self.received += self.hub.pump(wait)? as u64;
        let now = self.hub.now_us();
        for m in &mut self.modules {
            m.tick(now)?;
        }
        Ok(())
    }

    /// Runs until `until` (wall clock), or for ever with `None`.
    pub fn run(&mut self, until: Option<Instant>) -> std::result::Result<PeerReport, CkbotError> {
        while until.is_none_or(|u| Instant::now() < u) {
            self.service(SERVICE_PERIOD)?;
        }
        Ok(self.report())
    }

    /// What the peer did so far.
    pub fn report(&self) -> PeerReport {
        PeerReport {
            received: self.received,
            sent: self.hub.stats().tx_frames,
            lost: self.modules.iter().map(VirtualCkbot::lost_frames).sum(),
            send_errors: self.hub.send_errors(),
        }
    }

    /// The modules, for inspection.
    pub fn modules(&self) -> &[VirtualCkbot<HubPort>] {
        &self.modules
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ckbot::{CkbotDriver, SetPoint};
    use crate::sim::{SimBus, SimBusConfig};

    /// On a simulated bus (its clock advanced by hand) the peer's modules behave like the
    /// simulator's own: discovered, commanded, reporting.
    #[test]
    fn a_peer_on_a_simulated_bus_answers_a_driver() {
        let bus = SimBus::new("peer", SimBusConfig::default()).unwrap();
        let config = PeerConfig { nodes: vec![0x11, 0x12], ..PeerConfig::default() };
        let mut peer = ServoPeer::new(Box::new(bus.endpoint()), &config).unwrap();
        let mut driver = CkbotDriver::new(bus.endpoint());
        let mut t = 0;
        let mut step = |peer: &mut ServoPeer, driver: &mut CkbotDriver<_>| {
            peer.service(Duration::ZERO).unwrap();
            t += 10_000;
            bus.advance_to(t);
            driver.poll().unwrap();
        };
        step(&mut peer, &mut driver);
        assert_eq!(driver.alive_nodes(), vec![0x11, 0x12]);
        driver.set_position(0x12, SetPoint::degrees(30.0).unwrap()).unwrap();
        for _ in 0..60 {
            step(&mut peer, &mut driver);
        }
        assert_eq!(driver.position_degrees(0x12), Some(30.0));
        assert_eq!(driver.position_degrees(0x11), Some(0.0));
        assert!(peer.report().received >= 1);
    }
}
