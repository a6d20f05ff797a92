//! Checking program declarations: atomic programs, instances, `+ ... sharing`, `compose`.
//!
//! A program's signature is its parameter types and its *exports*: the variables an enclosing
//! composition may share. An atomic program exports its locals (the names it initialises and its
//! `needs`); `a + b sharing x` exports the merged `x` and every name only one side has; a name
//! both sides have but do not share is ambiguous and cannot be shared further out.

use super::arena::{Node, TypeId, VarKind};
use super::checker::{Checker, ProgVar, ProgramId};
use super::errors::{Side, clash};
use crate::ast::*;
use crate::diagnostic::Diagnostic;
use crate::source::{SourceMap, Span};
use rustc_hash::FxHashMap as HashMap;
use std::rc::Rc;

/// A variable a program makes available for sharing.
#[derive(Clone, Debug)]
pub struct Export {
    /// Its name.
    pub name: Rc<str>,
    /// Its type.
    pub ty: TypeId,
    /// Several parts have their own unshared variable of this name.
    pub ambiguous: bool,
    /// Where it is defined.
    pub span: Span,
}

/// A name of a `sharing` list, groups expanded: the group it came from (name, where it is
/// named), if any; its span is where it is written (the group's name, for a member).
struct Shared {
    name: Name,
    group: Option<(Rc<str>, Span)>,
}

impl Shared {
    /// " (of sharing group 'g')" for a member of a group, nothing otherwise.
    fn of(&self) -> String {
        self.group.as_ref().map_or(String::new(), |(g, _)| format!(" (of sharing group '{g}')"))
    }

    /// `d` with a label at the group's definition, for a member of a group.
    fn annotate(&self, d: Diagnostic) -> Diagnostic {
        match &self.group {
            Some((g, span)) => d.with_label(*span, format!("sharing group '{g}' is named here")),
            None => d,
        }
    }
}

/// An atomic program `{ ... }` with its locals worked out.
#[derive(Clone, Debug)]
pub struct AtomicProg {
    /// The statements, in order.
    pub stats: Rc<[ProgStat]>,
    /// Its locals: initialised names (not parameters) then `needs` names, first occurrence.
    pub locals: Vec<Name>,
    /// The `{ ... }`.
    pub span: Span,
}

/// A program body with every instance resolved to the declaration it meant.
#[derive(Clone, Debug)]
pub enum ProgNode {
    /// `{ ... }`.
    Atomic(Rc<AtomicProg>),
    /// `q(args)`.
    Instance {
        /// The program instantiated.
        program: ProgramId,
        /// Its name as written.
        name: Name,
        /// Argument expressions (evaluated in the declaring program's scope).
        args: Vec<Expr>,
        /// The whole instance.
        span: Span,
    },
    /// `left + right sharing names`.
    Plus {
        /// Left part (initialised and stepped first).
        left: Box<ProgNode>,
        /// Right part.
        right: Box<ProgNode>,
        /// Shared variable names.
        sharing: Vec<Name>,
        /// The whole composition.
        span: Span,
    },
    /// `compose var in list : q(args) sharing names`.
    Compose {
        /// The index variable.
        var: Name,
        /// The constant list (evaluated when the program is declared).
        list: Expr,
        /// The program instantiated per element.
        program: ProgramId,
        /// Its name as written.
        name: Name,
        /// Argument expressions (may mention `var`).
        args: Vec<Expr>,
        /// Shared variable names.
        sharing: Vec<Name>,
        /// The whole form.
        span: Span,
    },
}

/// A checked program declaration.
#[derive(Clone, Debug)]
pub struct ProgramInfo {
    /// Its id.
    pub id: ProgramId,
    /// Its name.
    pub name: Rc<str>,
    /// Parameter names.
    pub params: Vec<Name>,
    /// Parameter types (a scheme, instantiated with the exports per use).
    pub param_types: Vec<TypeId>,
    /// Shareable variables.
    pub exports: Vec<Export>,
    /// The resolved body.
    pub body: ProgNode,
    /// The declaration's span.
    pub span: Span,
}

