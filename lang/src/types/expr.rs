//! Type inference for expressions.

use super::arena::{Node, TypeId, UnifyError, VarKind};
use super::checker::{Bound, Checker, GlobalKind};
use super::display::TypeNamer;
use super::errors::{Side, clash, explain, snippet};
use super::suggest::closest;
use crate::ast::*;
use crate::diagnostic::Diagnostic;
use crate::source::{SourceMap, Span};
use rustc_hash::FxHashMap as HashMap;

/// What a name refers to at a use site.
pub(crate) enum Resolved {
    /// A lambda or let binding (type may be a scheme).
    Bound(TypeId, Span),
    /// A parameter or local of the program being checked.
    ProgVar(TypeId, Span),
    /// A global.
    Global(super::checker::GlobalId),
    /// Nothing.
    Unknown,
}

impl Checker {
    pub(crate) fn resolve(&self, name: &str) -> Resolved {
        if let Some(b) = self.bound.iter().rev().find(|b| &*b.name == name) {
            return Resolved::Bound(b.ty, b.span);
        }
        if let Some(vars) = &self.prog_vars
            && let Some(v) = vars.iter().find(|v| &*v.name == name)
        {
            return Resolved::ProgVar(v.ty, v.span);
        }
        match self.lookup_global(name) {
            Some(id) => Resolved::Global(id),
            None => Resolved::Unknown,
        }
    }

    fn unknown_name(&self, n: &Name) -> Diagnostic {
        let mut d =
            Diagnostic::error(n.span, format!("unknown name '{}'", n.text)).with_primary_message("not defined here");
        if self.lookup_program(&n.text).is_some() {
            d = d.with_hint(format!("'{}' is a program; programs are not values", n.text));
        } else if let Some(s) = self.suggest(&n.text) {
            d = d.with_hint(format!("did you mean '{s}'?"));
        } else if matches!(&*n.text, "print" | "exit" | "skip" | "tostring" | "length" | "map" | "range" | "foldl") {
            d = d.with_hint("it is in the standard library: add `include standard` at the top");
        } else if matches!(&*n.text, "sin" | "cos" | "sqrt" | "pi" | "atan" | "exp" | "log") {
            d = d.with_hint("it is in the math library: add `include math` at the top");
        }
        d
    }

    fn suggest(&self, name: &str) -> Option<String> {
        let mut candidates: Vec<&str> = self.bound.iter().map(|b| &*b.name).collect();
        if let Some(v) = &self.prog_vars {
            candidates.extend(v.iter().map(|v| &*v.name));
        }
        candidates.extend(self.globals.iter().map(|g| &*g.name));
        closest(name, candidates).map(str::to_string)
    }

    /// The type of a name used as a value.
    fn var_type(&mut self, n: &Name) -> Result<TypeId, Diagnostic> {
        let t = match self.resolve(&n.text) {
            Resolved::Bound(t, _) | Resolved::ProgVar(t, _) => self.types.instantiate(t, self.level),
            Resolved::Global(id) => {
                let g = self.global(id).clone();
                if let GlobalKind::External(_) = g.kind {
                    return Err(Diagnostic::error(
                        n.span,
                        format!("'{}' is a native function; it can only be called with parentheses", n.text),
                    )
                    .with_label(g.span, "declared external here")
                    .with_hint(format!("write {}(...)", n.text)));
                }
                self.types.instantiate(g.ty, self.level)
            }
            Resolved::Unknown => return Err(self.unknown_name(n)),
        };
        self.record_type(n.span, t);
        Ok(t)
    }

    fn fresh(&mut self) -> TypeId {
        self.types.var(VarKind::Any { eq: false }, self.level)
    }

    /// Infers the type of `e`.
    pub(crate) fn infer(&mut self, map: &SourceMap, e: &Expr) -> Result<TypeId, Diagnostic> {
        let t = self.infer_kind(map, e)?;
        self.record_type(e.span, t);
        Ok(t)
    }

