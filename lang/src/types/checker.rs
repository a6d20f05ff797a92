//! The type checker's state across statements: globals, programs, levels, and rollback.

use super::arena::{Node, Snapshot, TypeArena, TypeId, VarKind};
use super::display::TypeNamer;
use super::errors::{Side, clash};
use super::program::ProgramInfo;
use crate::ast::*;
use crate::diagnostic::Diagnostic;
use crate::source::{SourceMap, Span};
use rustc_hash::FxHashMap as HashMap;
use std::rc::Rc;

/// Index of a global variable; the runtime keeps its values in the same order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GlobalId(pub u32);

/// Index of a program declaration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ProgramId(pub u32);

/// The declared signature of a native function.
#[derive(Clone, Debug)]
pub struct ExternalSig {
    /// Parameter types (a scheme: quantified variables are instantiated per call).
    pub params: Vec<TypeId>,
    /// Result type.
    pub ret: TypeId,
    /// Accepts further arguments of any type.
    pub varargs: bool,
    /// Its result has a type variable no parameter mentions (`udp_get_data`'s `data := 'a`):
    /// the value comes from outside, and each call's value is checked at run time against the
    /// type the program gives it there.
    pub outside: bool,
    /// The declaration.
    pub decl: Rc<ExternalDecl>,
}

/// What a global name is bound to.
#[derive(Clone, Debug)]
pub enum GlobalKind {
    /// A value (including functions made with `fun` or `lambda`).
    Value,
    /// A native function (only callable with parentheses).
    External(Rc<ExternalSig>),
}

/// A global name with its type.
#[derive(Clone, Debug)]
pub struct GlobalInfo {
    /// The name.
    pub name: Rc<str>,
    /// Its type (a scheme when generalized).
    pub ty: TypeId,
    /// Value or native.
    pub kind: GlobalKind,
    /// Where it was first defined.
    pub span: Span,
}

/// What checking a statement found.
#[derive(Clone, Debug)]
pub enum StmtOutcome {
    /// An expression statement of this type.
    Expr(TypeId),
    /// A new global was defined.
    Defined(GlobalId),
    /// An existing global (or part of it) was assigned.
    Assigned(GlobalId),
    /// A program was declared.
    Program(ProgramId),
    /// An include marker (nothing to do).
    Include,
    /// A sharing group was named (nothing to run).
    Group,
}

/// A binding visible inside an expression.
#[derive(Clone, Debug)]
pub(crate) struct Bound {
    pub name: Rc<str>,
    pub ty: TypeId,
    pub span: Span,
}

/// A variable of the program being checked (parameter or local).
#[derive(Clone, Debug)]
pub(crate) struct ProgVar {
    pub name: Rc<str>,
    pub ty: TypeId,
    pub span: Span,
    /// Parameters are bound by instantiation; locals by initializers or `needs`.
    pub is_param: bool,
}

/// Everything needed to undo a statement.
#[derive(Clone, Copy, Debug)]
pub struct CheckerSnapshot {
    types: Snapshot,
    outside: usize,
    globals: usize,
    programs: usize,
    groups: usize,
}

/// The type checker. One per session (file run or REPL); statements are checked in order.
pub struct Checker {
    /// The type arena (public so callers can print types).
    pub types: TypeArena,
    pub(crate) globals: Vec<GlobalInfo>,
    pub(crate) global_index: HashMap<Rc<str>, GlobalId>,
    pub(crate) programs: Vec<Rc<ProgramInfo>>,
    pub(crate) program_index: HashMap<Rc<str>, ProgramId>,
    pub(crate) level: u32,
    pub(crate) bound: Vec<Bound>,
    pub(crate) prog_vars: Option<Vec<ProgVar>>,
    /// When set, the type of every checked expression and name is recorded (for hover).
    pub record: Option<Vec<(Span, TypeId)>>,
    /// The calls of natives whose values come from outside ([`ExternalSig::outside`]), with
    /// the type each call's value has in the program: the compiler checks values against it.
    pub outside: Vec<(Span, TypeId)>,
    /// Sharing groups (`sharing g := a, b`) in definition order; the latest of a name wins.
    pub(crate) groups: Vec<SharingGroupInfo>,
}

