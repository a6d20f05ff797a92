//! Property test of the simulator and the tile program together (issue 7): over random small
//! structures (testbeds up to 3x3, one or two floors, every truss ending at two nodes) and
//! random faults of every kind (removals of any element and drops at random ticks, backbone
//! frame loss up to 30%, runtime restarts, arm faults up to 2,000 ticks), every run completes
//! with every invariant holding.
//!
//! Seeded and bounded: two tests of `CASES` cases each (they run in parallel), with fixed RNG
//! seeds, so a failure is reproducible; it is printed as a `ccl sim` command line. More cases:
//! `CCL_SIM_PROP_CASES=50 cargo test --release -p ccl-sim --test props`.

use ccl_lang::source::{FileId, Span};
use ccl_sim::engine::{Ending, SimSetup, Simulation};
use ccl_sim::faults::Fault;
use ccl_sim::geometry::{ArmName, Elem, ElemKind, elem_position, owner};
use ccl_sim::map::TestbedMap;
use ccl_sim::summary::Summary;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

const CASES: u32 = 6;

/// A random structure: per floor, which lattice points hold a node and which trusses (kept only
/// when both end nodes are present).
#[derive(Clone, Debug)]
struct Structure {
    rows: usize,
    cols: usize,
    floors: Vec<Vec<Elem>>,
}

#[derive(Clone, Debug)]
enum FaultDraw {
    /// Remove the `i`-th element (modulo their number) at `frac` of the expected run length.
    Remove {
        i: usize,
        frac: f64,
    },
    /// Tile `tile`'s arm `arm` drops what it holds, at `frac` or as soon after as it holds.
    Drop {
        tile: usize,
        arm: usize,
        frac: f64,
    },
    FrameLoss(f64),
    Restart {
        tile: usize,
        frac: f64,
    },
    Arm {
        tile: usize,
        arm: usize,
        frac: f64,
        ticks: u64,
    },
}

#[derive(Clone, Debug)]
struct Case {
    s: Structure,
    seed: u64,
    faults: Vec<FaultDraw>,
}

fn structure() -> impl Strategy<Value = Structure> {
    (1usize..=3, 1usize..=3)
        .prop_flat_map(|(rows, cols)| {
            let w = 2 * cols + 1;
            let h = rows + 1;
            // Bigger testbeds build one floor, to bound the run time in debug builds.
            let floors = if rows * cols > 6 { 1..=1usize } else { 1..=2usize };
            let floor = (
                proptest::collection::vec(proptest::bool::weighted(0.6), w * h),
                proptest::collection::vec(proptest::bool::weighted(0.6), (w - 1) * h),
                proptest::collection::vec(proptest::bool::weighted(0.6), w * rows),
            );
            (Just((rows, cols)), proptest::collection::vec(floor, floors))
        })
        .prop_map(|((rows, cols), fl)| {
            let w = 2 * cols + 1;
            let h = rows + 1;
            let floors = fl
                .into_iter()
                .map(|(nodes, hs, vs)| {
                    let node = |x: usize, y: usize| nodes[y * w + x];
                    let mut v = Vec::new();
                    for y in 0..h {
                        for x in 0..w {
                            if node(x, y) {
                                v.push(Elem { kind: ElemKind::Node, x: x as i32, y: y as i32 });
                            }
                        }
                    }
                    if v.is_empty() {
                        v.push(Elem { kind: ElemKind::Node, x: 0, y: 0 });
                    }
                    let has = |x: usize, y: usize| v.iter().any(|e| e.x == x as i32 && e.y == y as i32);
                    let mut t = Vec::new();
                    for y in 0..h {
                        for x in 0..w - 1 {
                            if hs[y * (w - 1) + x] && has(x, y) && has(x + 1, y) {
                                t.push(Elem { kind: ElemKind::HTruss, x: x as i32, y: y as i32 });
                            }
                        }
                    }
                    for y in 0..rows {
                        for x in 0..w {
                            if vs[y * w + x] && has(x, y) && has(x, y + 1) {
                                t.push(Elem { kind: ElemKind::VTruss, x: x as i32, y: y as i32 });
                            }
                        }
                    }
                    v.extend(t);
                    v
                })
                .collect();
            Structure { rows, cols, floors }
        })
}

