//! Issue 16's reproductions, run against the `ccl` binary: every hostile input ends with a
//! clear error and the right exit status, in bounded time and memory, and a runaway tile stops
//! alone (docs/reliability.md).

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const CCL: &str = env!("CARGO_BIN_EXE_ccl");

struct Run {
    status: Option<i32>,
    stdout: String,
    stderr: String,
    took: Duration,
}

fn finish(out: Output, took: Duration) -> Run {
    Run {
        status: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        took,
    }
}

/// Runs `ccl ARGS` under a 4 GiB address-space limit, with `stdin` as its input.
fn ccl_with(args: &[&str], stdin: &[u8]) -> Run {
    let t = Instant::now();
    let mut child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 4194304; exec \"$0\" \"$@\"")
        .arg(CCL)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run ccl");
    let mut input = child.stdin.take().expect("stdin");
    let data = stdin.to_vec();
    let feeder = std::thread::spawn(move || {
        let _ = input.write_all(&data);
    });
    let out = child.wait_with_output().expect("wait for ccl");
    let _ = feeder.join();
    finish(out, t.elapsed())
}

fn ccl(args: &[&str]) -> Run {
    ccl_with(args, b"")
}

fn dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("limits-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn file(name: &str, bytes: impl AsRef<[u8]>) -> String {
    let p = dir().join(name);
    std::fs::write(&p, bytes).expect("write a test input");
    p.display().to_string()
}

/// An error with `status`, naming `needle`, no panic, a short stderr.
fn refused(r: &Run, status: i32, needle: &str) {
    assert_eq!(r.status, Some(status), "stderr: {}", r.stderr);
    assert!(r.stderr.contains(needle), "expected {needle:?} in: {}", r.stderr);
    assert!(!r.stderr.contains("panicked") && !r.stderr.contains("internal error (a bug)"), "{}", r.stderr);
    assert!(r.stderr.len() < 20_000, "stderr is {} bytes", r.stderr.len());
}

#[test]
fn testbed_sizes_that_wrap_are_refused() {
    refused(&ccl(&["sim", "--testbed", "6148914691236517206x3"]), 65, "more than 511 tiles");
    let grs = file("wrap.grs", "testbed 9223372036854775808x2\nfloor\n");
    refused(&ccl(&["sim", "--structure", &grs]), 65, "more than 511 tiles");
    let r = ccl(&["sim", "--testbed", &format!("{}x3", "7".repeat(300))]);
    refused(&r, 65, "more than 511 tiles");
    let r = ccl(&["sim", "--testbed", &format!("{}x3", "z".repeat(300))]);
    refused(&r, 65, "characters)");
    assert!(!r.stderr.contains(&"z".repeat(100)), "the input is echoed in full: {}", r.stderr);
}

#[test]
fn diagnostics_inside_a_multibyte_character_do_not_panic() {
    let a = file("e1.grs", b"# \xc3\xa9");
    refused(&ccl(&["sim", "--structure", &a]), 65, "missing `testbed");
    let b = file("e2.grs", "testbed 1x1\n# \u{e9}");
    refused(&ccl(&["sim", "--structure", &b]), 65, "no floors");
    let m = file("e3.map", b"\xe3\x80\x80;c");
    // (U+3000 is white space: the line is a `;` comment, and the error's span is inside it.)
    refused(&ccl(&["sim", "--map", &m]), 65, "no tiles");
}

#[test]
fn a_huge_map_is_refused_before_it_is_laid_out() {
    let mut text = ".".repeat(100_000);
    text.push_str("#\n");
    text.push_str(&"#\n".repeat(100_000));
    let m = file("huge.map", text);
    let r = ccl(&["sim", "--map", &m]);
    refused(&r, 65, "more than 511 places");
    assert!(r.took < Duration::from_secs(10), "{:?}", r.took);
}

#[test]
fn deep_prefix_chains_are_a_diagnostic_not_a_stack_overflow() {
    let src = file("neg.ccl", format!("{}1;\n", "- ".repeat(2_000_000)));
    for cmd in ["check", "run", "fmt"] {
        let args: Vec<&str> = if cmd == "fmt" { vec![cmd, "--check", &src] } else { vec![cmd, &src] };
        refused(&ccl(&args), 65, "nested or chained more than 100000 deep");
    }
    // Within the limit, every pass copes.
    let ok = file("neg_ok.ccl", format!("include standard\nx := {}1;\nprint(x, \"\\n\");\n", "- ".repeat(90_000)));
    let r = ccl(&["run", &ok]);
    assert_eq!((r.status, r.stdout.as_str()), (Some(0), "1\n"), "{}", r.stderr);
}