/// A named group of shared variables, its members expanded (groups in it replaced by theirs).
#[derive(Clone, Debug)]
pub struct SharingGroupInfo {
    /// The group's name.
    pub name: Rc<str>,
    /// The variable names it stands for, each once, in written order.
    pub members: Vec<Rc<str>>,
    /// Where the group is named.
    pub span: Span,
}

impl Default for Checker {
    fn default() -> Self {
        Checker::new()
    }
}

impl Checker {
    /// A checker with no globals.
    pub fn new() -> Checker {
        Checker {
            types: TypeArena::new(),
            globals: Vec::new(),
            global_index: HashMap::default(),
            programs: Vec::new(),
            program_index: HashMap::default(),
            level: 0,
            bound: Vec::new(),
            prog_vars: None,
            record: None,
            outside: Vec::new(),
            groups: Vec::new(),
        }
    }

    /// The sharing group of this name, if any (the latest definition).
    pub fn sharing_group(&self, name: &str) -> Option<&SharingGroupInfo> {
        self.groups.iter().rev().find(|g| &*g.name == name)
    }

    /// Every sharing group, in definition order (a redefined name appears more than once).
    pub fn sharing_groups(&self) -> &[SharingGroupInfo] {
        &self.groups
    }

    /// The global with this id.
    pub fn global(&self, id: GlobalId) -> &GlobalInfo {
        &self.globals[id.0 as usize]
    }

    /// The global with this name, if any.
    pub fn lookup_global(&self, name: &str) -> Option<GlobalId> {
        self.global_index.get(name).copied()
    }

    /// All globals in definition order.
    pub fn globals(&self) -> &[GlobalInfo] {
        &self.globals
    }

    /// The program with this id.
    pub fn program(&self, id: ProgramId) -> &Rc<ProgramInfo> {
        &self.programs[id.0 as usize]
    }

    /// The program currently bound to this name.
    pub fn lookup_program(&self, name: &str) -> Option<ProgramId> {
        self.program_index.get(name).copied()
    }

    /// Names of all declared programs, sorted.
    pub fn program_names(&self) -> Vec<Rc<str>> {
        let mut v: Vec<_> = self.program_index.keys().cloned().collect();
        v.sort();
        v
    }

    /// The fields of a record type (name and type, in order); `None` when `t` is not a record.
    pub fn record_fields(&self, t: TypeId) -> Option<Vec<(Rc<str>, TypeId)>> {
        self.types.flatten_record(t).map(|f| f.fields)
    }

    /// Renders a type.
    pub fn show(&self, t: TypeId) -> String {
        TypeNamer::new().show(&self.types, t)
    }

    /// Records the current state so a statement can be undone.
    pub fn snapshot(&self) -> CheckerSnapshot {
        CheckerSnapshot {
            types: self.types.snapshot(),
            outside: self.outside.len(),
            globals: self.globals.len(),
            programs: self.programs.len(),
            groups: self.groups.len(),
        }
    }

    /// Undoes everything since `s`.
    pub fn rollback(&mut self, s: CheckerSnapshot) {
        self.types.rollback(s.types);
        self.outside.truncate(s.outside);
        for g in self.globals.drain(s.globals..) {
            self.global_index.remove(&g.name);
        }
        self.programs.truncate(s.programs);
        self.groups.truncate(s.groups);
        self.program_index.retain(|_, id| (id.0 as usize) < s.programs);
        // A redefined program name may now point at a removed id: restore the latest survivor.
        for (i, p) in self.programs.iter().enumerate() {
            self.program_index.entry(p.name.clone()).or_insert(ProgramId(i as u32));
        }
        self.bound.clear();
        self.prog_vars = None;
        self.level = 0;
    }

    /// Makes everything since the last snapshot permanent (drops the undo log).
    pub fn commit(&mut self) {
        self.types.commit();
    }