    fn infer_kind(&mut self, map: &SourceMap, e: &Expr) -> Result<TypeId, Diagnostic> {
        let level = self.level;
        Ok(match &e.kind {
            ExprKind::Int(_) => self.types.int(level),
            ExprKind::Real(_) => self.types.real(level),
            ExprKind::Str(_) => self.types.add(Node::Str),
            ExprKind::Bool(_) => self.types.add(Node::Bool),
            ExprKind::Var(n) => self.var_type(n)?,
            ExprKind::List(items) => {
                let elem = self.fresh();
                let mut first: Option<Side> = None;
                for it in items {
                    let t = self.infer(map, it)?;
                    if let Err(err) = self.types.unify(elem, t) {
                        let a = first.unwrap_or(Side { span: it.span, ty: elem });
                        return Err(clash(
                            map,
                            &self.types,
                            "list elements must all have one type",
                            ", while",
                            a,
                            Side { span: it.span, ty: t },
                            &err,
                        ));
                    }
                    first.get_or_insert(Side { span: it.span, ty: t });
                }
                self.types.add(Node::List(elem))
            }
            ExprKind::Record(fields) => {
                let mut fs = Vec::with_capacity(fields.len());
                for (n, x) in fields {
                    let t = self.infer(map, x)?;
                    fs.push((n.text.clone(), t));
                }
                self.types.add(Node::record(fs, None))
            }
            ExprKind::Lambda(x, body) => {
                let p = self.fresh();
                self.bound.push(Bound { name: x.text.clone(), ty: p, span: x.span });
                self.record_type(x.span, p);
                let b = self.infer(map, body);
                self.bound.pop();
                let b = b?;
                self.types.add(Node::Fun(p, b))
            }
            ExprKind::Let(binds, body) => {
                let depth = self.bound.len();
                let mut result = Ok(());
                for (n, x) in binds {
                    self.level += 1;
                    let t = self.infer(map, x);
                    self.level -= 1;
                    match t {
                        Ok(t) => {
                            // Lets are immutable, so full generalization is sound.
                            self.types.generalize(t, self.level, false);
                            self.record_type(n.span, t);
                            self.bound.push(Bound { name: n.text.clone(), ty: t, span: n.span });
                        }
                        Err(d) => {
                            result = Err(d);
                            break;
                        }
                    }
                }
                let t = result.and_then(|()| self.infer(map, body));
                self.bound.truncate(depth);
                t?
            }
            ExprKind::If(c, a, b) => {
                let tc = self.infer(map, c)?;
                self.expect_bool(map, c, tc, "the condition of if must be boolean")?;
                let ta = self.infer(map, a)?;
                let tb = self.infer(map, b)?;
                self.types.unify(ta, tb).map_err(|err| {
                    clash(
                        map,
                        &self.types,
                        "the branches of if have different types",
                        ", while",
                        Side { span: a.span, ty: ta },
                        Side { span: b.span, ty: tb },
                        &err,
                    )
                })?;
                ta
            }
            ExprKind::Unary(op, x) => self.unary(map, e, *op, x)?,
            ExprKind::Binary(op, l, r) => self.binary(map, *op, l, r)?,
            ExprKind::Apply(..) => self.apply_spine(map, e)?,
            ExprKind::Call(n, args) => self.call(map, e, n, args)?,
            ExprKind::Field(x, f) => {
                let t = self.infer(map, x)?;
                self.field_type(map, t, x.span, f)?
            }
            ExprKind::Index(x, i) => {
                let t = self.infer(map, x)?;
                let elem = self.fresh();
                let list = self.types.add(Node::List(elem));
                if let Err(err) = self.types.unify(t, list) {
                    let d = Diagnostic::error(
                        x.span,
                        format!("only lists can be indexed; {} has type {}", snippet(map, x.span), self.show(t)),
                    )
                    .with_primary_message(format!("this has type {}", self.show(t)));
                    return Err(explain(d, &self.types, &mut TypeNamer::new(), &err, t, list));
                }
                let ti = self.infer(map, i)?;
                self.require_index(map, i, ti)?;
                elem
            }
        })
    }

    /// `f a b c`: the head, then each argument in turn (left to right, as the nested
    /// applications would), so that an error can say how many arguments `f` takes.
    fn apply_spine(&mut self, map: &SourceMap, e: &Expr) -> Result<TypeId, Diagnostic> {
        let mut spine = Vec::new();
        let mut head = e;
        while let ExprKind::Apply(f, _) = &head.kind {
            spine.push(head);
            head = f;
        }
        let mut tf = self.infer(map, head)?;
        let total = spine.len();
        for (k, node) in spine.iter().rev().enumerate() {
            let ExprKind::Apply(f, x) = &node.kind else { continue };
            let tx = self.infer(map, x)?;
            let not_fun = self.is_not_function(tf);
            tf = match self.apply(map, f.span, tf, x.span, tx) {
                Ok(t) => t,
                Err(d) if not_fun => return Err(self.too_many_arguments(head, k, total, &spine, tf).unwrap_or(d)),
                Err(d) => return Err(d),
            };
            if k + 1 < total {
                // The outermost application is recorded by `infer`.
                self.record_type(node.span, tf);
            }
        }
        Ok(tf)
    }