fn fault() -> impl Strategy<Value = FaultDraw> {
    prop_oneof![
        (any::<usize>(), 0.0f64..1.0).prop_map(|(i, frac)| FaultDraw::Remove { i, frac }),
        (any::<usize>(), 0usize..3, 0.0f64..1.0).prop_map(|(tile, arm, frac)| FaultDraw::Drop { tile, arm, frac }),
        (0.0f64..=0.3).prop_map(FaultDraw::FrameLoss),
        (any::<usize>(), 0.0f64..1.0).prop_map(|(tile, frac)| FaultDraw::Restart { tile, frac }),
        (any::<usize>(), 0usize..3, 0.0f64..1.0, 1u64..=2000).prop_map(|(tile, arm, frac, ticks)| FaultDraw::Arm {
            tile,
            arm,
            frac,
            ticks
        }),
    ]
}

fn case() -> impl Strategy<Value = Case> {
    (structure(), any::<u64>(), proptest::collection::vec(fault(), 0..=3)).prop_map(|(s, seed, faults)| Case {
        s,
        seed: seed % 1000,
        faults,
    })
}

/// The structure as a `.grs` file.
fn grs_text(s: &Structure) -> String {
    let mut out = format!("# generated by runtime/sim/tests/props.rs\ntestbed {}x{}\n", s.rows, s.cols);
    for f in &s.floors {
        out.push_str("floor\n");
        let (tw, th) = (4 * s.cols + 1, 2 * s.rows + 1);
        let mut g = vec![vec![' '; tw]; th];
        for (ty, row) in g.iter_mut().enumerate() {
            for (tx, ch) in row.iter_mut().enumerate() {
                if ty % 2 == 0 && tx % 2 == 0 {
                    *ch = '.';
                }
            }
        }
        for e in f {
            let (x, y) = (e.x as usize, e.y as usize);
            match e.kind {
                ElemKind::Node => g[2 * y][2 * x] = 'o',
                ElemKind::HTruss => g[2 * y][2 * x + 1] = '-',
                ElemKind::VTruss => g[2 * y + 1][2 * x] = '|',
            }
        }
        for row in g {
            out.push_str(row.iter().collect::<String>().trim_end());
            out.push('\n');
        }
    }
    out
}

/// A rough length of the undisturbed run, in ticks (faults are drawn over it).
fn expected_ticks(s: &Structure) -> u64 {
    let elems: usize = s.floors.iter().map(Vec::len).sum();
    (350 * elems / s.cols + 1000 * s.floors.len()) as u64
}

fn spec(f: &Fault) -> String {
    match f {
        Fault::Remove { tick, rc, pos } => format!("remove:{tick}:{},{}:{pos}", rc.0, rc.1),
        Fault::Drop { tick, rc, arm } => format!("drop:{tick}:{},{}:{}", rc.0, rc.1, arm.name()),
        Fault::Arm { tick, rc, arm, ticks } => format!("arm:{tick}:{},{}:{}:{ticks}", rc.0, rc.1, arm.name()),
        Fault::FrameLoss(r) => format!("frame-loss:{r:.4}"),
        Fault::Restart { tick, rc } => format!("restart:{tick}:{},{}", rc.0, rc.1),
    }
}

fn resolve(c: &Case, map: &TestbedMap) -> Vec<Fault> {
    let est = expected_ticks(&c.s);
    let at = |frac: f64| (frac * est as f64) as u64;
    let tiles = map.tiles();
    let elems: Vec<Elem> = c.s.floors.iter().flatten().copied().collect();
    let mut out = Vec::new();
    let mut loss = false;
    for f in &c.faults {
        match *f {
            FaultDraw::Remove { i, frac } if !elems.is_empty() => {
                let e = elems[i % elems.len()];
                if let Some((r, col)) = owner(e, map)
                    && let Some(pos) = elem_position(r, col, e)
                {
                    out.push(Fault::Remove { tick: at(frac), rc: (r, col), pos });
                }
            }
            FaultDraw::Remove { .. } => {}
            FaultDraw::Drop { tile, arm, frac } => {
                out.push(Fault::Drop { tick: at(frac), rc: tiles[tile % tiles.len()], arm: ArmName::ALL[arm] })
            }
            FaultDraw::FrameLoss(r) if !loss => {
                loss = true;
                out.push(Fault::FrameLoss(r));
            }
            FaultDraw::FrameLoss(_) => {}
            FaultDraw::Restart { tile, frac } => {
                out.push(Fault::Restart { tick: at(frac), rc: tiles[tile % tiles.len()] })
            }
            FaultDraw::Arm { tile, arm, frac, ticks } => {
                out.push(Fault::Arm { tick: at(frac), rc: tiles[tile % tiles.len()], arm: ArmName::ALL[arm], ticks })
            }
        }
    }
    out
}

