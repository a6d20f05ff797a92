//! The in-process simulated CAN bus.
//!
//! A [`SimNetwork`] is one independent world of named buses; each [`SimBus`] handle owns a
//! simulated clock and any number of [`SimEndpoint`]s (which implement [`CanBus`]). The
//! simulator creates its own network (or standalone buses) and advances each bus's clock
//! explicitly; `sim://NAME` URIs resolve through [`SimNetwork::global`], a process-wide network
//! whose buses advance time on demand, for the CLI and lone runtimes.
//!
//! Model: each endpoint has a FIFO transmit queue (like SocketCAN's default queueing); when the
//! bus is idle, the heads of all queues that are ready arbitrate and the lowest identifier
//! wins (standard before extended on the same base id; ties between identical identifiers go to
//! the frame sent first). Frames go back to back, each taking its exact bit time. A frame is
//! delivered, stamped with the time its transmission ends, to every other endpoint whose
//! filters pass it.

mod config;
mod engine;
mod load;

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};
use std::time::Duration;

pub use config::{ClockMode, FaultConfig, SimBusConfig};
use engine::Engine;
pub use engine::SimBusStats;

use crate::bus::{BusStats, CanBus, ReceivedFrame};
use crate::error::{BusError, Result};
use crate::filter::CanFilter;
use crate::frame::CanFrame;

/// Locks a mutex, carrying on if a thread panicked while holding it: the bus state is a set of
/// queues and counters that stay consistent between operations.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Checks a bus name: 1-64 characters from `A-Z a-z 0-9 _ - .`, so it can stand as the
/// interface field of a candump log line.
pub fn validate_bus_name(name: &str) -> std::result::Result<(), String> {
    if name.is_empty() {
        return Err("bus name is empty".to_string());
    }
    if name.len() > 64 {
        return Err(format!("bus name '{name}' is longer than 64 characters"));
    }
    if let Some(c) = name.chars().find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))) {
        return Err(format!("bus name '{name}' contains '{c}' (allowed: letters, digits, _ - .)"));
    }
    Ok(())
}

/// A handle to one simulated bus and its clock. Cloning shares the bus.
#[derive(Debug, Clone)]
pub struct SimBus {
    engine: Arc<Mutex<Engine>>,
    name: Arc<str>,
}

impl SimBus {
    /// A standalone bus, not registered in any network.
    pub fn new(name: &str, config: SimBusConfig) -> Result<SimBus> {
        let bad = |reason| BusError::Sim { bus: name.to_string(), reason };
        validate_bus_name(name).map_err(bad)?;
        let engine = Engine::new(config).map_err(bad)?;
        Ok(SimBus { engine: Arc::new(Mutex::new(engine)), name: name.into() })
    }

    /// The bus name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Attaches a new endpoint (a node on the bus).
    pub fn endpoint(&self) -> SimEndpoint {
        let mut e = lock(&self.engine);
        let (port, rx_waiting) = e.attach();
        let manual = e.clock() == ClockMode::Manual;
        drop(e);
        SimEndpoint { bus: self.clone(), port, rx_waiting, manual }
    }

    /// Current simulated time in microseconds.
    pub fn now_us(&self) -> u64 {
        lock(&self.engine).now_us()
    }

    /// Delivers, one at a time and back to back, every frame whose transmission completes by
    /// `t_us`, then sets the clock to `t_us` (a no-op if that is in the past). Returns the
    /// number of frames transmitted.
    pub fn advance_to(&self, t_us: u64) -> usize {
        lock(&self.engine).advance_to(t_us)
    }

    /// `advance_to(now + d_us)`.
    pub fn advance_by(&self, d_us: u64) -> usize {
        let mut e = lock(&self.engine);
        let t = e.now_us().saturating_add(d_us);
        e.advance_to(t)
    }

    /// Transmits everything queued; the clock ends at the end of the last frame.
    pub fn run_until_idle(&self) -> usize {
        lock(&self.engine).run_until_idle()
    }

    /// When the next queued frame would finish if nothing else were sent first (a discrete-event
    /// scheduler's next wake-up), in microseconds; `None` when nothing is queued.
    pub fn next_completion_us(&self) -> Option<u64> {
        lock(&self.engine).next_completion_us()
    }