    /// True when `t` is known not to be a function (numbers included).
    fn is_not_function(&self, t: TypeId) -> bool {
        match self.types.node(t) {
            Node::Fun(..) => false,
            Node::Var(v) => matches!(v.kind, VarKind::Num { .. }),
            _ => true,
        }
    }

    /// The error for the `k`-th argument (0-based) of `total` given to `head` when what `head`
    /// gave after `k` arguments, `tf`, is not a function.
    fn too_many_arguments(
        &self,
        head: &Expr,
        k: usize,
        total: usize,
        spine: &[&Expr],
        tf: TypeId,
    ) -> Option<Diagnostic> {
        let ExprKind::Var(n) = &head.kind else { return None };
        let args = |i: usize| match &spine[total - 1 - i].kind {
            ExprKind::Apply(_, x) => Some(x.span),
            _ => None,
        };
        let (first_extra, last) = (args(k)?, args(total - 1)?);
        let extra = Span::new(first_extra.file, first_extra.start as usize, last.end as usize);
        let st = self.show(tf);
        if k == 0 {
            let article = if st.starts_with(['a', 'e', 'i', 'o', 'u']) { "an" } else { "a" };
            return Some(
                Diagnostic::error(head.span, format!("'{}' is {article} {st}, not a function", n.text))
                    .with_primary_message(format!("this has type {st}"))
                    .with_label(extra, "applied to this")
                    .with_hint("application is juxtaposition: f x; is an operator missing?"),
            );
        }
        let plural = |c: usize| if c == 1 { "argument" } else { "arguments" };
        Some(
            Diagnostic::error(head.span, format!("'{}' takes {k} {}, {total} given", n.text, plural(k)))
                .with_primary_message(format!("after {k} {} this gives {st}", plural(k)))
                .with_label(extra, if total - k == 1 { "one too many" } else { "too many" }),
        )
    }

    fn apply(
        &mut self,
        map: &SourceMap,
        fspan: Span,
        tf: TypeId,
        xspan: Span,
        tx: TypeId,
    ) -> Result<TypeId, Diagnostic> {
        let res = self.fresh();
        let want = self.types.add(Node::Fun(tx, res));
        if let Err(err) = self.types.unify(tf, want) {
            let not_fun = self.is_not_function(tf);
            if not_fun {
                let st = self.show(tf);
                return Err(Diagnostic::error(
                    fspan,
                    format!(
                        "could not apply function to argument; {} has type {st}, which is not a function",
                        snippet(map, fspan)
                    ),
                )
                .with_primary_message(format!("this has type {st}"))
                .with_label(xspan, "applied to this")
                .with_hint("application is juxtaposition: f x; is an operator missing?"));
            }
            return Err(clash(
                map,
                &self.types,
                "could not apply function to argument",
                ", while",
                Side { span: fspan, ty: tf },
                Side { span: xspan, ty: tx },
                &err,
            ));
        }
        Ok(res)
    }

    fn expect_bool(&mut self, map: &SourceMap, e: &Expr, t: TypeId, title: &str) -> Result<(), Diagnostic> {
        let b = self.types.add(Node::Bool);
        self.types.unify(t, b).map_err(|_| {
            let st = self.show(t);
            Diagnostic::error(e.span, format!("{title}; {} has type {st}", snippet(map, e.span)))
                .with_primary_message(format!("this has type {st}"))
        })
    }

    pub(crate) fn require_index(&mut self, map: &SourceMap, i: &Expr, ti: TypeId) -> Result<(), Diagnostic> {
        self.types.require_int(ti).map_err(|_| {
            let st = self.show(ti);
            Diagnostic::error(
                i.span,
                format!("a list index must be an integer; {} has type {st}", snippet(map, i.span)),
            )
            .with_primary_message(format!("this has type {st}"))
        })
    }

    fn need(&mut self, map: &SourceMap, what: &str, e: &Expr, t: TypeId, want: TypeId) -> Result<(), Diagnostic> {
        self.types.unify(t, want).map_err(|err| {
            let st = self.show(t);
            let d = Diagnostic::error(e.span, format!("{what}; {} has type {st}", snippet(map, e.span)))
                .with_primary_message(format!("this has type {st}"));
            explain(d, &self.types, &mut TypeNamer::new(), &err, t, want)
        })
    }

