//! The host side of the arm bus: discovers modules from heartbeats, tracks their liveness and
//! reported positions, and sends set-points.

use std::collections::BTreeMap;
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
}

impl ModuleInfo {
    /// Alive: a heartbeat no older than the timeout at `now_us`.
    pub fn is_alive(&self, now_us: u64, timeout_us: u64) -> bool {
        self.last_heartbeat_us.is_some_and(|t| now_us.saturating_sub(t) <= timeout_us)
    }

    /// Last reported position in degrees.
    pub fn position_degrees(&self) -> Option<f64> {
        self.position.map(|c| f64::from(c) / 100.0)
    }
}

/// Drives the CKBot modules on one bus. It is passive until polled, so a simulator can call
/// [`poll`](Self::poll) once per tick and check liveness against its own clock.
#[derive(Debug)]
pub struct CkbotDriver<B: CanBus> {
    bus: B,
    modules: BTreeMap<u8, ModuleInfo>,
    timeout_us: u64,
    malformed: u64,
}

impl<B: CanBus> CkbotDriver<B> {
    /// A driver on `bus` with the spec's 2 s heartbeat timeout.
    pub fn new(bus: B) -> Self {
        Self::with_timeout(bus, HEARTBEAT_TIMEOUT_US)
    }

    /// A driver with another heartbeat timeout (microseconds).
    pub fn with_timeout(bus: B, timeout_us: u64) -> Self {
        CkbotDriver { bus, modules: BTreeMap::new(), timeout_us, malformed: 0 }
    }

    /// Reads every frame available now and updates the module table; returns how many CKBot
    /// messages were processed. Undecodable CKBot frames are counted and skipped.
    pub fn poll(&mut self) -> Result<usize, CkbotError> {
        let mut n = 0;
        while let Some(rx) = self.bus.recv(Some(Duration::ZERO))? {
            let msg = match CkbotMessage::from_frame(&rx.frame) {
                Ok(Some(m)) => m,
                Ok(None) => continue,
                Err(_) => {
                    self.malformed += 1;
                    continue;
                }
            };
            n += 1;
            match msg {
                CkbotMessage::Heartbeat { node, module_type } => {
                    let m = self.entry(node);
                    m.module_type = module_type;
                    m.last_heartbeat_us = Some(rx.timestamp_us);
                }
                CkbotMessage::PositionReport { node, centidegrees } => {
                    let m = self.entry(node);
                    m.position = Some(centidegrees);
                    m.last_report_us = Some(rx.timestamp_us);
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

    /// Sends a set-point. Unknown and dead modules are refused: a command that nothing will
    /// carry out must surface as a fault rather than vanish.
    pub fn set_position(&mut self, node: u8, set_point: SetPoint, now_us: u64) -> Result<(), CkbotError> {
        let timeout = self.timeout_us;
        let Some(m) = self.modules.get(&node) else {
            return Err(CkbotError::UnknownModule(node));
        };
        let Some(seen) = m.last_heartbeat_us else {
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

    /// Whether `node` has sent a heartbeat within the timeout.
    pub fn is_alive(&self, node: u8, now_us: u64) -> bool {
        self.modules.get(&node).is_some_and(|m| m.is_alive(now_us, self.timeout_us))
    }

    /// Nodes alive at `now_us`, ascending.
    pub fn alive_nodes(&self, now_us: u64) -> Vec<u8> {
        self.modules.values().filter(|m| m.is_alive(now_us, self.timeout_us)).map(|m| m.node).collect()
    }

    /// Nodes that sent heartbeats once but are now silent for longer than the timeout.
    pub fn dead_nodes(&self, now_us: u64) -> Vec<u8> {
        self.modules
            .values()
            .filter(|m| m.last_heartbeat_us.is_some() && !m.is_alive(now_us, self.timeout_us))
            .map(|m| m.node)
            .collect()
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

    /// CKBot frames that could not be decoded.
    pub fn malformed(&self) -> u64 {
        self.malformed
    }

    /// The bus's current time (for `set_position` and liveness checks on real buses).
    pub fn now_us(&self) -> u64 {
        self.bus.now_us()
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