    /// Replaces the fault injection settings (the random streams carry on, so a run that
    /// changes faults at fixed times stays deterministic).
    pub fn set_faults(&self, faults: FaultConfig) -> Result<()> {
        lock(&self.engine).set_faults(faults).map_err(|reason| BusError::Sim { bus: self.name.to_string(), reason })
    }

    /// The configuration (with the current faults).
    pub fn config(&self) -> SimBusConfig {
        lock(&self.engine).config()
    }

    /// Lists from now on the endpoints that receive frames, for [`SimBus::take_arrivals`].
    pub fn watch_arrivals(&self) {
        lock(&self.engine).watch_arrivals();
    }

    /// Appends to `out` the port ([`SimEndpoint::port`]) of every endpoint that received a
    /// frame since the last call (since [`SimBus::watch_arrivals`] the first time), each once:
    /// a simulator of hundreds of nodes looks at those only, not at every node in every tick.
    pub fn take_arrivals(&self, out: &mut Vec<usize>) {
        lock(&self.engine).take_arrivals(out);
    }

    /// Bus-wide counters and load.
    pub fn stats(&self) -> SimBusStats {
        lock(&self.engine).stats()
    }
}

/// One node on a simulated bus. Dropping it detaches it: it receives nothing more, but frames
/// it already queued are still transmitted, like frames handed to the kernel before a close.
#[derive(Debug)]
pub struct SimEndpoint {
    bus: SimBus,
    port: usize,
    /// Frames delivered to this endpoint and not received yet (the engine keeps it).
    rx_waiting: Arc<AtomicUsize>,
    /// The bus's clock is [`ClockMode::Manual`]: a receive never advances it, so with nothing
    /// waiting there is nothing to receive.
    manual: bool,
}

impl SimEndpoint {
    /// The bus this endpoint is attached to.
    pub fn bus(&self) -> &SimBus {
        &self.bus
    }

    /// This endpoint's port on its bus (as [`SimBus::take_arrivals`] names it).
    pub fn port(&self) -> usize {
        self.port
    }

    /// Frames delivered to this endpoint and not read yet (what `recv` returns on the manual
    /// clock without waiting), read without taking the bus's lock.
    pub fn delivered(&self) -> usize {
        self.rx_waiting.load(Ordering::Acquire)
    }

    /// Frames this endpoint queued that are not on the wire yet (its transmit queue).
    pub fn pending(&self) -> usize {
        lock(&self.bus.engine).tx_pending(self.port)
    }
}

impl Drop for SimEndpoint {
    fn drop(&mut self) {
        lock(&self.bus.engine).detach(self.port);
    }
}

impl CanBus for SimEndpoint {
    fn send(&mut self, frame: &CanFrame) -> Result<()> {
        lock(&self.bus.engine)
            .send(self.port, frame)
            .map_err(|reason| BusError::Sim { bus: self.bus.name.to_string(), reason })
    }

    /// Manual clock: returns an already delivered frame, ignoring the timeout. On-demand clock:
    /// see [`ClockMode::OnDemand`]; the timeout is simulated time.
    fn recv(&mut self, timeout: Option<Duration>) -> Result<Option<ReceivedFrame>> {
        // The common case, without the lock: a poll of an empty inbox on the manual clock.
        if self.manual && self.rx_waiting.load(Ordering::Acquire) == 0 {
            return Ok(None);
        }
        let mut e = lock(&self.bus.engine);
        Ok(match e.clock() {
            ClockMode::Manual => e.pop_rx(self.port),
            ClockMode::OnDemand => {
                let t = timeout.map(|d| u64::try_from(d.as_micros()).unwrap_or(u64::MAX));
                e.recv_on_demand(self.port, t)
            }
        })
    }

    /// Manual clock: everything delivered, under one lock (a node of a large testbed takes
    /// every broadcast).
    fn recv_available(&mut self, each: &mut dyn FnMut(ReceivedFrame)) -> Result<()> {
        if !self.manual {
            while let Some(f) = self.recv(Some(Duration::ZERO))? {
                each(f);
            }
            return Ok(());
        }
        if self.rx_waiting.load(Ordering::Acquire) == 0 {
            return Ok(());
        }
        let mut e = lock(&self.bus.engine);
        while let Some(f) = e.pop_rx(self.port) {
            each(f);
        }
        Ok(())
    }

    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<()> {
        lock(&self.bus.engine).set_filters(self.port, filters);
        Ok(())
    }