    fn need_num(&mut self, map: &SourceMap, op: &str, e: &Expr, t: TypeId, int: bool) -> Result<(), Diagnostic> {
        let r = if int { self.types.require_int(t) } else { self.types.require_num(t) };
        r.map_err(|_| {
            let st = self.show(t);
            let kind = if int { "integers" } else { "numbers" };
            let mut d = Diagnostic::error(e.span, format!("{op} needs {kind}; {} has type {st}", snippet(map, e.span)))
                .with_primary_message(format!("this has type {st}"));
            if op == "+" && st == "string" {
                d = d.with_hint("strings are joined with <>");
            }
            d
        })
    }

    fn unary(&mut self, map: &SourceMap, _e: &Expr, op: UnOp, x: &Expr) -> Result<TypeId, Diagnostic> {
        let t = self.infer(map, x)?;
        Ok(match op {
            UnOp::Not => {
                let b = self.types.add(Node::Bool);
                self.need(map, "! needs a boolean", x, t, b)?;
                b
            }
            UnOp::Neg => {
                self.need_num(map, "-", x, t, false)?;
                t
            }
            UnOp::Prev => t,
            UnOp::Head | UnOp::Tail => {
                let elem = self.fresh();
                let list = self.types.add(Node::List(elem));
                let what = if op == UnOp::Head { "head needs a list" } else { "tail needs a list" };
                self.need(map, what, x, t, list)?;
                if op == UnOp::Head { elem } else { list }
            }
        })
    }

    fn binary(&mut self, map: &SourceMap, op: BinOp, l: &Expr, r: &Expr) -> Result<TypeId, Diagnostic> {
        // `x = 1` with `x` unknown is an assignment written with `=`.
        if op == BinOp::Eq
            && let ExprKind::Var(n) = &l.kind
            && matches!(self.resolve(&n.text), Resolved::Unknown)
            && self.lookup_program(&n.text).is_none()
            && self.suggest(&n.text).is_none()
        {
            return Err(self.unknown_name(n).with_hint(format!(
                "'=' compares; to assign, write `{} := {}`",
                n.text,
                snippet(map, r.span)
            )));
        }
        let tl = self.infer(map, l)?;
        let tr = self.infer(map, r)?;
        let sym = op.symbol();
        let sides = (Side { span: l.span, ty: tl }, Side { span: r.span, ty: tr });
        use BinOp::*;
        Ok(match op {
            And | Or => {
                let b = self.types.add(Node::Bool);
                self.need(map, &format!("{sym} needs booleans"), l, tl, b)?;
                self.need(map, &format!("{sym} needs booleans"), r, tr, b)?;
                b
            }
            Concat => {
                let s = self.types.add(Node::Str);
                let tostring_hint = |d: Diagnostic, side: &Expr| {
                    d.with_hint(format!("make it a string first: tostring({})", snippet(map, side.span)))
                };
                self.need(map, "<> joins strings", l, tl, s).map_err(|d| tostring_hint(d, l))?;
                self.need(map, "<> joins strings", r, tr, s).map_err(|d| tostring_hint(d, r))?;
                s
            }
            Lt | Le | Gt | Ge => {
                let is_str = |c: &Checker, t| matches!(c.types.node(t), Node::Str);
                if is_str(self, tl) || is_str(self, tr) {
                    let side = if is_str(self, tl) { l } else { r };
                    return Err(Diagnostic::error(
                        side.span,
                        format!("could not compare ({sym}) arguments; strings are not ordered"),
                    )
                    .with_primary_message("this is a string")
                    .with_hint("only numbers can be compared with < <= > >=; strings support = and !="));
                }
                self.need_num(map, sym, l, tl, false)?;
                self.need_num(map, sym, r, tr, false)?;
                self.types.unify(tl, tr).map_err(|err| {
                    clash(
                        map,
                        &self.types,
                        &format!("could not compare ({sym}) arguments"),
                        ",",
                        sides.0,
                        sides.1,
                        &err,
                    )
                })?;
                self.types.add(Node::Bool)
            }
            Eq | Ne => {
                self.types.unify(tl, tr).map_err(|err| {
                    clash(map, &self.types, "could not compare (= or !=) arguments", ",", sides.0, sides.1, &err)
                })?;
                self.types.require_eq(tl).map_err(|err| {
                    let st = self.show(tl);
                    let d = Diagnostic::error(
                        l.span,
                        format!("could not compare (= or !=) arguments; {} has type {st}", snippet(map, l.span)),
                    )
                    .with_primary_message(format!("this has type {st}"));
                    explain(d, &self.types, &mut TypeNamer::new(), &err, tl, tl)
                })?;
                self.types.add(Node::Bool)
            }
            Add | Sub | Mul | Div | Pow | Rem => {
                let int = op == Rem;
                self.need_num(map, sym, l, tl, int)?;
                self.need_num(map, sym, r, tr, int)?;
                self.types.unify(tl, tr).map_err(|err| {
                    clash(map, &self.types, &format!("could not apply {sym} to arguments"), ",", sides.0, sides.1, &err)
                })?;
                tl
            }
            Append => {
                let elem = self.fresh();
                let list = self.types.add(Node::List(elem));
                self.need(map, "# joins lists", l, tl, list)?;
                self.types
                    .unify(tl, tr)
                    .map_err(|err| clash(map, &self.types, "could not join lists (#)", ",", sides.0, sides.1, &err))?;
                tl
            }
            Cons => {
                let list = self.types.add(Node::List(tl));
                if let Err(err) = self.types.unify(list, tr) {
                    let d = clash(
                        map,
                        &self.types,
                        "could not put an element in front of a list (@)",
                        ",",
                        sides.0,
                        sides.1,
                        &err,
                    );
                    let d = if matches!(r.kind, ExprKind::Binary(..))
                        || !matches!(self.types.node(tr), Node::List(_) | Node::Var(_))
                    {
                        d.with_hint("@ is left-associative: write 1 @ (2 @ { })")
                    } else {
                        d
                    };
                    return Err(d);
                }
                tr
            }
            Merge => self.merge(map, l, tl, r, tr)?,
        })
    }

