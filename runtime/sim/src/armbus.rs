//! A tile's local arm bus: the CKBot driver and the virtual modules of its three arms (and the
//! elevator) on a simulated CAN bus, or a real bus for a hardware tile.
//!
//! Every arm action is a motion: the planner finds a torque-minimising joint path from the
//! arm's current configuration to the action's target (feeder, cradle, hand-over point; see
//! `ccl_arm::TileGeometry`), the path is sampled at 60 Hz and streamed as set-position frames
//! through the driver, the modules follow and report their positions, and the world completes
//! the action only once the modules report the goal. The action's duration is the streamed
//! motion's. With `ArmMotion::Fixed` the configured durations are used instead and the goal is
//! sent once.
//!
//! A hardware arm bus (hardware in the loop, docs/deployment.md) meets servo reality: reports that
//! lag, jitter and get lost. There a goal counts as reached when the mean of each joint's
//! reports of the last 250 ms (or its last report) is within 1 degree of it; the goal is sent
//! again every 100 ms until then; an arm that has not settled 5 s after its motion ended, a
//! module silent for longer than the liveness timeout (2 s) and a refused set-point are
//! [`BusFault`]s, which the simulation turns into a faulted arm the tile program sees.

use crate::config::{BITRATE, MODULE_SERVICE_TICKS, TICK_US};
use crate::geometry::ArmName;
use crate::shared::Shared;
use ccl_arm::stream::{StreamConfig, setpoints};
use ccl_arm::{ArmModel, Payload, PlanCache, Target, TileGeometry};
use ccl_bus::ckbot::{CkbotDriver, SetPoint, VirtualCkbot, VirtualModuleConfig, nodes};
use ccl_bus::sim::SimBusConfig;
use ccl_bus::{CanBus, SimBus, SimEndpoint};
use nalgebra::Vector4;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// How arm actions take time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ArmMotion {
    /// Planned torque-minimising paths streamed at 60 Hz; durations come from the motions.
    #[default]
    Planned,
    /// Fixed durations (`--take-ticks` ...); the goal pose is commanded once.
    Fixed,
}

/// When a goal counts as reached, and what a hardware bus does until it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settle {
    /// Each joint within this many degrees of its goal.
    pub tolerance_deg: f64,
    /// Judged on the mean of the reports of this window (bus time); 0 = the last report.
    pub window_us: u64,
    /// The goal is sent again this often until reached (`None`: sent once).
    pub resend_us: Option<u64>,
    /// An arm that has not reached its goal this long after its motion ended is faulted
    /// (`None`: never).
    pub timeout_us: Option<u64>,
}

impl Settle {
    /// Simulated modules report their position exactly: the last report within half a degree.
    pub const SIMULATED: Settle = Settle { tolerance_deg: 0.5, window_us: 0, resend_us: None, timeout_us: None };
    /// Real servos lag, jitter and lose frames (see the module documentation).
    pub const HARDWARE: Settle =
        Settle { tolerance_deg: 1.0, window_us: 250_000, resend_us: Some(100_000), timeout_us: Some(5_000_000) };
}

/// Position reports kept per module on a hardware bus (four times the window at 60 Hz).
const REPORT_HISTORY: usize = 64;

/// Something a hardware arm bus found wrong: the simulation faults the arm (every arm when
/// `arm` is `None`) and reports `message`.
#[derive(Clone, Debug, PartialEq)]
pub struct BusFault {
    /// The arm concerned, or `None` for the whole bus.
    pub arm: Option<ArmName>,
    /// What happened, naming the module (the tile and bus are added by the caller).
    pub message: String,
}

/// An arm whose motion has ended but whose goal is not confirmed yet.
#[derive(Clone, Copy, Debug)]
struct Settling {
    /// When the motion ended (simulated time).
    since_us: u64,
    /// When the goal was last sent.
    sent_us: u64,
}