/// The locals of an atomic program: names initialised with a whole assignment (that are not
/// parameters), then `needs` names; each once, at its first occurrence.
pub fn atomic_locals(stats: &[ProgStat], params: &[Name]) -> Vec<Name> {
    let mut out: Vec<Name> = Vec::new();
    let add = |n: &Name, out: &mut Vec<Name>| {
        if !params.iter().any(|p| p.text == n.text) && !out.iter().any(|o| o.text == n.text) {
            out.push(n.clone());
        }
    };
    for s in stats {
        if let ProgStat::Init(Command::Assign(lv, _)) = s
            && lv.path.is_empty()
        {
            add(&lv.root, &mut out);
        }
    }
    for s in stats {
        if let ProgStat::Needs(names) = s {
            for n in names {
                add(n, &mut out);
            }
        }
    }
    out
}

impl Checker {
    pub(crate) fn program_decl(&mut self, map: &SourceMap, p: &ProgramDecl) -> Result<ProgramId, Diagnostic> {
        for (i, a) in p.params.iter().enumerate() {
            if let Some(b) = p.params[..i].iter().find(|b| b.text == a.text) {
                return Err(Diagnostic::error(a.span, format!("parameter '{}' is listed twice", a.text))
                    .with_label(b.span, "first here"));
            }
        }
        let params: Vec<ProgVar> = p
            .params
            .iter()
            .map(|n| ProgVar {
                name: n.text.clone(),
                ty: self.types.var(VarKind::Any { eq: false }, self.level),
                span: n.span,
                is_param: true,
            })
            .collect();
        for v in &params {
            self.record_type(v.span, v.ty);
        }
        let (body, exports) = self.prog_node(map, &p.body, &params)?;
        let param_types: Vec<TypeId> = params.iter().map(|v| v.ty).collect();
        for t in param_types.iter().chain(exports.iter().map(|e| &e.ty)) {
            self.types.generalize(*t, 0, false);
        }
        let id = ProgramId(self.programs.len() as u32);
        let info = ProgramInfo {
            id,
            name: p.name.text.clone(),
            params: p.params.clone(),
            param_types,
            exports,
            body,
            span: p.span,
        };
        self.programs.push(Rc::new(info));
        self.program_index.insert(p.name.text.clone(), id);
        Ok(id)
    }