    fn merge(&mut self, map: &SourceMap, l: &Expr, tl: TypeId, r: &Expr, tr: TypeId) -> Result<TypeId, Diagnostic> {
        let mut flat = Vec::new();
        for (e, t) in [(l, tl), (r, tr)] {
            if self.types.as_var(t).is_some_and(|v| matches!(v.kind, VarKind::Any { .. })) {
                let row = self.types.var(VarKind::Row, self.level);
                let open = self.types.add(Node::record(Vec::new(), Some(row)));
                let _ = self.types.unify(t, open);
            }
            match self.types.flatten_record(t) {
                Some(f) => flat.push(f),
                None => {
                    let st = self.show(t);
                    return Err(Diagnostic::error(
                        e.span,
                        format!("<< merges records; {} has type {st}", snippet(map, e.span)),
                    )
                    .with_primary_message(format!("this has type {st}")));
                }
            }
        }
        let (fr, fs) = (&flat[0], &flat[1]);
        let mut fields = fr.fields.clone();
        for (n, t) in &fs.fields {
            match fields.iter().find(|(m, _)| m == n) {
                Some((_, t0)) => {
                    let t0 = *t0;
                    self.types.unify(t0, *t).map_err(|err| {
                        clash(
                            map,
                            &self.types,
                            &format!("could not merge records: field '{n}' differs"),
                            ",",
                            Side { span: l.span, ty: tl },
                            Side { span: r.span, ty: tr },
                            &err,
                        )
                    })?;
                }
                None => fields.push((n.clone(), *t)),
            }
        }
        let rest = (fr.tail.is_some() || fs.tail.is_some()).then(|| self.types.var(VarKind::Row, self.level));
        Ok(self.types.add(Node::record(fields, rest)))
    }

    /// The type of field `f` of a value of type `t`.
    pub(crate) fn field_type(
        &mut self,
        map: &SourceMap,
        t: TypeId,
        span: Span,
        f: &Name,
    ) -> Result<TypeId, Diagnostic> {
        if let Some(flat) = self.types.flatten_record(t)
            && let Some((_, ft)) = flat.fields.iter().find(|(n, _)| *n == f.text)
        {
            self.record_type(f.span, *ft);
            return Ok(*ft);
        }
        let ft = self.fresh();
        let row = self.types.var(VarKind::Row, self.level);
        let want = self.types.add(Node::record(vec![(f.text.clone(), ft)], Some(row)));
        if let Err(err) = self.types.unify(t, want) {
            let st = self.show(t);
            let msg = match err {
                UnifyError::MissingField(_) | UnifyError::Mismatch(..)
                    if matches!(self.types.node(t), Node::Record(..)) =>
                {
                    format!("record has no field '{}'; {} has type {st}", f.text, snippet(map, span))
                }
                _ => format!("only records have fields; {} has type {st}", snippet(map, span)),
            };
            let mut d = Diagnostic::error(f.span, msg).with_label(span, format!("this has type {st}"));
            if let Some(r) = self.types.flatten_record(t)
                && let Some(near) = closest(&f.text, r.fields.iter().map(|(n, _)| &**n))
            {
                d = d.with_hint(format!("did you mean '{near}'?"));
            }
            return Err(d);
        }
        self.record_type(f.span, ft);
        Ok(ft)
    }