    /// Checks one top-level statement. On error the caller should [`Checker::rollback`].
    pub fn check_stmt(&mut self, map: &SourceMap, stmt: &Stmt) -> Result<StmtOutcome, Diagnostic> {
        self.bound.clear();
        self.prog_vars = None;
        self.level = 1;
        self.types.limit_growth(Some(MAX_STMT_TYPE_NODES));
        let r = self.stmt(map, stmt);
        self.level = 0;
        let overflowed = self.types.overflowed();
        self.types.limit_growth(None);
        if overflowed {
            return Err(too_large(stmt_span(stmt)));
        }
        r
    }

    /// Infers the type of an expression in the global scope (the REPL's `:type`).
    pub fn check_expr(&mut self, map: &SourceMap, e: &Expr) -> Result<TypeId, Diagnostic> {
        self.bound.clear();
        self.prog_vars = None;
        self.level = 1;
        self.types.limit_growth(Some(MAX_STMT_TYPE_NODES));
        let r = self.infer(map, e);
        self.level = 0;
        let overflowed = self.types.overflowed();
        self.types.limit_growth(None);
        if overflowed {
            return Err(too_large(e.span));
        }
        r
    }

    fn stmt(&mut self, map: &SourceMap, stmt: &Stmt) -> Result<StmtOutcome, Diagnostic> {
        if self.types.overflowed() {
            return Err(too_large(stmt_span(stmt)));
        }
        match stmt {
            Stmt::Include { .. } => Ok(StmtOutcome::Include),
            Stmt::Expr(e) => Ok(StmtOutcome::Expr(self.infer(map, e)?)),
            Stmt::Assign(lv, e) => self.assign_global(map, lv, e),
            Stmt::Fun(f) => self.fun_decl(map, f),
            Stmt::External(x) => self.external(x),
            Stmt::Program(p) => self.program_decl(map, p).map(StmtOutcome::Program),
            Stmt::SharingGroup(g) => {
                self.define_group(g);
                Ok(StmtOutcome::Group)
            }
        }
    }

    /// Names a sharing group: a member that is a group stands for that group's members (so
    /// `sharing g := g, x` adds `x` to `g`). Which members are variables is checked where the
    /// group is used, against the programs it joins.
    fn define_group(&mut self, g: &SharingGroup) {
        let mut members: Vec<Rc<str>> = Vec::new();
        for m in &g.members {
            let expanded = match self.sharing_group(&m.text) {
                Some(inner) => inner.members.clone(),
                None => vec![m.text.clone()],
            };
            for x in expanded {
                if !members.contains(&x) {
                    members.push(x);
                }
            }
        }
        self.groups.push(SharingGroupInfo { name: g.name.text.clone(), members, span: g.name.span });
    }

    fn define_global(&mut self, name: &Name, ty: TypeId, kind: GlobalKind) -> GlobalId {
        let id = GlobalId(self.globals.len() as u32);
        self.globals.push(GlobalInfo { name: name.text.clone(), ty, kind, span: name.span });
        self.global_index.insert(name.text.clone(), id);
        id
    }

    fn assign_global(&mut self, map: &SourceMap, lv: &LValue, e: &Expr) -> Result<StmtOutcome, Diagnostic> {
        let existing = self.lookup_global(&lv.root.text);
        match existing {
            None if lv.path.is_empty() => {
                self.level += 1;
                let t = self.infer(map, e)?;
                self.level -= 1;
                // Globals are polymorphic at each use (section 4), until a whole assignment
                // gives their variables a type: assignment unifies with the stored type itself.
                self.types.generalize(t, self.level, false);
                self.record_type(lv.root.span, t);
                Ok(StmtOutcome::Defined(self.define_global(&lv.root, t, GlobalKind::Value)))
            }
            None => Err(Diagnostic::error(lv.root.span, format!("'{}' is not defined", lv.root.text))
                .with_hint("define the variable first with a whole assignment, e.g. L := { ... }")),
            Some(id) => {
                let g = self.global(id).clone();
                if let GlobalKind::External(_) = g.kind {
                    return Err(Diagnostic::error(
                        lv.root.span,
                        format!("'{}' is a native function and cannot be assigned", g.name),
                    )
                    .with_label(g.span, "declared here"));
                }
                let target = self.assign_target(map, g.ty, g.span, lv)?;
                let t = self.infer(map, e)?;
                self.unify_assign(map, &lv.root, lv.span, target, e.span, t)?;
                if !matches!(self.types.node(g.ty), Node::Fun(..)) {
                    self.types.generalize(g.ty, 0, true);
                }
                Ok(StmtOutcome::Assigned(id))
            }
        }
    }

