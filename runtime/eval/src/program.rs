//! Instantiating a declared program: the composition tree becomes cells (one per variable,
//! shared variables merged), argument values (bound top-down when the run starts) and compiled
//! initializers and guarded commands in the scheduler's order.

use crate::compile::freevars::free_vars;
use crate::compile::{
    Compiler, EvalBool, Exec, GlobalEnv, ProgEnv, Unit, compile_cached_command, compile_command, run_unit,
};
use crate::list::List;
use crate::machine::{Cell, Machine, Trap};
use crate::value::{Closure, Value};
use ccl_lang::ast::*;
use ccl_lang::diagnostic::Diagnostic;
use ccl_lang::types::{AtomicProg, Checker, ProgNode, ProgramId};
use ccl_lang::{Span, ast::Expr};
use rustc_hash::FxHashMap as HashMap;
use std::rc::Rc;

/// Values computed when a program was declared (the lists of its `compose` forms, in
/// left-to-right order of the body).
#[derive(Clone, Default)]
pub struct DeclaredProgram {
    /// One list per `compose`.
    pub compose_lists: Vec<List>,
}

/// One guarded command ready to run.
pub struct GuardedCode {
    /// The guard.
    pub guard: Unit<EvalBool>,
    /// The program cells the guard may read (see [`Compiler::guard_unit`]).
    pub guard_reads: Vec<u32>,
    /// When the guard reads the host's clock: what says when it can next be true.
    pub due: Option<crate::compile::Due>,
    /// The body's commands in order.
    pub body: Vec<Unit<Exec>>,
    /// Per command of the body: the cells an assignment to a program variable may read (its
    /// target included), `None` for the commands that always run.
    pub body_reads: Vec<Option<Vec<u32>>>,
    /// The source of the guarded command.
    pub span: Span,
    /// The guard's source text span.
    pub guard_span: Span,
    /// Which atomic instance it belongs to.
    pub instance: usize,
    /// What of it the JIT compiles (see [`crate::jit`]).
    pub jit: crate::jit::JitShape,
}

/// An initializer ready to run, with the cells it reads (checked to be initialised).
pub struct InitCode {
    /// The command.
    pub code: Unit<Exec>,
    /// Program variables the initializer reads, with the span of a use.
    pub reads: Vec<(u32, Rc<str>, Span)>,
    /// The cell it initialises, if it is a whole assignment of a local.
    pub defines: Option<u32>,
    /// Which atomic instance it belongs to.
    pub instance: usize,
}

/// A variable of a running program, for display.
#[derive(Clone, Debug)]
pub struct VarInfo {
    /// Instance label, e.g. `main/p#2`.
    pub instance: String,
    /// Variable name.
    pub name: Rc<str>,
    /// Its cell.
    pub cell: u32,
    /// A parameter (bound by instantiation) rather than a local.
    pub is_param: bool,
}

/// An instantiated program: cells allocated, arguments bound, code compiled.
pub struct Instantiated {
    /// Initializers, in run order.
    pub inits: Vec<InitCode>,
    /// Guarded commands, in step order (shared by the runs of machines built alike, see
    /// [`crate::sched::Run::share_code`]).
    pub commands: Rc<Vec<GuardedCode>>,
    /// The variables (parameters first per instance), for `:vars` and reports.
    pub vars: Vec<VarInfo>,
    /// Instance labels.
    pub instances: Vec<String>,
    /// For each instance, the globals its variables shadow (global, cell).
    pub shadows: Vec<Vec<(u32, u32)>>,
}

struct Atomic {
    prog: Rc<AtomicProg>,
    params: Vec<(Rc<str>, u32)>,
    locals: Vec<(Rc<str>, u32)>,
    label: String,
}

struct Export {
    name: Rc<str>,
    cell: u32,
    ambiguous: bool,
}

/// Builds the instance tree of a program.
pub struct Instantiator<'a> {
    checker: &'a Checker,
    env_natives: &'a [Option<(Rc<str>, crate::natives::NativeDef)>],
    declared: &'a [DeclaredProgram],
    machine: &'a mut Machine,
    parent: Vec<u32>,
    atomics: Vec<Atomic>,
    counter: usize,
}

