//! What the fuzz targets share: running a case on a stack as large as the `ccl` command's
//! interpreter thread, and rendering every diagnostic (rendering is part of what must not
//! panic).

use ccl_lang::{Diagnostic, RenderOptions, SourceMap, render};

/// Counts live heap bytes, as in the `ccl` binary, so the memory budget is the real one.
#[global_allocator]
static ALLOC: ccl_runtime::budget::CountingAlloc = ccl_runtime::budget::CountingAlloc;

/// The stack the `ccl` command gives its interpreter thread.
pub const STACK: usize = 1 << 30;

/// Runs `f` on a thread with the command's stack size and waits for it; a panic on that
/// thread is re-raised here, so libFuzzer sees it as a crash.
pub fn on_big_stack<F: FnOnce() + Send>(f: F) {
    std::thread::scope(|s| {
        let h = std::thread::Builder::new().stack_size(STACK).spawn_scoped(s, f).expect("spawn the case thread");
        if let Err(p) = h.join() {
            std::panic::resume_unwind(p);
        }
    });
}

/// Renders a diagnostic against `map` and checks the text names it.
pub fn render_checked(map: &SourceMap, d: &Diagnostic) {
    let text = render(map, d, RenderOptions::default());
    assert!(text.contains(d.message.lines().next().unwrap_or("")), "{text}");
}

/// The fuzz input as text (invalid UTF-8 is replaced, as no reader of ours accepts it).
pub fn text(data: &[u8]) -> String {
    String::from_utf8_lossy(data).into_owned()
}

/// Runs a program as `ccl run` would, with small budgets: the top-level statements, then
/// `main` (if declared) for at most 16 steps. Every diagnostic is rendered. The steps run
/// twice, as `ccl run` steps them and as a simulated tile does (`Run::step_unobserved`, which
/// passes settled commands over as a whole): both must print the same, stop the same way and
/// leave the same variables.
pub fn run_program(text: &str) {
    let observed = run_once(text, true);
    let unobserved = run_once(text, false);
    // (A wall-clock limit may cut either run at another step.)
    let timed = |r: &Outcome| r.stop.as_deref().is_some_and(|m| m.contains("time limit"));
    if !timed(&observed) && !timed(&unobserved) {
        let same_cells = observed.cells.len() == unobserved.cells.len()
            && observed.cells.iter().zip(&unobserved.cells).all(|((a, pa), (b, pb))| alike(a, b) && alike(pa, pb));
        assert!(
            observed.printed == unobserved.printed && observed.stop == unobserved.stop && same_cells,
            "the two step paths differ: {:?} / {:?}, printed {:?} / {:?}, cells {} / {} (same: {same_cells})",
            observed.stop,
            unobserved.stop,
            String::from_utf8_lossy(&observed.printed),
            String::from_utf8_lossy(&unobserved.printed),
            observed.cells.len(),
            unobserved.cells.len()
        );
    }
}

/// The same value, where two closures made by the two runs count as alike (a closure is
/// compared by identity within one run).
fn alike(a: &ccl_runtime::value::Value, b: &ccl_runtime::value::Value) -> bool {
    use ccl_runtime::value::Value;
    match (a, b) {
        (Value::Closure(_), Value::Closure(_)) => true,
        (Value::List(x), Value::List(y)) => x.len() == y.len() && x.iter().zip(y.iter()).all(|(p, q)| alike(p, q)),
        (Value::Record(x), Value::Record(y)) => {
            x.fields == y.fields && x.values.iter().zip(y.values.iter()).all(|(p, q)| alike(p, q))
        }
        _ => ccl_runtime::value::identical(a, b),
    }
}

/// What one run of [`run_once`] did: its output, how it stopped, its variables (value and
/// memory).
struct Outcome {
    printed: Vec<u8>,
    stop: Option<String>,
    cells: Vec<(ccl_runtime::value::Value, ccl_runtime::value::Value)>,
}

fn run_once(text: &str, observed: bool) -> Outcome {
    use ccl_runtime::machine::Limits;
    use ccl_runtime::sched::SchedulerKind;
    use ccl_runtime::session::{Session, SessionOptions, Stop, trap_to_stop};
    use std::cell::RefCell;
    use std::rc::Rc;
    let opts = SessionOptions { argv: vec!["fuzz.ccl".into()], ..Default::default() };
    let printed = Rc::new(RefCell::new(Vec::new()));
    let out: Box<dyn std::io::Write> = Box::new(Shared(printed.clone()));
    let limits = Limits { max_depth: 2_000, ..fuzz_limits() };
    let mut s = Session::new(&opts, Rc::new(RefCell::new(out)), limits);
    let r = (|| -> Result<(), Stop> {
        s.load_source("fuzz.ccl", text)?;
        if s.has_program("main") {
            // A step's work without calls grows with the program (a thousand composed
            // instances): the case stops after 16 steps or 2 s, whichever comes first.
            let started = std::time::Instant::now();
            let mut run = s.start("main", SchedulerKind::Ordered)?;
            for n in 1..=16 {
                if started.elapsed() > std::time::Duration::from_secs(2) {
                    return Err(Stop::Interrupt);
                }
                if observed {
                    s.run_steps(&mut run, Some(n), Some(&mut |_| {}))?;
                } else {
                    run.step_unobserved(&mut s.machine).map_err(trap_to_stop)?;
                }
            }
        }
        Ok(())
    })();
    let stop = match &r {
        Ok(()) => None,
        Err(Stop::Error(d)) => {
            render_checked(&s.map, d);
            Some(d.message.clone())
        }
        Err(Stop::Exit) => Some("exit".into()),
        Err(Stop::Interrupt) => Some("time limit (the case's 2 s)".into()),
    };
    let cells = s.machine.cells.iter().map(|c| (c.val.clone(), c.prev.clone())).collect();
    let printed = printed.borrow().clone();
    Outcome { printed, stop, cells }
}

/// A writer into a shared buffer.
struct Shared(std::rc::Rc<std::cell::RefCell<Vec<u8>>>);

impl std::io::Write for Shared {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// The budgets of a fuzzed run: small enough that a case takes milliseconds (a counted call
/// budget, a wall-clock safety net, 64 MiB of values).
fn fuzz_limits() -> ccl_runtime::machine::Limits {
    ccl_runtime::machine::Limits {
        step_calls: Some(20_000),
        step_time: Some(std::time::Duration::from_secs(1)),
        memory: 64 << 20,
        ..ccl_runtime::machine::Limits::default()
    }
}