    /// Type of the location an assignment writes, given the root's type.
    pub(crate) fn assign_target(
        &mut self,
        map: &SourceMap,
        root_ty: TypeId,
        _root_span: Span,
        lv: &LValue,
    ) -> Result<TypeId, Diagnostic> {
        // A polymorphic function global assigned as a whole unifies with an instance; cells
        // (monomorphic) unify with their stored type so that e.g. `x := 0.5` makes x real.
        let is_fun = matches!(self.types.node(root_ty), Node::Fun(..));
        let mut cur = if is_fun && self.types.is_polymorphic(root_ty) {
            self.types.instantiate(root_ty, self.level)
        } else {
            root_ty
        };
        let mut span = lv.root.span;
        for acc in &lv.path {
            match acc {
                Accessor::Index(i) => {
                    let elem = self.types.var(VarKind::Any { eq: false }, self.level);
                    let list = self.types.add(Node::List(elem));
                    if let Err(err) = self.types.unify(cur, list) {
                        return Err(clash(
                            map,
                            &self.types,
                            "can only index lists",
                            ", but",
                            Side { span, ty: cur },
                            Side { span, ty: list },
                            &err,
                        ));
                    }
                    let ti = self.infer(map, i)?;
                    self.require_index(map, i, ti)?;
                    cur = elem;
                    span = span.to(i.span);
                }
                Accessor::Field(f) => {
                    cur = self.field_type(map, cur, span, f)?;
                    span = span.to(f.span);
                }
            }
        }
        Ok(cur)
    }

    pub(crate) fn unify_assign(
        &mut self,
        map: &SourceMap,
        root: &Name,
        target_span: Span,
        target: TypeId,
        value_span: Span,
        value: TypeId,
    ) -> Result<(), Diagnostic> {
        self.types.unify(target, value).map_err(|err| {
            clash(
                map,
                &self.types,
                "could not assign",
                ", while",
                Side { span: target_span, ty: target },
                Side { span: value_span, ty: value },
                &err,
            )
            .with_hint(format!("'{}' keeps the type it was first given", root.text))
        })
    }

    fn fun_decl(&mut self, map: &SourceMap, f: &FunDecl) -> Result<StmtOutcome, Diagnostic> {
        if let Some(id) = self.lookup_global(&f.name.text) {
            // `fun f` over an existing f is an assignment of the lambda.
            let lam = fun_as_lambda(f);
            let lv = LValue { root: f.name.clone(), path: Vec::new(), span: f.name.span };
            let _ = id;
            return self.assign_global(map, &lv, &lam);
        }
        self.level += 1;
        let fvar = self.types.var(VarKind::Any { eq: false }, self.level);
        // Visible in its own body (recursion), monomorphically.
        self.bound.push(Bound { name: f.name.text.clone(), ty: fvar, span: f.name.span });
        let t = self.infer_fun(map, f);
        self.bound.pop();
        let t = t?;
        self.level -= 1;
        self.types.unify(fvar, t).map_err(|err| {
            clash(
                map,
                &self.types,
                "recursive use does not match the definition",
                ", while",
                Side { span: f.name.span, ty: fvar },
                Side { span: f.body.span, ty: t },
                &err,
            )
        })?;
        self.types.generalize(t, self.level, false);
        self.record_type(f.name.span, t);
        Ok(StmtOutcome::Defined(self.define_global(&f.name, t, GlobalKind::Value)))
    }

