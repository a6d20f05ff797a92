//! The REPL's state and evaluation, independent of how input is read (a line editor on a
//! terminal, or lines from a pipe): one [`Session`] with the standard library pre-included,
//! the files loaded so far, and the last program run.

use super::format::{Out, SCRATCH_PROGRAM, echo_line, guard_labels};
use super::input;
use ccl_lang::diagnostic::Diagnostic;
use ccl_lang::include::LoadedSource;
use ccl_runtime::machine::Limits;
use ccl_runtime::sched::{Run, SchedulerKind};
use ccl_runtime::session::{Session, SessionOptions, Stop, trap_to_stop};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// What the REPL includes before the first input (and again after `:reset`), silently.
pub const PRELUDE: &str = "include standard\ninclude math\n";

/// Whether to go on reading input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Read the next input.
    Continue,
    /// Stop (`:quit`, or `exit()` at top level).
    Quit,
}

/// How a REPL is set up.
pub struct Config {
    /// `-I` directories.
    pub include_dirs: Vec<PathBuf>,
    /// Deepest lambda nesting.
    pub max_depth: u32,
    /// Where results and `print` output go.
    pub out: Box<dyn Write>,
    /// Where diagnostics go.
    pub err: Box<dyn Write>,
    /// Colour in diagnostics.
    pub color: bool,
    /// Set (by Ctrl-C) to interrupt a long evaluation or run.
    pub interrupt: Arc<AtomicBool>,
}

/// The last program started with `:run`.
pub struct LastRun {
    /// The program's name.
    pub name: String,
    /// The run (its state stays inspectable after it ends).
    pub run: Run,
    /// `instance: guard` of each guarded command.
    pub labels: Vec<String>,
    /// Why it ended, once it has.
    pub ended: Option<String>,
}

/// Commands and behaviour a front end adds to the REPL (`ccl sim --inspect`): it sees every
/// input first and may handle it.
pub trait Extension {
    /// A `:` command line, before the REPL's own commands; `None` leaves it to the REPL.
    fn command(&mut self, repl: &mut Repl, line: &str) -> Option<Flow>;
    /// A statement input, before it runs; `None` leaves it to the REPL.
    fn statement(&mut self, repl: &mut Repl, text: &str) -> Option<Flow>;
    /// Lines `:help` adds after the REPL's own.
    fn help(&self) -> Vec<String>;
    /// The commands it adds, for completion and highlighting: name, and whether it takes
    /// arguments.
    fn commands(&self) -> Vec<(String, bool)> {
        Vec::new()
    }
}

/// The REPL.
pub struct Repl {
    /// The interpreter.
    pub session: Session,
    /// Standard output (shared with `print`).
    pub out: Out,
    err: Box<dyn Write>,
    /// Colour in diagnostics.
    pub color: bool,
    include_dirs: Vec<PathBuf>,
    max_depth: u32,
    interrupt: Arc<AtomicBool>,
    /// Files loaded (command line and `:load`), in order, for `:reload`.
    pub files: Vec<PathBuf>,
    /// Globals defined by the prelude (`:env` lists the ones after them).
    pub prelude_globals: usize,
    /// The last `:run`.
    pub run: Option<LastRun>,
    /// Print each guard that fires.
    pub trace: bool,
    /// What a front end adds (see [`Extension`]).
    pub ext: Option<Box<dyn Extension>>,
}

impl Repl {
    /// A REPL with the prelude loaded.
    pub fn new(c: Config) -> Repl {
        let out = Out::new(c.out);
        let session = new_session(&c.include_dirs, c.max_depth, &out, &c.interrupt);
        let mut r = Repl {
            session,
            out,
            err: c.err,
            color: c.color,
            include_dirs: c.include_dirs,
            max_depth: c.max_depth,
            interrupt: c.interrupt,
            files: Vec::new(),
            prelude_globals: 0,
            run: None,
            trace: false,
            ext: None,
        };
        r.load_prelude();
        r
    }

    fn load_prelude(&mut self) {
        let src = LoadedSource { key: "<prelude>".into(), name: "<prelude>".into(), text: PRELUDE.into() };
        let _ = self.exec_source(src, false);
        self.prelude_globals = self.session.checker.globals().len();
    }

    /// Forgets every definition and the last run: a fresh session with the prelude. The list
    /// of loaded files is kept (for `:reload`) unless `forget_files`.
    pub fn reset(&mut self, forget_files: bool) {
        self.run = None;
        self.session = new_session(&self.include_dirs, self.max_depth, &self.out, &self.interrupt);
        self.load_prelude();
        if forget_files {
            self.files.clear();
        }
    }