impl<'a> Instantiator<'a> {
    /// Prepares to instantiate programs on `machine` (its cells are replaced).
    pub fn new(
        checker: &'a Checker,
        natives: &'a [Option<(Rc<str>, crate::natives::NativeDef)>],
        declared: &'a [DeclaredProgram],
        machine: &'a mut Machine,
    ) -> Instantiator<'a> {
        machine.cells.clear();
        Instantiator {
            checker,
            env_natives: natives,
            declared,
            machine,
            parent: Vec::new(),
            atomics: Vec::new(),
            counter: 0,
        }
    }

    fn new_cell(&mut self) -> u32 {
        self.machine.cells.push(Cell::default());
        self.parent.push(self.parent.len() as u32);
        self.parent.len() as u32 - 1
    }

    fn find(&mut self, mut c: u32) -> u32 {
        while self.parent[c as usize] != c {
            let p = self.parent[c as usize];
            self.parent[c as usize] = self.parent[p as usize];
            c = p;
        }
        c
    }

    fn union(&mut self, a: u32, b: u32) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            self.parent[b as usize] = a;
        }
    }

    /// Instantiates program `id` with no arguments (a `main`).
    pub fn run(mut self, id: ProgramId) -> Result<Instantiated, Diagnostic> {
        let info = self.checker.program(id).clone();
        if !info.params.is_empty() {
            return Err(Diagnostic::error(
                info.span,
                format!("program '{}' takes parameters, so it cannot be run on its own", info.name),
            )
            .with_hint("declare a program without parameters that instantiates it, e.g. program main() := p(1)"));
        }
        let label = info.name.to_string();
        self.node(&info.body, &[], id, &label)?;
        self.finish()
    }

    /// Instantiates the body `node` of program `owner`, whose parameters are `params` (cells).
    fn node(
        &mut self,
        node: &ProgNode,
        params: &[(Rc<str>, u32)],
        owner: ProgramId,
        label: &str,
    ) -> Result<Vec<Export>, Diagnostic> {
        match node {
            ProgNode::Atomic(ap) => {
                let locals: Vec<(Rc<str>, u32)> = ap.locals.iter().map(|n| (n.text.clone(), self.new_cell())).collect();
                let exports =
                    locals.iter().map(|(n, c)| Export { name: n.clone(), cell: *c, ambiguous: false }).collect();
                let label = if self.atomics.iter().any(|a| a.label == label) {
                    format!("{label}#{}", self.atomics.len())
                } else {
                    label.to_string()
                };
                self.atomics.push(Atomic { prog: ap.clone(), params: params.to_vec(), locals, label });
                Ok(exports)
            }
            ProgNode::Instance { program, args, span, .. } => self.instance(*program, args, *span, params, None, label),
            ProgNode::Plus { left, right, sharing, .. } => {
                let l = self.node(left, params, owner, label)?;
                let r = self.node(right, params, owner, label)?;
                Ok(self.share(l, r, sharing))
            }
            ProgNode::Compose { var, program, args, sharing, span, .. } => {
                let index = self.compose_index(node, owner);
                let list = self
                    .declared
                    .get(owner.0 as usize)
                    .and_then(|d| d.compose_lists.get(index))
                    .cloned()
                    .unwrap_or_default();
                let mut acc: Option<Vec<Export>> = None;
                for v in list.iter() {
                    let e = self.instance(*program, args, *span, params, Some((var, v.clone())), label)?;
                    acc = Some(match acc {
                        None => e,
                        Some(prev) => self.share(prev, e, sharing),
                    });
                }
                Ok(acc.unwrap_or_default())
            }
        }
    }

    /// The position of a `compose` node among the compose nodes of its program's body.
    fn compose_index(&self, target: &ProgNode, owner: ProgramId) -> usize {
        fn walk(n: &ProgNode, target: *const ProgNode, count: &mut usize) -> Option<usize> {
            match n {
                ProgNode::Compose { .. } => {
                    if std::ptr::eq(n, target) {
                        return Some(*count);
                    }
                    *count += 1;
                    None
                }
                ProgNode::Plus { left, right, .. } => walk(left, target, count).or_else(|| walk(right, target, count)),
                _ => None,
            }
        }
        let info = self.checker.program(owner);
        walk(&info.body, target, &mut 0).unwrap_or(0)
    }

    fn instance(
        &mut self,
        program: ProgramId,
        args: &[Expr],
        span: Span,
        params: &[(Rc<str>, u32)],
        index: Option<(&Name, Value)>,
        label: &str,
    ) -> Result<Vec<Export>, Diagnostic> {
        let info = self.checker.program(program).clone();
        let mut new_params = Vec::new();
        for (p, a) in info.params.iter().zip(args) {
            let v = self.eval_arg(a, params, index.as_ref().map(|(n, v)| (*n, v)))?;
            let v = freeze(self.checker, self.env_natives, self.machine, v);
            let c = self.new_cell();
            self.machine.cells[c as usize] = Cell::new(v);
            new_params.push((p.text.clone(), c));
        }
        let _ = span;
        self.counter += 1;
        let sub = format!("{label}/{}", info.name);
        self.node(&info.body, &new_params, program, &sub)
    }

    /// Evaluates an argument expression in the instantiating program's scope.
    fn eval_arg(
        &mut self,
        e: &Expr,
        params: &[(Rc<str>, u32)],
        index: Option<(&Name, &Value)>,
    ) -> Result<Value, Diagnostic> {
        let env = ProgEnv { vars: params.to_vec() };
        let mut c = Compiler::new(GlobalEnv { checker: self.checker, natives: self.env_natives }, Some(&env));
        let slot = index.map(|(n, _)| c.bind_slot(n.text.clone()));
        let unit = c.unit(e);
        let machine = &mut *self.machine;
        let r = machine.metered(|m| {
            run_unit(m, unit.frame, |m| {
                if let (Some(s), Some((_, v))) = (slot, index) {
                    m.stack[s] = v.clone();
                }
                (unit.code)(m)
            })
        });
        r.map_err(|t| trap_diag(t, e.span))
    }

    fn share(&mut self, left: Vec<Export>, right: Vec<Export>, sharing: &[Name]) -> Vec<Export> {
        let mut out: Vec<Export> = Vec::new();
        for s in sharing {
            if out.iter().any(|e| e.name == s.text) {
                continue;
            }
            let l = left.iter().find(|e| e.name == s.text && !e.ambiguous).map(|e| e.cell);
            let r = right.iter().find(|e| e.name == s.text && !e.ambiguous).map(|e| e.cell);
            match (l, r) {
                (Some(a), Some(b)) => {
                    self.union(a, b);
                    out.push(Export { name: s.text.clone(), cell: a, ambiguous: false });
                }
                (Some(a), None) | (None, Some(a)) => {
                    out.push(Export { name: s.text.clone(), cell: a, ambiguous: false })
                }
                (None, None) => {}
            }
        }
        for e in left.iter().chain(right.iter()) {
            if out.iter().any(|o| o.name == e.name) {
                continue;
            }
            let both = left.iter().any(|x| x.name == e.name) && right.iter().any(|x| x.name == e.name);
            out.push(Export { name: e.name.clone(), cell: e.cell, ambiguous: e.ambiguous || both });
        }
        out
    }

    fn finish(mut self) -> Result<Instantiated, Diagnostic> {
        let atomics = std::mem::take(&mut self.atomics);
        let mut resolved: Vec<(Rc<AtomicProg>, ProgEnv, String)> = Vec::new();
        for a in atomics {
            let mut vars = a.params.clone();
            for (n, c) in &a.locals {
                vars.push((n.clone(), self.find(*c)));
            }
            resolved.push((a.prog, ProgEnv { vars }, a.label));
        }
        // Every variable must be initialised by some part (needs are provided by sharing).
        let mut initialised: Vec<bool> = vec![false; self.parent.len()];
        for (ap, env, _) in &resolved {
            for s in ap.stats.iter() {
                if let ProgStat::Init(Command::Assign(lv, _)) = s
                    && lv.path.is_empty()
                    && let Some(c) = env.vars.iter().rev().find(|(n, _)| *n == lv.root.text).map(|(_, c)| *c)
                {
                    initialised[c as usize] = true;
                }
            }
        }
        for (ap, env, label) in &resolved {
            for s in ap.stats.iter() {
                if let ProgStat::Needs(names) = s {
                    for n in names {
                        if let Some(c) = env.vars.iter().rev().find(|(m, _)| *m == n.text).map(|(_, c)| *c)
                            && !initialised[c as usize]
                        {
                            return Err(Diagnostic::error(
                                n.span,
                                format!("'{}' needed by {label} is never provided", n.text),
                            )
                            .with_hint(format!(
                                "share '{}' with a part that initialises it: ... + q() sharing {}",
                                n.text, n.text
                            )));
                        }
                    }
                }
            }
        }
        let mut out = Instantiated {
            inits: Vec::new(),
            commands: Rc::new(Vec::new()),
            vars: Vec::new(),
            instances: Vec::new(),
            shadows: Vec::new(),
        };
        let mut commands = Vec::new();
        for (i, (ap, env, label)) in resolved.iter().enumerate() {
            out.instances.push(label.clone());
            out.shadows
                .push(env.vars.iter().filter_map(|(n, c)| self.checker.lookup_global(n).map(|g| (g.0, *c))).collect());
            let nparams = env.vars.len() - ap.locals.len();
            for (k, (n, c)) in env.vars.iter().enumerate() {
                out.vars.push(VarInfo { instance: label.clone(), name: n.clone(), cell: *c, is_param: k < nparams });
            }
            let genv = || GlobalEnv { checker: self.checker, natives: self.env_natives };
            for s in ap.stats.iter() {
                match s {
                    ProgStat::Init(cmd) => {
                        let code = compile_command(Compiler::new(genv(), Some(env)), cmd);
                        let reads = init_reads(cmd, env);
                        let defines = match cmd {
                            Command::Assign(lv, _) if lv.path.is_empty() => env.lookup_cell(&lv.root.text),
                            _ => None,
                        };
                        out.inits.push(InitCode { code, reads, defines, instance: i });
                    }
                    ProgStat::Needs(_) => {}
                    ProgStat::Guarded(g) => {
                        let (guard, guard_reads, due) = Compiler::new(genv(), Some(env)).guard_unit(&g.guard);
                        let (body, body_reads) =
                            g.body.iter().map(|c| compile_cached_command(Compiler::new(genv(), Some(env)), c)).unzip();
                        let shapes = Compiler::new(genv(), Some(env));
                        let jit = crate::jit::JitShape {
                            guard: shapes.jit_tree(&g.guard),
                            body: g.body.iter().map(|c| shapes.jit_assignment(c)).collect(),
                        };
                        commands.push(GuardedCode {
                            guard,
                            guard_reads,
                            due,
                            body,
                            body_reads,
                            span: g.span,
                            guard_span: g.guard.span,
                            instance: i,
                            jit,
                        });
                    }
                }
            }
        }
        out.commands = Rc::new(commands);
        Ok(out)
    }
}

