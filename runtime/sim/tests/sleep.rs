//! A tile that can do nothing before a message, a change of its arms or inputs, or a tick its
//! clock guards wait for is not stepped before then (`SimSetup::sleep`), and that changes
//! nothing in what the tiles do: with faults that wake tiles from the outside (removals,
//! drops, arm faults, restarts, lost frames) the event log is the same as when every tile is
//! stepped in every tick.

use ccl_lang::source::FileId;
use ccl_sim::engine::{SimSetup, Simulation};
use ccl_sim::faults::Fault;
use ccl_sim::map::TestbedMap;

/// The default 3x3 structure with `faults`, run to its end: (event log, tick steps left out).
fn run(sleep: bool, faults: &[&str]) -> (String, u64, u64) {
    let (_, text) = ccl_sim::cli::DEFAULT_STRUCTURE;
    let grs = ccl_sim::grs::parse(FileId(0), text).unwrap_or_else(|d| panic!("{}", d.message));
    let mut setup = SimSetup::new(TestbedMap::rect(3, 3), grs);
    setup.sleep = sleep;
    setup.faults = faults.iter().map(|f| Fault::parse(f).unwrap_or_else(|e| panic!("{f}: {e}"))).collect();
    let mut sim = Simulation::new(setup).unwrap_or_else(|_| panic!("the default structure starts"));
    while sim.step().is_none() {}
    let log = sim.world.lock().events.to_json_lines();
    (log, sim.steps_left_out, sim.tick)
}

fn same_run(faults: &[&str]) {
    let (awake, none, ticks) = run(false, faults);
    let (asleep, left_out, _) = run(true, faults);
    assert_eq!(none, 0, "--no-sleep steps every tile");
    assert!(left_out > ticks * 2, "tiles slept ({left_out} steps left out in {ticks} ticks)");
    assert!(awake.lines().count() > 100, "the tiles did something");
    assert_eq!(asleep, awake, "the same events with {faults:?}");
}

#[test]
fn undisturbed() {
    same_run(&[]);
}

#[test]
fn with_removals_drops_and_arm_faults() {
    same_run(&["remove:3000:2,1:4", "drop:5200:1,1:B", "arm:7000:0,2:A:300", "remove:9000:1,0:7"]);
}

#[test]
fn with_restarts_and_frame_loss() {
    same_run(&["restart:2500:1,1", "restart:8000:0,0", "frame-loss:0.2"]);
}