    fn stats(&self) -> BusStats {
        lock(&self.bus.engine).port_stats(self.port)
    }

    fn name(&self) -> &str {
        &self.bus.name
    }

    fn now_us(&self) -> u64 {
        self.bus.now_us()
    }
}

/// An independent world of named simulated buses. Cloning shares the world.
#[derive(Debug, Clone, Default)]
pub struct SimNetwork {
    inner: Arc<Mutex<NetInner>>,
}

#[derive(Debug, Default)]
struct NetInner {
    default_config: SimBusConfig,
    buses: BTreeMap<String, SimBus>,
}

impl SimNetwork {
    /// A network whose buses are created with `default_config` unless created explicitly.
    pub fn new(default_config: SimBusConfig) -> Result<SimNetwork> {
        default_config.validate().map_err(|reason| BusError::Sim { bus: "(default)".to_string(), reason })?;
        Ok(SimNetwork { inner: Arc::new(Mutex::new(NetInner { default_config, buses: BTreeMap::new() })) })
    }

    /// The process-wide network behind `sim://NAME` URIs; its buses use [`ClockMode::OnDemand`].
    pub fn global() -> &'static SimNetwork {
        static GLOBAL: OnceLock<SimNetwork> = OnceLock::new();
        GLOBAL.get_or_init(|| SimNetwork {
            inner: Arc::new(Mutex::new(NetInner { default_config: SimBusConfig::on_demand(), buses: BTreeMap::new() })),
        })
    }

    /// The bus called `name`, created with the default configuration if it does not exist.
    pub fn bus(&self, name: &str) -> Result<SimBus> {
        let mut inner = lock(&self.inner);
        if let Some(b) = inner.buses.get(name) {
            return Ok(b.clone());
        }
        let bus = SimBus::new(name, inner.default_config)?;
        inner.buses.insert(name.to_string(), bus.clone());
        Ok(bus)
    }

    /// Creates the bus `name` with its own configuration; an error if it already exists.
    pub fn create_bus(&self, name: &str, config: SimBusConfig) -> Result<SimBus> {
        let mut inner = lock(&self.inner);
        if inner.buses.contains_key(name) {
            return Err(BusError::Sim {
                bus: name.to_string(),
                reason: "a bus with this name already exists".to_string(),
            });
        }
        let bus = SimBus::new(name, config)?;
        inner.buses.insert(name.to_string(), bus.clone());
        Ok(bus)
    }

    /// The bus called `name`, if it exists.
    pub fn get(&self, name: &str) -> Option<SimBus> {
        lock(&self.inner).buses.get(name).cloned()
    }

    /// Names of all buses, sorted.
    pub fn names(&self) -> Vec<String> {
        lock(&self.inner).buses.keys().cloned().collect()
    }

    /// Advances every bus to `t_us`, in name order; returns the frames transmitted.
    pub fn advance_all_to(&self, t_us: u64) -> usize {
        let buses: Vec<SimBus> = lock(&self.inner).buses.values().cloned().collect();
        buses.iter().map(|b| b.advance_to(t_us)).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bus_names_are_checked() {
        assert!(validate_bus_name("backbone").is_ok());
        assert!(validate_bus_name("tile-0.arm_1").is_ok());
        assert!(validate_bus_name("").is_err());
        assert!(validate_bus_name("a b").unwrap_err().contains("' '"));
        assert!(validate_bus_name(&"x".repeat(65)).is_err());
    }

    #[test]
    fn networks_are_independent_worlds() {
        let a = SimNetwork::default();
        let b = SimNetwork::default();
        let mut tx = a.bus("x").unwrap().endpoint();
        let mut rx_a = a.bus("x").unwrap().endpoint();
        let mut rx_b = b.bus("x").unwrap().endpoint();
        tx.send(&CanFrame::new(crate::frame::CanId::Standard(1), &[]).unwrap()).unwrap();
        a.advance_all_to(1000);
        b.advance_all_to(1000);
        assert!(rx_a.recv(None).unwrap().is_some());
        assert!(rx_b.recv(None).unwrap().is_none());
        assert!(a.create_bus("x", SimBusConfig::default()).is_err());
        assert_eq!(a.names(), vec!["x".to_string()]);
    }
}