    fn call(&mut self, map: &SourceMap, e: &Expr, n: &Name, args: &[Expr]) -> Result<TypeId, Diagnostic> {
        if let Resolved::Global(id) = self.resolve(&n.text)
            && let GlobalKind::External(sig) = self.global(id).kind.clone()
        {
            return self.native_call(map, e, n, &sig, args);
        }
        if args.len() != 1 {
            let what = if args.is_empty() { "no arguments" } else { "several arguments" };
            return Err(Diagnostic::error(
                e.span,
                format!("'{}' is not a native function, so it cannot be called with {what}", n.text),
            )
            .with_hint(format!("functions take one argument at a time: {} a b", n.text)));
        }
        let tf = self.var_type(n)?;
        let tx = self.infer(map, &args[0])?;
        self.apply(map, n.span, tf, args[0].span, tx)
    }

    fn native_call(
        &mut self,
        map: &SourceMap,
        e: &Expr,
        n: &Name,
        sig: &super::checker::ExternalSig,
        args: &[Expr],
    ) -> Result<TypeId, Diagnostic> {
        let np = sig.params.len();
        if args.len() < np || (args.len() > np && !sig.varargs) {
            let expect = if sig.varargs { format!("at least {np}") } else { np.to_string() };
            return Err(Diagnostic::error(
                e.span,
                format!("'{}' takes {expect} argument{}, {} given", n.text, if np == 1 { "" } else { "s" }, args.len()),
            )
            .with_label(sig.decl.span, "declared here"));
        }
        let mut memo = HashMap::default();
        let params: Vec<_> =
            sig.params.iter().map(|p| self.types.instantiate_with(*p, self.level, &mut memo)).collect();
        let ret = self.types.instantiate_with(sig.ret, self.level, &mut memo);
        for (i, a) in args.iter().enumerate() {
            let ta = self.infer(map, a)?;
            if let Some(&tp) = params.get(i)
                && let Err(err) = self.types.unify(tp, ta)
            {
                let mut namer = TypeNamer::new();
                let (sp, sa) = (namer.show(&self.types, tp), namer.show(&self.types, ta));
                let d = Diagnostic::error(
                    a.span,
                    format!(
                        "argument {} of {} must have type {sp}; {} has type {sa}",
                        i + 1,
                        n.text,
                        snippet(map, a.span)
                    ),
                )
                .with_primary_message(format!("this has type {sa}"))
                .with_label(sig.decl.span, "declared here");
                return Err(explain(d, &self.types, &mut namer, &err, tp, ta));
            }
        }
        self.record_type(n.span, ret);
        if sig.outside {
            self.outside.push((e.span, ret));
        }
        Ok(ret)
    }
}

impl Checker {
    /// The type of `fun f x y . e` as that of `lambda x . lambda y . e` (the same fresh
    /// variables in the same order), without building the lambda: a large file's functions
    /// would otherwise all be copied once to be checked.
    pub(crate) fn infer_fun(&mut self, map: &SourceMap, f: &FunDecl) -> Result<TypeId, Diagnostic> {
        let depth = self.bound.len();
        let mut params = Vec::with_capacity(f.params.len());
        for x in &f.params {
            let p = self.fresh();
            self.bound.push(Bound { name: x.text.clone(), ty: p, span: x.span });
            self.record_type(x.span, p);
            params.push(p);
        }
        let body = self.infer(map, &f.body);
        self.bound.truncate(depth);
        let mut t = body?;
        // Each partial lambda's type at its span (`x y . e`, then `y . e`... as the lambdas
        // would record them, innermost first), for hover.
        for (p, x) in params.into_iter().zip(&f.params).rev() {
            t = self.types.add(Node::Fun(p, t));
            self.record_type(x.span.to(f.body.span), t);
        }
        Ok(t)
    }
}
