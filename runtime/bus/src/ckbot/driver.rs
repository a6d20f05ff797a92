//! The host side of the arm bus: discovers modules from heartbeats, tracks their liveness and
//! reported positions, and sends set-points.
//!
//! Liveness has one clock, the bus's: a frame is stamped with the bus's time when it is read
//! (simulated time on `sim://`, wall-clock time on the real backends), and "now" is the bus's
//! [`now_us`](CanBus::now_us). A module is alive while the last frame heard from it, a
//! heartbeat or a position report, is at most the timeout (2 s) old; a lost heartbeat is no
//! death as long as the module keeps reporting.

use std::collections::{BTreeMap, VecDeque};
use std::time::Duration;

use super::CkbotError;
use super::nodes::HEARTBEAT_TIMEOUT_US;
use super::protocol::{CkbotMessage, SetPoint};
use crate::bus::CanBus;

/// What the driver knows about one module.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ModuleInfo {
    /// Node id.
    pub node: u8,
    /// Type string from the last heartbeat (empty if none was heard).
    pub module_type: String,
    /// Time of the last heartbeat, in the bus's timebase.
    pub last_heartbeat_us: Option<u64>,
    /// Last reported position, hundredths of a degree.
    pub position: Option<i16>,
    /// Time of the last position report.
    pub last_report_us: Option<u64>,
    /// Last set-point sent by this driver.
    pub set_point: Option<SetPoint>,
    /// The most recent position reports (time, hundredths of a degree), oldest first; kept
    /// only when the driver was asked to (see [`CkbotDriver::keep_reports`]).
    pub recent: VecDeque<(u64, i16)>,
}

impl ModuleInfo {
    /// When anything (a heartbeat or a position report) was last heard from the module.
    pub fn last_seen_us(&self) -> Option<u64> {
        self.last_heartbeat_us.max(self.last_report_us)
    }

    /// Alive: heard from no longer than `timeout_us` before `now_us`.
    pub fn is_alive(&self, now_us: u64, timeout_us: u64) -> bool {
        self.last_seen_us().is_some_and(|t| now_us.saturating_sub(t) <= timeout_us)
    }

    /// Last reported position in degrees.
    pub fn position_degrees(&self) -> Option<f64> {
        self.position.map(|c| f64::from(c) / 100.0)
    }
}

/// Drives the CKBot modules on one bus. It is passive until polled, so a simulator can call
/// [`poll`](Self::poll) once per tick.
#[derive(Debug)]
pub struct CkbotDriver<B: CanBus> {
    bus: B,
    modules: BTreeMap<u8, ModuleInfo>,
    timeout_us: u64,
    malformed: u64,
    keep_reports: usize,
}

impl<B: CanBus> CkbotDriver<B> {
    /// A driver on `bus` with the spec's 2 s liveness timeout.
    pub fn new(bus: B) -> Self {
        Self::with_timeout(bus, HEARTBEAT_TIMEOUT_US)
    }

    /// A driver with another liveness timeout (microseconds).
    pub fn with_timeout(bus: B, timeout_us: u64) -> Self {
        CkbotDriver { bus, modules: BTreeMap::new(), timeout_us, malformed: 0, keep_reports: 0 }
    }

    /// Keeps the last `n` position reports of every module (0, the default, keeps none), for
    /// [`settled_degrees`](Self::settled_degrees).
    pub fn keep_reports(&mut self, n: usize) {
        self.keep_reports = n;
    }

    /// Reads every frame available now and updates the module table; returns how many CKBot
    /// messages were processed. Undecodable CKBot frames are counted and skipped.
    pub fn poll(&mut self) -> Result<usize, CkbotError> {
        self.poll_for(Duration::ZERO)
    }

    /// [`poll`](Self::poll), waiting up to `wait` for the first frame (a real bus's wall-clock
    /// time; a simulated bus does not wait).
    pub fn poll_for(&mut self, wait: Duration) -> Result<usize, CkbotError> {
        let mut n = 0;
        let mut timeout = wait;
        while let Some(rx) = self.bus.recv(Some(timeout))? {
            timeout = Duration::ZERO;
            // Every module's heartbeat, once a second: the type string is made again only
            // when it changed.
            if let Some(node) = super::protocol::heartbeat_node(&rx.frame) {
                let m = self.entry(node);
                if m.module_type.as_bytes() != rx.frame.data() {
                    m.module_type = String::from_utf8_lossy(rx.frame.data()).into_owned();
                }
                m.last_heartbeat_us = Some(rx.timestamp_us);
                n += 1;
                continue;
            }
            let msg = match CkbotMessage::from_frame(&rx.frame) {
                Ok(Some(m)) => m,
                Ok(None) => continue,
                Err(_) => {
                    self.malformed += 1;
                    continue;
                }
            };
            n += 1;
            let keep = self.keep_reports;
            match msg {
                // (Taken above, without decoding the type string.)
                CkbotMessage::Heartbeat { .. } => {}
                CkbotMessage::PositionReport { node, centidegrees } => {
                    let m = self.entry(node);
                    m.position = Some(centidegrees);
                    m.last_report_us = Some(rx.timestamp_us);
                    if keep > 0 {
                        if m.recent.len() >= keep {
                            m.recent.pop_front();
                        }
                        m.recent.push_back((rx.timestamp_us, centidegrees));
                    }
                }
                // Another host commanding the same modules; nothing to track.
                CkbotMessage::SetPosition { .. } => {}
            }
        }
        Ok(n)
    }