    /// Evaluates one input: a `:` command, or top-level statements.
    pub fn eval(&mut self, text: &str) -> Flow {
        if let Some(mut ext) = self.ext.take() {
            let handled = if input::is_command(text) {
                ext.command(self, text.trim())
            } else if input::is_blank(text) {
                None
            } else {
                ext.statement(self, text)
            };
            self.ext = Some(ext);
            if let Some(flow) = handled {
                self.out.finish();
                return flow;
            }
        }
        if input::is_command(text) {
            return super::commands::run(self, text.trim());
        }
        if input::is_blank(text) {
            return Flow::Continue;
        }
        let src = LoadedSource { key: "<repl>".into(), name: "<repl>".into(), text: text.into() };
        let flow = self.exec_source(src, true);
        self.out.finish();
        flow
    }

    /// Loads a file as if its statements were typed (their results are shown; the statements
    /// of files it includes run silently). Remembers it for `:reload`.
    pub fn load_file(&mut self, path: &Path) -> Flow {
        let src = match self.session.loader.read_root(path) {
            Ok(s) => s,
            Err(why) => {
                self.report(&why);
                return Flow::Continue;
            }
        };
        if !self.files.iter().any(|f| f == path) {
            self.files.push(path.to_path_buf());
        }
        let flow = self.exec_source(src, true);
        self.out.finish();
        flow
    }

    /// Parses `src`, then runs its statements one by one, showing each result of a statement
    /// of `src` itself when `show` is set; stops at the first failure.
    fn exec_source(&mut self, src: LoadedSource, show: bool) -> Flow {
        self.exec_source_ok(src, show).0
    }

    /// [`Self::exec_source`], and whether every statement ran.
    fn exec_source_ok(&mut self, src: LoadedSource, show: bool) -> (Flow, bool) {
        self.clear_interrupt();
        let before = self.session.includes();
        let (root, stmts) = match self.session.parse_input(src) {
            Ok(x) => x,
            Err(d) => {
                self.report(&d);
                return (Flow::Continue, false);
            }
        };
        for s in &stmts {
            let from_root = s.span().file == root;
            match self.session.exec(s) {
                Ok(echo) => {
                    if show
                        && from_root
                        && let Some(line) = echo_line(&echo)
                    {
                        self.out.line(&line);
                    }
                }
                Err(stop) => {
                    if !from_root {
                        // An included file did not run to its end: let it be included again.
                        self.session.restore_includes(before);
                    }
                    self.clear_interrupt();
                    let flow = match stop {
                        Stop::Exit => Flow::Quit,
                        Stop::Interrupt => {
                            // Only Ctrl-C on a terminal interrupts; end the line its ^C echo began.
                            self.out.line("");
                            self.note("interrupted");
                            Flow::Continue
                        }
                        Stop::Error(d) => {
                            self.report(&d);
                            Flow::Continue
                        }
                    };
                    return (flow, false);
                }
            }
        }
        (Flow::Continue, true)
    }

    /// Writes a rendered diagnostic to the error output.
    pub fn report(&mut self, d: &Diagnostic) {
        self.out.finish();
        let text = self.session.render(d, self.color);
        let _ = self.err.write_all(text.as_bytes());
        let _ = self.err.flush();
    }

    /// Writes a short message to the error output.
    pub fn note(&mut self, msg: &str) {
        self.out.finish();
        let _ = writeln!(self.err, "{msg}");
        let _ = self.err.flush();
    }

    fn clear_interrupt(&self) {
        self.interrupt.store(false, Ordering::SeqCst);
    }

    /// `:run p(3) N`: declares the instance as the program [`SCRATCH_PROGRAM`] (hidden from
    /// `:programs`), then starts it as [`Self::start_run`] does; the run is called `expr`.
    pub fn start_instance(&mut self, expr: &str, steps: u64) {
        // The instance on a line of its own, so that a diagnostic shows only what was typed.
        let text = format!("program {SCRATCH_PROGRAM}() :=\n{expr}");
        let src = LoadedSource { key: "<:run>".into(), name: "<:run>".into(), text: text.into() };
        if let (Flow::Continue, true) = self.exec_source_ok(src, false) {
            self.start_named(SCRATCH_PROGRAM, &super::format::one_line(expr), steps);
        }
    }

    /// `:run PROG N`: starts a fresh run of a declared program and runs `steps` steps.
    pub fn start_run(&mut self, name: &str, steps: u64) {
        self.start_named(name, name, steps);
    }