    fn external(&mut self, x: &ExternalDecl) -> Result<StmtOutcome, Diagnostic> {
        if let Some(id) = self.lookup_global(&x.name.text) {
            return Err(Diagnostic::error(x.name.span, format!("'{}' is already defined", x.name.text))
                .with_label(self.global(id).span, "first defined here"));
        }
        let mut vars = HashMap::default();
        let params = x.params.iter().map(|p| self.type_from_expr(p, true, &mut vars)).collect();
        let ret = self.type_from_expr(&x.ret, false, &mut vars);
        let params: Vec<TypeId> = params;
        let outside = self.types.invents_a_type(ret, &params);
        let sig = ExternalSig { params, ret, varargs: x.varargs, outside, decl: Rc::new(x.clone()) };
        let dummy = self.types.add(Node::Unit);
        Ok(StmtOutcome::Defined(self.define_global(&x.name, dummy, GlobalKind::External(Rc::new(sig)))))
    }

    /// Converts a written type into a scheme (all its variables quantified). `int` in argument
    /// position must stay an integer; in result position it may later join a real.
    fn type_from_expr(&mut self, t: &TypeExpr, param: bool, vars: &mut HashMap<Rc<str>, TypeId>) -> TypeId {
        use super::arena::GENERIC;
        match &t.kind {
            TypeExprKind::Var(v) => {
                *vars.entry(v.clone()).or_insert_with(|| self.types.var(VarKind::Any { eq: false }, GENERIC))
            }
            TypeExprKind::Unit => self.types.add(Node::Unit),
            TypeExprKind::Bool => self.types.add(Node::Bool),
            TypeExprKind::Str => self.types.add(Node::Str),
            TypeExprKind::Int => self.types.var(VarKind::Num { real: false, int_only: param }, GENERIC),
            TypeExprKind::Real => self.types.var(VarKind::Num { real: true, int_only: false }, GENERIC),
            TypeExprKind::List(x) => {
                let x = self.type_from_expr(x, param, vars);
                self.types.add(Node::List(x))
            }
            TypeExprKind::Fun(a, b) => {
                let a = self.type_from_expr(a, param, vars);
                let b = self.type_from_expr(b, param, vars);
                self.types.add(Node::Fun(a, b))
            }
            TypeExprKind::Record(fields, open) => {
                let fs: Vec<_> =
                    fields.iter().map(|(n, ft)| (n.text.clone(), self.type_from_expr(ft, param, vars))).collect();
                let rest = open.then(|| self.types.var(VarKind::Row, GENERIC));
                self.types.add(Node::record(fs, rest))
            }
        }
    }

    /// The shape a value from outside must have at the native call spanning `span`, if the
    /// call is one whose value comes from outside.
    pub fn outside_shape(&self, span: Span) -> Option<super::Shape> {
        self.outside.iter().rev().find(|(s, _)| *s == span).map(|(_, t)| self.types.shape(*t))
    }

    pub(crate) fn record_type(&mut self, span: Span, t: TypeId) {
        if let Some(r) = self.record.as_mut() {
            r.push((span, t));
        }
    }
}

/// `fun f x y . e` as the lambda `lambda x . lambda y . e`.
pub fn fun_as_lambda(f: &FunDecl) -> Expr {
    let mut body = f.body.clone();
    for p in f.params.iter().rev() {
        let span = p.span.to(body.span);
        body = Expr::new(ExprKind::Lambda(p.clone(), Box::new(body)), span);
    }
    body
}

/// The most type nodes checking one statement may create (a million: the tile program's
/// largest statement needs a few thousand).
pub const MAX_STMT_TYPE_NODES: usize = 1_000_000;

fn too_large(span: Span) -> Diagnostic {
    Diagnostic::error(
        span,
        format!("the types of this statement are too large (more than {MAX_STMT_TYPE_NODES} parts)"),
    )
    .with_hint("a function applied to its own results doubles its type each time; give it a simpler type")
}

fn stmt_span(stmt: &Stmt) -> Span {
    match stmt {
        Stmt::Include { span, .. } => *span,
        Stmt::Expr(e) => e.span,
        Stmt::Assign(lv, e) => lv.span.to(e.span),
        Stmt::Fun(f) => f.span,
        Stmt::External(x) => x.span,
        Stmt::Program(p) => p.span,
        Stmt::SharingGroup(g) => g.span,
    }
}
