//! Integration tests of `ccl sim` (issues 6 and 7), driving the real binary
//! (`CARGO_BIN_EXE_ccl`) as a user would.
//!
//! Regenerate the golden event log of the default run after an intended change of the
//! protocol or of the timing (then review the diff of tests/sim/default.events.jsonl):
//!
//!     SIM_BLESS=1 cargo test --test sim
//!
//! What is checked, and why it does not depend on exact tick counts (the durations of arm
//! actions change as arm motion planning evolves):
//! - every structure under programs/structures completes with every invariant holding;
//! - bad inputs are refused with a diagnostic (file:line:col where there is one) and exit 65,
//!   before any tile moves; a missing hardware interface is a one-line error;
//! - disturbances on the default 3x3 run (removals, drops, frame loss, restarts, arm faults)
//!   are repaired: the fault ticks are derived from the events of the undisturbed default run
//!   (when a tile became Floor Complete, when it placed or passed something), not hard-coded;
//! - determinism: equal inputs and seed give byte-identical traces and event logs;
//! - the golden event log (the one exact expectation, regenerated with the command above);
//! - the HTML report is self-contained and renders in headless Chromium.
//!
//! In a debug build (`cargo test`) the simulator is slow; `cargo test --release --test sim`
//! runs the same tests several times faster (see docs/simulator.md).

use libtest_mimic::{Arguments, Failed, Trial};
use serde_json::Value;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

type TestResult = Result<(), Failed>;
type Scenario = (&'static str, fn() -> TestResult);

const BIN: &str = env!("CARGO_BIN_EXE_ccl");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const GOLDEN: &str = "tests/sim/default.events.jsonl";
/// Wall-clock limit of one simulator run (a debug build is slow; a hung run must still end).
const RUN_TIMEOUT: Duration = Duration::from_secs(900);
/// Tick limit of the structure runs (several times what any bundled structure needs).
const STRUCTURE_MAX_TICKS: u64 = 200_000;
/// Keys the `--json` object must have (issue 6).
const JSON_KEYS: &[&str] = &[
    "complete",
    "structure_matches_grs",
    "floors",
    "ticks",
    "tiles",
    "placements",
    "passes",
    "repairs",
    "resources_taken",
    "resources_placed",
    "resources_lost",
    "tile_errors",
    "backbone_frames",
    "arm_bus_frames",
];

// ------------------------------------------------------------------------------------------
// Running the binary

/// One finished `ccl` process.
struct Run {
    args: Vec<String>,
    status: i32,
    stdout: String,
    stderr: String,
    secs: f64,
}

impl Run {
    /// The last stdout line as JSON.
    fn json(&self) -> Result<Value, Failed> {
        let last = self.stdout.lines().last().ok_or_else(|| self.fail("stdout is empty, expected a JSON line"))?;
        serde_json::from_str(last).map_err(|e| self.fail(&format!("last stdout line is not JSON ({e}): {last}")))
    }

    fn fail(&self, what: &str) -> Failed {
        let tail: String = self.stderr.lines().take(40).collect::<Vec<_>>().join("\n");
        let out: String = self.stdout.chars().take(3000).collect();
        Failed::from(format!(
            "{what}\n  command: ccl {}\n  exit status: {}\n  stdout: {out}\n  stderr: {tail}",
            self.args.join(" "),
            self.status
        ))
    }
}

fn tmp_dir() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("sim-tests-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("create the test's temporary directory");
        d
    })
    .clone()
}

fn tmp(name: &str) -> PathBuf {
    tmp_dir().join(name)
}

fn write_tmp(name: &str, text: &str) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, text).expect("write a temporary file");
    p
}

