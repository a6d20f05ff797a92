//! The simulator's real `tile` module has exactly the symbols and arities of the runtime's
//! table (`ccl_runtime::natives::testbed_stub::TILE_SIGNATURES`), which `ccl check`, the REPL
//! and the language server register as stubs; so a program that checks also binds in `ccl sim`.

use ccl_lang::source::FileId;
use ccl_runtime::natives::testbed_stub::TILE_SIGNATURES;
use ccl_sim::engine::{SimSetup, Simulation};
use ccl_sim::map::TestbedMap;
use ccl_sim::tile::ProgramSource;

const STRUCTURE: &str = "testbed 1x1\nfloor\no-o-o\n|   |\no-o-o\n";

#[test]
fn real_tile_module_matches_the_runtime_table() {
    // A minimal tile program, so the check does not depend on programs/tile.ccl.
    let dir = std::env::temp_dir().join(format!("ccl-sim-tile-bindings-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let program = dir.join("idle.ccl");
    std::fs::write(&program, "include standard\ninclude testbed\nprogram main() := { true : { skip() } };\n").unwrap();
    let grs = ccl_sim::grs::parse(FileId(0), STRUCTURE).unwrap_or_else(|d| panic!("{}", d.message));
    let mut setup = SimSetup::new(TestbedMap::rect(1, 1), grs);
    setup.program = ProgramSource::File(program);
    let sim = match Simulation::new(setup) {
        Ok(s) => s,
        Err(e) => panic!("setup failed: {}", e.rendered.unwrap_or_else(|| e.diagnostic.message.clone())),
    };
    let _ = std::fs::remove_dir_all(&dir);
    let module = sim.tiles[0]
        .local()
        .expect("a local tile")
        .session
        .registry()
        .module("tile")
        .expect("the tile module is registered");
    let mut real: Vec<(String, usize, Option<usize>)> =
        module.functions.iter().map(|(n, d)| (n.clone(), d.min_args, d.max_args)).collect();
    real.sort();
    let mut table: Vec<(String, usize, Option<usize>)> =
        TILE_SIGNATURES.iter().map(|(n, k)| (n.to_string(), *k, Some(*k))).collect();
    table.sort();
    assert_eq!(real, table, "update TILE_SIGNATURES in runtime/eval/src/natives/testbed_stub.rs");
    // The re-export keeps old users of `ccl_sim::natives::SIGNATURES` working.
    assert_eq!(ccl_sim::natives::SIGNATURES, TILE_SIGNATURES);
}
