//! In-process benchmarks of the run-time workloads of `scripts/bench/` (the same `.ccl` files
//! that `scripts/compare.sh` times against Lua and Python).
//!
//! Program workloads are loaded and started outside the timed region, then run for a fixed
//! number of steps, so a sample measures the step loop only. `fib` is timed as a whole load
//! (its work is a top-level expression). Run with `cargo bench --bench workloads`.

use ccl_runtime::machine::Limits;
use ccl_runtime::sched::{Run, SchedulerKind};
use ccl_runtime::session::{Session, SessionOptions, Stop};
use std::cell::RefCell;
use std::rc::Rc;

fn main() {
    // CCL recursion (map over a 500-element list) nests native calls: use a big stack, as the
    // CLI does.
    std::thread::Builder::new()
        .stack_size(ccl_cli::STACK_SIZE)
        .spawn(divan::main)
        .expect("bench thread")
        .join()
        .expect("bench thread panicked");
}

/// The text of `scripts/bench/NAME/NAME.ccl`.
fn workload(name: &str) -> String {
    let path = format!("{}/scripts/bench/{name}/{name}.ccl", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// A session whose output is thrown away (printing is not what these benchmarks measure).
fn session() -> Session {
    let out: Box<dyn std::io::Write> = Box::new(std::io::sink());
    Session::new(&SessionOptions::default(), Rc::new(RefCell::new(out)), Limits::default())
}

/// Loads `text` and starts its `main` (parameters bound, initializers run).
fn started(name: &str, text: &str) -> (Session, Run) {
    let mut s = session();
    s.load_source(name, text).unwrap_or_else(|e| panic!("{name}: load failed: {e:?}"));
    let run = s.start("main", SchedulerKind::Ordered).unwrap_or_else(|e| panic!("{name}: start failed: {e:?}"));
    (s, run)
}

/// Runs `steps` steps; reaching the step limit (`Ok`) is the expected end.
fn steps(name: &str, (mut s, mut run): (Session, Run), steps: u64) {
    match s.run_steps(&mut run, Some(steps), None) {
        Ok(_) => {}
        Err(Stop::Exit) => panic!("{name}: exit() before {steps} steps; lower the step count"),
        Err(e) => panic!("{name}: run failed: {e:?}"),
    }
}

/// Benchmarks `steps` steps of a program workload.
fn program_bench(bencher: divan::Bencher, name: &'static str, n: u64) {
    let text = workload(name);
    bencher
        .counter(divan::counter::ItemsCount::new(n))
        .with_inputs(|| started(name, &text))
        .bench_local_values(|sr| steps(name, sr, n));
}

/// 5 guards per step, integer arithmetic (counted in steps).
#[divan::bench(sample_count = 20)]
fn guard_loop(bencher: divan::Bencher) {
    program_bench(bencher, "guard_loop", 200_000);
}

/// 16 composed workers (3 guards each) and a monitor per step.
#[divan::bench(sample_count = 20)]
fn compose(bencher: divan::Bencher) {
    program_bench(bencher, "compose", 10_000);
}

/// One element update per step, a map/filter/fold/rev/concat round every 500 steps.
#[divan::bench(sample_count = 10)]
fn lists(bencher: divan::Bencher) {
    program_bench(bencher, "lists", 20_000);
}

/// Field updates every step, merges every other step.
#[divan::bench(sample_count = 20)]
fn records(bencher: divan::Bencher) {
    program_bench(bencher, "records", 100_000);
}

/// PID controller and plant in real arithmetic.
#[divan::bench(sample_count = 20)]
fn pid(bencher: divan::Bencher) {
    program_bench(bencher, "pid", 100_000);
}

/// Recursive `fun`: `fib N` as a top-level expression (load, check, compile and run).
#[divan::bench(args = [20, 25], sample_count = 10)]
fn fib(bencher: divan::Bencher, n: u32) {
    let text = workload("fib");
    let line = "print(fib 32, \"\\n\");";
    assert!(text.contains(line), "fib.ccl no longer ends with {line}");
    let text = text.replace(line, &format!("print(fib {n}, \"\\n\");"));
    bencher.bench_local(|| session().load_source("fib.ccl", &text).expect("fib runs"));
}