/// Runs `ccl ARGS` from the repository root, with a wall-clock limit.
fn ccl(args: &[String]) -> Run {
    let start = Instant::now();
    let mut child = Command::new(BIN)
        .args(args)
        .current_dir(ROOT)
        .env("NO_COLOR", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the ccl binary");
    let mut out = child.stdout.take().expect("stdout");
    let mut err = child.stderr.take().expect("stderr");
    let t_out = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out.read_to_string(&mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait for ccl") {
            break st.code().unwrap_or(-1);
        }
        if start.elapsed() > RUN_TIMEOUT {
            // Only the child this function started, by its handle.
            let _ = child.kill();
            let _ = child.wait();
            break -2;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let run = Run {
        args: args.to_vec(),
        status,
        stdout: t_out.join().unwrap_or_default(),
        stderr: t_err.join().unwrap_or_default(),
        secs: start.elapsed().as_secs_f64(),
    };
    eprintln!("    [{:6.1} s] ccl {}", run.secs, run.args.join(" "));
    run
}

fn strs(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// `ccl sim -q --json ARGS`.
fn sim(args: &[String]) -> Run {
    let mut a = strs(&["sim", "-q", "--json"]);
    a.extend(args.iter().cloned());
    ccl(&a)
}

// ------------------------------------------------------------------------------------------
// Checking results

/// Exit 0, complete, the structure equals the GRS, nothing lost, every invariant, no tile error.
fn assert_success(run: &Run) -> Result<Value, Failed> {
    let j = run.json()?;
    for k in JSON_KEYS {
        if j.get(*k).is_none() {
            return Err(run.fail(&format!("the JSON summary lacks the key {k:?}")));
        }
    }
    let b = |k: &str| j[k].as_bool() == Some(true);
    let n = |k: &str| j[k].as_i64().unwrap_or(i64::MIN);
    let mut bad = Vec::new();
    if run.status != 0 {
        bad.push(format!("exit status {}", run.status));
    }
    for k in ["complete", "structure_matches_grs", "invariants_hold"] {
        if !b(k) {
            bad.push(format!("{k} is {}", j[k]));
        }
    }
    if n("resources_lost") != 0 {
        bad.push(format!("resources_lost = {}", j["resources_lost"]));
    }
    if j["tile_errors"].as_array().is_none_or(|a| !a.is_empty()) {
        bad.push(format!("tile_errors = {}", j["tile_errors"]));
    }
    if j["violations"].as_array().is_some_and(|a| !a.is_empty()) {
        bad.push(format!("violations = {}", j["violations"]));
    }
    if n("floors") != n("floors_total") {
        bad.push(format!("floors {} of {}", j["floors"], j["floors_total"]));
    }
    // Conservation, recomputed from the reported counters.
    let accounted = n("resources_placed") + n("resources_held") + n("resources_dropped") + n("resources_removed");
    if n("resources_taken") != accounted {
        bad.push(format!("resources_taken {} != placed + held + dropped + removed {accounted}", j["resources_taken"]));
    }
    if n("resources_held") != 0 {
        bad.push(format!("resources still held by arms at the end: {}", j["resources_held"]));
    }
    if !bad.is_empty() {
        return Err(run.fail(&format!(
            "the run did not complete cleanly: {} (ending {}, ticks {})",
            bad.join("; "),
            j["ending"],
            j["ticks"]
        )));
    }
    Ok(j)
}

fn check(cond: bool, run: &Run, what: &str) -> TestResult {
    if cond { Ok(()) } else { Err(run.fail(what)) }
}

/// A refused input: exit 65, nothing on stdout, and stderr containing every `needle`.
fn assert_refused(run: &Run, needles: &[&str]) -> TestResult {
    check(run.status == 65, run, "expected exit status 65 (bad input)")?;
    check(run.stdout.trim().is_empty(), run, "expected nothing on stdout (nothing may run)")?;
    for n in needles {
        check(run.stderr.contains(n), run, &format!("expected the diagnostic to contain {n:?}"))?;
    }
    check(!run.stderr.contains("panicked"), run, "the binary panicked")
}

// ------------------------------------------------------------------------------------------
// Event logs

#[derive(Clone, Debug)]
struct Ev {
    tick: u64,
    tile: Option<u64>,
    kind: String,
    detail: String,
}

fn parse_events(text: &str) -> Result<Vec<Ev>, Failed> {
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            let v: Value = serde_json::from_str(l).map_err(|e| format!("event line {}: {e}: {l}", i + 1))?;
            Ok(Ev {
                tick: v["tick"].as_u64().ok_or_else(|| format!("event line {}: no tick", i + 1))?,
                tile: v.get("tile").and_then(Value::as_u64),
                kind: v["kind"].as_str().unwrap_or_default().to_string(),
                detail: v["detail"].as_str().unwrap_or_default().to_string(),
            })
        })
        .collect()
}

fn read_events(path: &Path) -> Result<Vec<Ev>, Failed> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    parse_events(&text)
}

fn first(evs: &[Ev], what: &str, f: impl Fn(&Ev) -> bool) -> Result<u64, Failed> {
    evs.iter().find(|e| f(e)).map(|e| e.tick).ok_or_else(|| Failed::from(format!("no event: {what}")))
}

/// The first tick at which tile `id` showed `job` in the event log.
fn job_tick(evs: &[Ev], id: u64, job: &str) -> Result<u64, Failed> {
    first(evs, &format!("tile {id} job {job}"), |e| e.tile == Some(id) && e.kind == "job" && e.detail == job)
}

/// The jobs tile `id` showed at or after `from`, in order.
fn jobs_after(evs: &[Ev], id: u64, from: u64) -> Vec<String> {
    evs.iter().filter(|e| e.tile == Some(id) && e.kind == "job" && e.tick >= from).map(|e| e.detail.clone()).collect()
}

fn count(evs: &[Ev], kind: &str) -> usize {
    evs.iter().filter(|e| e.kind == kind).count()
}

// ------------------------------------------------------------------------------------------
// The undisturbed default run, shared: golden log, report, and the source of scenario ticks.

struct Baseline {
    run: Run,
    json: Value,
    events_text: String,
    events: Vec<Ev>,
    report: PathBuf,
}

fn baseline() -> Result<&'static Baseline, Failed> {
    static B: OnceLock<Result<Baseline, String>> = OnceLock::new();
    let b = B.get_or_init(|| {
        let ev = tmp("default.events.jsonl");
        let report = tmp("default.report.html");
        let run = sim(&strs(&["--events", ev.to_str().unwrap(), "--report", report.to_str().unwrap()]));
        let json = assert_success(&run).map_err(|f| format!("the default run failed: {f:?}"))?;
        let events_text = std::fs::read_to_string(&ev).map_err(|e| format!("no event log: {e}"))?;
        let events = parse_events(&events_text).map_err(|f| format!("{f:?}"))?;
        Ok(Baseline { run, json, events_text, events, report })
    });
    b.as_ref().map_err(|s| Failed::from(s.clone()))
}

/// A tick limit for a disturbed default run: generous, but a stuck run still ends.
fn scenario_max_ticks(b: &Baseline) -> String {
    (2 * b.json["ticks"].as_u64().unwrap_or(20_000) + 2_000).to_string()
}