/// A motion computed but not started.
#[derive(Clone, Debug)]
pub struct PlannedMotion {
    arm: ArmName,
    points: Arc<Vec<ccl_arm::SetPoint>>,
    goal: Vector4<f64>,
    /// Duration in ticks (at least one).
    pub ticks: u64,
}

/// A motion being streamed.
struct Motion {
    start_us: u64,
    points: Arc<Vec<ccl_arm::SetPoint>>,
    next: usize,
}

/// Plans shared by every tile of a simulation (the same motions recur on every tile).
pub type SharedPlanner = Arc<Shared<PlanCache>>;

/// A planner cache for a simulation.
pub fn shared_planner() -> SharedPlanner {
    Arc::new(Shared::new(PlanCache::new(ccl_arm::Planner::default(), 4096)))
}

/// Per arm bus of a simulation, the tick before which its advance rests
/// ([`ArmBus::advance`]), readable without the bus's lock: the engine passes over the buses
/// at rest without touching them. (A large testbed's hundreds of arm buses rest most of the
/// time; taking each one's lock in every tick was a cache miss each.)
#[derive(Clone, Default)]
pub struct RestMarks(Arc<[AtomicU64]>);

impl RestMarks {
    /// Marks for `n` buses, none at rest.
    pub fn new(n: usize) -> RestMarks {
        RestMarks((0..n).map(|_| AtomicU64::new(0)).collect())
    }

    /// Whether the advance of bus `slot` in `tick` would only leave its clock behind (the
    /// bus's own advance does nothing more then: calling it or not is the same).
    #[inline]
    pub fn rests(&self, slot: usize, tick: u64) -> bool {
        self.0.get(slot).is_some_and(|m| tick < m.load(Ordering::Relaxed))
    }
}

/// The arm bus of one tile.
pub struct ArmBus {
    /// The simulated bus (absent for a hardware tile).
    pub sim: Option<SimBus>,
    driver: CkbotDriver<Box<dyn CanBus>>,
    modules: Vec<VirtualCkbot<SimEndpoint>>,
    /// A monitor endpoint for `--trace`.
    pub monitor: Option<SimEndpoint>,
    model: ArmModel,
    geometry: TileGeometry,
    planner: SharedPlanner,
    stream: StreamConfig,
    mode: ArmMotion,
    /// Commanded configuration of each arm (A, B, C).
    q: [Vector4<f64>; 3],
    motions: [Option<Motion>; 3],
    goals: [Option<[f64; 4]>; 3],
    active_until_us: u64,
    /// Set-points the driver refused on a simulated bus (before the simulated modules' first
    /// heartbeats reached it: a start-up race); on a hardware bus every refusal is a fault.
    pub command_errors: u64,
    settle: Settle,
    settling: [Option<Settling>; 3],
    /// What went wrong on a hardware bus and was not handed on yet.
    faults: Vec<BusFault>,
    /// Arms already faulted by this bus (each is reported once).
    faulted: [bool; 3],
    /// The bus's URI (a hardware bus).
    pub uri: Option<String>,
    /// Ticks before this one need only move the simulated bus's clock: no arm moves, nothing
    /// is on the wire and no module's heartbeat is due ([`ArmBus::idle_until`]). The ticks at
    /// rest leave the clock behind; it is moved before anything is sent
    /// ([`ArmBus::catch_up`]).
    idle_until: u64,
    /// Where `idle_until` is published for the engine, if it is ([`ArmBus::publish_rest`]).
    rest_mark: Option<(RestMarks, usize)>,
}

fn bus_arm(arm: ArmName) -> nodes::Arm {
    match arm {
        ArmName::A => nodes::Arm::A,
        ArmName::B => nodes::Arm::B,
        ArmName::C => nodes::Arm::C,
    }
}