fn run_case(c: &Case, label: &str) -> Result<(), TestCaseError> {
    let text = grs_text(&c.s);
    let grs = ccl_sim::grs::parse(FileId(0), &text)
        .map_err(|d| TestCaseError::fail(format!("generated structure does not parse: {}\n{text}", d.message)))?;
    let map = TestbedMap::rect(c.s.rows, c.s.cols);
    ccl_sim::preconditions::check(&map, &grs, Span::new(FileId(0), 0, 0), None)
        .map_err(|d| TestCaseError::fail(format!("generated structure fails a precondition: {}\n{text}", d.message)))?;
    let faults = resolve(c, &map);
    let max_ticks = 4 * expected_ticks(&c.s) + 6_000;
    let mut setup = SimSetup::new(map, grs);
    setup.seed = c.seed;
    setup.faults = faults.clone();
    setup.max_ticks = max_ticks;
    let start = std::time::Instant::now();
    let mut sim =
        Simulation::new(setup).map_err(|e| TestCaseError::fail(format!("setup: {}", e.diagnostic.message)))?;
    let ending = sim.run(&mut |_| {});
    let s = Summary::of(&sim, ending);
    let faults_txt: Vec<String> = faults.iter().map(spec).collect();
    eprintln!(
        "  [{label}] {}x{} {} floor(s) {} elements, seed {}, faults [{}]: {:?} at tick {} ({:.1} s)",
        c.s.rows,
        c.s.cols,
        c.s.floors.len(),
        c.s.floors.iter().map(Vec::len).sum::<usize>(),
        c.seed,
        faults_txt.join(" "),
        ending,
        s.ticks,
        start.elapsed().as_secs_f64()
    );
    let ok = ending == Ending::Complete
        && s.complete
        && s.structure_matches_grs
        && s.invariants_hold
        && s.resources_lost == 0
        && s.tile_errors.is_empty();
    if ok {
        return Ok(());
    }
    // A reproduction with the command-line tool.
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let file = dir.join(format!("props-{label}-{:x}.grs", fxhash(&text) ^ c.seed));
    let _ = std::fs::write(&file, &text);
    let mut cmd = format!("ccl sim --structure {} --seed {} --max-ticks {max_ticks}", file.display(), c.seed);
    for f in &faults_txt {
        cmd.push_str(&format!(" --fault {f}"));
    }
    Err(TestCaseError::fail(format!(
        "the run did not complete with every invariant: ending {:?}, complete {}, matches {}, invariants {} {:?}, lost {}, tile errors {:?}\n  reproduce: {cmd}\n  structure:\n{text}",
        ending,
        s.complete,
        s.structure_matches_grs,
        s.invariants_hold,
        s.violations,
        s.resources_lost,
        s.tile_errors.iter().map(|e| e.message.lines().next().unwrap_or("").to_string()).collect::<Vec<_>>()
    )))
}

fn fxhash(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3))
}

fn run_property(seed: u8, label: &str) {
    let cases = std::env::var("CCL_SIM_PROP_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(CASES);
    let config = Config {
        cases,
        // A failing case is printed with its reproduction; shrinking would re-run simulations.
        max_shrink_iters: 0,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]));
    if let Err(e) = runner.run(&case(), |c| run_case(&c, label)) {
        panic!("{e}");
    }
}

#[test]
fn random_structures_and_faults_always_complete_a() {
    run_property(1, "a");
}

#[test]
fn random_structures_and_faults_always_complete_b() {
    run_property(2, "b");
}

#[test]
fn generated_structures_are_well_formed() {
    // The generator itself: every truss ends at two nodes, and the text round-trips.
    let mut runner = TestRunner::new_with_rng(
        Config { cases: 64, failure_persistence: None, ..Config::default() },
        TestRng::from_seed(RngAlgorithm::ChaCha, &[3; 32]),
    );
    runner
        .run(&structure(), |s| {
            let text = grs_text(&s);
            let g = ccl_sim::grs::parse(FileId(0), &text).map_err(|d| TestCaseError::fail(d.message.clone()))?;
            prop_assert_eq!((g.rows, g.cols), (s.rows, s.cols));
            for (f, want) in g.floors.iter().zip(&s.floors) {
                let want: std::collections::BTreeSet<Elem> = want.iter().copied().collect();
                prop_assert_eq!(f, &want);
            }
            let map = TestbedMap::rect(s.rows, s.cols);
            prop_assert!(ccl_sim::preconditions::check(&map, &g, Span::new(FileId(0), 0, 0), None).is_ok());
            Ok(())
        })
        .unwrap();
}
