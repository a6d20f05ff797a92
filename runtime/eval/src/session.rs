//! A session: one interpreter instance. It loads files and REPL inputs statement by statement
//! (check, compile, run), keeps the globals and declared programs, and starts programs.
//!
//! The CLI, the REPL and the simulator (one session per tile) all go through this type.

use crate::compile::{Compiler, GlobalEnv, compile_command, run_unit};
use crate::loader::FsLoader;
use crate::machine::{Cell, Limits, Machine, Trap, TrapKind};
use crate::natives::{NativeDef, NativeRegistry, arm, math, std_lib, testbed_stub, udp};
use crate::program::{DeclaredProgram, Instantiator, trap_diag};
use crate::sched::{Run, SchedulerKind};
use crate::value::{Value, show};
use ccl_lang::ast::*;
use ccl_lang::diagnostic::Diagnostic;
use ccl_lang::include::{IncludeState, LoadedSource, SourceLoader, parse_with_includes};
use ccl_lang::source::{FileId, SourceMap};
use ccl_lang::types::{Checker, GlobalId, GlobalKind, ProgNode, StmtOutcome};
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// The evaluation stack's capacity [`Session::trim`] keeps (values): what a step of a tile
/// program needs.
const TRIMMED_STACK: usize = 256;
/// How a session is configured.
#[derive(Clone, Debug, Default)]
pub struct SessionOptions {
    /// `ARGV` of the program (the file first).
    pub argv: Vec<String>,
    /// Seed of `rand` (and of the random-epoch scheduler when not given separately).
    pub seed: u64,
    /// `-I` directories.
    pub include_dirs: Vec<PathBuf>,
    /// Also search `CCL_PATH`.
    pub use_ccl_path: bool,
    /// Deepest lambda nesting.
    pub max_depth: Option<u32>,
}

/// Why loading or running stopped.
#[derive(Debug)]
pub enum Stop {
    /// An error (load-time or run-time, see [`Diagnostic::exit_code`]).
    Error(Box<Diagnostic>),
    /// `exit()` was called.
    Exit,
    /// Interrupted (Ctrl-C).
    Interrupt,
}

impl Stop {
    /// The process exit status for this stop.
    pub fn exit_code(&self) -> i32 {
        match self {
            Stop::Error(d) => d.exit_code(),
            Stop::Exit => 0,
            Stop::Interrupt => 130,
        }
    }
}

impl From<Diagnostic> for Stop {
    fn from(d: Diagnostic) -> Stop {
        Stop::Error(Box::new(d))
    }
}

/// Converts a trap into a stop.
pub fn trap_to_stop(t: Trap) -> Stop {
    match *t.0 {
        TrapKind::Exit => Stop::Exit,
        TrapKind::Interrupt => Stop::Interrupt,
        _ => match t.to_diagnostic() {
            Some(d) => Stop::Error(Box::new(d)),
            None => Stop::Exit,
        },
    }
}

/// What one statement did (for the REPL's output).
#[derive(Clone, Debug)]
pub enum Echo {
    /// An expression: its value and type.
    Value {
        /// The value.
        value: Value,
        /// The type, printed.
        ty: String,
    },
    /// `x := e` (defined or assigned): name, type, value.
    Binding {
        /// The variable.
        name: Rc<str>,
        /// Its type, printed.
        ty: String,
        /// Its value after the statement.
        value: Value,
    },
    /// `fun f ...` or `external ...`: name and type.
    Function {
        /// The name.
        name: Rc<str>,
        /// Its type, printed.
        ty: String,
    },
    /// `program p ...`.
    Program(Rc<str>),
    /// Nothing to show (an include).
    Nothing,
}

