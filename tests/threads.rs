//! `ccl sim --threads N` makes the run one thread makes, byte for byte (issue 17): the trace,
//! the event log, the JSON summary and the table, for runs with faults, frame loss, restarts
//! of tiles on every lane, tile programs that stop on errors or exit on some tiles, and a tile
//! that fails while loading. Each case runs on 1, 2 and 3 threads (3 lanes on this 2-core
//! machine: more threads than cores is a run like any other).

use std::path::PathBuf;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_ccl");
const STRUCTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/programs/structures");

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("ccl-threads-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("a temporary directory");
    d
}

/// What a run wrote: stdout (the table and JSON), the trace and the event log, and its status.
#[derive(Debug, PartialEq, Eq)]
struct Outputs {
    status: Option<i32>,
    stdout: String,
    trace: Vec<u8>,
    events: Vec<u8>,
}

fn run(label: &str, threads: usize, args: &[&str]) -> Outputs {
    let d = dir();
    let trace = d.join(format!("{label}-{threads}.log"));
    let events = d.join(format!("{label}-{threads}.jsonl"));
    let out = Command::new(BIN)
        .arg("sim")
        .args(args)
        .args(["--json", "--threads", &threads.to_string(), "--trace"])
        .arg(&trace)
        .arg("--events")
        .arg(&events)
        .output()
        .expect("run ccl sim");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{label} on {threads} threads: {stderr}");
    Outputs {
        status: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        trace: std::fs::read(&trace).unwrap_or_default(),
        events: std::fs::read(&events).unwrap_or_default(),
    }
}

/// Runs `args` on 1, 2 and 3 threads; every output must be the same. Returns the one
/// thread's, for what a case checks of the run itself.
fn alike(label: &str, args: &[&str]) -> Outputs {
    let one = run(label, 1, args);
    assert!(!one.events.is_empty() && !one.trace.is_empty(), "{label}: the run wrote no events or trace");
    for threads in [2, 3] {
        let many = run(label, threads, args);
        assert_eq!(one.status, many.status, "{label}: exit status on {threads} threads");
        assert!(one.stdout == many.stdout, "{label}: stdout differs on {threads} threads");
        assert!(one.events == many.events, "{label}: events differ on {threads} threads");
        assert!(one.trace == many.trace, "{label}: trace differs on {threads} threads");
    }
    one
}

fn program(name: &str, text: &str) -> String {
    let p = dir().join(name);
    std::fs::write(&p, text).expect("write a tile program");
    p.display().to_string()
}

fn events_of(o: &Outputs, kind: &str) -> usize {
    String::from_utf8_lossy(&o.events).lines().filter(|l| l.contains(&format!("\"kind\":\"{kind}\""))).count()
}

#[test]
fn faults_loss_and_restarts_on_every_lane_give_the_same_run() {
    // The default 3x3: lanes by column (0, 1, 2 with three threads); restarts of a tile in
    // each column, a removal, an arm fault, 10% frame loss.
    let o = alike(
        "default",
        &[
            "--fault",
            "frame-loss:0.1",
            "--fault",
            "restart:2500:2,0",
            "--fault",
            "restart:3500:1,1",
            "--fault",
            "restart:4500:0,2",
            "--fault",
            "remove:4000:1,1:1",
            "--fault",
            "arm:3000:0,1:A:400",
            "--seed",
            "7",
        ],
    );
    assert_eq!(events_of(&o, "fault_restart"), 3);
    assert!(o.stdout.contains("\"complete\":true"), "{}", o.stdout);
}

#[test]
fn a_larger_testbed_in_segments_with_a_drop_gives_the_same_run() {
    // Several backbone segments and the trunk: the lanes advance the segments too.
    let plaza = format!("{STRUCTURES}/plaza.grs");
    let o = alike(
        "plaza",
        &[
            "--structure",
            &plaza,
            "--segment-nodes",
            "12",
            "--fault",
            "frame-loss:0.05",
            "--fault",
            "restart:5000:3,2",
            "--fault",
            "drop:6000:1,1:B",
            "--seed",
            "3",
        ],
    );
    assert!(o.stdout.contains("\"complete\":true"), "{}", o.stdout);
    assert!(o.stdout.contains("\"bus\":\"backbone2\""), "three segments: {}", o.stdout);
}

#[test]
fn tiles_that_stop_or_exit_on_other_lanes_are_reported_in_tile_order() {
    // Tile 4 (column 1) fails while loading; tiles 1 and 2 (columns 1 and 2: other lanes than
    // the engine's, and with two threads tile 2 is on the engine's and tile 1 is not) stop on an
    // error in the same step, the tiles of row 2 exit later, after an event each.
    let p = program(
        "stops.ccl",
        "include standard
include testbed
x := if tile_id() = 4 then 1 / (tile_id() - 4) else 1 end;
event(\"booted\", \"\");
program main() := {
    t := 0;
    true : { t := t + 1 };
    t = 3 : { event(\"three\", \"\") };
    tile_row() = 0 & tile_col() >= 1 & t = 5 : { t := t / (t - t) };
    tile_row() = 2 & t = 7 : { exit() };
};
",
    );
    let o = alike("stops", &["--program", &p, "--max-ticks", "30"]);
    assert_eq!(o.status, Some(1), "{}", o.stdout);
    let j: serde_json::Value = serde_json::from_str(o.stdout.lines().last().unwrap_or("")).expect("the JSON summary");
    let errors: Vec<(u64, u64)> = j["tile_errors"]
        .as_array()
        .expect("tile_errors")
        .iter()
        .map(|e| (e["tile"].as_u64().unwrap_or(99), e["tick"].as_u64().unwrap_or(99)))
        .collect();
    // Tile 4 at boot, then tiles 1 and 2 in one tick, in tile order.
    assert_eq!(errors.len(), 3, "{errors:?}");
    assert_eq!(errors[0], (4, 0), "{errors:?}");
    assert_eq!((errors[1].0, errors[2].0), (1, 2), "{errors:?}");
    assert_eq!(errors[1].1, errors[2].1, "{errors:?}");
    // Every tile but the one that failed while loading logged its events, the first while it
    // booted (on its lane's thread, beside the others).
    assert_eq!(events_of(&o, "booted"), 8);
    assert_eq!(events_of(&o, "three"), 8);
}
