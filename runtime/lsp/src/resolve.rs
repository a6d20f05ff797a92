//! Name resolution over the statements: which definition every name refers to, and which local
//! names are visible where (for go to definition, hover and completion).
//!
//! Lookup follows the language: lambda and `let` names, then (inside a program) the program's
//! parameters and locals, then globals. Programs are looked up among program declarations.

use ccl_lang::ast::*;
use ccl_lang::source::Span;
use ccl_lang::types::atomic_locals;
use std::collections::{HashMap, HashSet};
use std::rc::Rc;

/// What a definition defines.
#[derive(Clone, Debug, PartialEq)]
pub enum DefKind {
    /// A global variable.
    Global,
    /// A global function (`fun`, or a global assigned a lambda).
    Function,
    /// A native function; the text is its declared signature.
    External(String),
    /// A program; the text lists its parameters.
    Program(String),
    /// A program parameter.
    Param,
    /// A program local (initialised or `needs`).
    Local,
    /// A lambda, `let` or `fun` parameter, or a `compose` index.
    Bound,
    /// A sharing group (`sharing g := a, b`); the text lists its members as written.
    Group(String),
}

/// One definition.
#[derive(Clone, Debug)]
pub struct Def {
    /// The name.
    pub name: Rc<str>,
    /// Where it is defined (the name's span).
    pub span: Span,
    /// What it is.
    pub kind: DefKind,
}

/// The resolution of a whole file set.
#[derive(Debug, Default)]
pub struct Index {
    /// Every definition.
    pub defs: Vec<Def>,
    /// `(use, definition)` for every name that resolved (definitions refer to themselves).
    pub refs: Vec<(Span, usize)>,
    /// `(extent, visible local definitions)`: inside `extent`, these names are in scope.
    pub scopes: Vec<(Span, Vec<usize>)>,
}

impl Index {
    /// Resolves `stmts` (includes spliced, in order).
    pub fn build(stmts: &[Stmt]) -> Index {
        let mut r = Resolver::default();
        for s in stmts {
            r.stmt(s);
        }
        r.index
    }

    /// The definition referred to by the name at `offset` of `file`.
    pub fn at(&self, span_file: ccl_lang::FileId, offset: usize) -> Option<(Span, &Def)> {
        self.refs
            .iter()
            .filter(|(s, _)| s.file == span_file && (s.start as usize) <= offset && offset <= s.end as usize)
            .min_by_key(|(s, _)| s.end - s.start)
            .map(|(s, d)| (*s, &self.defs[*d]))
    }

    /// The local definitions visible at `offset` of `file` (innermost scope first).
    pub fn locals_at(&self, file: ccl_lang::FileId, offset: usize) -> Vec<&Def> {
        let mut scopes: Vec<&(Span, Vec<usize>)> = self
            .scopes
            .iter()
            .filter(|(s, _)| s.file == file && (s.start as usize) <= offset && offset <= s.end as usize)
            .collect();
        scopes.sort_by_key(|(s, _)| s.end - s.start);
        scopes.into_iter().flat_map(|(_, ds)| ds.iter().rev().map(|d| &self.defs[*d])).collect()
    }

    /// The global definitions (variables, functions, natives, programs), first definitions only.
    pub fn globals(&self) -> impl Iterator<Item = &Def> {
        self.defs.iter().filter(|d| {
            matches!(d.kind, DefKind::Global | DefKind::Function | DefKind::External(_) | DefKind::Program(_))
        })
    }
}

#[derive(Default)]
struct Resolver {
    index: Index,
    globals: HashMap<Rc<str>, usize>,
    programs: HashMap<Rc<str>, usize>,
    /// Sharing groups by name (the latest definition).
    groups: HashMap<Rc<str>, usize>,
    /// Lambda/let names in scope, innermost last.
    bound: Vec<usize>,
    /// Parameters and locals of the program being resolved.
    prog_vars: Vec<usize>,
    /// Spans of all definitions so far.
    def_spans: HashSet<Span>,
}

impl Resolver {
    fn define(&mut self, n: &Name, kind: DefKind) -> usize {
        let id = self.index.defs.len();
        self.index.defs.push(Def { name: n.text.clone(), span: n.span, kind });
        self.index.refs.push((n.span, id));
        self.def_spans.insert(n.span);
        id
    }