/// Runs the default structure with `faults` (and extra args) and checks it completes.
fn scenario(faults: &[String], extra: &[&str]) -> Result<(Run, Value, Vec<Ev>), Failed> {
    let b = baseline()?;
    let name = format!("scenario-{}.events.jsonl", fxhash(&faults.join(" ")));
    let ev = tmp(&name);
    let mut args = vec!["--max-ticks".to_string(), scenario_max_ticks(b), "--events".into(), ev.display().to_string()];
    for f in faults {
        args.push("--fault".into());
        args.push(f.clone());
    }
    args.extend(strs(extra));
    let run = sim(&args);
    let j = assert_success(&run)?;
    let evs = read_events(&ev)?;
    Ok((run, j, evs))
}

fn fxhash(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3))
}

// Tile ids on the 3x3 default testbed: id = 3 * row + col; column 0 is tiles 0, 3, 6 (6 is
// the front tile, with the feeder).

// ------------------------------------------------------------------------------------------
// Tests: structures

fn structure_test(name: &'static str) -> TestResult {
    let mut args = vec!["--max-ticks".to_string(), STRUCTURE_MAX_TICKS.to_string()];
    args.push("--structure".into());
    args.push(format!("programs/structures/{name}.grs"));
    if name == "notch" {
        args.push("--map".into());
        args.push("programs/structures/notch.map".into());
    }
    let run = sim(&args);
    let j = assert_success(&run)?;
    check(run.stdout.lines().count() == 1, &run, "with -q the JSON line is the only stdout")?;
    check(j["placements"].as_u64().unwrap_or(0) > 0, &run, "nothing was placed")?;
    check(j["repairs"].as_u64() == Some(0), &run, "an undisturbed run repaired something")?;
    check(j["resources_taken"] == j["resources_placed"], &run, "taken != placed in an undisturbed run")?;
    Ok(())
}

fn default_structure() -> TestResult {
    let b = baseline()?;
    check(b.json["tiles"].as_u64() == Some(9), &b.run, "the default testbed has 9 tiles")?;
    check(b.json["floors"].as_u64() == Some(2), &b.run, "the default structure has 2 floors")?;
    check(b.json["repairs"].as_u64() == Some(0), &b.run, "an undisturbed run repaired something")?;
    check(b.json["backbone_frames"].as_u64().unwrap_or(0) > 0, &b.run, "no backbone frames")?;
    check(b.json["arm_bus_frames"].as_u64().unwrap_or(0) > 0, &b.run, "no arm bus frames")?;
    let buses = b.json["buses"].as_array().cloned().unwrap_or_default();
    check(buses.len() == 10, &b.run, "expected 10 buses (backbone and arm0..arm8)")?;
    check(buses[0]["bus"] == "backbone" && buses[0]["lost"] == 0, &b.run, "backbone first, nothing lost")?;
    // Every tile ends Complete.
    for id in 0..9 {
        job_tick(&b.events, id, "C*")?;
    }
    Ok(())
}

/// Without -q: the final table, and the JSON object still the last stdout line.
fn table_and_json() -> TestResult {
    let run = ccl(&strs(&["sim", "--json", "--structure", "programs/structures/single.grs"]));
    assert_success(&run)?;
    for needle in ["Structure complete.", "placements", "backbone frames", "arm bus frames", "invariants", "all hold"] {
        check(run.stdout.contains(needle), &run, &format!("the table lacks {needle:?}"))?;
    }
    Ok(())
}

fn unattainable() -> TestResult {
    let ev = tmp("unattainable.events.jsonl");
    let run = sim(&strs(&["--structure", "programs/structures/unattainable.grs", "--events", ev.to_str().unwrap()]));
    assert_refused(&run, &["precondition 2", "does not end at a node", "programs/structures/unattainable.grs:5:9"])?;
    check(!ev.exists(), &run, "an event log was written: something ran")
}

// ------------------------------------------------------------------------------------------
// Tests: bad input

struct Bad {
    name: &'static str,
    /// A structure text written to NAME.grs, or None for the default structure.
    grs: Option<&'static str>,
    /// A map text written to NAME.map.
    map: Option<&'static str>,
    /// Extra arguments.
    args: &'static [&'static str],
    /// What the diagnostic must contain; `@` stands for the structure file written, `%` for
    /// the map file.
    needles: &'static [&'static str],
}

