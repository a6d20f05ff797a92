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

use bad_input::*;
use disturbance::*;
use endings::*;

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

/// The default run's `--trace` is in time order across every bus, and can-utils' `log2asc`
/// converts it with its header printed once (it printed it again for every frame that was
/// earlier than one before it, and for every frame of second 0).
fn trace_in_time_order() -> TestResult {
    let b = baseline()?;
    let text = std::fs::read_to_string(&b.trace).map_err(|e| b.run.fail(&format!("no trace: {e}")))?;
    let mut last = (0u64, 0u64);
    let mut ifaces = std::collections::BTreeSet::new();
    for (n, line) in text.lines().enumerate() {
        let parsed = line.strip_prefix('(').and_then(|l| l.split_once(") ")).and_then(|(ts, rest)| {
            let (s, us) = ts.split_once('.')?;
            Some(((s.parse::<u64>().ok()?, us.parse::<u64>().ok()?), rest.split_whitespace().next()?))
        });
        let Some((ts, iface)) = parsed else {
            return Err(b.run.fail(&format!("trace line {}: not a candump line: {line}", n + 1)));
        };
        check(ts >= last, &b.run, &format!("trace line {}: earlier than the line before it: {line}", n + 1))?;
        last = ts;
        ifaces.insert(iface.to_string());
    }
    check(ifaces.len() == 10, &b.run, &format!("expected the backbone and 9 arm buses, found {ifaces:?}"))?;
    let out = match Command::new("log2asc").arg("-I").arg(&b.trace).args(&ifaces).output() {
        Ok(o) => o,
        Err(e) => {
            if std::env::var("CCL_CI").as_deref() == Ok("1") {
                return Err(format!("log2asc (can-utils) is missing and CCL_CI=1: {e}").into());
            }
            eprintln!("    note: log2asc (can-utils) not found; the conversion was not checked");
            return Ok(());
        }
    };
    let asc = String::from_utf8_lossy(&out.stdout);
    check(out.status.success(), &b.run, &format!("log2asc failed: {}", String::from_utf8_lossy(&out.stderr)))?;
    let headers = asc.lines().filter(|l| l.starts_with("date ")).count();
    check(headers == 1, &b.run, &format!("log2asc printed its header {headers} times"))?;
    let frames = asc.lines().filter(|l| l.contains(" Rx ")).count();
    let lines = text.lines().count();
    check(frames == lines, &b.run, &format!("log2asc converted {frames} of {lines} frames"))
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
        svgs == floors + 4,
        &b.run,
        &format!(
            "expected {} <svg> (the backbone, a floor each, the timeline, the top view, the bus load), found {svgs}",
            floors + 4
        ),
    )?;
    check(html.contains("id=\"slider\"") && html.contains("id=\"play\""), &b.run, "no slider and play button")?;
    check(html.contains("aria-label=\"bus load\""), &b.run, "no bus load chart")?;
    check(html.matches("class=\"bus\"").count() == 10, &b.run, "not one bus load line per bus")?;
    check(html.contains("aria-label=\"backbone segments\""), &b.run, "no drawing of the backbone's segments")?;
    check(html.contains("Backbone: 1 segment</h2>"), &b.run, "the 3x3 backbone is not one segment")?;
    for f in 1..=floors {
        check(html.contains(&format!("aria-label=\"floor {f}\"")), &b.run, &format!("no drawing of floor {f}"))?;
        check(html.contains(&format!("floor {f} (lifted)")), &b.run, &format!("floor {f} is not shown lifted"))?;
    }
    check(html.contains("Tile jobs over time"), &b.run, "no timeline")?;
    for id in 0..9 {
        let label = format!(">tile {id} ({},{})</text>", id / 3, id % 3);
        check(html.contains(&label), &b.run, &format!("no timeline row for tile {id}"))?;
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
    let url = format!("file://{}", b.report.canonicalize().map_err(|e| e.to_string())?.display());
    let bytes = chromium_screenshot(&chrome, &url, &png, "report", (1200, 900))?;
    check_png(&bytes, 1200, 900)?;

    // The viewer at two slider positions (`#tick=N` sets the slider): what the page shows is
    // what the event log says of that tick, and the two screenshots differ.
    let end = b.json["ticks"].as_u64().unwrap_or(0);
    let mut shots = Vec::new();
    for tick in [end / 5 / 20 * 20, end * 3 / 4 / 20 * 20] {
        let url = format!("{url}#tick={tick}");
        let dom = chromium_dom(&chrome, &url)?;
        let lifted: Vec<u64> =
            b.events.iter().filter(|e| e.kind == "lifted" && e.tick < tick).map(|e| e.tick).collect();
        let since = lifted.last().copied();
        let placed =
            b.events.iter().filter(|e| e.kind == "place" && e.tick < tick && since.is_none_or(|l| e.tick > l)).count();
        let want = format!("data-tick=\"{tick}\" data-placed=\"{placed}\" data-floor=\"{}\"", lifted.len());
        check(dom.contains(&want), &b.run, &format!("at tick {tick} the top view does not show {want}"))?;
        for t in 0..9u64 {
            let job = b.events.iter().rfind(|e| e.kind == "job" && e.tile == Some(t) && e.tick < tick);
            let job = job.map_or("-", |e| e.detail.as_str());
            let want = format!("<tspan id=\"job{t}\">{job}</tspan>");
            check(dom.contains(&want), &b.run, &format!("at tick {tick} tile {t} is not shown as {job}"))?;
        }
        check(dom.contains(&format!("tick {tick} (")), &b.run, &format!("the clock does not show tick {tick}"))?;
        let png = tmp(&format!("viewer-{tick}.png"));
        let bytes = chromium_screenshot(&chrome, &url, &png, &format!("viewer at {tick}"), (1200, 1800))?;
        check_png(&bytes, 1200, 1800)?;
        shots.push(bytes);
    }
    check(shots[0] != shots[1], &b.run, "the viewer looks the same at two ticks")
}

