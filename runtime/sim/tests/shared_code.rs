//! Every tile of a simulation runs one compiled copy of the tile program (each with its own
//! cells, globals and natives), and that changes nothing in what the tiles do.

use ccl_lang::source::FileId;
use ccl_sim::engine::{SimSetup, Simulation};
use ccl_sim::map::TestbedMap;
use std::rc::Rc;

/// The default 3x3 structure, run for `ticks` ticks: (tiles sharing tile 0's commands, the
/// event log so far).
fn run(share_code: bool, ticks: u64) -> (usize, String) {
    let (_, text) = ccl_sim::cli::DEFAULT_STRUCTURE;
    let grs = ccl_sim::grs::parse(FileId(0), text).unwrap_or_else(|d| panic!("{}", d.message));
    let mut setup = SimSetup::new(TestbedMap::rect(3, 3), grs);
    setup.share_code = share_code;
    let mut sim = Simulation::new(setup).unwrap_or_else(|_| panic!("the default structure starts"));
    let first = sim.tiles[0].local().expect("a local tile").run.program.commands.clone();
    let sharing =
        sim.tiles.iter().filter_map(|t| t.local()).filter(|t| Rc::ptr_eq(&t.run.program.commands, &first)).count();
    for _ in 0..ticks {
        if sim.step().is_some() {
            break;
        }
    }
    let log = sim.world.lock().events.to_json_lines();
    (sharing, log)
}

#[test]
fn tiles_share_one_compiled_program_and_behave_the_same() {
    let (shared, log_shared) = run(true, 3000);
    let (own, log_own) = run(false, 3000);
    assert_eq!(shared, 9, "every tile runs tile 0's commands");
    assert_eq!(own, 1, "without sharing each tile has its own");
    assert!(log_shared.lines().count() > 50, "the tiles did something");
    assert_eq!(log_shared, log_own);
}
