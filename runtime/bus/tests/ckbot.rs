//! The CKBot driver against virtual modules on a simulated arm bus, driven by the sim clock.

use ccl_bus::ckbot::{
    Arm, CkbotDriver, CkbotError, ServoReality, SetPoint, VirtualCkbot, VirtualModuleConfig, tile_nodes,
};
use ccl_bus::sim::{SimBusConfig, SimEndpoint};
use ccl_bus::{CanBus, SimBus};

/// One simulated tick of 10 ms: modules run, then the bus delivers, then the driver reads.
struct World {
    bus: SimBus,
    driver: CkbotDriver<SimEndpoint>,
    modules: Vec<VirtualCkbot<SimEndpoint>>,
    now_us: u64,
}

impl World {
    fn new(nodes: &[u8], speed_deg_per_s: f64) -> World {
        World::real(nodes, speed_deg_per_s, ServoReality::default())
    }

    fn real(nodes: &[u8], speed_deg_per_s: f64, reality: ServoReality) -> World {
        let bus = SimBus::new("arm", SimBusConfig::default()).unwrap();
        let mut driver = CkbotDriver::new(bus.endpoint());
        driver.keep_reports(32);
        let modules = nodes
            .iter()
            .map(|&n| {
                let config =
                    VirtualModuleConfig { speed_deg_per_s, reality: reality.clone(), ..VirtualModuleConfig::new(n) };
                VirtualCkbot::new(bus.endpoint(), config).unwrap()
            })
            .collect();
        World { bus, driver, modules, now_us: 0 }
    }

    fn tick(&mut self) {
        for m in &mut self.modules {
            m.tick(self.now_us).unwrap();
        }
        self.now_us += 10_000;
        self.bus.advance_to(self.now_us);
        self.driver.poll().unwrap();
    }

    fn run_for(&mut self, us: u64) {
        let end = self.now_us + us;
        while self.now_us < end {
            self.tick();
        }
    }
}

#[test]
fn modules_are_discovered_from_heartbeats() {
    let nodes = tile_nodes();
    let mut w = World::new(&nodes, 90.0);
    w.tick();
    assert_eq!(w.driver.alive_nodes(), nodes);
    let info = w.driver.module(Arm::B.gripper()).unwrap();
    assert_eq!(info.module_type, "gripper");
    assert_eq!(w.driver.module(0x40).unwrap().module_type, "elevator");
}

#[test]
fn a_virtual_module_reaches_its_set_point_and_reports_it() {
    let node = Arm::A.joints()[0];
    let mut w = World::new(&[node], 90.0);
    w.tick();
    assert_eq!(w.driver.position_degrees(node), None);
    w.driver.set_position(node, SetPoint::degrees(45.0).unwrap()).unwrap();
    // 45 degrees at 90 deg/s: half a second. Not there after 0.25 s ...
    w.run_for(250_000);
    let mid = w.driver.position_degrees(node).unwrap();
    assert!(mid > 15.0 && mid < 30.0, "at 0.25 s: {mid}");
    // ... there (and reported) after 0.6 s, and it stays.
    w.run_for(350_000);
    assert_eq!(w.driver.position_degrees(node), Some(45.0));
    assert_eq!(w.modules[0].position_centideg(), 4500);
    w.run_for(100_000);
    assert_eq!(w.driver.position_degrees(node), Some(45.0));
    let info = w.driver.module(node).unwrap();
    assert_eq!(info.set_point, Some(SetPoint::Position(4500)));
    assert!(info.last_report_us.unwrap() > 600_000);
}

#[test]
fn slack_stops_the_servo() {
    let node = 0x21;
    let mut w = World::new(&[node], 10.0);
    w.tick();
    w.driver.set_position(node, SetPoint::degrees(-90.0).unwrap()).unwrap();
    w.run_for(500_000);
    w.driver.set_position(node, SetPoint::Slack).unwrap();
    w.run_for(50_000);
    let held = w.modules[0].position_centideg();
    assert!(w.modules[0].is_slack());
    w.run_for(500_000);
    assert_eq!(w.modules[0].position_centideg(), held);
    assert!(held < -400 && held > -700, "{held}");
}