    /// Starts program `program`, shown as `name`, and runs `steps` steps.
    fn start_named(&mut self, program: &str, name: &str, steps: u64) {
        // Starting replaces the machine's program cells, so the old run cannot be kept.
        self.run = None;
        self.clear_interrupt();
        let result = self.session.start(program, SchedulerKind::Ordered);
        self.clear_interrupt();
        match result {
            Ok(run) => {
                let labels = guard_labels(&self.session.map, &run.program);
                self.run = Some(LastRun { name: name.to_string(), run, labels, ended: None });
                self.steps(steps);
            }
            Err(Stop::Error(mut d)) => {
                // A program with parameters: here it runs as an instance, `:run p(1)`.
                if let Some(id) = self.session.checker.lookup_program(program) {
                    let params = &self.session.checker.program(id).params;
                    if !params.is_empty() {
                        let args: Vec<String> = (1..=params.len()).map(|i| i.to_string()).collect();
                        d.hint = Some(format!("give it arguments: :run {program}({})", args.join(", ")));
                    }
                }
                self.report(&d)
            }
            Err(Stop::Exit) => self.out.line(&format!("[{name}: ended by exit() in its initializers]")),
            Err(Stop::Interrupt) => {
                self.out.line("");
                self.out.line(&format!("[{name}: interrupted in its initializers]"));
            }
        }
    }

    /// Runs `n` more steps of the last run, then prints where it is.
    pub fn steps(&mut self, n: u64) {
        let Some(mut lr) = self.run.take() else {
            self.note("no program is running; start one with :run PROG");
            return;
        };
        self.step_run(&mut lr, n);
        self.run = Some(lr);
    }

    fn step_run(&mut self, lr: &mut LastRun, n: u64) {
        if let Some(why) = &lr.ended {
            let msg = format!("the run of {} has ended ({why}); start it again with :run {}", lr.name, lr.name);
            self.note(&msg);
            return;
        }
        self.clear_interrupt();
        let out = self.out.clone();
        let trace = self.trace;
        let mut failure = None;
        for _ in 0..n {
            let step = lr.run.steps + 1;
            let labels = &lr.labels;
            let mut fired = |i: usize| {
                if trace {
                    out.line(&format!("step {step} fired {}", labels.get(i).map_or("?", String::as_str)));
                }
            };
            if let Err(t) = lr.run.step(&mut self.session.machine, &mut fired) {
                failure = Some((step, trap_to_stop(t)));
                break;
            }
        }
        self.clear_interrupt();
        let name = &lr.name;
        match failure {
            None => {
                let s = lr.run.steps;
                self.out.line(&format!("[{name}: {s} step{}]", if s == 1 { "" } else { "s" }));
            }
            Some((step, Stop::Interrupt)) => {
                // The interrupted step was cut short; the run can go on. (Only Ctrl-C on a
                // terminal interrupts: end the line its ^C echo began.)
                self.out.line("");
                self.out.line(&format!("[{name}: interrupted in step {step}]"));
            }
            Some((step, Stop::Exit)) => {
                self.out.line(&format!("[{name}: ended by exit() in step {step}]"));
                lr.ended = Some(format!("exit() in step {step}"));
            }
            Some((step, Stop::Error(d))) => {
                self.report(&d);
                self.out.line(&format!("[{name}: stopped by an error in step {step}]"));
                lr.ended = Some(format!("error in step {step}"));
            }
        }
    }

    /// The field names of every global record, by path (`r`, `r.inner`, ...), for completion
    /// after `r.`.
    pub fn record_fields(&self) -> std::collections::HashMap<String, Vec<String>> {
        let c = &self.session.checker;
        let mut out = std::collections::HashMap::new();
        let mut todo: Vec<(String, ccl_lang::types::TypeId, usize)> =
            c.globals().iter().map(|g| (g.name.to_string(), g.ty, 0)).collect();
        while let Some((path, t, depth)) = todo.pop() {
            let Some(fields) = c.record_fields(t) else { continue };
            if depth < 4 {
                todo.extend(fields.iter().map(|(n, ft)| (format!("{path}.{n}"), *ft, depth + 1)));
            }
            out.insert(path, fields.into_iter().map(|(n, _)| n.to_string()).collect());
        }
        out
    }

    /// Names to offer for completion: globals and programs.
    pub fn completion_names(&self) -> (Vec<String>, Vec<String>) {
        let mut globals: Vec<String> = self.session.checker.globals().iter().map(|g| g.name.to_string()).collect();
        globals.sort();
        globals.dedup();
        let programs = self
            .session
            .checker
            .program_names()
            .iter()
            .map(|n| n.to_string())
            .filter(|n| n != SCRATCH_PROGRAM)
            .collect();
        (globals, programs)
    }
}

fn new_session(include_dirs: &[PathBuf], max_depth: u32, out: &Out, interrupt: &Arc<AtomicBool>) -> Session {
    let opts = SessionOptions {
        argv: vec!["<repl>".into()],
        seed: 0,
        include_dirs: include_dirs.to_vec(),
        use_ccl_path: true,
        max_depth: Some(max_depth),
    };
    let limits = Limits { interrupt: interrupt.clone(), ..Limits::default() };
    let mut s = Session::new(&opts, out.w.clone(), limits);
    s.echo = false;
    s
}