#[test]
fn max_depth_is_capped_to_what_the_stack_holds() {
    let src = file("deep.ccl", "fun f n . if n = 0 then 0 else 1 + f (n - 1) end;\nf 10000000;\n");
    refused(&ccl(&["run", "--max-depth", "4000000000", &src]), 64, "--max-depth");
    refused(&ccl(&["run", "--max-depth", "400000", &src]), 70, "depth limit");
    // The machine code of a function keeps no value stack, but a recursion too deep for the
    // memory budget's value stack fails as it does without it.
    let d = file("d300k.ccl", "fun d n . if n = 0 then 0 else 1 + d (n - 1) end;\nd 300000;\n");
    refused(&ccl(&["run", "--max-depth", "400000", "--max-memory", "8M", &d]), 70, "memory limit");
}

#[test]
fn values_growing_without_end_hit_the_memory_limit() {
    let l = file("dbl.ccl", "program main() := { L := {1}; true : { L := L # L } };\n");
    refused(&ccl(&["run", &l]), 70, "memory limit");
    let s = file("sdbl.ccl", "program main() := { s := \"ab\"; true : { s := s <> s } };\n");
    refused(&ccl(&["run", "--max-memory", "256M", &s]), 70, "memory limit");
    let m = file("mk.ccl", "include standard\nx := makelist 134217728 0;\n");
    refused(&ccl(&["run", &m]), 70, "memory limit");
    // A value sharing its parts prints exponentially longer than the memory it holds.
    let mut dag = String::from("include standard\nx0 := {1};\n");
    for i in 1..=40 {
        dag.push_str(&format!("x{i} := {{x{}, x{}}};\n", i - 1, i - 1));
    }
    dag.push_str("print(tostring(x40));\n");
    let shared = file("dag.ccl", dag);
    refused(&ccl(&["run", &shared]), 70, "memory limit");
}

#[test]
fn inputs_are_read_with_a_size_cap() {
    let zeros = vec![b'0'; 20 << 20];
    let r = ccl_with(&["run", "/dev/stdin"], &zeros);
    refused(&r, 65, "larger than 16 MiB");
    refused(&ccl(&["bus", "replay", "--bus", "sim://x", "/dev/zero"]), 65, "longer than 4096 bytes");
}

#[test]
fn inputs_that_cannot_be_opened_exit_66() {
    refused(&ccl(&["run", "/nonexistent/x.ccl"]), 66, "cannot open input '/nonexistent/x.ccl'");
    refused(&ccl(&["check", &dir().display().to_string()]), 66, "is a directory");
    refused(&ccl(&["fmt", "/nonexistent/x.ccl"]), 66, "cannot open input");
    refused(&ccl(&["sim", "--structure", "/nonexistent/s.grs"]), 66, "cannot open input");
    refused(&ccl(&["sim", "--program", "/nonexistent/t.ccl"]), 66, "cannot open input");
}

#[test]
fn bus_errors_have_usage_and_io_statuses() {
    refused(&ccl(&["bus", "dump", "--bus", "bogus://x"]), 64, "unknown scheme");
    refused(&ccl(&["bus", "send", "--bus", "sim://x", "12G#00"]), 64, "not a hex digit");
    refused(&ccl(&["bus", "dump", "--bus", "socketcan://nosuchcan0"]), 74, "does not exist");
}

#[test]
fn the_language_server_refuses_a_frame_it_cannot_read() {
    let r = ccl_with(&["lsp"], b"Content-Length: 9000000000000000000\r\n\r\n{}");
    refused(&r, 65, "larger than");
}

#[test]
fn very_long_lines_and_numbers_are_not_echoed_in_full() {
    let line = format!("x := {} + \"a\";\n", "1 + ".repeat(250_000));
    let src = file("long.ccl", &line);
    let r = ccl(&["check", &src]);
    assert_eq!(r.status, Some(65), "{}", r.stderr);
    assert!(r.stderr.len() < 2_000, "stderr is {} bytes", r.stderr.len());
    let big = file("big.ccl", format!("x := {};\n", "9".repeat(300)));
    let r = ccl(&["check", &big]);
    refused(&r, 65, "integer literal too large");
    assert!(!r.stderr.contains(&"9".repeat(300)), "{}", r.stderr);
}