impl ArmBus {
    fn with_driver(driver: CkbotDriver<Box<dyn CanBus>>, planner: SharedPlanner, mode: ArmMotion) -> ArmBus {
        let geometry = TileGeometry::default();
        let home = geometry.home_config();
        ArmBus {
            sim: None,
            driver,
            modules: Vec::new(),
            monitor: None,
            model: ArmModel::default(),
            geometry,
            planner,
            stream: StreamConfig::default(),
            mode,
            q: [home, home, home],
            motions: [None, None, None],
            goals: [None, None, None],
            active_until_us: 0,
            command_errors: 0,
            settle: Settle::SIMULATED,
            settling: [None; 3],
            faults: Vec::new(),
            faulted: [false; 3],
            uri: None,
            idle_until: 0,
            rest_mark: None,
        }
    }

    /// A simulated arm bus named `arm<id>` with every module of a tile, standing at home.
    pub fn simulated(
        id: u16,
        trace: bool,
        seed: u64,
        planner: SharedPlanner,
        mode: ArmMotion,
    ) -> Result<ArmBus, String> {
        let cfg = SimBusConfig { bitrate: BITRATE, seed, ..SimBusConfig::default() };
        let sim = SimBus::new(&format!("arm{id}"), cfg).map_err(|e| e.to_string())?;
        let driver_bus: Box<dyn CanBus> = Box::new(sim.endpoint());
        let mut ab = ArmBus::with_driver(CkbotDriver::new(driver_bus), planner, mode);
        let home = ab.geometry.home_config();
        for node in nodes::tile_nodes() {
            let initial = match nodes::Arm::of_node(node) {
                Some(_) => {
                    let j = node as usize % 16;
                    if (1..=4).contains(&j) { servo_centideg(&ab.model, j - 1, home[j - 1]) } else { 0 }
                }
                None => 0,
            };
            let mc = VirtualModuleConfig {
                speed_deg_per_s: 120.0,
                report_when_idle: false,
                initial_centideg: initial,
                ..VirtualModuleConfig::new(node)
            };
            ab.modules.push(VirtualCkbot::new(sim.endpoint(), mc).map_err(|e| e.to_string())?);
        }
        ab.monitor = trace.then(|| sim.endpoint());
        ab.sim = Some(sim);
        Ok(ab)
    }

    /// An arm bus on real hardware (hardware in the loop), opened from `uri`. Nothing is known
    /// of its modules until [`await_modules`](Self::await_modules).
    pub fn hardware(bus: Box<dyn CanBus>, uri: &str, planner: SharedPlanner, mode: ArmMotion) -> ArmBus {
        let mut driver = CkbotDriver::new(bus);
        driver.keep_reports(REPORT_HISTORY);
        let mut ab = ArmBus::with_driver(driver, planner, mode);
        ab.settle = Settle::HARDWARE;
        ab.uri = Some(uri.to_string());
        ab
    }