/// One interpreter instance.
pub struct Session {
    /// Every source file loaded.
    pub map: SourceMap,
    /// The type checker with the globals' types.
    pub checker: Checker,
    /// The machine with the globals' values.
    pub machine: Machine,
    natives: Vec<Option<(Rc<str>, NativeDef)>>,
    registry: NativeRegistry,
    includes: IncludeState,
    /// The include search.
    pub loader: FsLoader,
    declared: Vec<DeclaredProgram>,
    /// Where `print` and echoes go.
    pub out: std_lib::Output,
    /// Echo top-level expression values (file mode) as they run.
    pub echo: bool,
}

impl Session {
    /// A session with the standard native modules (`std`, `math`, `udp`, `arm`) and stubs of
    /// the host bindings (`tile`, `bus`) whose functions fail until a host replaces them
    /// (`registry_mut().insert`): programs including `testbed` or `bus` check everywhere.
    pub fn new(opts: &SessionOptions, out: std_lib::Output, limits: Limits) -> Session {
        let mut registry = NativeRegistry::empty();
        registry.insert(
            "std",
            std_lib::module(out.clone(), std_lib::StdConfig { argv: opts.argv.clone(), seed: opts.seed }),
        );
        registry.insert("math", math::module());
        registry.insert("udp", udp::module());
        registry.insert("arm", arm::module());
        registry.insert("tile", testbed_stub::tile_stub());
        registry.insert("bus", testbed_stub::bus_stub());
        let mut limits = limits;
        if let Some(d) = opts.max_depth {
            limits.max_depth = d;
        }
        Session {
            map: SourceMap::new(),
            checker: Checker::new(),
            machine: Machine::new(limits),
            natives: Vec::new(),
            registry,
            includes: IncludeState::new(),
            loader: FsLoader::new(&opts.include_dirs, opts.use_ccl_path),
            declared: Vec::new(),
            out,
            echo: true,
        }
    }

    /// The native modules (to add host bindings before loading).
    pub fn registry_mut(&mut self) -> &mut NativeRegistry {
        &mut self.registry
    }

    /// The native modules.
    pub fn registry(&self) -> &NativeRegistry {
        &self.registry
    }

    fn write_out(&self, s: &str) {
        use std::io::Write;
        let mut o = self.out.borrow_mut();
        let _ = o.write_all(s.as_bytes()).and_then(|_| o.flush());
    }

    /// Loads and runs a file's top-level statements.
    pub fn load_file(&mut self, path: &Path) -> Result<(), Stop> {
        let src = self.loader.read_root(path)?;
        self.includes.mark(&src.key);
        let id = self.map.add(src.name, src.text);
        let stmts = parse_with_includes(&mut self.map, id, &src.key, &mut self.loader, &mut self.includes)?;
        for s in &stmts {
            self.exec(s)?;
        }
        Ok(())
    }

    /// Loads and runs source text given directly (`name` is shown in diagnostics and is the
    /// include key: its includes are looked for relative to it).
    pub fn load_source(&mut self, name: &str, text: &str) -> Result<Vec<Echo>, Stop> {
        let id = self.map.add(name, text);
        self.load_file_id(id, name)
    }

    /// Loads and runs a bundled program: its includes come from the bundled files (and the
    /// search path), never from the current directory.
    pub fn load_bundled(&mut self, name: &str, text: &str) -> Result<Vec<Echo>, Stop> {
        let key = crate::loader::bundled_key(name);
        self.includes.mark(&key);
        let id = self.map.add_shared(name, text);
        self.load_file_id(id, &key)
    }

    fn load_file_id(&mut self, id: FileId, key: &str) -> Result<Vec<Echo>, Stop> {
        let before_files = self.map.len();
        let stmts = match parse_with_includes(&mut self.map, id, key, &mut self.loader, &mut self.includes) {
            Ok(s) => s,
            Err(d) => {
                let _ = before_files;
                return Err(d.into());
            }
        };
        let mut echoes = Vec::new();
        for s in &stmts {
            echoes.push(self.exec(s)?);
        }
        Ok(echoes)
    }

