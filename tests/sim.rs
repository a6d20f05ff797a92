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

#[path = "sim/bad_input.rs"]
mod bad_input;
#[path = "sim/disturbance.rs"]
mod disturbance;
#[path = "sim/endings.rs"]
mod endings;
#[path = "sim/outputs.rs"]
mod outputs;

use bad_input::*;
use disturbance::*;
use endings::*;
use outputs::*;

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
    let accounted = n("resources_placed")
        + n("resources_held")
        + n("resources_dropped")
        + n("resources_removed")
        + n("resources_returned");
    if n("resources_taken") != accounted {
        bad.push(format!(
            "resources_taken {} != placed + held + dropped + removed + returned {accounted}",
            j["resources_taken"]
        ));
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
    trace: PathBuf,
}

fn baseline() -> Result<&'static Baseline, Failed> {
    static B: OnceLock<Result<Baseline, String>> = OnceLock::new();
    let b = B.get_or_init(|| {
        let ev = tmp("default.events.jsonl");
        let report = tmp("default.report.html");
        let trace = tmp("default.trace.log");
        let run = sim(&strs(&[
            "--events",
            ev.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
            "--trace",
            trace.to_str().unwrap(),
        ]));
        let json = assert_success(&run).map_err(|f| format!("the default run failed: {f:?}"))?;
        let events_text = std::fs::read_to_string(&ev).map_err(|e| format!("no event log: {e}"))?;
        let events = parse_events(&events_text).map_err(|f| format!("{f:?}"))?;
        Ok(Baseline { run, json, events_text, events, report, trace })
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

/// A backbone split into segments (`--segment-nodes 4` on 3x3: a column of 3 tiles and its
/// gateway per segment, a trunk joining the gateways), under frame loss: the run completes, the
/// gateways forwarded in both directions, every bus stayed at or below 50% peak load, and the
/// table lists the segments.
fn segments_and_gateways() -> TestResult {
    let run = ccl(&strs(&["sim", "--json", "--segment-nodes", "4", "--fault", "frame-loss:0.1", "--seed", "5"]));
    let j = assert_success(&run)?;
    let segs = j["segments"].as_array().cloned().unwrap_or_default();
    let names: Vec<&str> = segs.iter().filter_map(|s| s["bus"].as_str()).collect();
    check(names == ["backbone0", "backbone1", "backbone2", "trunk"], &run, &format!("segments {names:?}"))?;
    check(segs.iter().take(3).all(|s| s["tiles"] == 3), &run, "a segment does not hold one column of 3 tiles")?;
    for s in &segs {
        let peak = s["peak_load"].as_f64().unwrap_or(1.0);
        check(peak > 0.0 && peak <= 0.5, &run, &format!("{} peaked at {peak}", s["bus"]))?;
    }
    let gws = j["gateways"].as_array().cloned().unwrap_or_default();
    check(gws.len() == 3, &run, "not one gateway per segment")?;
    for g in &gws {
        let n = |k: &str| g[k].as_u64().unwrap_or(0);
        check(n("to_trunk") > 0 && n("from_trunk") > 0, &run, &format!("a gateway forwarded nothing: {g}"))?;
        check(n("dropped") == 0, &run, &format!("a gateway dropped frames: {g}"))?;
    }
    check(j["buses"][0]["bus"] == "backbone", &run, "buses[0] is not the backbone")?;
    for needle in ["backbone0", "trunk", "gateways"] {
        check(run.stdout.contains(needle), &run, &format!("the table lacks {needle:?}"))?;
    }
    let bad = ccl(&strs(&["sim", "-q", "--segment-nodes", "1"]));
    assert_refused(&bad, &["--segment-nodes 1", "at least 2 nodes"])
}

/// A GRS text for a `rows` x `cols` testbed with nodes only, each floor listing its nodes as
/// (node row, node column) in the GRS grid (2 * cols + 1 node columns): small structures on
/// big testbeds, whose runs are mostly the protocol's traffic.
fn sparse_structure(rows: usize, cols: usize, floors: &[&[(usize, usize)]]) -> String {
    let mut out = format!("# nodes only, generated by tests/sim.rs\ntestbed {rows}x{cols}\n");
    for nodes in floors {
        out.push_str("floor\n");
        for line in 0..=2 * rows {
            if line % 2 == 0 {
                let row: Vec<&str> =
                    (0..=2 * cols).map(|x| if nodes.contains(&(line / 2, x)) { "o" } else { "." }).collect();
                out.push_str(&row.join(" "));
            }
            out.push('\n');
        }
    }
    out
}

/// A testbed with columns of 20 tiles, 10 columns wide (so `ME % 10` is the column) and split
/// into segments of whole columns: a new floor, which every tile takes in the same tick, sends
/// its ARMS spread over ten ticks, two to three rows of a column a tick, not a whole column at
/// once (before `ARMS_PHASE`: 19 frames of one column in one tick, the segments at 45-48%).
fn deep_columns_spread_their_bursts() -> TestResult {
    let cols = 10;
    let grs = sparse_structure(20, cols, &[&[(0, 0), (0, 2)], &[(0, 0)]]);
    let structure = write_tmp("deep.grs", &grs);
    let trace = tmp("deep.log");
    let run = sim(&strs(&[
        "--structure",
        structure.to_str().unwrap_or_default(),
        "--arm-motion",
        "fixed",
        "--trace",
        trace.to_str().unwrap_or_default(),
    ]));
    let j = assert_success(&run)?;
    check(j["floors"] == 2, &run, "the run did not reach its second floor")?;
    for seg in j["segments"].as_array().cloned().unwrap_or_default() {
        let peak = seg["peak_load"].as_f64().unwrap_or(1.0);
        check(peak <= 0.4, &run, &format!("{} peaked at {peak}", seg["bus"]))?;
    }
    // ARMS frames (type 11 in bits 18-25 of the id) per (tick, bus, sending column).
    let text = std::fs::read_to_string(&trace).map_err(|e| run.fail(&format!("no trace: {e}")))?;
    let mut arms: std::collections::HashMap<(u64, String, u32), u32> = std::collections::HashMap::new();
    for line in text.lines() {
        let mut parts = line.split_whitespace();
        let (Some(ts), Some(bus), Some(frame)) = (parts.next(), parts.next(), parts.next()) else { continue };
        let Some((secs, micros)) = ts.trim_matches(|c| c == '(' || c == ')').split_once('.') else { continue };
        let (Ok(secs), Ok(micros)) = (secs.parse::<u64>(), micros.parse::<u64>()) else { continue };
        let Some(Ok(id)) = frame.split_once('#').map(|(id, _)| u32::from_str_radix(id, 16)) else { continue };
        if bus.starts_with("backbone") && (id >> 18) & 0xFF == 11 {
            let tick = (secs.saturating_sub(946_684_800) * 1_000_000 + micros) / 10_000;
            *arms.entry((tick, bus.to_string(), ((id >> 9) & 0x1FF) % cols as u32)).or_default() += 1;
        }
    }
    let most = arms.values().copied().max().unwrap_or(0);
    check(most > 0, &run, "no ARMS frames in the trace")?;
    check(most <= 8, &run, &format!("one column sent {most} ARMS in one tick"))
}

/// A structure drawn for a smaller testbed is built at the back-left of a bigger one; one drawn
/// for a bigger testbed is refused.
fn smaller_structure_on_a_bigger_testbed() -> TestResult {
    let run = sim(&strs(&["--structure", "programs/structures/tower.grs", "--testbed", "5x3"]));
    let j = assert_success(&run)?;
    check(j["tiles"] == 15, &run, "15 tiles")?;
    let run = sim(&strs(&["--structure", "programs/structures/tower.grs", "--testbed", "3x3"]));
    assert_refused(&run, &["drawn for a 4x2 testbed, bigger than the 3x3 testbed"])
}

fn unattainable() -> TestResult {
    let ev = tmp("unattainable.events.jsonl");
    let run = sim(&strs(&["--structure", "programs/structures/unattainable.grs", "--events", ev.to_str().unwrap()]));
    assert_refused(&run, &["precondition 2", "does not end at a node", "programs/structures/unattainable.grs:5:9"])?;
    check(!ev.exists(), &run, "an event log was written: something ran")
}

// ------------------------------------------------------------------------------------------

/// Every example of `ccl sim --help` starts a run (a short one: `--max-ticks 50`), with its
/// output files in the temporary directory.
fn help_examples() -> TestResult {
    let help = ccl(&strs(&["sim", "--help"]));
    let examples: Vec<Vec<String>> = help
        .stdout
        .lines()
        .skip_while(|l| !l.starts_with("Examples:"))
        .filter_map(|l| l.trim().strip_prefix("ccl sim"))
        .map(|rest| rest.split("   ").next().unwrap_or("").split_whitespace().map(str::to_string).collect())
        .collect();
    check(examples.len() >= 3, &help, "the help has examples")?;
    for words in examples {
        let mut args = strs(&["sim", "-q", "--max-ticks", "50"]);
        let mut it = words.into_iter().peekable();
        while let Some(w) = it.next() {
            let file_arg = matches!(w.as_str(), "--events" | "--trace" | "--report");
            args.push(w);
            if file_arg && let Some(f) = it.next() {
                args.push(tmp(&format!("help-example-{f}")).display().to_string());
            }
        }
        let run = ccl(&args);
        // A run cut short by --max-ticks is not complete (exit 1); a refused one exits 64 or 65.
        check(matches!(run.status, 0 | 1) && !run.stderr.contains("rror"), &run, "a --help example runs")?;
    }
    Ok(())
}

fn main() {
    let args = Arguments::from_args();
    let mut trials = Vec::new();
    // Longest first, so that two test threads finish together.
    for name in ["plaza", "tower"] {
        trials.push(Trial::test(format!("structures::{name}"), move || structure_test(name)));
    }
    trials.push(Trial::test("structures::default", default_structure));
    trials.push(Trial::test("golden::default_events", golden_events));
    trials.push(Trial::test("trace::time_order_and_log2asc", trace_in_time_order));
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
        ("disturbance::issue15_front_tile_restart", issue15_front_tile_restart),
        ("disturbance::issue15_drop_under_frame_loss", issue15_drop_under_frame_loss),
        ("disturbance::issue15_removal_under_a_held_truss", issue15_removal_under_a_held_truss),
        ("disturbance::repair_clears_its_arm_column", repair_clears_its_arm_column),
        ("disturbance::removal_after_the_lift_request", removal_after_the_lift_request),
        ("ending::arm_faulted_for_good", arm_faulted_for_good),
        ("ending::over_taken_and_stranded", over_taken_and_stranded),
        ("ending::confirmations_are_progress", confirmations_are_progress),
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
    trials.push(Trial::test("structures::segments_and_gateways", segments_and_gateways));
    trials.push(Trial::test("structures::deep_columns_spread_their_bursts", deep_columns_spread_their_bursts));
    trials.push(Trial::test("bad_input::unattainable", unattainable));
    trials.push(Trial::test("cli::help_examples_are_accepted", help_examples));
    trials.push(Trial::test("structures::smaller_on_a_bigger_testbed", smaller_structure_on_a_bigger_testbed));
    for case in BAD {
        trials.push(Trial::test(format!("bad_input::{}", case.name), move || bad_input(case)));
    }
    for (name, a, needles) in BAD_ARGS {
        let (a, needles) = (*a, *needles);
        trials.push(Trial::test(format!("bad_input::{name}"), move || bad_arg(a, needles)));
    }
    trials.push(Trial::test("bad_input::hil_missing_interface", hil_missing_interface));
    // The 10x10 hall takes minutes even in release (docs/simulator.md): run it with
    // `cargo test --release --test sim -- --ignored structures::hall10`.
    trials.push(Trial::test("structures::hall10", || structure_test("hall10")).with_ignored_flag(true));
    if chromium().is_none() && std::env::var("CCL_CI").as_deref() != Ok("1") {
        eprintln!("note: Chromium not found: report::html_and_screenshot checks the HTML only");
    }
    let conclusion = libtest_mimic::run(&args, trials);
    let _ = std::fs::remove_dir_all(tmp_dir());
    conclusion.exit();
}