    fn prog_node(
        &mut self,
        map: &SourceMap,
        prog: &Prog,
        params: &[ProgVar],
    ) -> Result<(ProgNode, Vec<Export>), Diagnostic> {
        match prog {
            Prog::Atomic(stats, span) => self.atomic(map, stats, *span, params),
            Prog::Instance(name, args, span) => {
                let (program, exports) = self.instance(map, name, args, *span, params, None)?;
                Ok((ProgNode::Instance { program, name: name.clone(), args: args.clone(), span: *span }, exports))
            }
            Prog::Plus(l, r, sharing, span) => {
                let (ln, le) = self.prog_node(map, l, params)?;
                let (rn, re) = self.prog_node(map, r, params)?;
                let sharing = self.expand_sharing(sharing, &[&le, &re])?;
                let exports = self.share(map, le, re, &sharing, l.span(), r.span())?;
                let sharing = sharing.into_iter().map(|s| s.name).collect();
                Ok((ProgNode::Plus { left: Box::new(ln), right: Box::new(rn), sharing, span: *span }, exports))
            }
            Prog::Compose(c) => {
                // The list is a constant: checked in the global scope only.
                let saved = self.prog_vars.take();
                let tl = self.infer(map, &c.list);
                self.prog_vars = saved;
                let tl = tl?;
                let elem = self.types.var(VarKind::Any { eq: false }, self.level);
                let want = self.types.add(Node::List(elem));
                self.types.unify(tl, want).map_err(|_| {
                    let st = self.show(tl);
                    Diagnostic::error(c.list.span, format!("compose needs a list to iterate over; this has type {st}"))
                        .with_primary_message(format!("this has type {st}"))
                })?;
                self.record_type(c.var.span, elem);
                let (program, inst_exports) =
                    self.instance(map, &c.program, &c.args, c.span, params, Some((&c.var, elem)))?;
                let sharing = self.expand_sharing(&c.sharing, &[&inst_exports])?;
                let mut exports = Vec::new();
                for sh in &sharing {
                    let s = &sh.name;
                    match inst_exports.iter().find(|e| e.name == s.text && !e.ambiguous) {
                        Some(e) => exports.push(Export { span: s.span, ..e.clone() }),
                        None => {
                            return Err(sh.annotate(
                                Diagnostic::error(
                                    s.span,
                                    format!(
                                        "'{}'{} is not a variable of program '{}'",
                                        s.text,
                                        sh.of(),
                                        c.program.text
                                    ),
                                )
                                .with_hint("only names a program initialises or needs can be shared"),
                            ));
                        }
                    }
                }
                for e in inst_exports {
                    if !exports.iter().any(|x| x.name == e.name) {
                        exports.push(Export { ambiguous: true, ..e });
                    }
                }
                let node = ProgNode::Compose {
                    var: c.var.clone(),
                    list: c.list.clone(),
                    program,
                    name: c.program.clone(),
                    args: c.args.clone(),
                    sharing: sharing.into_iter().map(|s| s.name).collect(),
                    span: c.span,
                };
                Ok((node, exports))
            }
        }
    }

    fn atomic(
        &mut self,
        map: &SourceMap,
        stats: &Rc<[ProgStat]>,
        span: Span,
        params: &[ProgVar],
    ) -> Result<(ProgNode, Vec<Export>), Diagnostic> {
        let param_names: Vec<Name> = params.iter().map(|p| Name { text: p.name.clone(), span: p.span }).collect();
        let locals = atomic_locals(stats, &param_names);
        let mut vars: Vec<ProgVar> = params.to_vec();
        for n in &locals {
            let ty = self.types.var(VarKind::Any { eq: false }, self.level);
            self.record_type(n.span, ty);
            vars.push(ProgVar { name: n.text.clone(), ty, span: n.span, is_param: false });
        }
        let saved = self.prog_vars.replace(vars);
        let r = self.atomic_body(map, stats);
        let vars = std::mem::replace(&mut self.prog_vars, saved).unwrap_or_default();
        r?;
        let exports = vars
            .into_iter()
            .filter(|v| !v.is_param)
            .map(|v| Export { name: v.name, ty: v.ty, ambiguous: false, span: v.span })
            .collect();
        let prog = AtomicProg { stats: stats.clone(), locals, span };
        Ok((ProgNode::Atomic(Rc::new(prog)), exports))
    }