    /// Parses `text` as one REPL input without running it (for `:type`).
    pub fn type_of(&mut self, text: &str) -> Result<String, Diagnostic> {
        let id = self.map.add("<repl>", text);
        let e = ccl_lang::syntax::parse_expr(id, text)?;
        let snap = self.checker.snapshot();
        let r = self.checker.check_expr(&self.map, &e).map(|t| self.checker.show(t));
        self.checker.rollback(snap);
        r
    }

    /// Checks, compiles and runs one top-level statement. On failure nothing changes.
    pub fn exec(&mut self, stmt: &Stmt) -> Result<Echo, Stop> {
        // Whatever the statement does to globals, cached guards must look again.
        self.machine.globals_changed();
        let snap = self.checker.snapshot();
        let nglobals = self.machine.globals.len();
        let ndeclared = self.declared.len();
        let r = self.exec_inner(stmt);
        match r {
            Ok(e) => {
                self.checker.commit();
                Ok(e)
            }
            Err(stop) => {
                self.checker.rollback(snap);
                self.machine.globals.truncate(nglobals);
                self.machine.natives.truncate(nglobals);
                self.natives.truncate(nglobals);
                self.declared.truncate(ndeclared);
                Err(stop)
            }
        }
    }

    /// Checks one statement without running it (the statement's effects on types are kept
    /// when it succeeds, and undone when it fails).
    pub fn check_stmt_only(&mut self, stmt: &Stmt) -> Result<(), Diagnostic> {
        let snap = self.checker.snapshot();
        let r = (|| {
            if let Stmt::External(x) = stmt {
                self.resolve_native(x).map_err(|s| match s {
                    Stop::Error(d) => *d,
                    _ => Diagnostic::bare("unexpected stop"),
                })?;
            }
            self.checker.check_stmt(&self.map, stmt).map(|_| ())
        })();
        match r {
            Ok(()) => {
                self.checker.commit();
                Ok(())
            }
            Err(d) => {
                self.checker.rollback(snap);
                Err(d)
            }
        }
    }

