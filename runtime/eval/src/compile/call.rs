//! Calls: applications of lambdas (flattened, arguments evaluated into the callee's frame),
//! calls of natives (with what they tell the guard cache), and lambda values.

use super::expr::{Place, confused};
use super::freevars::free_vars;
use super::{Compiler, Eval, FnScope, LambdaCode, Operand, Ref};
use crate::machine::{Machine, R, Trap, TrapKind};
use crate::natives::NativeError;
use crate::value::{Closure, Value};
use ccl_lang::Span;
use ccl_lang::ast::*;
use smallvec::SmallVec;
use std::rc::Rc;

/// Evaluates `codes` onto the value stack, left to right; on an error, pops what was pushed.
/// (Out of line: the caller's frame stays on the host stack for the whole call, once per
/// level of a recursion, and should not hold this loop's state.)
#[inline(never)]
fn push_args(m: &mut Machine, codes: &[Eval]) -> R<()> {
    let base = m.stack.len();
    for c in codes {
        match c(m) {
            Ok(v) => m.stack.push(v),
            Err(t) => {
                m.stack.truncate(base);
                return Err(t);
            }
        }
    }
    Ok(())
}

/// Calls the function `fv` (unless evaluating it failed) with `codes` evaluated straight
/// into its frame. (The function is taken as its result: unwrapping it in the caller would
/// copy it into a second slot of that frame, which a recursion keeps per level; inlined so
/// that the call adds no frame of its own.)
#[inline(always)]
fn call_with_args(m: &mut Machine, fv: R<Value>, codes: &[Eval], span: Span) -> R<Value> {
    #[allow(clippy::question_mark)] // (`?` would move the value out: the copy this avoids)
    if fv.is_err() {
        return fv;
    }
    let base = m.stack.len();
    push_args(m, codes)?;
    match fv {
        Ok(Value::Closure(c)) => m.call_on_stack(&c, base, codes.len(), span),
        other => {
            m.stack.truncate(base);
            other.and_then(|v| Err(confused(span, "a function", &v)))
        }
    }
}