const BAD: &[Bad] = &[
    Bad {
        name: "unknown_character",
        grs: Some("testbed 1x1\nfloor\no-o-o\n| x |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["unknown character 'x'", "@:4:3"],
    },
    Bad {
        name: "node_off_lattice",
        grs: Some("testbed 1x1\nfloor\no-oo-\n|   |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["a node must be at a lattice point", "@:3:4"],
    },
    Bad {
        name: "htruss_without_end_node",
        grs: Some("testbed 1x1\nfloor\no-o-.\n|   |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["precondition 2", "horizontal truss htruss(1,0)", "does not end at a node at (2,0)", "@:3:4"],
    },
    Bad {
        name: "vtruss_without_end_node",
        grs: Some("testbed 1x1\nfloor\no-o-o\n|   |\n. o-o\n"),
        map: None,
        args: &[],
        needles: &["precondition 2", "vertical truss vtruss(0,0)", "does not end at a node at (0,1)", "@:4:1"],
    },
    Bad {
        name: "too_few_lines",
        grs: Some("testbed 2x1\nfloor\no-o-o\n|   |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["floor 1 has 3 drawing lines; a 2x1 testbed needs 5", "@:5:"],
    },
    Bad {
        name: "too_many_lines",
        grs: Some("testbed 1x1\nfloor\no-o-o\n|   |\no-o-o\n|   |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["expected `floor`", "@:6:1"],
    },
    Bad {
        name: "too_wide",
        grs: Some("testbed 1x1\nfloor\no-o-o-o\n|   |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["7 characters wide", "allows 5", "@:3:6"],
    },
    Bad {
        name: "missing_testbed_line",
        grs: Some("# no header\nfloor\no-o-o\n|   |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["expected `testbed ROWSxCOLS`", "@:2:1"],
    },
    Bad { name: "empty_structure", grs: Some(""), map: None, args: &[], needles: &["missing `testbed ROWSxCOLS`"] },
    Bad {
        name: "no_floors",
        grs: Some("testbed 1x1\n"),
        map: None,
        args: &[],
        needles: &["the structure has no floors"],
    },
    Bad {
        name: "bad_testbed_line",
        grs: Some("testbed 0x2\nfloor\n"),
        map: None,
        args: &[],
        needles: &["testbed size 0x2 has no tiles", "@:1:9"],
    },
    Bad {
        name: "testbed_mismatch",
        grs: None,
        map: None,
        args: &["--testbed", "2x2"],
        needles: &["drawn for a 3x3 testbed, but the testbed is 2x2", "programs/structures/default.grs:3:1"],
    },
    Bad {
        name: "map_mismatch",
        grs: Some("testbed 1x1\nfloor\no-o-o\n|   |\no-o-o\n"),
        map: Some("##\n##\n"),
        args: &[],
        needles: &["drawn for a 1x1 testbed, but the testbed is 2x2"],
    },
    Bad {
        name: "map_unknown_character",
        grs: Some("testbed 1x1\nfloor\no-o-o\n|   |\no-o-o\n"),
        map: Some("#x\n"),
        args: &[],
        needles: &["unknown character 'x' in a testbed map", "%:1:2"],
    },
    Bad {
        name: "map_empty",
        grs: Some("testbed 1x1\nfloor\no-o-o\n|   |\no-o-o\n"),
        map: Some(""),
        args: &[],
        needles: &["the testbed map has no tiles", "%:1:1"],
    },
    Bad {
        name: "map_without_tiles",
        grs: Some("testbed 1x1\nfloor\no-o-o\n|   |\no-o-o\n"),
        map: Some("; only dots\n..\n"),
        args: &[],
        needles: &["the testbed map has no tiles"],
    },
    Bad {
        name: "map_hole_in_column",
        grs: Some("testbed 3x1\nfloor\no-o-o\n|   |\no-o-o\n|   |\no-o-o\n|   |\no-o-o\n"),
        map: Some("#\n.\n#\n"),
        args: &[],
        needles: &["precondition 1", "tile (1,0) is missing", "%:1:1"],
    },
    Bad {
        name: "map_column_off_entry_face",
        grs: Some("testbed 2x2\nfloor\no-o-o . .\n|   |\no-o-o . .\n. . . . .\n. . . . .\n"),
        map: Some("##\n#.\n"),
        args: &[],
        needles: &["precondition 1", "column 1 does not reach the entry face"],
    },
    Bad {
        name: "element_over_missing_tile",
        grs: Some("testbed 2x2\nfloor\no-o-o-o-o\n|   |   |\no-o-o-o-o\n|       |\no-o-o-o-o\n"),
        map: Some(".#\n##\n"),
        args: &[],
        needles: &["precondition 2", "node(0,0) on floor 1 is not over any tile", "@:3:1"],
    },
];

fn bad_input(case: &'static Bad) -> TestResult {
    let mut args = Vec::new();
    let (mut grs, mut map) = (String::new(), String::new());
    if let Some(g) = case.grs {
        grs = write_tmp(&format!("{}.grs", case.name), g).display().to_string();
        args.extend(["--structure".to_string(), grs.clone()]);
    }
    if let Some(m) = case.map {
        map = write_tmp(&format!("{}.map", case.name), m).display().to_string();
        args.extend(["--map".to_string(), map.clone()]);
    }
    args.extend(strs(case.args));
    let run = sim(&args);
    let needles: Vec<String> = case.needles.iter().map(|n| n.replace('@', &grs).replace('%', &map)).collect();
    let refs: Vec<&str> = needles.iter().map(String::as_str).collect();
    assert_refused(&run, &refs)
}

/// Bad command-line values: (name, args, what stderr must contain).
const BAD_ARGS: &[(&str, &[&str], &[&str])] = &[
    ("testbed_not_rxc", &["--testbed", "3by3"], &["--testbed", "'3by3' is not ROWSxCOLS"]),
    ("testbed_zero", &["--testbed", "0x3"], &["--testbed", "no tiles"]),
    ("testbed_not_number", &["--testbed", "axb"], &["--testbed", "rows 'a' is not a number"]),
    ("testbed_too_big", &["--testbed", "30x30"], &["--testbed", "more than 511 tiles"]),
    ("fault_unknown_kind", &["--fault", "explode:1"], &["--fault", "unknown kind 'explode'"]),
    ("fault_wrong_fields", &["--fault", "restart:5"], &["--fault", "wrong number of fields"]),
    ("fault_bad_tick", &["--fault", "drop:x:1,1:A"], &["--fault", "tick 'x' is not a number"]),
    ("fault_bad_tile", &["--fault", "remove:10:1:1"], &["--fault", "tile '1' is not R,C"]),
    ("fault_bad_position", &["--fault", "remove:10:1,1:14"], &["--fault", "cradle position 14 is not 1..13"]),
    ("fault_bad_arm", &["--fault", "arm:10:0,0:D:5"], &["--fault", "arm 'D' is not A, B or C"]),
    ("fault_bad_duration", &["--fault", "arm:10:0,0:A:long"], &["--fault", "duration 'long' is not a number"]),
    ("fault_bad_rate", &["--fault", "frame-loss:2"], &["--fault", "rate 2 is not between 0 and 1"]),
    ("fault_rate_not_number", &["--fault", "frame-loss:lots"], &["--fault", "rate 'lots' is not a number"]),
    ("fault_no_such_tile", &["--fault", "restart:5:7,7"], &["no tile (7,7)"]),
    ("hil_no_colon", &["--hil", "1,1"], &["--hil", "expected R,C:arm=URI"]),
    ("hil_bad_row", &["--hil", "x,1:arm=socketcan://can0"], &["--hil", "row 'x' is not a number"]),
    ("hil_bad_inputs", &["--hil", "1,1:inputs=usb:1"], &["--hil", "must be phidget:SERIAL"]),
    ("hil_bad_serial", &["--hil", "1,1:inputs=phidget:abc"], &["--hil", "serial 'abc' is not a number"]),
    ("hil_unknown_part", &["--hil", "1,1:foo=bar"], &["--hil", "unknown part 'foo=bar'"]),
    ("hil_nothing", &["--hil", "1,1:"], &["--hil", "nothing to map"]),
    ("hil_no_such_tile", &["--hil", "9,9:arm=socketcan://can0"], &["no tile (9,9)"]),
    ("missing_structure", &["--structure", "no/such/file.grs"], &["cannot read 'no/such/file.grs'"]),
    ("missing_map", &["--map", "no/such/file.map"], &["cannot read 'no/such/file.map'"]),
    ("missing_program", &["--program", "no/such/tile.ccl"], &["--program", "'no/such/tile.ccl'"]),
];

fn bad_arg(args: &'static [&'static str], needles: &'static [&'static str]) -> TestResult {
    let run = sim(&strs(args));
    assert_refused(&run, needles)?;
    check(run.stderr.lines().count() == 1, &run, "expected a one-line error")
}

/// A hardware tile whose CAN interface does not exist: one clear line naming it, before the
/// run starts (no progress, no table, no JSON, no event log).
fn hil_missing_interface() -> TestResult {
    let ev = tmp("hil.events.jsonl");
    let run =
        ccl(&strs(&["sim", "--json", "--events", ev.to_str().unwrap(), "--hil", "1,1:arm=socketcan://nosuchcan0"]));
    check(run.status != 0, &run, "expected a non-zero exit status")?;
    check(run.stdout.trim().is_empty(), &run, "expected nothing on stdout")?;
    check(run.stderr.trim().lines().count() == 1, &run, "expected exactly one line on stderr")?;
    check(run.stderr.contains("nosuchcan0"), &run, "the error must name the interface")?;
    check(run.stderr.contains("(1,1)"), &run, "the error must name the tile")?;
    check(!ev.exists(), &run, "an event log was written: the run started")
}

// ------------------------------------------------------------------------------------------
// Tests: disturbances on the default 3x3 run. Fault ticks come from the undisturbed run.

fn repairs_at_least(run: &Run, j: &Value, n: u64) -> TestResult {
    check(j["repairs"].as_u64().unwrap_or(0) >= n, run, &format!("expected at least {n} repairs"))
}

fn removed_exactly(run: &Run, j: &Value, n: u64) -> TestResult {
    check(j["resources_removed"].as_u64() == Some(n), run, &format!("expected {n} resources removed"))
}

/// A node removed from the back-left tile after it became Floor Complete, while tile (1,0)
/// builds: tile 0 becomes Repairer, the tiles in front of it Emergency Passers.
fn remove_from_fc_tile() -> TestResult {
    let b = baseline()?;
    let t0 = job_tick(&b.events, 0, "FC")?;
    let t3 = job_tick(&b.events, 3, "FC")?;
    let at = t0 + (t3 - t0) / 4;
    let (run, j, evs) = scenario(&[format!("remove:{at}:0,0:1")], &[])?;
    removed_exactly(&run, &j, 1)?;
    repairs_at_least(&run, &j, 1)?;
    let removed = first(&evs, "fault_remove", |e| e.kind == "fault_remove")?;
    check(jobs_after(&evs, 0, removed).iter().any(|s| s == "R"), &run, "tile 0 never became Repairer")?;
    for id in [3, 6] {
        check(jobs_after(&evs, id, removed).iter().any(|s| s == "EP"), &run, &format!("tile {id} never became EP"))?;
    }
    Ok(())
}

/// Two trusses removed in column 0 while its front tile builds: first from tile (1,0), then,
/// during that repair, from tile (0,0), whose repair takes precedence (tile 3 turns EP).
fn two_removals_in_one_column() -> TestResult {
    let b = baseline()?;
    let t3 = job_tick(&b.events, 3, "FC")?;
    let t6 = job_tick(&b.events, 6, "FC")?;
    let a = t3 + ((t6 - t3) / 10).max(1);
    let c = a + ((t6 - t3) / 20).max(1);
    let (run, j, evs) = scenario(&[format!("remove:{a}:1,0:10"), format!("remove:{c}:0,0:2")], &[])?;
    removed_exactly(&run, &j, 2)?;
    repairs_at_least(&run, &j, 2)?;
    let first_removal = first(&evs, "fault_remove", |e| e.kind == "fault_remove")?;
    let jobs3 = jobs_after(&evs, 3, first_removal);
    check(jobs3.iter().any(|s| s == "R"), &run, "tile 3 never became Repairer")?;
    check(jobs3.iter().any(|s| s == "EP"), &run, "tile 3 never became EP for tile 0's repair")?;
    check(jobs_after(&evs, 0, first_removal).iter().any(|s| s == "R"), &run, "tile 0 never became Repairer")?;
    Ok(())
}

/// A truss removed from the Builder (0,0) before it finished: repaired once it is FC.
fn removal_during_building() -> TestResult {
    let b = baseline()?;
    let p2 = first(&b.events, "tile 0 places position 2", |e| {
        e.tile == Some(0) && e.kind == "place" && e.detail.split(' ').nth(1) == Some("2")
    })?;
    let t0 = job_tick(&b.events, 0, "FC")?;
    let at = p2 + ((t0 - p2) / 2).max(1);
    let (run, j, evs) = scenario(&[format!("remove:{at}:0,0:2")], &[])?;
    removed_exactly(&run, &j, 1)?;
    repairs_at_least(&run, &j, 1)?;
    let removed = first(&evs, "fault_remove", |e| e.kind == "fault_remove")?;
    let fc = job_tick(&evs, 0, "FC")?;
    check(removed < fc, &run, &format!("the removal (tick {removed}) was not during building (FC at {fc})"))
}

/// A resource dropped by a Passer's arm on its way: the front tile takes another.
fn dropped_resource() -> TestResult {
    let b = baseline()?;
    let at = first(&b.events, "tile 6 passes A to 3", |e| {
        e.tile == Some(6) && e.kind == "pass" && e.detail.starts_with("A to 3")
    })?;
    let (run, j, evs) = scenario(&[format!("drop:{at}:1,0:A")], &[])?;
    check(j["resources_dropped"].as_u64() == Some(1), &run, "expected exactly one resource dropped")?;
    check(count(&evs, "fault_drop") == 1, &run, "expected one fault_drop event")?;
    check(
        j["resources_taken"].as_u64() == j["resources_placed"].as_u64().map(|p| p + 1),
        &run,
        "expected one resource taken more than placed (the dropped one)",
    )
}

/// 2% of the backbone frames lost: the periodic status messages carry the protocol through.
fn frame_loss() -> TestResult {
    let (run, j, _) = scenario(&["frame-loss:0.02".into()], &["--seed", "7"])?;
    let lost = j["buses"][0]["lost"].as_u64().unwrap_or(0);
    check(j["buses"][0]["bus"] == "backbone", &run, "buses[0] is not the backbone")?;
    check(lost > 0, &run, "frame loss 2% lost no frame")?;
    let frames = j["backbone_frames"].as_u64().unwrap_or(1);
    check(lost * 10 < frames, &run, &format!("lost {lost} of {frames} frames: far more than 2%"))
}

/// The runtime of the Builder (1,0) restarts in the middle of its work.
fn restart_builder() -> TestResult {
    let b = baseline()?;
    let s = job_tick(&b.events, 3, "B")?;
    let e = job_tick(&b.events, 3, "FC")?;
    let (run, _, evs) = scenario(&[format!("restart:{}:1,0", (s + e) / 2)], &[])?;
    check(count(&evs, "fault_restart") == 1, &run, "expected one fault_restart event")
}

/// The runtime of a front tile (2,1) restarts while it feeds its column's Builder (1,1): it
/// must get its books (what it had taken) back from the tile behind.
fn restart_front_tile() -> TestResult {
    let b = baseline()?;
    let s = job_tick(&b.events, 4, "B")?;
    let e = job_tick(&b.events, 4, "FC")?;
    let (run, _, evs) = scenario(&[format!("restart:{}:2,1", (s + e) / 2)], &[])?;
    check(count(&evs, "fault_restart") == 1, &run, "expected one fault_restart event")
}

/// Restarts of a Floor Complete back tile (0,2) while its column builds, and of tile (1,1)
/// while the elevators lift: each must recover its role from its sensors and the bus.
fn restart_fc_tile_and_during_lift() -> TestResult {
    let b = baseline()?;
    let t2 = job_tick(&b.events, 2, "FC")?;
    let t5 = job_tick(&b.events, 5, "FC")?;
    let lift = first(&b.events, "lift", |e| e.kind == "lift")?;
    let lifted = first(&b.events, "lifted", |e| e.kind == "lifted")?;
    let (run, _, evs) =
        scenario(&[format!("restart:{}:0,2", (t2 + t5) / 2), format!("restart:{}:1,1", (lift + lifted) / 2)], &[])?;
    check(count(&evs, "fault_restart") == 2, &run, "expected two fault_restart events")
}

/// Arm faults: the front tile's arm during a take, the Builder's arm during a placement, and
/// a receiving arm during a pass (abandoned on both sides).
fn arm_faults() -> TestResult {
    let b = baseline()?;
    let take = first(&b.events, "tile 6 takes with A", |e| {
        e.tile == Some(6) && e.kind == "take" && e.detail.starts_with("A ")
    })?;
    let place = first(&b.events, "tile 0 places with C", |e| {
        e.tile == Some(0) && e.kind == "place" && e.detail.starts_with("C ")
    })?;
    let pass = first(&b.events, "tile 6 passes B to 3", |e| {
        e.tile == Some(6) && e.kind == "pass" && e.detail.starts_with("B to 3")
    })?;
    let (run, _, evs) = scenario(
        &[
            format!("arm:{}:2,0:A:300", take.saturating_sub(5)),
            format!("arm:{}:0,0:C:250", place.saturating_sub(5)),
            format!("arm:{}:1,0:B:200", pass.saturating_sub(5)),
        ],
        &[],
    )?;
    check(count(&evs, "fault_arm") == 3, &run, "expected three fault_arm events")?;
    check(count(&evs, "arm_recovered") == 3, &run, "expected three arm_recovered events")
}

// ------------------------------------------------------------------------------------------
// Tests: determinism, golden log, report

/// Two runs with equal inputs and seed (frame loss and other faults included) write the same
/// bytes; another seed loses other frames, so its trace differs. On the 2x4 wall (8 tiles,
/// every code path of the default run, a fraction of its time).
fn determinism() -> TestResult {
    let go = |tag: &str, seed: &str| -> Result<(Run, Vec<u8>, Vec<u8>), Failed> {
        let tr = tmp(&format!("det-{tag}.log"));
        let ev = tmp(&format!("det-{tag}.events.jsonl"));
        let run = sim(&strs(&[
            "--structure",
            "programs/structures/wall.grs",
            "--max-ticks",
            "100000",
            "--seed",
            seed,
            "--fault",
            "frame-loss:0.03",
            "--fault",
            // Late, after tile (0,1) placed it (a removal that fires right after a
            // placement can go unseen: see programs/README.md, known limitations).
            "remove:4000:0,1:2",
            "--fault",
            "arm:700:1,2:B:120",
            "--trace",
            tr.to_str().unwrap(),
            "--events",
            ev.to_str().unwrap(),
        ]));
        let t = std::fs::read(&tr).map_err(|e| run.fail(&format!("no trace: {e}")))?;
        let e = std::fs::read(&ev).map_err(|e| run.fail(&format!("no event log: {e}")))?;
        Ok((run, t, e))
    };
    let (a, ta, ea) = go("a", "11")?;
    assert_success(&a)?;
    let (b, tb, eb) = go("b", "11")?;
    check(a.status == b.status, &b, "equal runs ended differently")?;
    check(!ta.is_empty(), &a, "the trace is empty")?;
    check(ta == tb, &b, &format!("traces differ ({} and {} bytes)", ta.len(), tb.len()))?;
    check(ea == eb, &b, "event logs differ")?;
    check(a.stdout == b.stdout, &b, "the JSON summaries differ")?;
    // candump log format, one interface per bus: backbone and arm<ID>.
    let text = String::from_utf8_lossy(&ta);
    let first_line = text.lines().next().unwrap_or_default();
    check(
        first_line.starts_with('(') && first_line.contains(") ") && first_line.contains('#'),
        &a,
        &format!("not a candump log line: {first_line}"),
    )?;
    check(text.lines().any(|l| l.contains(") backbone ")), &a, "no backbone frame in the trace")?;
    check(text.lines().any(|l| l.contains(") arm0 ")), &a, "no arm0 frame in the trace")?;
    check(text.lines().any(|l| l.contains(") arm7 ")), &a, "no arm7 frame in the trace")?;
    let (c, tc, _) = go("c", "12")?;
    check(tc != ta, &c, "a different seed with frame loss gave the same trace")?;
    Ok(())
}

fn golden_events() -> TestResult {
    let b = baseline()?;
    let path = Path::new(ROOT).join(GOLDEN);
    if std::env::var_os("SIM_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).map_err(|e| e.to_string())?;
        std::fs::write(&path, &b.events_text).map_err(|e| e.to_string())?;
        eprintln!("    blessed {GOLDEN} ({} events)", b.events.len());
        return Ok(());
    }
    let want = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {GOLDEN} ({e}); create it with `SIM_BLESS=1 cargo test --test sim`"))?;
    if want == b.events_text {
        return Ok(());
    }
    let (w, g): (Vec<&str>, Vec<&str>) = (want.lines().collect(), b.events_text.lines().collect());
    let i = w.iter().zip(&g).position(|(a, b)| a != b).unwrap_or(w.len().min(g.len()));
    let ctx = |v: &[&str]| v.iter().skip(i.saturating_sub(2)).take(6).cloned().collect::<Vec<_>>().join("\n    ");
    Err(format!(
        "the event log of `ccl sim` differs from {GOLDEN} ({} lines expected, {} got), first at line {}:\n  expected:\n    {}\n  got:\n    {}\nIf the change is intended: SIM_BLESS=1 cargo test --test sim, and review the diff.",
        w.len(),
        g.len(),
        i + 1,
        ctx(&w),
        ctx(&g)
    )
    .into())
}

fn chromium() -> Option<PathBuf> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"].iter().map(PathBuf::from).find(|p| p.exists())
}

fn report_html() -> TestResult {
    let b = baseline()?;
    let html = std::fs::read_to_string(&b.report).map_err(|e| format!("no report: {e}"))?;
    let floors = b.json["floors_total"].as_u64().unwrap_or(0) as usize;
    check(html.starts_with("<!DOCTYPE html>"), &b.run, "not an HTML document")?;
    // Self-contained: nothing is fetched. The only URL allowed is the SVG namespace name.
    let stripped = html.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    for bad in ["http://", "https://", "<script src", "<link", "src=\"", "url(", "@import"] {
        check(!stripped.contains(bad), &b.run, &format!("the report refers to something external: {bad:?}"))?;
    }
    let svgs = html.matches("<svg").count();
    check(
        svgs == floors + 1,
        &b.run,
        &format!("expected {} <svg> (a floor each and the timeline), found {svgs}", floors + 1),
    )?;
    for f in 1..=floors {
        check(html.contains(&format!("aria-label=\"floor {f}\"")), &b.run, &format!("no drawing of floor {f}"))?;
        check(html.contains(&format!("floor {f} (lifted)")), &b.run, &format!("floor {f} is not shown lifted"))?;
    }
    check(html.contains("Tile jobs over time"), &b.run, "no timeline")?;
    for id in 0..9 {
        check(html.contains(&format!(">tile {id}</text>")), &b.run, &format!("no timeline row for tile {id}"))?;
    }
    check(html.contains("<title>C* from tick"), &b.run, "the timeline shows no C* segment")?;
    check(html.matches("<circle").count() > 20, &b.run, "the floor drawings have no nodes")?;
    check(html.contains("structure complete"), &b.run, "the report does not say the structure is complete")?;

    let Some(chrome) = chromium() else {
        if std::env::var("CCL_CI").as_deref() == Ok("1") {
            return Err("Chromium is missing (apt-get install chromium) and CCL_CI=1".into());
        }
        eprintln!("    note: Chromium not found; the screenshot of the report was skipped");
        return Ok(());
    };
    let png = tmp("report.png");
    let profile = tmp("chromium-profile");
    let _ = std::fs::remove_file(&png);
    let url = format!("file://{}", b.report.canonicalize().map_err(|e| e.to_string())?.display());
    let args = vec![
        "--headless".to_string(),
        "--no-sandbox".into(),
        "--disable-gpu".into(),
        "--disable-background-networking".into(),
        "--disable-component-update".into(),
        "--disable-sync".into(),
        "--no-first-run".into(),
        format!("--user-data-dir={}", profile.display()),
        format!("--screenshot={}", png.display()),
        "--window-size=1200,900".into(),
        url,
    ];
    let start = Instant::now();
    let mut child = Command::new(&chrome)
        .args(&args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", chrome.display()))?;
    loop {
        if child.try_wait().map_err(|e| e.to_string())?.is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            return Err("Chromium did not finish the screenshot within 120 s".into());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    eprintln!("    [{:6.1} s] chromium --screenshot", start.elapsed().as_secs_f64());
    let bytes = std::fs::read(&png).map_err(|e| format!("Chromium wrote no screenshot: {e}"))?;
    check_png(&bytes, 1200, 900)
}

/// A PNG of the given size that is not blank: the signature, the IHDR size, and a size in
/// bytes that a single-colour image of that size never reaches (it compresses to ~4 KB).
fn check_png(bytes: &[u8], w: u32, h: u32) -> TestResult {
    if bytes.len() < 33 || &bytes[..8] != b"\x89PNG\r\n\x1a\n" || &bytes[12..16] != b"IHDR" {
        return Err("the screenshot is not a PNG".into());
    }
    let dim = |o: usize| u32::from_be_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let (pw, ph) = (dim(16), dim(20));
    if (pw, ph) != (w, h) {
        return Err(format!("the screenshot is {pw}x{ph}, expected {w}x{h}").into());
    }
    if bytes.len() < 20_000 {
        return Err(format!("the screenshot is only {} bytes: the page looks blank", bytes.len()).into());
    }
    Ok(())
}

// ------------------------------------------------------------------------------------------

fn main() {
    let args = Arguments::from_args();
    let mut trials = Vec::new();
    // Longest first, so that two test threads finish together.
    for name in ["plaza", "tower"] {
        trials.push(Trial::test(format!("structures::{name}"), move || structure_test(name)));
    }
    trials.push(Trial::test("structures::default", default_structure));
    trials.push(Trial::test("golden::default_events", golden_events));
    trials.push(Trial::test("report::html_and_screenshot", report_html));
    let scenarios: &[Scenario] = &[
        ("disturbance::remove_from_fc_tile", remove_from_fc_tile),
        ("disturbance::two_removals_in_one_column", two_removals_in_one_column),
        ("disturbance::removal_during_building", removal_during_building),
        ("disturbance::dropped_resource", dropped_resource),
        ("disturbance::frame_loss_2_percent", frame_loss),
        ("disturbance::restart_builder", restart_builder),
        ("disturbance::restart_front_tile", restart_front_tile),
        ("disturbance::restart_fc_tile_and_during_lift", restart_fc_tile_and_during_lift),
        ("disturbance::arm_faults", arm_faults),
    ];
    for (name, f) in scenarios {
        let f = *f;
        trials.push(Trial::test(*name, f));
    }
    trials.push(Trial::test("determinism::trace_and_events", determinism));
    for name in ["column", "wall", "notch", "beam", "single"] {
        trials.push(Trial::test(format!("structures::{name}"), move || structure_test(name)));
    }
    trials.push(Trial::test("structures::table_and_json", table_and_json));
    trials.push(Trial::test("bad_input::unattainable", unattainable));
    for case in BAD {
        trials.push(Trial::test(format!("bad_input::{}", case.name), move || bad_input(case)));
    }
    for (name, a, needles) in BAD_ARGS {
        let (a, needles) = (*a, *needles);
        trials.push(Trial::test(format!("bad_input::{name}"), move || bad_arg(a, needles)));
    }
    trials.push(Trial::test("bad_input::hil_missing_interface", hil_missing_interface));
    if chromium().is_none() && std::env::var("CCL_CI").as_deref() != Ok("1") {
        eprintln!("note: Chromium not found: report::html_and_screenshot checks the HTML only");
    }
    let conclusion = libtest_mimic::run(&args, trials);
    let _ = std::fs::remove_dir_all(tmp_dir());
    conclusion.exit();
}