/// Headless Chromium's arguments for `url` (a fresh profile, nothing fetched).
fn chromium_args(extra: &[String], url: &str) -> Vec<String> {
    let profile = tmp(&format!("chromium-profile-{}", fxhash(url)));
    let mut args = vec![
        "--headless".to_string(),
        "--no-sandbox".into(),
        "--disable-gpu".into(),
        "--disable-background-networking".into(),
        "--disable-component-update".into(),
        "--disable-sync".into(),
        "--no-first-run".into(),
        format!("--user-data-dir={}", profile.display()),
    ];
    args.extend(extra.iter().cloned());
    args.push(url.to_string());
    args
}

/// The page's DOM after its script ran.
fn chromium_dom(chrome: &Path, url: &str) -> Result<String, Failed> {
    let out = Command::new(chrome)
        .args(chromium_args(&["--dump-dom".to_string()], url))
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output()
        .map_err(|e| format!("cannot start {}: {e}", chrome.display()))?;
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// A screenshot of `url` into `png`; its bytes.
fn chromium_screenshot(chrome: &Path, url: &str, png: &Path, what: &str, size: (u32, u32)) -> Result<Vec<u8>, Failed> {
    let _ = std::fs::remove_file(png);
    let args = chromium_args(
        &[format!("--screenshot={}", png.display()), format!("--window-size={},{}", size.0, size.1)],
        url,
    );
    let start = Instant::now();
    let mut child = Command::new(chrome)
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
    eprintln!("    [{:6.1} s] chromium --screenshot ({what})", start.elapsed().as_secs_f64());
    Ok(std::fs::read(png).map_err(|e| format!("Chromium wrote no screenshot: {e}"))?)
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
        ("ending::arm_faulted_for_good", arm_faulted_for_good),
        ("ending::over_taken_and_stranded", over_taken_and_stranded),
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