impl Compiler<'_> {
    pub(super) fn apply(&mut self, e: &Expr) -> Eval {
        // Flatten `f a b c` so a saturated call of a multi-parameter lambda builds no partial
        // closures.
        let mut args = Vec::new();
        let mut head = e;
        while let ExprKind::Apply(f, x) = &head.kind {
            args.push(&**x);
            head = f;
        }
        args.reverse();
        let span = e.span;
        if let ExprKind::Call(name, first) = &head.kind
            && first.len() == 1
            && !matches!(self.place(&name.text), Place::Native(_))
        {
            return self.apply_call_head(name, &first[0], head.span, &args, span);
        }
        let f = self.operand(head);
        if args.len() == 1 {
            let a = self.operand(args[0]);
            return match (f, a) {
                (Operand::Access(f), Operand::Code(a)) => Box::new(move |m| {
                    let x = a(m)?;
                    match f.get(m) {
                        Value::Closure(c) => {
                            let c = c.clone();
                            m.apply1(&c, x, span)
                        }
                        other => Err(confused(span, "a function", other)),
                    }
                }),
                (f, a) => {
                    let (f, a) = (f.into_eval(), a.into_eval());
                    Box::new(move |m| {
                        let fv = f(m)?;
                        let x = a(m)?;
                        m.apply(fv, x, span)
                    })
                }
            };
        }
        let f = f.into_eval();
        let codes: Vec<Eval> = args.iter().map(|a| self.expr(a)).collect();
        Box::new(move |m| {
            let fv = f(m);
            call_with_args(m, fv, &codes, span)
        })
    }

    /// `f(x) y ...` (how `f (x) y` parses) where `f` is no native: `f x y ...`. A call with
    /// exactly the arguments `f` takes goes straight to its frame, as `f x y` does; any
    /// other applies `f(x)` first and then the result to the rest, as written (what runs
    /// when, and the span each call reports, stay the same).
    fn apply_call_head(&mut self, name: &Name, x: &Expr, head_span: Span, rest: &[&Expr], span: Span) -> Eval {
        let f = self.operand(&Expr::new(ExprKind::Var(name.clone()), name.span)).into_eval();
        let mut codes: Vec<Eval> = vec![self.expr(x)];
        codes.extend(rest.iter().map(|a| self.expr(a)));
        Box::new(move |m| {
            let fv = f(m);
            let exact = matches!(&fv, Ok(Value::Closure(c))
                if c.code.arity == codes.len() && c.env.len() == c.code.captures.len());
            if exact || fv.is_err() {
                return call_with_args(m, fv, &codes, span);
            }
            let x = codes[0](m)?;
            let g = m.apply(fv?, x, head_span);
            call_with_args(m, g, &codes[1..], span)
        })
    }

    pub(super) fn call(&mut self, n: &Name, args: &[Expr], span: Span) -> Eval {
        if let Place::Native(id) = self.place(&n.text) {
            let Some((_, def)) = self.global_native(ccl_lang::types::GlobalId(id)).cloned() else {
                let name = n.text.clone();
                return Box::new(move |_| Err(Trap::error(span, format!("native '{name}' is not bound"))));
            };
            let name = n.text.clone();
            if def.inline == Some(crate::natives::Inline::ListLength) && args.len() == 1 && def.pure {
                return self.inline_length(&args[0], id, name, span);
            }
            let codes: Vec<Eval> = args.iter().map(|a| self.expr(a)).collect();
            // A native reading a host signal, called from a unit's code or from a lambda
            // written in it, is a read of that signal by the unit. Such a lambda may also be
            // applied by other code, which did not note the signal: it counts as reading
            // cells, so applied by code other than the run that made it, it makes that run's
            // result uncached. So do the lambdas around it (which would make it afresh).
            let tracked = match def.reads {
                Some(s) if self.collecting() => {
                    self.note_read(crate::machine::SIGNAL_TAG | u32::from(s));
                    for f in self.fns.iter_mut().skip(1) {
                        f.reads_host = true;
                    }
                    true
                }
                _ => false,
            };
            let volatile = !def.pure && !tracked;
            let touches = def.touches;
            // A value from outside is checked against the type the program gives it here.
            if let Some(shape) = self.env.checker.outside_shape(span).filter(|s| *s != ccl_lang::types::Shape::Any) {
                return Box::new(move |m| {
                    m.volatile |= volatile;
                    let mut vals: SmallVec<[Value; 4]> = SmallVec::new();
                    for c in &codes {
                        vals.push(c(m)?);
                    }
                    let func = match m.natives.get(id as usize) {
                        Some(Some(func)) => func.clone(),
                        _ => return Err(Trap::error(span, format!("native '{name}' is not bound"))),
                    };
                    let r = super::outside::call_checked(m, &func, &vals, &shape, &name, span);
                    if let Some(s) = touches {
                        m.touch_signal(s);
                    }
                    r
                });
            }
            return Box::new(move |m| {
                // The clock, a sensor: the cache cannot see what these read.
                m.volatile |= volatile;
                let mut vals: SmallVec<[Value; 4]> = SmallVec::new();
                for c in &codes {
                    vals.push(c(m)?);
                }
                let r = match m.natives.get(id as usize) {
                    Some(Some(func)) => func(&vals),
                    _ => return Err(Trap::error(span, format!("native '{name}' is not bound"))),
                };
                if let Some(s) = touches {
                    m.touch_signal(s);
                }
                match r {
                    Ok(v) => Ok(v),
                    Err(NativeError::Exit) => Err(Trap(Box::new(TrapKind::Exit))),
                    Err(NativeError::Failed(msg)) => Err(Trap::error(span, format!("{name}: {msg}"))),
                }
            });
        }
        // `f(x)` on a lambda is `f x`.
        let f = Expr::new(ExprKind::Var(n.clone()), n.span);
        let arg = args.first().cloned().unwrap_or_else(|| Expr::new(ExprKind::Bool(false), span));
        let app = Expr::new(ExprKind::Apply(Box::new(f), Box::new(arg)), span);
        self.apply(&app)
    }

    /// `length(l)` of a list without a native call (the list is read in place when it is a
    /// variable); anything else goes to the bound native, for the same result or error.
    fn inline_length(&mut self, arg: &Expr, id: u32, name: Rc<str>, span: Span) -> Eval {
        fn slow(m: &Machine, v: Value, id: u32, name: &str, span: Span) -> R<Value> {
            match m.natives.get(id as usize) {
                Some(Some(func)) => func(&[v]).map_err(|e| match e {
                    NativeError::Exit => Trap(Box::new(TrapKind::Exit)),
                    NativeError::Failed(msg) => Trap::error(span, format!("{name}: {msg}")),
                }),
                _ => Err(Trap::error(span, format!("native '{name}' is not bound"))),
            }
        }
        match self.operand(arg) {
            Operand::Access(a) => Box::new(move |m| match a.get(m) {
                Value::List(l) => Ok(Value::Int(l.len() as i64)),
                other => slow(m, other.clone(), id, &name, span),
            }),
            Operand::Path(p) => Box::new(move |m| match p.get(m)? {
                Value::List(l) => Ok(Value::Int(l.len() as i64)),
                other => slow(m, other.clone(), id, &name, span),
            }),
            Operand::Code(c) => Box::new(move |m| match c(m)? {
                Value::List(l) => Ok(Value::Int(l.len() as i64)),
                other => slow(m, other, id, &name, span),
            }),
        }
    }

    pub(super) fn lambda(&mut self, e: &Expr) -> Eval {
        let mut params = Vec::new();
        let mut body = e;
        while let ExprKind::Lambda(x, b) = &body.kind {
            params.push(x.text.clone());
            body = b;
        }
        let free = free_vars(body, &params);
        let mut captures = Vec::new();
        let mut capture_slots = Vec::new();
        let mut free_refs = Vec::new();
        for name in free {
            match self.place(&name) {
                Place::Slot(s, _) => {
                    captures.push(name);
                    capture_slots.push(s);
                }
                Place::Global(g) => free_refs.push((name, Ref::Global(g))),
                Place::Cell(c) => free_refs.push((name, Ref::Cell(c))),
                _ => {}
            }
        }
        // The frame: parameters (as the caller pushes them), then captures, then lets.
        let mut scope = FnScope::default();
        for (i, p) in params.iter().enumerate() {
            // A parameter shadowed by a later one of the chain is never read.
            let shadowed = params[i + 1..].contains(p);
            scope.bind_moving(p.clone(), !shadowed && super::freevars::max_uses(body, p).is_some_and(|n| n <= 1));
        }
        for c in &captures {
            scope.bind(c.clone());
        }
        self.fns.push(scope);
        // A body of numbers that reads nothing but its parameters and the functions it
        // calls may become machine code.
        let reads_cell_refs = free_refs.iter().any(|(_, r)| matches!(r, Ref::Cell(_)));
        let tree = if capture_slots.is_empty() && !reads_cell_refs { self.jit_tree(body) } else { None };
        let code = self.expr(body);
        // (A frame of exactly the arguments: the machine code counts the value stack so.)
        let frame = self.fns.last().map_or(0, |f| f.max);
        let jit = tree.filter(|_| frame == params.len()).and_then(|t| crate::jit::FunJit::new(t, params.len()));
        // (A leaf is compiled only into its callers: its own calls stay the closure's.)
        let code: Eval = match jit.as_ref().filter(|j| j.entered()) {
            Some(j) => {
                let j = j.clone();
                Box::new(move |m| j.call(m, &code))
            }
            None => code,
        };
        let (frame_size, reads_host) = self.fns.pop().map_or((0, false), |f| (f.max, f.reads_host));
        let reads_cells = reads_host || reads_cell_refs;
        let lc = Rc::new(LambdaCode {
            reads_cells,
            arity: params.len(),
            params,
            captures,
            free_refs,
            frame_size,
            body: code,
            body_ast: body.clone(),
            span: e.span,
            jit,
        });
        // (One that reads program variables is made afresh, so it carries the clock.)
        if capture_slots.is_empty() && !reads_cells {
            let v = Value::Closure(Rc::new(Closure { code: lc, env: Vec::new(), born: 0 }));
            return Box::new(move |_| Ok(v.clone()));
        }
        Box::new(move |m| {
            let env = capture_slots.iter().map(|s| m.stack[m.fp + s].clone()).collect();
            Ok(Value::Closure(Rc::new(Closure { code: lc.clone(), env, born: m.clock })))
        })
    }
}