    fn genv(&self) -> GlobalEnv<'_> {
        GlobalEnv { checker: &self.checker, natives: &self.natives }
    }

    fn exec_inner(&mut self, stmt: &Stmt) -> Result<Echo, Stop> {
        if let Stmt::External(x) = stmt {
            self.bind_external(x)?;
        }
        let outcome = self.checker.check_stmt(&self.map, stmt)?;
        match (stmt, outcome) {
            (_, StmtOutcome::Include) => Ok(Echo::Nothing),
            (Stmt::Expr(e), StmtOutcome::Expr(t)) => {
                let unit = Compiler::new(self.genv(), None).unit(e);
                let v = self.machine.metered(|m| run_unit(m, unit.frame, |m| (unit.code)(m))).map_err(trap_to_stop)?;
                let ty = self.checker.show(t);
                if self.echo && !v.is_unit() {
                    self.write_out(&format!("{}\n", show(&v)));
                }
                Ok(Echo::Value { value: v, ty })
            }
            (Stmt::Assign(lv, e), StmtOutcome::Defined(id)) => {
                self.push_global(id, None);
                let unit = Compiler::new(self.genv(), None).unit(e);
                let v = self.machine.metered(|m| run_unit(m, unit.frame, |m| (unit.code)(m))).map_err(trap_to_stop)?;
                self.machine.globals[id.0 as usize] = Cell::new(v.clone());
                Ok(self.binding_echo(&lv.root.text, id))
            }
            (Stmt::Assign(lv, e), StmtOutcome::Assigned(id)) => {
                let cmd = Command::Assign(lv.clone(), e.clone());
                let unit = compile_command(Compiler::new(self.genv(), None), &cmd);
                self.machine.metered(|m| run_unit(m, unit.frame, |m| (unit.code)(m))).map_err(trap_to_stop)?;
                Ok(self.binding_echo(&lv.root.text, id))
            }
            (Stmt::Fun(f), StmtOutcome::Defined(id) | StmtOutcome::Assigned(id)) => {
                if id.0 as usize >= self.machine.globals.len() {
                    self.push_global(id, None);
                }
                let lam = ccl_lang::types::fun_as_lambda(f);
                let unit = Compiler::new(self.genv(), None).unit(&lam);
                let mut v =
                    self.machine.metered(|m| run_unit(m, unit.frame, |m| (unit.code)(m))).map_err(trap_to_stop)?;
                if self.map.get(f.span.file).name == crate::loader::bundled_key("standard.ccl") {
                    v = crate::compile::intrinsics::replace(&f.name.text, &v).unwrap_or(v);
                }
                self.machine.globals[id.0 as usize].assign(v);
                let ty = self.checker.show(self.checker.global(id).ty);
                Ok(Echo::Function { name: f.name.text.clone(), ty })
            }
            (Stmt::External(x), StmtOutcome::Defined(id)) => {
                let def = self.resolve_native(x)?;
                self.push_global(id, Some((x.name.text.clone(), def)));
                let ty = self.external_type(id);
                Ok(Echo::Function { name: x.name.text.clone(), ty })
            }
            (Stmt::Program(p), StmtOutcome::Program(pid)) => {
                let lists = self.eval_compose_lists(pid)?;
                while self.declared.len() <= pid.0 as usize {
                    self.declared.push(DeclaredProgram::default());
                }
                self.declared[pid.0 as usize] = DeclaredProgram { compose_lists: lists };
                Ok(Echo::Program(p.name.text.clone()))
            }
            _ => Ok(Echo::Nothing),
        }
    }

    fn push_global(&mut self, id: GlobalId, native: Option<(Rc<str>, NativeDef)>) {
        debug_assert_eq!(id.0 as usize, self.machine.globals.len());
        self.machine.globals.push(Cell::default());
        self.machine.natives.push(native.as_ref().map(|(_, d)| d.func.clone()));
        self.natives.push(native);
    }

    fn binding_echo(&self, name: &Rc<str>, id: GlobalId) -> Echo {
        Echo::Binding {
            name: name.clone(),
            ty: self.checker.show(self.checker.global(id).ty),
            value: self.machine.globals[id.0 as usize].val.clone(),
        }
    }

    /// The type of an external as `t1 -> ... -> result` (or `... -> result` for varargs).
    pub fn external_type(&self, id: GlobalId) -> String {
        let g = self.checker.global(id);
        let GlobalKind::External(sig) = &g.kind else { return self.checker.show(g.ty) };
        let mut namer = ccl_lang::types::TypeNamer::new();
        let mut parts: Vec<String> = sig.params.iter().map(|p| namer.show(&self.checker.types, *p)).collect();
        if sig.varargs {
            parts.push("...".into());
        }
        if parts.is_empty() {
            parts.push("unit".into());
        }
        format!("{} -> {}", parts.join(", "), namer.show(&self.checker.types, sig.ret))
    }

    fn bind_external(&self, x: &ExternalDecl) -> Result<(), Stop> {
        self.resolve_native(x).map(|_| ())
    }

    fn resolve_native(&self, x: &ExternalDecl) -> Result<NativeDef, Stop> {
        let Some(module) = self.registry.module(&x.module) else {
            let known = self.registry.module_names().join(", ");
            return Err(Diagnostic::error(x.module_span, format!("unknown native module \"{}\"", x.module))
                .with_hint(format!("known modules: {known}"))
                .into());
        };
        // ccli's libraries prefixed their symbols with `ccl_` (`"libcclmath.so" "ccl_cos"`).
        let def = module
            .functions
            .get(&x.symbol)
            .or_else(|| x.symbol.strip_prefix("ccl_").and_then(|s| module.functions.get(s)));
        let Some(def) = def else {
            return Err(Diagnostic::error(
                x.symbol_span,
                format!("module \"{}\" has no native \"{}\"", x.module, x.symbol),
            )
            .into());
        };
        let n = x.params.len();
        let fits =
            if x.varargs { def.max_args.is_none() } else { n >= def.min_args && def.max_args.is_none_or(|m| n <= m) };
        if !fits {
            let takes = match def.max_args {
                None => format!("{} or more", def.min_args),
                Some(m) if m == def.min_args => m.to_string(),
                Some(m) => format!("{}..{m}", def.min_args),
            };
            return Err(Diagnostic::error(
                x.span,
                format!(
                    "native \"{}\" takes {takes} arguments, but is declared with {}{}",
                    x.symbol,
                    n,
                    if x.varargs { " and ..." } else { "" }
                ),
            )
            .into());
        }
        Ok(def.clone())
    }

    /// Evaluates the lists of a program's `compose` forms (constant, at declaration).
    fn eval_compose_lists(&mut self, pid: ccl_lang::types::ProgramId) -> Result<Vec<crate::list::List>, Stop> {
        let info = self.checker.program(pid).clone();
        let mut lists = Vec::new();
        let mut exprs = Vec::new();
        collect_compose(&info.body, &mut exprs);
        for e in exprs {
            let unit = Compiler::new(self.genv(), None).unit(e);
            let v = self.machine.metered(|m| run_unit(m, unit.frame, |m| (unit.code)(m))).map_err(trap_to_stop)?;
            match v {
                Value::List(l) if !l.is_empty() => lists.push(l),
                _ => {
                    return Err(Diagnostic::error(e.span, "compose needs a non-empty list")
                        .with_primary_message("this list is empty")
                        .into());
                }
            }
        }
        Ok(lists)
    }

    /// Instantiates program `name` (parameters bound, initializers run) and returns the run.
    pub fn start(&mut self, name: &str, sched: SchedulerKind) -> Result<Run, Stop> {
        let Some(pid) = self.checker.lookup_program(name) else {
            return Err(Diagnostic::bare(format!("no program named '{name}'")).into());
        };
        let inst = Instantiator::new(&self.checker, &self.natives, &self.declared, &mut self.machine).run(pid)?;
        Run::start(inst, sched, &mut self.machine).map_err(trap_to_stop)
    }

    /// Frees the type checker's state (types, the globals' and programs' signatures) of a
    /// session that will check nothing more: a simulated tile, whose program is loaded and
    /// started, runs on its machine only (a restarted tile boots a new session). Checking or
    /// starting anything afterwards starts from an empty checker.
    pub fn release_checker(&mut self) {
        self.checker = Checker::new();
    }

    /// Gives back the spare capacity loading and starting left behind: the evaluation stack
    /// the top level's deepest recursion grew (a tile of a 20x20 testbed: 200 KB of it, kept
    /// for the whole run), the cells' vector. Nothing a program can see changes; a deeper
    /// recursion later grows the stack again.
    pub fn trim(&mut self) {
        let m = &mut self.machine;
        m.stack.shrink_to(m.stack.len().max(TRIMMED_STACK));
        m.cells.shrink_to_fit();
        m.globals.shrink_to_fit();
    }

    /// Makes this session's global functions the same values as `other`'s where both hold a
    /// function made from the same source (a lambda with nothing captured or applied), so the
    /// compiled bodies are shared (see [`Run::share_code`]); returns how many. Both sessions
    /// must have loaded the same statements (their globals line up); otherwise nothing is
    /// shared.
    pub fn share_functions(&mut self, other: &Session) -> usize {
        if self.machine.globals.len() != other.machine.globals.len() || self.natives.len() != other.natives.len() {
            return 0;
        }
        let mut shared = 0;
        for (mine, theirs) in self.machine.globals.iter_mut().zip(&other.machine.globals) {
            if let (Value::Closure(a), Value::Closure(b)) = (&mine.val, &theirs.val)
                && a.env.is_empty()
                && b.env.is_empty()
                && a.code.span == b.code.span
                && a.code.arity == b.code.arity
                && a.code.params == b.code.params
                && !Rc::ptr_eq(a, b)
            {
                let same_prev = matches!(&mine.prev, Value::Closure(p) if Rc::ptr_eq(p, a));
                mine.val = theirs.val.clone();
                if same_prev {
                    mine.prev = theirs.val.clone();
                }
                shared += 1;
            }
        }
        shared
    }

    /// True when a program of this name is declared.
    pub fn has_program(&self, name: &str) -> bool {
        self.checker.lookup_program(name).is_some()
    }

    /// Runs up to `max_steps` steps (forever when `None`); `Ok(true)` when the step limit was
    /// reached. `fired`, when given, hears of every guarded command that fires (without it
    /// the steps are [`Run::step_unobserved`], which do the same).
    pub fn run_steps(
        &mut self,
        run: &mut Run,
        max_steps: Option<u64>,
        mut fired: Option<&mut dyn FnMut(usize)>,
    ) -> Result<bool, Stop> {
        loop {
            if max_steps.is_some_and(|n| run.steps >= n) {
                return Ok(true);
            }
            match fired.as_deref_mut() {
                Some(f) => run.step(&mut self.machine, f),
                None => run.step_unobserved(&mut self.machine),
            }
            .map_err(trap_to_stop)?;
        }
    }

    /// The diagnostic text of a stop, rendered against this session's sources.
    pub fn render(&self, d: &Diagnostic, color: bool) -> String {
        ccl_lang::render(&self.map, d, ccl_lang::RenderOptions { color })
    }

    /// Converts a trap raised while evaluating something at `span`.
    pub fn trap_diagnostic(&self, t: Trap, span: ccl_lang::Span) -> Diagnostic {
        trap_diag(t, span)
    }
}