#[test]
fn the_front_end_is_near_linear() {
    let cases = [
        ("sum", format!("x := {};\n", vec!["1"; 100_000].join(" + "))),
        ("lines", "x := 1;\n".repeat(40_000)),
        ("lets", {
            let n = 10_000;
            let lets: String = (0..n).map(|i| format!("let a{i} := 1 in ")).collect();
            format!("x := {lets}1{};\n", " end".repeat(n))
        }),
        ("ifs", {
            let n = 100_000;
            format!("x := {}1{};\n", "if true then ".repeat(n), " else 2 end".repeat(n))
        }),
    ];
    for (name, text) in cases {
        let src = file(&format!("{name}.ccl"), text);
        let r = ccl(&["check", &src]);
        assert_eq!(r.status, Some(0), "{name}: {}", r.stderr);
        // Well under a second in a release build; the bound leaves room for a debug build on a
        // loaded machine.
        assert!(r.took < Duration::from_secs(8), "{name} took {:?}", r.took);
    }
}

#[test]
fn types_that_grow_exponentially_are_refused() {
    // Each definition doubles the list type of the one before.
    let mut text = String::from("fun d0 x . {x};\n");
    for i in 1..40 {
        text.push_str(&format!("fun d{i} x . d{} (d{} x);\n", i - 1, i - 1));
    }
    text.push_str("y := d39 1 + 1;\n");
    let r = ccl(&["check", &file("exptype.ccl", text)]);
    refused(&r, 65, "the types of this statement are too large");
    assert!(r.took < Duration::from_secs(20), "{:?}", r.took);
    // A merely long type is shown cut.
    let mut text = String::from("fun d0 x . {x};\n");
    for i in 1..12 {
        text.push_str(&format!("fun d{i} x . d{} (d{} x);\n", i - 1, i - 1));
    }
    text.push_str("y := d11 1 + 1;\n");
    let r = ccl(&["check", &file("longtype.ccl", text)]);
    refused(&r, 65, "characters)");
}

fn sim_json(args: &[&str]) -> (Run, serde_json::Value) {
    let mut all = vec!["sim", "-q", "--json"];
    all.extend_from_slice(args);
    let r = ccl(&all);
    let json = r.stdout.lines().last().and_then(|l| serde_json::from_str(l).ok()).unwrap_or(serde_json::Value::Null);
    (r, json)
}

/// The tile errors of a run: (tile, tick, first line).
fn tile_errors(j: &serde_json::Value) -> Vec<(u64, u64, String)> {
    j["tile_errors"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|e| {
                    let msg = e["message"].as_str().unwrap_or("").lines().next().unwrap_or("").to_string();
                    (e["tile"].as_u64().unwrap_or(999), e["tick"].as_u64().unwrap_or(999), msg)
                })
                .collect()
        })
        .unwrap_or_default()
}

const RUNAWAY: &str = "include testbed
fun fexp n . if n <= 0 then 1 else fexp (n - 1) + fexp (n - 1) end;
program main() := { n := 0; tile_id() = 4 & n < 3 : { n := fexp 60 } tile_id() != 4 & n < 5 : { n := n + 1 } };
";

#[test]
fn an_exponential_guard_stops_its_tile_only_and_the_same_way_every_run() {
    let p = file("runaway.ccl", RUNAWAY);
    let (r, j) = sim_json(&["--program", &p, "--max-ticks", "40", "--max-step-calls", "200000"]);
    assert_eq!(j["ending"], "tick_limit", "{}", r.stderr);
    let errs = tile_errors(&j);
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert_eq!((errs[0].0, errs[0].1), (4, 0));
    assert!(errs[0].2.contains("step budget exhausted"), "{errs:?}");
    let full = j["tile_errors"][0]["message"].as_str().unwrap_or("");
    assert!(full.contains("in this guarded command") && full.contains(" 3 │"), "{full}");
    // A counted budget: the same inputs give the same bytes.
    let (r2, _) = sim_json(&["--program", &p, "--max-ticks", "40", "--max-step-calls", "200000"]);
    assert_eq!(r.stdout, r2.stdout);
}

