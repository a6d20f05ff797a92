//! `ccl sim` tests: honest endings. A run that cannot finish ends as `stalled` or `deadlock`
//! soon after its last progress, with a diagnosis, and a resource taken that nothing needs is
//! reported as a violation.

use super::*;

/// The stall window (`--stall-ticks` default): a run ends at most this long after its last
/// progress.
const STALL: u64 = 20_000;

/// Arm A of tile (0,1) faults for good (a billion ticks) early in the default run: the run
/// ends as stalled or deadlock within the stall window, exits 1 and says what it saw; its
/// report draws the second floor as not started and marks the fault on the time axis.
pub(crate) fn arm_faulted_for_good() -> TestResult {
    let report = tmp("faulted.report.html");
    let args = ["--fault", "arm:2000:0,1:A:1000000000", "--report", report.to_str().unwrap_or_default()];
    let run = sim(&strs(&args));
    let j = run.json()?;
    check(run.status == 1, &run, "expected exit status 1")?;
    let ending = j["ending"].as_str().unwrap_or("");
    check(ending == "stalled" || ending == "deadlock", &run, "expected the run to end as stalled or deadlock")?;
    let (ticks, last) = (j["ticks"].as_u64().unwrap_or(0), j["last_progress"].as_u64().unwrap_or(0));
    check(ticks <= last + STALL + 1, &run, &format!("ended at tick {ticks}, last progress at {last}"))?;
    let d = &j["diagnosis"];
    let tile1 = d["tiles"].as_array().and_then(|t| t.iter().find(|t| t["tile"] == 1).cloned()).unwrap_or_default();
    check(tile1["arms"][0]["state"] == "fault", &run, "the diagnosis does not show arm A of tile 1 faulted")?;
    let html = std::fs::read_to_string(&report).map_err(|e| run.fail(&format!("no report: {e}")))?;
    check(html.contains("floor 2 (not started)"), &run, "the report does not draw floor 2 as not started")?;
    check(html.contains("class=\"marker fault\""), &run, "the report does not mark the fault")?;
    let table = sim_table(&args[..2]);
    check(table.stdout.contains("diagnosis: no progress since tick"), &table, "the table has no diagnosis")?;
    check(table.stdout.contains("A fault"), &table, "the table's diagnosis does not show the faulted arm")?;
    check(!table.stdout.contains("all hold"), &table, "an incomplete run printed 'all hold'")
}

/// A tile program that takes two nodes for a one-node structure: over-taken and stranded
/// resources are violations, the run stalls, and the table does not claim the invariants hold.
pub(crate) fn over_taken_and_stranded() -> TestResult {
    let args = ["--structure", "programs/structures/single.grs", "--program", "tests/sim/programs/overtake.ccl"];
    let run = sim(&strs(&args));
    let j = run.json()?;
    check(run.status == 1, &run, "expected exit status 1")?;
    check(j["ending"] == "stalled", &run, "expected the run to end as stalled")?;
    let v: Vec<String> = j["violations"]
        .as_array()
        .cloned()
        .unwrap_or_default()
        .iter()
        .filter_map(|v| v.as_str().map(String::from))
        .collect();
    check(v.iter().any(|v| v.starts_with("over-taken: 1 node")), &run, "no over-taken violation")?;
    check(v.iter().filter(|v| v.starts_with("stranded:")).count() == 2, &run, "expected two stranded arm columns")?;
    check(j["invariants_hold"] == false, &run, "invariants_hold is not false")?;
    let table = sim_table(&args);
    check(table.stdout.contains("3 violated"), &table, "the table does not count the violations")
}

/// The end of a floor is progress: on a 10x7 testbed (two segments) under 30% frame loss the
/// confirmations and lift requests take longer to spread than a short stall window allows
/// between the last placement and the lift (3,281 ticks for this seed), but each tile's first
/// confirmation and lift request count, so the run completes with `--stall-ticks 2000`, in
/// the ticks of a run with the default window (before, it ended as stalled at tick 7,857).
pub(crate) fn confirmations_are_progress() -> TestResult {
    let structure = write_tmp("sparse10x7.grs", &sparse_structure(10, 7, &[&[(0, 0), (0, 2)], &[(0, 0)]]));
    let base = ["--structure", structure.to_str().unwrap_or_default(), "--arm-motion", "fixed"];
    let lossy = [&base[..], &["--fault", "frame-loss:0.3", "--seed", "1"]].concat();
    let run = sim(&strs(&[&lossy[..], &["--stall-ticks", "2000"]].concat()));
    let j = assert_success(&run)?;
    let reference = sim(&strs(&lossy));
    let r = assert_success(&reference)?;
    check(j["ticks"] == r["ticks"], &run, &format!("{} ticks, {} with the default window", j["ticks"], r["ticks"]))
}

/// `ccl sim ARGS` with its table (not quiet).
fn sim_table(args: &[&str]) -> Run {
    let mut a = strs(&["sim"]);
    a.extend(strs(args));
    ccl(&a)
}
