//! The tile program checks the seed's three preconditions itself (programs/tile/
//! preconditions.ccl), so that a tile deployed without a simulator refuses what the simulator
//! refuses. Differential: on every bundled structure, and on testbeds and structures made to
//! break each precondition, the tiles stop with a `precondition` event exactly when the
//! simulator's own check (`preconditions.rs`) fails.

use ccl_lang::source::{FileId, Span};
use ccl_sim::engine::{SimSetup, Simulation};
use ccl_sim::map::TestbedMap;

/// Runs the first tick of every tile and returns the preconditions they reported (one per
/// tile that found one failing), with the simulator's verdict on the same inputs.
fn verdicts(grs_text: &str, map: &TestbedMap) -> (Vec<String>, Result<(), String>) {
    let grs = ccl_sim::grs::parse(FileId(0), grs_text).expect("the structure parses");
    let host = ccl_sim::preconditions::check(map, &grs, Span::new(FileId(0), 0, 0), None).map_err(|d| d.message);
    let mut setup = SimSetup::new(map.clone(), grs);
    setup.preconditions_ok = host.is_ok();
    let mut sim = Simulation::new(setup).unwrap_or_else(|e| panic!("setup: {}", e.diagnostic.message));
    sim.step();
    let w = sim.world.lock();
    let found = w.events.events.iter().filter(|e| e.kind == "precondition").map(|e| e.detail.clone()).collect();
    (found, host)
}

fn agree(name: &str, grs_text: &str, map: &TestbedMap) {
    let (found, host) = verdicts(grs_text, map);
    match &host {
        Ok(()) => assert!(found.is_empty(), "{name}: the simulator accepts it, the tiles say {found:?}"),
        Err(m) => {
            assert_eq!(found.len(), map.tiles().len(), "{name}: the simulator says {m:?}, the tiles {found:?}");
            let number = |s: &str| s.split("precondition ").nth(1).and_then(|r| r.chars().next());
            assert_eq!(number(&found[0]), number(m), "{name}: the simulator says {m:?}, the tiles {:?}", found[0]);
        }
    }
}

#[test]
fn tiles_agree_with_the_simulator_on_every_bundled_structure() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../programs/structures");
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "grs") {
            let text = std::fs::read_to_string(&p).unwrap();
            let grs = ccl_sim::grs::parse(FileId(0), &text).unwrap();
            let mut map = TestbedMap::rect(grs.rows, grs.cols);
            if p.file_stem().is_some_and(|s| s == "notch") {
                let m = std::fs::read_to_string(p.with_extension("map")).unwrap();
                map = TestbedMap::parse(FileId(1), &m).unwrap();
            }
            agree(&p.display().to_string(), &text, &map);
        }
    }
}

#[test]
fn tiles_refuse_what_breaks_each_precondition() {
    let floor_2x2 = "testbed 2x2\nfloor\no-o-o-o-o\n|   |   |\no-o-o-o-o\n|   |   |\no-o-o-o-o\n";
    // 1. A hole between two tiles of a column (3x1, the middle tile missing).
    let column = "testbed 3x1\nfloor\no . .\n\n. . .\n\n. . .\n\no . .\n";
    agree("hole", column, &TestbedMap::parse(FileId(1), "#\n.\n#\n").unwrap());
    // 3. A column that does not reach the entry face (its front tile missing).
    agree("no feeder", floor_2x2, &TestbedMap::parse(FileId(1), "##\n#.\n").unwrap());
    // 2. A truss without its end node, and an element over no tile of the testbed.
    agree("open truss", "testbed 1x1\nfloor\no-o .\n\n. . .\n", &TestbedMap::rect(1, 1));
    let over_nothing = "testbed 2x2\nfloor\n. . . . o\n\n. . . . .\n\no . . . .\n";
    agree("over nothing", over_nothing, &TestbedMap::parse(FileId(1), "#.\n##\n").unwrap());
    // And one that holds, for contrast.
    agree("fine", floor_2x2, &TestbedMap::rect(2, 2));
}