    fn atomic_body(&mut self, map: &SourceMap, stats: &[ProgStat]) -> Result<(), Diagnostic> {
        for s in stats {
            match s {
                ProgStat::Init(c) => self.command(map, c)?,
                ProgStat::Needs(_) => {}
                ProgStat::Guarded(g) => {
                    let t = self.infer(map, &g.guard)?;
                    let b = self.types.add(Node::Bool);
                    if self.types.unify(t, b).is_err() {
                        let st = self.show(t);
                        return Err(Diagnostic::error(
                            g.guard.span,
                            format!(
                                "a guard must be boolean; {} has type {st}",
                                super::errors::snippet(map, g.guard.span)
                            ),
                        )
                        .with_primary_message(format!("this has type {st}")));
                    }
                    for c in &g.body {
                        self.command(map, c)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Checks a command inside a program.
    fn command(&mut self, map: &SourceMap, c: &Command) -> Result<(), Diagnostic> {
        match c {
            Command::Expr(e) => self.infer(map, e).map(|_| ()),
            Command::Assign(lv, e) => {
                let (root_ty, root_span) = match self.resolve(&lv.root.text) {
                    super::expr::Resolved::ProgVar(t, s) | super::expr::Resolved::Bound(t, s) => (t, s),
                    super::expr::Resolved::Global(id) => {
                        let g = self.global(id).clone();
                        if let super::checker::GlobalKind::External(_) = g.kind {
                            return Err(Diagnostic::error(
                                lv.root.span,
                                format!("'{}' is a native function and cannot be assigned", g.name),
                            ));
                        }
                        (g.ty, g.span)
                    }
                    super::expr::Resolved::Unknown => {
                        return Err(Diagnostic::error(lv.root.span, format!("unknown variable '{}'", lv.root.text))
                            .with_primary_message("assigned here")
                            .with_hint("assignment never creates a variable: initialise it at the start of the program (x := ...;) or declare it with needs"));
                    }
                };
                self.record_type(lv.root.span, root_ty);
                let target = self.assign_target(map, root_ty, root_span, lv)?;
                let t = self.infer(map, e)?;
                self.unify_assign(map, &lv.root, lv.span, target, e.span, t)
            }
        }
    }

    /// Checks `q(args)` (or the body of a `compose`, with its index variable) and returns the
    /// instance's exports.
    fn instance(
        &mut self,
        map: &SourceMap,
        name: &Name,
        args: &[Expr],
        span: Span,
        params: &[ProgVar],
        index_var: Option<(&Name, TypeId)>,
    ) -> Result<(ProgramId, Vec<Export>), Diagnostic> {
        let Some(pid) = self.lookup_program(&name.text) else {
            let mut d = Diagnostic::error(name.span, format!("unknown program '{}'", name.text));
            if self.lookup_global(&name.text).is_some() {
                d = d.with_hint(format!("'{}' is a value, not a program", name.text));
            } else {
                d = d.with_hint("programs must be declared before they are used");
            }
            return Err(d);
        };
        let info = self.program(pid).clone();
        if info.params.len() != args.len() {
            return Err(Diagnostic::error(
                span,
                format!(
                    "program '{}' takes {} argument{}, but is given {}",
                    name.text,
                    info.params.len(),
                    if info.params.len() == 1 { "" } else { "s" },
                    args.len()
                ),
            )
            .with_label(info.span, "declared here"));
        }
        let mut memo = HashMap::default();
        let ptypes: Vec<TypeId> =
            info.param_types.iter().map(|t| self.types.instantiate_with(*t, self.level, &mut memo)).collect();
        let exports: Vec<Export> = info
            .exports
            .iter()
            .map(|e| Export { ty: self.types.instantiate_with(e.ty, self.level, &mut memo), ..e.clone() })
            .collect();
        // Arguments are evaluated in the declaring program's scope: its parameters, globals,
        // and the compose index.
        let saved_vars = self.prog_vars.replace(params.to_vec());
        let depth = self.bound.len();
        if let Some((v, t)) = index_var {
            self.bound.push(super::checker::Bound { name: v.text.clone(), ty: t, span: v.span });
        }
        let mut result = Ok(());
        for (i, a) in args.iter().enumerate() {
            match self.infer(map, a) {
                Ok(ta) => {
                    if let Err(err) = self.types.unify(ptypes[i], ta) {
                        let title = format!(
                            "argument {} of '{}' does not match how its parameter '{}' is used",
                            i + 1,
                            name.text,
                            info.params[i].text
                        );
                        result = Err(clash(
                            map,
                            &self.types,
                            &title,
                            ", while",
                            Side { span: info.params[i].span, ty: ptypes[i] },
                            Side { span: a.span, ty: ta },
                            &err,
                        ));
                        break;
                    }
                }
                Err(d) => {
                    result = Err(d);
                    break;
                }
            }
        }
        self.bound.truncate(depth);
        self.prog_vars = saved_vars;
        result?;
        Ok((pid, exports))
    }

    /// A `sharing` list with its groups replaced by their members (at the group's place in
    /// the list) that some side has, each name once. A name that is a group and also a variable of one of the
    /// composed programs is refused: which one was meant cannot be told.
    fn expand_sharing(&self, sharing: &[Name], sides: &[&[Export]]) -> Result<Vec<Shared>, Diagnostic> {
        let mut out: Vec<Shared> = Vec::new();
        let mut push = |sh: Shared| {
            if !out.iter().any(|o| o.name.text == sh.name.text) {
                out.push(sh);
            }
        };
        for s in sharing {
            let Some(g) = self.sharing_group(&s.text) else {
                push(Shared { name: s.clone(), group: None });
                continue;
            };
            if let Some(v) = sides.iter().flat_map(|side| side.iter()).find(|e| e.name == s.text) {
                return Err(Diagnostic::error(
                    s.span,
                    format!("'{}' is both a sharing group and a variable of the programs composed here", s.text),
                )
                .with_label(g.span, "the group is named here")
                .with_label(v.span, "the variable")
                .with_hint("give the group a name no program uses for a variable"));
            }
            // A group names the state of many programs: a member that no side has is not
            // shared here (where a plain name is an error).
            for m in g.members.iter().filter(|m| sides.iter().any(|side| side.iter().any(|e| e.name == **m))) {
                push(Shared { name: Name { text: m.clone(), span: s.span }, group: Some((g.name.clone(), g.span)) });
            }
        }
        Ok(out)
    }

    fn share(
        &mut self,
        map: &SourceMap,
        left: Vec<Export>,
        right: Vec<Export>,
        sharing: &[Shared],
        lspan: Span,
        rspan: Span,
    ) -> Result<Vec<Export>, Diagnostic> {
        let mut out = Vec::new();
        for sh in sharing {
            let s = &sh.name;
            let l = left.iter().find(|e| e.name == s.text);
            let r = right.iter().find(|e| e.name == s.text);
            for (side, e) in [("left", l), ("right", r)] {
                if let Some(e) = e.filter(|e| e.ambiguous) {
                    return Err(sh.annotate(
                        Diagnostic::error(
                            s.span,
                            format!(
                                "'{}'{} is ambiguous on the {side} of +: several parts there have their own '{}'",
                                s.text,
                                sh.of(),
                                s.text
                            ),
                        )
                        .with_label(e.span, "one of them")
                        .with_hint("share it where those parts are composed"),
                    ));
                }
            }
            match (l, r) {
                (Some(a), Some(b)) => {
                    if let Err(err) = self.types.unify(a.ty, b.ty) {
                        let title = format!(
                            "shared variable '{}'{} has different types on the two sides of +",
                            s.text,
                            sh.of()
                        );
                        return Err(sh.annotate(clash(
                            map,
                            &self.types,
                            &title,
                            ", while",
                            Side { span: a.span, ty: a.ty },
                            Side { span: b.span, ty: b.ty },
                            &err,
                        )));
                    }
                    out.push(Export { span: a.span, ..a.clone() });
                }
                (Some(a), None) | (None, Some(a)) => out.push(a.clone()),
                (None, None) => {
                    return Err(sh.annotate(
                        Diagnostic::error(
                            s.span,
                            format!(
                                "'{}'{} is shared, but neither side of + has a variable of that name",
                                s.text,
                                sh.of()
                            ),
                        )
                        .with_label(lspan, "left side")
                        .with_label(rspan, "right side")
                        .with_hint("a program's variables are the names it initialises or declares with needs"),
                    ));
                }
            }
        }
        for e in left.iter().chain(right.iter()) {
            if out.iter().any(|o| o.name == e.name) {
                continue;
            }
            let in_left = left.iter().any(|x| x.name == e.name);
            let in_right = right.iter().any(|x| x.name == e.name);
            out.push(Export { ambiguous: e.ambiguous || (in_left && in_right), ..e.clone() });
        }
        Ok(out)
    }
}