fn collect_compose<'a>(n: &'a ProgNode, out: &mut Vec<&'a Expr>) {
    match n {
        ProgNode::Compose { list, .. } => out.push(list),
        ProgNode::Plus { left, right, .. } => {
            collect_compose(left, out);
            collect_compose(right, out);
        }
        _ => {}
    }
}

/// Makes a loader usable as a `SourceLoader` trait object.
pub fn as_loader(l: &mut FsLoader) -> &mut dyn SourceLoader {
    l
}

/// Statement-by-statement loading, for the REPL: parse an input (a line typed at the prompt or
/// a file given to `:load`) with its includes spliced, then run its statements one at a time
/// with [`Session::exec`] so that each one's [`Echo`] can be shown as soon as it has run.
impl Session {
    /// Parses one input without running it: adds `src` to the source map (under `src.name`),
    /// marks `src.key` as included, splices its includes (marking them included too) and
    /// returns the input's file id and its statements (each included file's statements follow
    /// its `Stmt::Include` marker; their spans name the included file).
    ///
    /// The key `<repl>` makes relative includes search the current directory. On error the
    /// include-once state is left as it was.
    pub fn parse_input(&mut self, src: LoadedSource) -> Result<(FileId, Vec<Stmt>), Diagnostic> {
        let before = self.includes.clone();
        self.includes.mark(&src.key);
        let id = self.map.add(src.name, src.text);
        let (map, loader, includes) = (&mut self.map, &mut self.loader, &mut self.includes);
        match parse_with_includes(map, id, &src.key, loader, includes) {
            Ok(stmts) => Ok((id, stmts)),
            Err(d) => {
                self.includes = before;
                Err(d)
            }
        }
    }

    /// The include-once state (which files are already included), to restore with
    /// [`Session::restore_includes`] when an input fails part way.
    pub fn includes(&self) -> IncludeState {
        self.includes.clone()
    }

    /// Restores the include-once state saved by [`Session::includes`], so that a file whose
    /// statements did not all run can be included again.
    pub fn restore_includes(&mut self, state: IncludeState) {
        self.includes = state;
    }
}