    fn refer(&mut self, n: &Name, def: Option<usize>) {
        if let Some(d) = def {
            self.index.refs.push((n.span, d));
        }
    }

    fn lookup(&self, name: &str) -> Option<usize> {
        let defs = &self.index.defs;
        self.bound
            .iter()
            .rev()
            .chain(self.prog_vars.iter().rev())
            .find(|d| &*defs[**d].name == name)
            .copied()
            .or_else(|| self.globals.get(name).copied())
    }

    fn scope(&mut self, extent: Span) {
        let visible: Vec<usize> = self.prog_vars.iter().chain(&self.bound).copied().collect();
        if !visible.is_empty() {
            self.index.scopes.push((extent, visible));
        }
    }

    fn global(&mut self, n: &Name, kind: DefKind) {
        match self.globals.get(&n.text) {
            Some(&d) => self.refer(n, Some(d)),
            None => {
                let d = self.define(n, kind);
                self.globals.insert(n.text.clone(), d);
            }
        }
    }

    fn stmt(&mut self, s: &Stmt) {
        self.bound.clear();
        self.prog_vars.clear();
        match s {
            Stmt::Include { .. } => {}
            Stmt::Expr(e) => self.expr(e),
            Stmt::Assign(lv, e) => {
                self.expr(e);
                self.path(lv);
                if lv.path.is_empty() {
                    let kind = if matches!(e.kind, ExprKind::Lambda(..)) { DefKind::Function } else { DefKind::Global };
                    self.global(&lv.root, kind);
                } else {
                    let d = self.lookup(&lv.root.text);
                    self.refer(&lv.root, d);
                }
            }
            Stmt::Fun(f) => {
                self.global(&f.name, DefKind::Function);
                for p in &f.params {
                    let d = self.define(p, DefKind::Bound);
                    self.bound.push(d);
                }
                self.scope(f.body.span);
                self.expr(&f.body);
            }
            Stmt::External(x) => {
                let sig = external_signature(x);
                self.global(&x.name, DefKind::External(sig));
            }
            Stmt::Program(p) => {
                let params: Vec<&str> = p.params.iter().map(Name::as_str).collect();
                let d =
                    self.define(&p.name, DefKind::Program(format!("program {}({})", p.name.text, params.join(", "))));
                self.programs.insert(p.name.text.clone(), d);
                let params: Vec<usize> = p.params.iter().map(|n| self.define(n, DefKind::Param)).collect();
                self.prog(&p.body, &params);
            }
            Stmt::SharingGroup(g) => {
                // A member that is an earlier group refers to it; variables are resolved where
                // the group is used, not here.
                for m in &g.members {
                    if let Some(&d) = self.groups.get(&m.text) {
                        self.refer(m, Some(d));
                    }
                }
                let members: Vec<&str> = g.members.iter().map(Name::as_str).collect();
                let d = self.define(&g.name, DefKind::Group(members.join(", ")));
                self.groups.insert(g.name.text.clone(), d);
            }
        }
    }

    fn path(&mut self, lv: &LValue) {
        for a in &lv.path {
            if let Accessor::Index(i) = a {
                self.expr(i);
            }
        }
    }

    fn prog(&mut self, p: &Prog, params: &[usize]) {
        self.prog_vars = params.to_vec();
        match p {
            Prog::Atomic(stats, span) => {
                let names: Vec<Name> = params.iter().map(|d| self.name_of(*d)).collect();
                for n in atomic_locals(stats, &names) {
                    let d = self.define(&n, DefKind::Local);
                    self.prog_vars.push(d);
                }
                self.scope(*span);
                for s in stats.iter() {
                    self.pstat(s);
                }
            }
            Prog::Instance(n, args, _) => {
                let d = self.programs.get(&n.text).copied();
                self.refer(n, d);
                args.iter().for_each(|a| self.expr(a));
            }
            Prog::Plus(l, r, sharing, _) => {
                let first = self.index.defs.len();
                self.prog(l, params);
                self.prog(r, params);
                for n in sharing {
                    let d = (first..self.index.defs.len())
                        .find(|&d| self.index.defs[d].kind == DefKind::Local && self.index.defs[d].name == n.text)
                        .or_else(|| self.groups.get(&n.text).copied());
                    self.refer(n, d);
                }
            }
            Prog::Compose(c) => {
                self.expr(&c.list);
                let d = self.programs.get(&c.program.text).copied();
                self.refer(&c.program, d);
                let v = self.define(&c.var, DefKind::Bound);
                self.bound.push(v);
                for a in &c.args {
                    self.scope(a.span);
                    self.expr(a);
                }
                self.bound.pop();
                for n in &c.sharing {
                    if let Some(&d) = self.groups.get(&n.text) {
                        self.refer(n, Some(d));
                    }
                }
            }
        }
        self.prog_vars = params.to_vec();
    }

