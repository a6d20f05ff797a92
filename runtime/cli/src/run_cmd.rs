//! `ccl run`.

use crate::cli::{RunArgs, SchedulerArg};
use ccl_runtime::machine::Limits;
use ccl_runtime::sched::SchedulerKind;
use ccl_runtime::session::{Session, SessionOptions, Stop};
use std::cell::RefCell;
use std::io::Write;
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Installs the Ctrl-C handler once and returns the flag it sets.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let f = Arc::new(AtomicBool::new(false));
        let g = f.clone();
        // If a handler cannot be installed, Ctrl-C simply kills the process.
        let _ = ctrlc::set_handler(move || g.store(true, Ordering::SeqCst));
        f
    })
    .clone()
}

/// Options of one program run (shared by `ccl run` and `ccl test`).
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// The file.
    pub file: std::path::PathBuf,
    /// ARGV after the file.
    pub args: Vec<String>,
    /// Step limit.
    pub steps: Option<u64>,
    /// Scheduler.
    pub scheduler: SchedulerArg,
    /// Seed.
    pub seed: u64,
    /// `-I` directories.
    pub include: Vec<std::path::PathBuf>,
    /// Max lambda depth.
    pub max_depth: u32,
    /// Memory budget of values.
    pub max_memory: usize,
    /// Wall-clock limit of one step.
    pub max_step_time: Option<std::time::Duration>,
    /// Call budget of one step.
    pub max_step_calls: Option<u64>,
    /// Print fired guards to stderr.
    pub trace: bool,
    /// Bus URI for the `bus` natives (`--bus`); without one they fail with "no bus attached".
    pub bus: Option<String>,
    /// Node id on that bus (`--node`).
    pub node: i64,
}

/// What a run produced.
pub struct RunResult {
    /// Exit status.
    pub status: i32,
    /// The rendered diagnostic, if the run failed.
    pub error: Option<String>,
    /// The first line of the diagnostic's message.
    pub message: Option<String>,
    /// The run stopped because it reached the step limit.
    pub hit_step_limit: bool,
    /// Values from outside (datagrams) dropped for not having the type the program expects.
    pub outside_dropped: u64,
}

/// Runs a program, printing to `out`, diagnostics rendered (not printed) in the result.
pub fn execute(spec: &RunSpec, out: Rc<RefCell<Box<dyn Write>>>, color: bool, interrupt: Arc<AtomicBool>) -> RunResult {
    let mut argv = vec![spec.file.display().to_string()];
    argv.extend(spec.args.iter().cloned());
    let opts = SessionOptions {
        argv,
        seed: spec.seed,
        include_dirs: spec.include.clone(),
        use_ccl_path: true,
        max_depth: Some(spec.max_depth),
    };
    // The bus is attached before anything runs, so a bad URI or a port in use is reported at
    // once, as one line.
    let node = match spec.bus.as_deref().map(|uri| crate::bus_natives::attach(uri, spec.node)).transpose() {
        Ok(n) => n,
        Err(e) => {
            let message = format!("ccl run: {e}");
            return RunResult {
                status: e.exit_code(),
                error: Some(format!("{message}\n")),
                message: Some(message),
                hit_step_limit: false,
                outside_dropped: 0,
            };
        }
    };
    let limits = Limits {
        interrupt,
        memory: spec.max_memory,
        step_time: spec.max_step_time,
        step_calls: spec.max_step_calls,
        ..Limits::default()
    };
    let mut session = Session::new(&opts, out, limits);
    if let Some(node) = node {
        session.registry_mut().insert("bus", crate::bus_natives::module(node));
    }
    let result = (|| -> Result<bool, Stop> {
        session.load_file(&spec.file)?;
        if !session.has_program("main") {
            return Ok(false);
        }
        let kind = match spec.scheduler {
            SchedulerArg::Ordered => SchedulerKind::Ordered,
            SchedulerArg::RandomEpoch => SchedulerKind::RandomEpoch { seed: spec.seed },
        };
        let mut run = session.start("main", kind)?;
        if spec.trace {
            let spans: Vec<_> = run.program.commands.iter().map(|c| c.guard_span).collect();
            let map = session.map.clone();
            let mut fired = |i: usize| eprintln!("fired {} at {}", map.snippet(spans[i]), map.location(spans[i]));
            session.run_steps(&mut run, spec.steps, Some(&mut fired))
        } else {
            session.run_steps(&mut run, spec.steps, None)
        }
    })();
    let _ = session.out.borrow_mut().flush();
    let outside_dropped = session.machine.outside_dropped;
    match result {
        Ok(hit) => RunResult { status: 0, error: None, message: None, hit_step_limit: hit, outside_dropped },
        Err(Stop::Exit) => RunResult { status: 0, error: None, message: None, hit_step_limit: false, outside_dropped },
        Err(Stop::Interrupt) => RunResult {
            status: 130,
            error: Some("interrupted\n".into()),
            message: Some("interrupted".into()),
            hit_step_limit: false,
            outside_dropped,
        },
        Err(Stop::Error(d)) => RunResult {
            status: d.exit_code(),
            error: Some(session.render(&d, color)),
            message: Some(d.message.clone()),
            hit_step_limit: false,
            outside_dropped,
        },
    }
}

/// `ccl run`: exit status 0 / 65 load-time error / 70 run-time error / 130 interrupt; 64 for a
/// bad `--bus` URI or `--node`, 74 when the bus cannot be opened.
pub fn run(a: &RunArgs) -> i32 {
    let spec = RunSpec {
        file: a.file.clone(),
        args: a.args.clone(),
        steps: a.steps,
        scheduler: a.scheduler,
        seed: a.seed,
        include: a.load.include.clone(),
        max_depth: a.load.max_depth,
        max_memory: a.load.max_memory,
        max_step_time: a.max_step_time,
        max_step_calls: a.max_step_calls,
        trace: a.trace,
        bus: a.bus.clone(),
        node: a.node,
    };
    let closed = Rc::new(std::cell::Cell::new(false));
    let out: Box<dyn Write> = Box::new(PipeWatch { inner: std::io::stdout(), closed: closed.clone() });
    let r = execute(&spec, Rc::new(RefCell::new(out)), crate::term::stderr_color(), interrupt_flag());
    // The reader of stdout went away (`ccl run p.ccl | head`): the program's `print` failed and
    // stopped it, which is the reader's choice, not the program's error. End quietly, as the
    // other commands do (`crate::BROKEN_PIPE_STATUS`).
    if closed.get() && r.status != 0 {
        return crate::BROKEN_PIPE_STATUS;
    }
    if let Some(e) = r.error {
        eprint!("{e}");
    }
    if r.outside_dropped > 0 {
        eprintln!(
            "ccl run: note: {} value{} received from outside dropped: not of the type the program expects",
            r.outside_dropped,
            if r.outside_dropped == 1 { "" } else { "s" }
        );
    }
    r.status
}

/// Stdout that remembers whether a write found the pipe closed.
struct PipeWatch {
    inner: std::io::Stdout,
    closed: Rc<std::cell::Cell<bool>>,
}

impl PipeWatch {
    fn watch<T>(&self, r: std::io::Result<T>) -> std::io::Result<T> {
        if r.as_ref().is_err_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe) {
            self.closed.set(true);
        }
        r
    }
}

impl Write for PipeWatch {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.inner.write(buf);
        self.watch(r)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.inner.flush();
        self.watch(r)
    }
}