    /// Waits up to `timeout` (wall clock) for a heartbeat or position report from every
    /// module of the three arms; `Err` lists those that did not answer.
    pub fn await_modules(&mut self, timeout: std::time::Duration) -> Result<(), String> {
        let deadline = std::time::Instant::now() + timeout;
        let want = nodes::arm_nodes();
        let missing = |d: &CkbotDriver<Box<dyn CanBus>>| -> Vec<u8> {
            want.iter().copied().filter(|n| d.module(*n).is_none_or(|m| m.last_seen_us().is_none())).collect()
        };
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            let m = missing(&self.driver);
            if m.is_empty() {
                return Ok(());
            }
            if left.is_zero() {
                let secs = timeout.as_secs_f64();
                return Err(if m.len() == want.len() {
                    format!(
                        "no CKBot module answered within {secs:.1} s (no heartbeat or position report from {})",
                        node_list(&m)
                    )
                } else {
                    format!(
                        "CKBot modules {} did not answer within {secs:.1} s ({} of {} did)",
                        node_list(&m),
                        want.len() - m.len(),
                        want.len()
                    )
                });
            }
            self.driver
                .poll_for(left.min(std::time::Duration::from_millis(50)))
                .map_err(|e| format!("cannot read it: {e}"))?;
        }
    }

    /// Takes what went wrong on the bus since the last call.
    pub fn take_faults(&mut self) -> Vec<BusFault> {
        std::mem::take(&mut self.faults)
    }

    fn fault(&mut self, arm: Option<ArmName>, message: String) {
        let arms: Vec<usize> = match arm {
            Some(a) => vec![a.index()],
            None => (0..3).collect(),
        };
        if arms.iter().all(|i| self.faulted[*i]) {
            return;
        }
        for i in arms {
            self.faulted[i] = true;
            self.motions[i] = None;
            self.settling[i] = None;
        }
        self.faults.push(BusFault { arm, message });
    }

    /// Plans the motion of `arm` to `target` carrying `payload` (nothing moves yet). `None` in
    /// fixed mode (the configured duration applies).
    pub fn plan(&mut self, arm: ArmName, target: Target, payload: Payload) -> Result<Option<PlannedMotion>, String> {
        let goal = self
            .geometry
            .target_config(&self.model, arm.kinematic(), target)
            .map_err(|e| format!("arm {} cannot reach {target:?}: {e}", arm.name()))?;
        if self.mode == ArmMotion::Fixed {
            self.goals[arm.index()] = Some(servo_goal(&self.model, &goal));
            self.q[arm.index()] = goal;
            return Ok(None);
        }
        let from = self.q[arm.index()];
        let plan = self
            .planner
            .lock()
            .plan(&from, &goal, payload)
            .map_err(|e| format!("arm {} cannot move to {target:?} carrying {payload:?}: {e}", arm.name()))?;
        let points = setpoints(&plan.path, &self.stream).map_err(|e| e.to_string())?;
        let seconds = points.last().map_or(0.0, |p| p.t_s);
        let ticks = ((seconds * 1e6) / TICK_US as f64).ceil().max(1.0) as u64;
        Ok(Some(PlannedMotion { arm, points: Arc::new(points), goal, ticks }))
    }

    /// Starts a planned motion now (after the world accepted the action).
    pub fn start(&mut self, m: PlannedMotion, now_us: u64) {
        self.set_idle_until(0);
        self.catch_up(now_us);
        let i = m.arm.index();
        self.q[i] = m.goal;
        self.goals[i] = Some(servo_goal(&self.model, &m.goal));
        let end = now_us + m.ticks * TICK_US;
        self.active_until_us = self.active_until_us.max(end);
        self.motions[i] = Some(Motion { start_us: now_us, points: m.points, next: 0 });
        self.settling[i] = None;
        self.poll();
    }

    /// Fixed mode: commands the goal pose of `arm` once (after the world accepted the action).
    pub fn command_goal(&mut self, arm: ArmName, now_us: u64, until_us: u64) {
        self.set_idle_until(0);
        self.catch_up(now_us);
        self.active_until_us = self.active_until_us.max(until_us);
        let q = self.q[arm.index()];
        self.poll();
        self.send_pose(arm, &q);
        if self.sim.is_none() {
            self.settling[arm.index()] = Some(Settling { since_us: until_us.max(now_us), sent_us: now_us });
        }
    }

    /// Reads the bus; a hardware bus that cannot be read is a fault of every arm.
    fn poll(&mut self) {
        if let Err(e) = self.driver.poll() {
            self.fault(None, format!("cannot read the arm bus: {e}"));
        }
    }

    fn send_pose(&mut self, arm: ArmName, q: &Vector4<f64>) {
        if self.faulted[arm.index()] {
            return;
        }
        for (j, node) in bus_arm(arm).joints().into_iter().enumerate() {
            let servo = (q[j] - self.model.servo_zero_deg[j]).clamp(-90.0, 90.0);
            let sent = SetPoint::degrees(servo).and_then(|sp| self.driver.set_position(node, sp));
            match sent {
                Ok(()) => {}
                Err(_) if self.sim.is_some() => self.command_errors += 1,
                Err(e) => {
                    self.fault(
                        Some(arm),
                        format!("arm {}: set-point for module 0x{node:02X} refused: {e}", arm.name()),
                    );
                    return;
                }
            }
        }
    }

    /// True once the modules of `arm` report its goal (always true for an arm never moved;
    /// never for a joint that has not reported).
    pub fn reached(&self, arm: ArmName) -> bool {
        let i = arm.index();
        if self.motions[i].as_ref().is_some_and(|m| m.next < m.points.len()) {
            return false;
        }
        let Some(goal) = self.goals[i] else { return true };
        self.off_goal(arm, &goal).is_none()
    }

    /// The first joint of `arm` not within tolerance of `goal`: (node, where it is, if known).
    fn off_goal(&self, arm: ArmName, goal: &[f64; 4]) -> Option<(u8, Option<f64>)> {
        let s = &self.settle;
        bus_arm(arm).joints().into_iter().zip(goal.iter()).find_map(|(node, g)| {
            let at = if s.window_us == 0 {
                self.driver.position_degrees(node)
            } else {
                self.driver.settled_degrees(node, s.window_us)
            };
            match at {
                Some(p) if (p - g).abs() <= s.tolerance_deg => None,
                other => Some((node, other)),
            }
        })
    }

    /// A hardware bus: modules silent for longer than the liveness timeout fault their arms.
    fn check_liveness(&mut self) {
        for arm in ArmName::ALL {
            if self.faulted[arm.index()] {
                continue;
            }
            let dead = bus_arm(arm).nodes().into_iter().find(|n| !self.driver.is_alive(*n));
            if let Some(node) = dead {
                let silent = self.driver.silent_us(node).map_or("never heard".to_string(), |us| {
                    format!("silent for {:.1} s: no heartbeat or position report", us as f64 / 1e6)
                });
                self.fault(
                    Some(arm),
                    format!("arm {}: CKBot module 0x{node:02X} stopped answering ({silent})", arm.name()),
                );
            }
        }
    }

    /// A hardware bus: arms whose motion ended wait for their goal, sending it again now and
    /// then, and fault when it does not come.
    fn check_settling(&mut self, now: u64) {
        for arm in ArmName::ALL {
            let i = arm.index();
            let (Some(st), Some(goal)) = (self.settling[i], self.goals[i]) else { continue };
            let Some((node, at)) = self.off_goal(arm, &goal) else {
                self.settling[i] = None;
                continue;
            };
            if let Some(limit) = self.settle.timeout_us
                && now.saturating_sub(st.since_us) > limit
            {
                let j = bus_arm(arm).joints().iter().position(|n| *n == node).unwrap_or(0);
                let at = at.map_or("no position report".to_string(), |p| format!("at {p:.1} deg"));
                self.fault(
                    Some(arm),
                    format!(
                        "arm {}: did not settle within {:.1} s after its motion ended (module 0x{node:02X} {at}, goal {:.1} deg)",
                        arm.name(),
                        limit as f64 / 1e6,
                        goal[j]
                    ),
                );
                continue;
            }
            if self.settle.resend_us.is_some_and(|every| now.saturating_sub(st.sent_us) >= every) {
                let q = self.q[i];
                self.send_pose(arm, &q);
                if let Some(s) = self.settling[i].as_mut() {
                    s.sent_us = now;
                }
            }
        }
    }

    /// Advances the bus to the end of `tick`: streams the set-points due, services the
    /// modules (every tick while an arm moves, every few ticks otherwise) and collects reports.
    pub fn advance(&mut self, tick: u64) {
        let now = (tick + 1) * TICK_US;
        if tick < self.idle_until {
            // What the full advance would do: the modules would count servo updates that
            // change nothing, the driver would find nothing to read, and the bus, with nothing
            // to carry, would only move its clock (which nothing reads before the next send:
            // it is moved then). So the engine need not call this at all ([`RestMarks`]).
            return;
        }
        self.catch_up(tick * TICK_US);
        for i in 0..3 {
            let Some(m) = self.motions[i].as_mut() else { continue };
            // Only the newest due set-point matters to the servo loop.
            let mut newest = None;
            while m.next < m.points.len() && m.start_us + (m.points[m.next].t_s * 1e6) as u64 <= now {
                newest = Some(m.points[m.next].q);
                m.next += 1;
            }
            let finished = m.next >= m.points.len();
            if let Some(q) = newest {
                self.send_pose(ArmName::ALL[i], &q);
            }
            if finished {
                self.motions[i] = None;
                if self.sim.is_none() {
                    self.settling[i] = Some(Settling { since_us: now, sent_us: now });
                }
            }
        }
        let moving = now <= self.active_until_us.saturating_add(20 * TICK_US);
        if moving || tick.is_multiple_of(MODULE_SERVICE_TICKS) {
            for m in &mut self.modules {
                // A module at rest with nothing to read and no heartbeat due would only count
                // servo updates that change nothing (the arm that moves is serviced in full,
                // the other two and the base only count).
                if m.idle_until_us().is_some_and(|heartbeat| now < heartbeat) && m.bus().delivered() == 0 {
                    m.idle_tick(now);
                } else {
                    let _ = m.tick(now);
                }
            }
        }
        if let Some(sim) = &self.sim {
            sim.advance_to(now);
        }
        self.poll();
        if self.sim.is_none() {
            self.check_liveness();
            self.check_settling(now);
        }
        let horizon = self.idle_horizon(tick);
        self.set_idle_until(horizon);
    }

    fn set_idle_until(&mut self, tick: u64) {
        self.idle_until = tick;
        if let Some((marks, slot)) = &self.rest_mark
            && let Some(m) = marks.0.get(*slot)
        {
            m.store(tick, Ordering::Relaxed);
        }
    }

    /// From now on this bus publishes when it rests in `marks` at `slot`, where the engine
    /// reads it without the bus's lock.
    pub fn publish_rest(&mut self, marks: &RestMarks, slot: usize) {
        self.rest_mark = Some((marks.clone(), slot));
        self.set_idle_until(self.idle_until);
    }

    /// Moves the simulated bus's clock to `now_us` (the start of the tick) where the ticks at
    /// rest left it behind, before a frame is sent (a frame is queued at the bus's time, and
    /// the driver judges its modules' liveness by it). With nothing on the wire that is all
    /// those ticks would have done: the bus's load is kept per window, and the windows in
    /// between carried nothing. (After a tick that did not rest, the clock is there already.)
    fn catch_up(&mut self, now_us: u64) {
        if let Some(sim) = &self.sim
            && sim.now_us() < now_us
        {
            sim.advance_to(now_us);
        }
    }

    /// After the advance of `tick`: the first later tick whose advance must run in full if no
    /// arm is commanded meanwhile (0: the next). Only a simulated bus whose arms stand still and
    /// whose wire is empty rests; it wakes in the first tick that services the modules (every
    /// [`MODULE_SERVICE_TICKS`]) when one of their heartbeats is due. Skipping the ticks
    /// before is exact: an idle module's servo updates change nothing (its position is its
    /// set-point and was reported), and they are counted at its next tick as they would have
    /// been one by one.
    fn idle_horizon(&self, tick: u64) -> u64 {
        let Some(sim) = &self.sim else { return 0 };
        let next_end = (tick + 2) * TICK_US;
        let moving_next = next_end <= self.active_until_us.saturating_add(20 * TICK_US);
        if moving_next || self.motions.iter().any(Option::is_some) || sim.next_completion_us().is_some() {
            return 0;
        }
        let mut heartbeat = u64::MAX;
        for m in &self.modules {
            match m.idle_until_us() {
                Some(t) => heartbeat = heartbeat.min(t),
                None => return 0,
            }
        }
        // The first servicing tick at whose end (`(t + 1) * TICK_US`) a heartbeat is due.
        let due = (heartbeat.div_ceil(TICK_US)).saturating_sub(1).max(tick + 1);
        due.div_ceil(MODULE_SERVICE_TICKS).saturating_mul(MODULE_SERVICE_TICKS)
    }

    /// Frames carried so far (a hardware bus: those this tile sent and received).
    pub fn frames(&self) -> u64 {
        match &self.sim {
            Some(s) => s.stats().frames,
            None => {
                let st = self.driver.bus().stats();
                st.tx_frames + st.rx_frames
            }
        }
    }

    /// Time the bus was busy so far, microseconds (0 for a hardware bus).
    pub fn busy_us(&self) -> u64 {
        self.sim.as_ref().map_or(0, |s| s.stats().busy_us)
    }

    /// Peak load of the bus (not measured on a hardware bus).
    pub fn peak_load(&self) -> f64 {
        self.sim.as_ref().map_or(0.0, |s| s.stats().peak_load)
    }

    /// Error frames received (a hardware bus; none on a simulated one).
    pub fn error_frames(&self) -> u64 {
        if self.sim.is_some() { 0 } else { self.driver.bus().stats().error_frames }
    }
}

