//! A tile's local arm bus: the CKBot driver and the virtual modules of its three arms (and the
//! elevator), on a simulated CAN bus. Arm actions command the joints through the driver exactly
//! as they would command real modules; a tile mapped to hardware gets a real bus instead.

use crate::config::{BITRATE, MODULE_SERVICE_TICKS, TICK_US};
use crate::geometry::ArmName;
use ccl_arm::{ArmModel, TileGeometry, geometry::Target};
use ccl_bus::ckbot::{CkbotDriver, SetPoint, VirtualCkbot, VirtualModuleConfig, nodes};
use ccl_bus::sim::SimBusConfig;
use ccl_bus::{CanBus, SimBus, SimEndpoint};

/// The arm bus of one tile.
pub struct ArmBus {
    /// The simulated bus (absent for a hardware tile).
    pub sim: Option<SimBus>,
    driver: CkbotDriver<Box<dyn CanBus>>,
    modules: Vec<VirtualCkbot<SimEndpoint>>,
    /// A monitor endpoint for `--trace`.
    pub monitor: Option<SimEndpoint>,
    active_until: u64,
    model: ArmModel,
    geometry: TileGeometry,
    /// Commands that could not be sent (dead modules), for the report.
    pub command_errors: u64,
}

impl ArmBus {
    /// A simulated arm bus named `arm<id>` with every module of a tile.
    pub fn simulated(id: u16, trace: bool, seed: u64) -> Result<ArmBus, String> {
        let cfg = SimBusConfig { bitrate: BITRATE, seed, ..SimBusConfig::default() };
        let sim = SimBus::new(&format!("arm{id}"), cfg).map_err(|e| e.to_string())?;
        let mut modules = Vec::new();
        for node in nodes::tile_nodes() {
            let mc = VirtualModuleConfig {
                speed_deg_per_s: 120.0,
                report_when_idle: false,
                ..VirtualModuleConfig::new(node)
            };
            modules.push(VirtualCkbot::new(sim.endpoint(), mc).map_err(|e| e.to_string())?);
        }
        let monitor = trace.then(|| sim.endpoint());
        let driver_bus: Box<dyn CanBus> = Box::new(sim.endpoint());
        Ok(ArmBus {
            sim: Some(sim),
            driver: CkbotDriver::new(driver_bus),
            modules,
            monitor,
            active_until: 0,
            model: ArmModel::default(),
            geometry: TileGeometry::default(),
            command_errors: 0,
        })
    }

    /// An arm bus on real hardware (hardware in the loop).
    pub fn hardware(bus: Box<dyn CanBus>) -> ArmBus {
        ArmBus {
            sim: None,
            driver: CkbotDriver::new(bus),
            modules: Vec::new(),
            monitor: None,
            active_until: 0,
            model: ArmModel::default(),
            geometry: TileGeometry::default(),
            command_errors: 0,
        }
    }

    /// Commands `arm` toward `target` (the pose of an action), with the gripper closed when it
    /// will hold something. Returns false when a module did not accept the command.
    pub fn command(&mut self, arm: ArmName, target: Target, grip: bool, now_us: u64, busy_until_us: u64) -> bool {
        self.active_until = self.active_until.max(busy_until_us);
        let Ok(q) = self.geometry.target_config(&self.model, arm.kinematic(), target) else {
            self.command_errors += 1;
            return false;
        };
        let bus_arm = match arm {
            ArmName::A => nodes::Arm::A,
            ArmName::B => nodes::Arm::B,
            ArmName::C => nodes::Arm::C,
        };
        let _ = self.driver.poll();
        let mut ok = true;
        for (j, node) in bus_arm.joints().into_iter().enumerate() {
            let servo = q[j] - self.model.servo_zero_deg[j];
            let sp = SetPoint::degrees(servo.clamp(-90.0, 90.0));
            ok &= sp.is_ok_and(|sp| self.driver.set_position(node, sp, now_us).is_ok());
        }
        let grip_sp = SetPoint::degrees(if grip { 30.0 } else { 0.0 });
        ok &= grip_sp.is_ok_and(|sp| self.driver.set_position(bus_arm.gripper(), sp, now_us).is_ok());
        if !ok {
            self.command_errors += 1;
        }
        ok
    }

    /// Advances the bus and its modules to the end of `tick`. Modules are serviced every tick
    /// while an arm moves and every few ticks otherwise (heartbeats need no more).
    pub fn advance(&mut self, tick: u64) {
        let now = (tick + 1) * TICK_US;
        let moving = now <= self.active_until + TICK_US;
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

    /// Peak load of the bus.
    pub fn peak_load(&self) -> f64 {
        self.sim.as_ref().map_or(0.0, |s| s.stats().peak_load)
    }
}