#[test]
fn a_tile_out_of_memory_or_failing_while_loading_stops_alone() {
    let grow = file("grow.ccl", "include testbed\nprogram main() := { L := {1}; tile_id() = 2 : { L := L # L } };\n");
    let (r, j) = sim_json(&["--program", &grow, "--max-ticks", "60", "--max-memory", "64M"]);
    let errs = tile_errors(&j);
    assert_eq!(errs.len(), 1, "{errs:?} {}", r.stderr);
    assert_eq!(errs[0].0, 2);
    assert!(errs[0].2.contains("memory limit"), "{errs:?}");
    let load =
        file("load.ccl", "include testbed\nx := 10 / (tile_id() - 4);\nprogram main() := { true : { x := x } };\n");
    let (r, j) = sim_json(&["--program", &load, "--max-ticks", "20"]);
    assert_eq!(r.status, Some(1), "a run with a tile error is not a success: {}", r.stderr);
    assert_eq!(j["ending"], "tick_limit");
    let errs = tile_errors(&j);
    assert_eq!(errs, vec![(4, 0, "Error: division by zero".to_string())]);
}

#[test]
fn ticks_computed_from_input_do_not_wrap() {
    let max = u64::MAX.to_string();
    let (r, j) = sim_json(&["--arm-motion", "fixed", "--take-ticks", &max, "--max-ticks", "3000"]);
    assert_ne!(j["ending"], "complete", "{}", r.stderr);
    let fault = format!("arm:10:0,0:A:{max}");
    let (r, j) = sim_json(&["--fault", &fault, "--max-ticks", "3000"]);
    assert_ne!(j["ending"], "complete", "{}", r.stderr);
}

/// Runs `ccl ARGS`, reads the first bytes of its output (which must start with `starts`), closes
/// the pipe and expects the command to end quietly with the shell's status for SIGPIPE.
fn closes_quietly(args: &[&str], starts: &[u8]) {
    let mut child =
        Command::new(CCL).args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("run ccl");
    let mut stdout = child.stdout.take().expect("stdout");
    let mut first = [0u8; 64];
    let n = std::io::Read::read(&mut stdout, &mut first).expect("read the first bytes");
    assert!(n > 0 && first.starts_with(starts), "{:?}", String::from_utf8_lossy(&first[..n]));
    drop(stdout);
    let out = child.wait_with_output().expect("wait for ccl");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked") && !stderr.contains("internal error"), "{stderr}");
    assert!(stderr.is_empty(), "{stderr}");
    assert_eq!(out.status.code(), Some(141), "{stderr}");
}

#[test]
fn a_reader_that_closes_the_pipe_early_ends_the_command_quietly() {
    // `ccl campaign gen ... | head -1`: 1.4 MB of runs, far more than a pipe buffer holds.
    closes_quietly(
        &["campaign", "gen", "remove", "--structure", "programs/structures/beam.grs", "--every", "1"],
        b"# ccl campaign gen remove",
    );
    // `ccl run p.ccl | head -1` of a program printing for ever: its `print` fails and stops it,
    // which is the reader's doing, not a run-time error of the program.
    let dir = std::env::temp_dir().join(format!("ccl-limits-pipe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("forever.ccl");
    std::fs::write(
        &file,
        "include standard\nprogram main() := { n := 0; true : { n := n + 1, print(\"line \", n, \"\\n\") }; };\n",
    )
    .expect("write the program");
    closes_quietly(&["run", file.to_str().expect("utf-8 path")], b"line 1\n");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_output_file_that_cannot_be_written_is_found_before_the_run() {
    // A report, event log or trace in a directory that does not exist: said at once, with the
    // status of an output that cannot be written, instead of after a run of minutes.
    let missing = dir().join("no-such-dir");
    for option in ["--report", "--events", "--trace"] {
        let file = missing.join("out");
        let r = ccl(&["sim", option, file.to_str().expect("utf-8 path")]);
        assert_eq!(r.status, Some(74), "{option}: {}", r.stderr);
        assert!(r.stderr.contains("cannot write") && r.stderr.contains("no-such-dir"), "{option}: {}", r.stderr);
        assert!(!r.stdout.contains("ticks"), "{option}: the run did not happen: {}", r.stdout);
        assert!(r.took < Duration::from_secs(20), "{option}: {:?}", r.took);
    }
}
