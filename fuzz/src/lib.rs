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
/// `main` (if declared) for at most 16 steps. Every diagnostic is rendered.
pub fn run_program(text: &str) {
    use ccl_runtime::machine::Limits;
    use ccl_runtime::sched::SchedulerKind;
    use ccl_runtime::session::{Session, SessionOptions, Stop};
    use std::cell::RefCell;
    use std::rc::Rc;
    let opts = SessionOptions { argv: vec!["fuzz.ccl".into()], ..Default::default() };
    let out: Box<dyn std::io::Write> = Box::new(std::io::sink());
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
                    break;
                }
                s.run_steps(&mut run, Some(n), &mut |_| {})?;
            }
        }
        Ok(())
    })();
    if let Err(Stop::Error(d)) = r {
        render_checked(&s.map, &d);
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