    fn name_of(&self, d: usize) -> Name {
        let def = &self.index.defs[d];
        Name { text: def.name.clone(), span: def.span }
    }

    fn pstat(&mut self, s: &ProgStat) {
        match s {
            ProgStat::Init(c) => self.command(c),
            ProgStat::Needs(names) => {
                for n in names {
                    if !self.def_spans.contains(&n.span) {
                        let d = self.lookup(&n.text);
                        self.refer(n, d);
                    }
                }
            }
            ProgStat::Guarded(g) => {
                self.expr(&g.guard);
                g.body.iter().for_each(|c| self.command(c));
            }
        }
    }

    fn command(&mut self, c: &Command) {
        match c {
            Command::Assign(lv, e) => {
                self.path(lv);
                if !self.def_spans.contains(&lv.root.span) {
                    let d = self.lookup(&lv.root.text);
                    self.refer(&lv.root, d);
                }
                self.expr(e);
            }
            Command::Expr(e) => self.expr(e),
        }
    }

    fn expr(&mut self, e: &Expr) {
        match &e.kind {
            ExprKind::Int(_) | ExprKind::Real(_) | ExprKind::Str(_) | ExprKind::Bool(_) => {}
            ExprKind::Var(n) => {
                let d = self.lookup(&n.text);
                self.refer(n, d);
            }
            ExprKind::List(xs) => xs.iter().for_each(|x| self.expr(x)),
            ExprKind::Record(fs) => fs.iter().for_each(|(_, x)| self.expr(x)),
            ExprKind::Lambda(x, body) => {
                let d = self.define(x, DefKind::Bound);
                self.bound.push(d);
                self.scope(body.span);
                self.expr(body);
                self.bound.pop();
            }
            ExprKind::Let(binds, body) => {
                let depth = self.bound.len();
                for (n, x) in binds {
                    self.expr(x);
                    let d = self.define(n, DefKind::Bound);
                    self.bound.push(d);
                }
                self.scope(Span { start: binds.first().map_or(e.span.start, |(n, _)| n.span.end), ..e.span });
                self.expr(body);
                self.bound.truncate(depth);
            }
            ExprKind::If(c, a, b) => {
                self.expr(c);
                self.expr(a);
                self.expr(b);
            }
            ExprKind::Unary(_, x) | ExprKind::Field(x, _) => self.expr(x),
            ExprKind::Binary(_, a, b) | ExprKind::Apply(a, b) | ExprKind::Index(a, b) => {
                self.expr(a);
                self.expr(b);
            }
            ExprKind::Call(n, args) => {
                let d = self.lookup(&n.text);
                self.refer(n, d);
                args.iter().for_each(|a| self.expr(a));
            }
        }
    }
}

/// `name(T1, T2) : R`, the declared signature of a native, its types spelled as inferred types
/// are (`integer`, not the declaration's `int`), so that an editor shows one spelling.
pub fn external_signature(x: &ExternalDecl) -> String {
    let mut params: Vec<String> = x.params.iter().map(spelled).collect();
    if x.varargs {
        params.push("...".into());
    }
    format!("{}({}) : {}", x.name.text, params.join(", "), spelled(&x.ret))
}

/// A declared type as text, with `int` spelled `integer`.
fn spelled(t: &ccl_lang::ast::TypeExpr) -> String {
    let text = ccl_lang::pretty::type_expr_to_string(t);
    let mut out = String::with_capacity(text.len() + 8);
    let mut at = 0;
    for tok in ccl_lang::syntax::lexer::tokenize(&text) {
        out.push_str(&text[at..tok.range.start]);
        let word = &text[tok.range.clone()];
        out.push_str(if word == "int" { "integer" } else { word });
        at = tok.range.end;
    }
    out.push_str(&text[at..]);
    out
}
