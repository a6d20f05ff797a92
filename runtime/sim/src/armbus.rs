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

use crate::config::{BITRATE, MODULE_SERVICE_TICKS, TICK_US};
use crate::geometry::ArmName;
use ccl_arm::stream::{StreamConfig, setpoints};
use ccl_arm::{ArmModel, Payload, PlanCache, Target, TileGeometry};
use ccl_bus::ckbot::{CkbotDriver, SetPoint, VirtualCkbot, VirtualModuleConfig, nodes};
use ccl_bus::sim::SimBusConfig;
use ccl_bus::{CanBus, SimBus, SimEndpoint};
use nalgebra::Vector4;
use std::cell::RefCell;
use std::rc::Rc;

/// How arm actions take time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ArmMotion {
    /// Planned torque-minimising paths streamed at 60 Hz; durations come from the motions.
    #[default]
    Planned,
    /// Fixed durations (`--take-ticks` ...); the goal pose is commanded once.
    Fixed,
}

/// Joint positions reported within this many degrees of the goal count as reached.
const GOAL_TOLERANCE_DEG: f64 = 0.5;

/// A motion computed but not started.
#[derive(Clone, Debug)]
pub struct PlannedMotion {
    arm: ArmName,
    points: Rc<Vec<ccl_arm::SetPoint>>,
    goal: Vector4<f64>,
    /// Duration in ticks (at least one).
    pub ticks: u64,
}

/// A motion being streamed.
struct Motion {
    start_us: u64,
    points: Rc<Vec<ccl_arm::SetPoint>>,
    next: usize,
}

/// Plans shared by every tile of a simulation (the same motions recur on every tile).
pub type SharedPlanner = Rc<RefCell<PlanCache>>;

/// A planner cache for a simulation.
pub fn shared_planner() -> SharedPlanner {
    Rc::new(RefCell::new(PlanCache::new(ccl_arm::Planner::default(), 4096)))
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
    /// Set-points the driver could not send (dead modules), for the report.
    pub command_errors: u64,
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

    /// An arm bus on real hardware (hardware in the loop).
    pub fn hardware(bus: Box<dyn CanBus>, planner: SharedPlanner, mode: ArmMotion) -> ArmBus {
        ArmBus::with_driver(CkbotDriver::new(bus), planner, mode)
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
            .borrow_mut()
            .plan(&from, &goal, payload)
            .map_err(|e| format!("arm {} cannot move to {target:?} carrying {payload:?}: {e}", arm.name()))?;
        let points = setpoints(&plan.path, &self.stream).map_err(|e| e.to_string())?;
        let seconds = points.last().map_or(0.0, |p| p.t_s);
        let ticks = ((seconds * 1e6) / TICK_US as f64).ceil().max(1.0) as u64;
        Ok(Some(PlannedMotion { arm, points: Rc::new(points), goal, ticks }))
    }

    /// Starts a planned motion now (after the world accepted the action).
    pub fn start(&mut self, m: PlannedMotion, now_us: u64) {
        let i = m.arm.index();
        self.q[i] = m.goal;
        self.goals[i] = Some(servo_goal(&self.model, &m.goal));
        let end = now_us + m.ticks * TICK_US;
        self.active_until_us = self.active_until_us.max(end);
        self.motions[i] = Some(Motion { start_us: now_us, points: m.points, next: 0 });
        let _ = self.driver.poll();
    }

    /// Fixed mode: commands the goal pose of `arm` once (after the world accepted the action).
    pub fn command_goal(&mut self, arm: ArmName, now_us: u64, until_us: u64) {
        self.active_until_us = self.active_until_us.max(until_us);
        let q = self.q[arm.index()];
        let _ = self.driver.poll();
        self.send_pose(arm, &q, now_us);
    }

    fn send_pose(&mut self, arm: ArmName, q: &Vector4<f64>, now_us: u64) {
        for (j, node) in bus_arm(arm).joints().into_iter().enumerate() {
            let servo = (q[j] - self.model.servo_zero_deg[j]).clamp(-90.0, 90.0);
            let ok = SetPoint::degrees(servo).is_ok_and(|sp| self.driver.set_position(node, sp, now_us).is_ok());
            if !ok {
                self.command_errors += 1;
            }
        }
    }

    /// True once the modules of `arm` report its goal (always true for an arm never moved, and
    /// for a hardware tile without position reports).
    pub fn reached(&self, arm: ArmName) -> bool {
        let i = arm.index();
        if self.motions[i].as_ref().is_some_and(|m| m.next < m.points.len()) {
            return false;
        }
        let Some(goal) = self.goals[i] else { return true };
        bus_arm(arm).joints().iter().zip(goal.iter()).all(|(node, g)| match self.driver.position_degrees(*node) {
            Some(p) => (p - g).abs() <= GOAL_TOLERANCE_DEG,
            None => self.sim.is_none(),
        })
    }

    /// Advances the bus to the end of `tick`: streams the set-points due, services the
    /// modules (every tick while an arm moves, every few ticks otherwise) and collects reports.
    pub fn advance(&mut self, tick: u64) {
        let now = (tick + 1) * TICK_US;
        for i in 0..3 {
            let Some(m) = self.motions[i].as_mut() else { continue };
            let mut due = Vec::new();
            while m.next < m.points.len() && m.start_us + (m.points[m.next].t_s * 1e6) as u64 <= now {
                due.push(m.points[m.next].q);
                m.next += 1;
            }
            let finished = m.next >= m.points.len();
            // Only the newest due set-point matters to the servo loop.
            if let Some(q) = due.last().copied() {
                self.send_pose(ArmName::ALL[i], &q, now);
            }
            if finished {
                self.motions[i] = None;
            }
        }
        let moving = now <= self.active_until_us.saturating_add(20 * TICK_US);
        if moving || tick.is_multiple_of(MODULE_SERVICE_TICKS) {
            for m in &mut self.modules {
                let _ = m.tick(now);
            }
        }
        if let Some(sim) = &self.sim {
            sim.advance_to(now);
        }
        let _ = self.driver.poll();
    }

    /// Frames carried so far.
    pub fn frames(&self) -> u64 {
        self.sim.as_ref().map_or(0, |s| s.stats().frames)
    }

    /// Time the bus was busy so far, microseconds (0 for a hardware bus).
    pub fn busy_us(&self) -> u64 {
        self.sim.as_ref().map_or(0, |s| s.stats().busy_us)
    }

    /// Peak load of the bus.
    pub fn peak_load(&self) -> f64 {
        self.sim.as_ref().map_or(0.0, |s| s.stats().peak_load)
    }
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