impl ProgEnv {
    fn lookup_cell(&self, name: &str) -> Option<u32> {
        self.vars.iter().rev().find(|(n, _)| &**n == name).map(|(_, c)| *c)
    }
}

/// Program variables an initializer reads (free names that are cells).
fn init_reads(cmd: &Command, env: &ProgEnv) -> Vec<(u32, Rc<str>, Span)> {
    let mut exprs: Vec<&Expr> = Vec::new();
    match cmd {
        Command::Expr(e) => exprs.push(e),
        Command::Assign(lv, e) => {
            for a in &lv.path {
                if let Accessor::Index(i) = a {
                    exprs.push(i);
                }
            }
            exprs.push(e);
        }
    }
    let mut out = Vec::new();
    for e in exprs {
        for n in free_vars(e, &[]) {
            if let Some(c) = env.lookup_cell(&n)
                && !out.iter().any(|(d, _, _): &(u32, Rc<str>, Span)| *d == c)
            {
                out.push((c, n.clone(), find_use(e, &n).unwrap_or(e.span)));
            }
        }
    }
    if let Command::Assign(lv, _) = cmd
        && !lv.path.is_empty()
        && let Some(c) = env.lookup_cell(&lv.root.text)
    {
        out.push((c, lv.root.text.clone(), lv.root.span));
    }
    out
}