#[test]
fn heartbeat_timeout_marks_a_module_dead_and_commanding_it_fails() {
    let mut w = World::new(&[0x31, 0x32], 90.0);
    // Ticks at 0, 10 ms, ..., 1.0 s: heartbeats go out at t = 0 and t = 1.0 s.
    w.run_for(1_010_000);
    assert_eq!(w.driver.alive_nodes(), vec![0x31, 0x32]);
    // Module 0x32 loses power: it stops being ticked (and so stops sending).
    let dead = w.modules.remove(1);
    drop(dead);
    // Its last frames (a heartbeat and a report) arrived just after t = 1.0 s: alive until
    // just after 3.0 s, by the bus's clock.
    w.run_for(1_500_000);
    assert!(w.driver.is_alive(0x32), "t = {}", w.now_us);
    w.run_for(700_000);
    assert!(!w.driver.is_alive(0x32));
    assert_eq!(w.driver.dead_nodes(), vec![0x32]);
    assert_eq!(w.driver.alive_nodes(), vec![0x31]);
    let e = w.driver.set_position(0x32, SetPoint::Position(0)).unwrap_err();
    assert!(matches!(e, CkbotError::DeadModule { node: 0x32, .. }));
    assert!(e.to_string().starts_with("CKBot module 0x32 is dead"), "{e}");
    let e = w.driver.set_position(0x55, SetPoint::Position(0)).unwrap_err();
    assert_eq!(e.to_string(), "CKBot module 0x55 is unknown (no heartbeat or position report received)");
    assert!(w.driver.set_position(0x31, SetPoint::Position(100)).is_ok());
}

#[test]
fn simulation_is_repeatable() {
    let run = || {
        let mut w = World::new(&[0x11, 0x12, 0x13], 33.3);
        w.tick();
        for (i, n) in [0x11u8, 0x12, 0x13].into_iter().enumerate() {
            let target = SetPoint::centidegrees(1000 * (i as i16 + 1)).unwrap();
            w.driver.set_position(n, target).unwrap();
        }
        w.run_for(400_000);
        let positions: Vec<i16> = w.modules.iter().map(|m| m.position_centideg()).collect();
        (positions, w.bus.stats().frames, w.driver.bus_mut().stats().rx_frames)
    };
    let a = run();
    assert_eq!(a, run());
    assert!(a.1 > 60, "servo loop reports at 60 Hz: {a:?}");
}

/// A fast but lagging (first-order, 150 ms), noisy (+-0.8 degrees) module that loses a fifth of what it
/// sends: the last report jitters around the goal, the mean of the recent reports settles
/// within a degree of it, and the module is never taken for dead.
#[test]
fn a_lagging_noisy_lossy_module_settles_and_stays_alive() {
    let node = 0x22;
    let reality = ServoReality { lag_us: 150_000, noise_centideg: 80, send_loss: 0.2, command_loss: 0.0, seed: 7 };
    let mut w = World::real(&[node], 400.0, reality);
    w.tick();
    w.driver.set_position(node, SetPoint::degrees(40.0).unwrap()).unwrap();
    // 150 ms lag: after 0.15 s about 63% of the way (the 400 deg/s limit does not bind).
    w.run_for(150_000);
    let early = w.modules[0].position_centideg();
    assert!((2000..=3000).contains(&early), "at 0.15 s: {early}");
    w.run_for(1_850_000);
    let exact = w.modules[0].position_centideg();
    assert_eq!(exact, 4000, "the lag converges exactly");
    let mut spread = (f64::MAX, f64::MIN);
    for _ in 0..100 {
        w.tick();
        let last = w.driver.position_degrees(node).unwrap();
        spread = (spread.0.min(last), spread.1.max(last));
        let settled = w.driver.settled_degrees(node, 250_000).unwrap();
        assert!((settled - 40.0).abs() < 1.0, "settled estimate {settled}");
        assert!(w.driver.is_alive(node));
    }
    assert!(spread.1 - spread.0 > 0.5, "the reports jitter: {spread:?}");
    assert!(w.modules[0].lost_frames() > 20, "{}", w.modules[0].lost_frames());
}

/// A module whose heartbeats are lost but whose reports arrive is alive: liveness counts any
/// frame heard, on the bus's clock.
#[test]
fn reports_keep_a_module_alive_without_heartbeats() {
    let node = 0x13;
    let mut w = World::new(&[node], 90.0);
    w.tick();
    let before = w.driver.module(node).unwrap().last_heartbeat_us;
    // Only position reports from now on: drain heartbeats by filtering them out at the driver.
    w.driver.bus_mut().set_filters(&[ccl_bus::CanFilter::standard(0x200 | u16::from(node))]).unwrap();
    w.run_for(5_000_000);
    assert_eq!(w.driver.module(node).unwrap().last_heartbeat_us, before);
    assert!(w.driver.is_alive(node));
    assert_eq!(
        w.driver.silent_us(node),
        Some(w.driver.now_us() - w.driver.module(node).unwrap().last_report_us.unwrap())
    );
}