/// Node ids as `0x11, 0x12`, runs of consecutive ids as `0x11-0x15`.
pub fn node_list(nodes: &[u8]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < nodes.len() {
        let mut j = i;
        while j + 1 < nodes.len() && nodes[j + 1] == nodes[j].wrapping_add(1) {
            j += 1;
        }
        parts.push(if j > i + 1 {
            format!("0x{:02X}-0x{:02X}", nodes[i], nodes[j])
        } else if j == i + 1 {
            format!("0x{:02X}, 0x{:02X}", nodes[i], nodes[j])
        } else {
            format!("0x{:02X}", nodes[i])
        });
        i = j + 1;
    }
    parts.join(", ")
}

fn servo_goal(model: &ArmModel, q: &Vector4<f64>) -> [f64; 4] {
    let mut g = [0.0; 4];
    for (j, v) in g.iter_mut().enumerate() {
        // What a module reports: the set-point rounded to hundredths of a degree.
        *v = f64::from(servo_centideg(model, j, q[j])) / 100.0;
    }
    g
}

fn servo_centideg(model: &ArmModel, j: usize, q: f64) -> i16 {
    ((q - model.servo_zero_deg[j]).clamp(-90.0, 90.0) * 100.0).round() as i16
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hardware_bus_without_modules(name: &str) -> ArmBus {
        let bus = ccl_bus::open_bus(&format!("sim://{name}")).unwrap();
        ArmBus::hardware(bus, &format!("sim://{name}"), shared_planner(), ArmMotion::Fixed)
    }

    #[test]
    fn a_set_point_refused_on_a_hardware_bus_faults_the_arm_instead_of_being_counted() {
        let mut ab = hardware_bus_without_modules("armbus-refused");
        ab.command_goal(ArmName::B, 0, 10_000);
        let faults = ab.take_faults();
        assert_eq!(ab.command_errors, 0, "not a silent count");
        assert_eq!(faults.len(), 1, "{faults:?}");
        assert_eq!(faults[0].arm, Some(ArmName::B));
        assert!(faults[0].message.starts_with("arm B: set-point for module 0x21 refused"), "{}", faults[0].message);
        // Reported once: the faulted arm is not commanded again.
        ab.command_goal(ArmName::B, 10_000, 20_000);
        assert!(ab.take_faults().is_empty());
    }

    #[test]
    fn a_hardware_arm_without_position_reports_has_not_reached_its_goal() {
        let mut ab = hardware_bus_without_modules("armbus-unreported");
        ab.goals[0] = Some([0.0; 4]);
        assert!(!ab.reached(ArmName::A), "no report is not a reached goal");
    }

    #[test]
    fn modules_listed_compactly() {
        assert_eq!(node_list(&[0x11, 0x12, 0x13, 0x21, 0x22, 0x31]), "0x11-0x13, 0x21, 0x22, 0x31");
    }
}