fn find_use(e: &Expr, name: &str) -> Option<Span> {
    let mut found = None;
    visit(e, &mut |x| {
        if found.is_none()
            && let ExprKind::Var(n) = &x.kind
            && &*n.text == name
        {
            found = Some(n.span);
        }
    });
    found
}

fn visit(e: &Expr, f: &mut dyn FnMut(&Expr)) {
    f(e);
    match &e.kind {
        ExprKind::List(xs) | ExprKind::Call(_, xs) => xs.iter().for_each(|x| visit(x, f)),
        ExprKind::Record(fs) => fs.iter().for_each(|(_, x)| visit(x, f)),
        ExprKind::Let(bs, b) => {
            bs.iter().for_each(|(_, x)| visit(x, f));
            visit(b, f)
        }
        ExprKind::If(a, b, c) => {
            visit(a, f);
            visit(b, f);
            visit(c, f)
        }
        ExprKind::Lambda(_, x) | ExprKind::Unary(_, x) | ExprKind::Field(x, _) => visit(x, f),
        ExprKind::Binary(_, a, b) | ExprKind::Apply(a, b) | ExprKind::Index(a, b) => {
            visit(a, f);
            visit(b, f)
        }
        _ => {}
    }
}

/// Function-valued program arguments have their free names frozen to their values when the run
/// starts: the closure is recompiled with those names as constants.
pub fn freeze(
    checker: &Checker,
    natives: &[Option<(Rc<str>, crate::natives::NativeDef)>],
    m: &mut Machine,
    v: Value,
) -> Value {
    match v {
        Value::Closure(c) => {
            let code = &c.code;
            let mut consts: HashMap<Rc<str>, Value> = HashMap::default();
            for (n, v) in code.captures.iter().zip(c.env.iter()) {
                consts.insert(n.clone(), v.clone());
            }
            let applied = c.applied();
            for (n, v) in code.params.iter().zip(c.env.iter().skip(code.captures.len())) {
                consts.insert(n.clone(), v.clone());
            }
            for (n, r) in &code.free_refs {
                let v = match r {
                    crate::compile::Ref::Global(g) => m.globals.get(*g as usize).map(|c| c.val.clone()),
                    crate::compile::Ref::Cell(c) => m.cells.get(*c as usize).map(|c| c.val.clone()),
                };
                if let Some(v) = v {
                    consts.insert(n.clone(), v);
                }
            }
            // Rebuild `lambda p_k . ... . body` for the parameters not applied yet.
            let mut e = code.body_ast.clone();
            for p in code.params[applied..].iter().rev() {
                let span = code.span;
                e = Expr::new(ExprKind::Lambda(Name { text: p.clone(), span }, Box::new(e)), span);
            }
            let comp = Compiler::new(GlobalEnv { checker, natives }, None).with_consts(&consts);
            let unit = comp.unit(&e);
            match m.metered(|m| run_unit(m, unit.frame, |m| (unit.code)(m))) {
                Ok(v) => v,
                Err(_) => Value::Closure(Rc::new(Closure { code: c.code.clone(), env: c.env.clone(), born: c.born })),
            }
        }
        Value::List(l) if l.iter().any(|x| matches!(x, Value::Closure(_) | Value::List(_) | Value::Record(_))) => {
            Value::List(l.iter().map(|x| freeze(checker, natives, m, x.clone())).collect())
        }
        Value::Record(r)
            if r.values.iter().any(|x| matches!(x, Value::Closure(_) | Value::List(_) | Value::Record(_))) =>
        {
            let mut r2 = (*r).clone();
            for x in r2.values.iter_mut() {
                *x = freeze(checker, natives, m, x.clone());
            }
            Value::Record(Rc::new(r2))
        }
        other => other,
    }
}

/// The diagnostic of a trap during instantiation (exit and interrupt become errors there).
pub fn trap_diag(t: Trap, span: Span) -> Diagnostic {
    t.to_diagnostic().unwrap_or_else(|| {
        Diagnostic::error(span, "the run stopped while program arguments were evaluated").at_run_time()
    })
}