    fn entry(&mut self, node: u8) -> &mut ModuleInfo {
        self.modules.entry(node).or_insert_with(|| ModuleInfo { node, ..ModuleInfo::default() })
    }

    /// Sends a set-point. Unknown and dead modules (at the bus's time) are refused: a command
    /// that nothing will carry out must surface as a fault rather than vanish.
    pub fn set_position(&mut self, node: u8, set_point: SetPoint) -> Result<(), CkbotError> {
        let now_us = self.bus.now_us();
        let timeout = self.timeout_us;
        let Some(m) = self.modules.get(&node) else {
            return Err(CkbotError::UnknownModule(node));
        };
        let Some(seen) = m.last_seen_us() else {
            return Err(CkbotError::UnknownModule(node));
        };
        if !m.is_alive(now_us, timeout) {
            return Err(CkbotError::DeadModule { node, silent_ms: now_us.saturating_sub(seen) / 1000 });
        }
        let frame = CkbotMessage::SetPosition { node, set_point }.to_frame()?;
        self.bus.send(&frame)?;
        self.entry(node).set_point = Some(set_point);
        Ok(())
    }

    /// Whether `node` was heard from within the timeout, at the bus's time.
    pub fn is_alive(&self, node: u8) -> bool {
        let now = self.bus.now_us();
        self.modules.get(&node).is_some_and(|m| m.is_alive(now, self.timeout_us))
    }

    /// How long `node` has been silent at the bus's time (`None` if it was never heard).
    pub fn silent_us(&self, node: u8) -> Option<u64> {
        let seen = self.modules.get(&node)?.last_seen_us()?;
        Some(self.bus.now_us().saturating_sub(seen))
    }

    /// Nodes alive at the bus's time, ascending.
    pub fn alive_nodes(&self) -> Vec<u8> {
        let now = self.bus.now_us();
        self.modules.values().filter(|m| m.is_alive(now, self.timeout_us)).map(|m| m.node).collect()
    }

    /// Nodes heard from once but silent for longer than the timeout now.
    pub fn dead_nodes(&self) -> Vec<u8> {
        let now = self.bus.now_us();
        self.modules
            .values()
            .filter(|m| m.last_seen_us().is_some() && !m.is_alive(now, self.timeout_us))
            .map(|m| m.node)
            .collect()
    }

    /// The liveness timeout, microseconds.
    pub fn timeout_us(&self) -> u64 {
        self.timeout_us
    }

    /// What is known about `node`.
    pub fn module(&self, node: u8) -> Option<&ModuleInfo> {
        self.modules.get(&node)
    }

    /// All modules heard from, by node id.
    pub fn modules(&self) -> impl Iterator<Item = &ModuleInfo> {
        self.modules.values()
    }

    /// Last reported position of `node` in degrees.
    pub fn position_degrees(&self, node: u8) -> Option<f64> {
        self.modules.get(&node)?.position_degrees()
    }

    /// Where `node` rests, in degrees, seen through jittering reports: the mean of the reports
    /// kept from the last `window_us` of the bus's time, or the last report when none is that
    /// recent (a module that reports only when it moves). `None` before any report.
    pub fn settled_degrees(&self, node: u8, window_us: u64) -> Option<f64> {
        let m = self.modules.get(&node)?;
        let since = self.bus.now_us().saturating_sub(window_us);
        let (sum, n) = m
            .recent
            .iter()
            .filter(|(t, _)| *t >= since)
            .fold((0i64, 0i64), |(s, n), (_, c)| (s + i64::from(*c), n + 1));
        if n == 0 { m.position_degrees() } else { Some(sum as f64 / n as f64 / 100.0) }
    }

    /// CKBot frames that could not be decoded.
    pub fn malformed(&self) -> u64 {
        self.malformed
    }

    /// The bus's current time.
    pub fn now_us(&self) -> u64 {
        self.bus.now_us()
    }

    /// The bus.
    pub fn bus(&self) -> &B {
        &self.bus
    }

    /// The bus.
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// Unwraps the bus.
    pub fn into_inner(self) -> B {
        self.bus
    }
}
