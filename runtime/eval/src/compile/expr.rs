//! The expression compiler.

use super::num::fast_compare;
use super::ops::{arith, compare, int_arith, negate};
use super::path::{Path, element, field};
use super::{Access, Compiler, Eval, EvalBool, Operand};
use crate::list::List;
use crate::machine::{Machine, R, Trap};
use crate::symbols::{self, Sym};
use crate::value::{Record, Value, values_equal};
use ccl_lang::Span;
use ccl_lang::ast::*;
use ccl_lang::types::GlobalKind;
use std::rc::Rc;

/// The bytes of one list element (for the memory budget).
const VALUE_BYTES: usize = std::mem::size_of::<Value>();

/// Where a name resolves.
pub(crate) enum Place {
    Slot(usize, bool),
    Const(Value),
    Cell(u32),
    Global(u32),
    Native(u32),
    Unknown,
}

#[cold]
pub(crate) fn confused(span: Span, what: &str, v: &Value) -> Trap {
    Trap::error(span, format!("internal error: expected {what}, found a {}", v.kind()))
}

/// `x @ tail`, once both are evaluated (`x` first: an error in it came before `tail` ran).
#[inline(never)]
fn cons_onto(m: &mut Machine, x: R<Value>, tail: R<Value>, span: Span) -> R<Value> {
    let x = x?;
    match tail? {
        Value::List(l) => {
            m.reserve(VALUE_BYTES, span)?;
            Ok(Value::List(l.cons(x)))
        }
        other => Err(confused(span, "a list", &other)),
    }
}

impl Compiler<'_> {
    pub(crate) fn place(&self, name: &str) -> Place {
        if let Some((s, movable)) = self.fns.last().and_then(|f| f.lookup(name)) {
            return Place::Slot(s, movable);
        }
        if let Some(v) = self.consts.and_then(|c| c.get(name)) {
            return Place::Const(v.clone());
        }
        if let Some(c) = self.prog.and_then(|p| p.lookup(name)) {
            self.note_read(c);
            return Place::Cell(c);
        }
        match self.env.checker.lookup_global(name) {
            Some(id) => match self.env.checker.global(id).kind {
                GlobalKind::External(_) => Place::Native(id.0),
                GlobalKind::Value => Place::Global(id.0),
            },
            None => Place::Unknown,
        }
    }

    /// Compiles `e` to a direct access when it is a variable or a constant.
    pub(crate) fn operand(&mut self, e: &Expr) -> Operand {
        let prev = self.prev;
        match &e.kind {
            ExprKind::Int(v) => Operand::Access(Access::Const(Value::Int(*v))),
            ExprKind::Real(v) => Operand::Access(Access::Const(Value::Real(*v))),
            ExprKind::Bool(v) => Operand::Access(Access::Const(Value::Bool(*v))),
            ExprKind::Str(s) => Operand::Access(Access::Const(Value::Str(crate::value::shared_str(s)))),
            ExprKind::Var(n) => match self.place(&n.text) {
                Place::Slot(s, true) if !prev => Operand::Access(Access::SlotMove(s)),
                Place::Slot(s, _) => Operand::Access(Access::Slot(s)),
                Place::Const(v) => Operand::Access(Access::Const(v)),
                Place::Cell(c) => Operand::Access(if prev { Access::CellPrev(c) } else { Access::Cell(c) }),
                Place::Global(g) if self.in_lambda() => {
                    Operand::Access(if prev { Access::DynGlobalPrev(g) } else { Access::DynGlobal(g) })
                }
                Place::Global(g) => Operand::Access(if prev { Access::GlobalPrev(g) } else { Access::Global(g) }),
                Place::Native(_) | Place::Unknown => {
                    let span = n.span;
                    let name = n.text.clone();
                    Operand::Code(Box::new(move |_| {
                        Err(Trap::error(span, format!("internal error: '{name}' is not a value")))
                    }))
                }
            },
            ExprKind::Unary(UnOp::Prev, x) => {
                let saved = std::mem::replace(&mut self.prev, true);
                let r = self.operand(x);
                self.prev = saved;
                r
            }
            ExprKind::Field(..) | ExprKind::Index(..) => self.component(e),
            _ => Operand::Code(self.expr_code(e)),
        }
    }

    /// Compiles an expression.
    pub fn expr(&mut self, e: &Expr) -> Eval {
        self.operand(e).into_eval()
    }

    fn expr_code(&mut self, e: &Expr) -> Eval {
        let span = e.span;
        match &e.kind {
            ExprKind::Int(_) | ExprKind::Real(_) | ExprKind::Bool(_) | ExprKind::Str(_) | ExprKind::Var(_) => {
                self.operand(e).into_eval()
            }
            ExprKind::List(items) => {
                let codes: Vec<Eval> = items.iter().map(|x| self.expr(x)).collect();
                if codes.is_empty() {
                    return Box::new(|_| Ok(Value::List(List::empty())));
                }
                Box::new(move |m| {
                    let mut v = Vec::with_capacity(codes.len());
                    for c in &codes {
                        v.push(c(m)?);
                    }
                    Ok(Value::List(List::from_vec(v)))
                })
            }
            ExprKind::Record(fields) => {
                let shape: Rc<[Sym]> = fields.iter().map(|(n, _)| symbols::intern(&n.text)).collect::<Vec<_>>().into();
                let codes: Vec<Eval> = fields.iter().map(|(_, x)| self.expr(x)).collect();
                Box::new(move |m| {
                    let mut values = Vec::with_capacity(codes.len());
                    for c in &codes {
                        values.push(c(m)?);
                    }
                    Ok(Value::Record(Rc::new(Record { fields: shape.clone(), values })))
                })
            }
            ExprKind::Lambda(..) => self.lambda(e),
            ExprKind::Let(binds, body) => {
                let depth = self.fns.last().map_or(0, |f| f.visible.len());
                let next = self.fns.last().map_or(0, |f| f.next);
                let mut steps: Vec<(usize, Eval)> = Vec::new();
                for (i, (n, x)) in binds.iter().enumerate() {
                    let code = self.expr(x);
                    // Movable when read at most once in what follows it (the later bindings and
                    // the body, as one let).
                    let rest = Expr::new(ExprKind::Let(binds[i + 1..].to_vec(), body.clone()), body.span);
                    let uses = if binds.len() == i + 1 {
                        super::freevars::max_uses(body, &n.text)
                    } else {
                        super::freevars::max_uses(&rest, &n.text)
                    };
                    let movable = uses.is_some_and(|u| u <= 1);
                    let slot = self.fns.last_mut().map(|f| f.bind_moving(n.text.clone(), movable)).unwrap_or(0);
                    steps.push((slot, code));
                }
                let body = self.expr(body);
                if let Some(f) = self.fns.last_mut() {
                    f.visible.truncate(depth);
                    f.next = next;
                }
                Box::new(move |m| {
                    for (slot, code) in &steps {
                        let v = code(m)?;
                        let i = m.fp + slot;
                        m.stack[i] = v;
                    }
                    body(m)
                })
            }
            ExprKind::If(c, a, b) if !matches!(b.kind, ExprKind::If(..)) => {
                let c = self.bool_expr(c);
                let a = self.expr(a);
                let b = self.expr(b);
                Box::new(move |m| if c(m)? { a(m) } else { b(m) })
            }
            // `if c1 then a1 else if c2 then a2 else b end end` is one closure: a recursive
            // function's body is often such a chain with the recursion at its end, and each
            // closure on the way keeps a host frame per level. (Compiled in the order the
            // nested form is, so that slots are numbered alike.)
            ExprKind::If(..) => {
                let mut arms = Vec::new();
                let mut rest = e;
                while let ExprKind::If(c, a, b) = &rest.kind {
                    arms.push((self.bool_expr(c), self.expr(a)));
                    rest = b;
                }
                let otherwise = self.expr(rest);
                // (Two conditions, the common chain, without the loop's state in the frame.)
                let arms = match <[(EvalBool, Eval); 2]>::try_from(arms) {
                    Ok([(c1, a1), (c2, a2)]) => {
                        return Box::new(move |m| {
                            if c1(m)? {
                                a1(m)
                            } else if c2(m)? {
                                a2(m)
                            } else {
                                otherwise(m)
                            }
                        });
                    }
                    Err(arms) => arms,
                };
                Box::new(move |m| {
                    for (c, a) in &arms {
                        if c(m)? {
                            return a(m);
                        }
                    }
                    otherwise(m)
                })
            }
            ExprKind::Unary(op, x) => self.unary(*op, x, span),
            ExprKind::Binary(op, l, r) => match op {
                BinOp::And | BinOp::Or | BinOp::Eq | BinOp::Ne | BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => {
                    let b = self.bool_expr(e);
                    Box::new(move |m| b(m).map(Value::Bool))
                }
                BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div | BinOp::Rem => {
                    // Arithmetic over variables and constants computes in the number code
                    // (compile/num.rs) and builds only the result; the general code stays
                    // behind it.
                    match self.num_code_if_arithmetic(e) {
                        Some(fast) => {
                            let general = self.binary(*op, l, r, span);
                            Box::new(move |m| match fast(m) {
                                Some(n) => Ok(n.value()),
                                None => general(m),
                            })
                        }
                        None => self.binary(*op, l, r, span),
                    }
                }
                _ => self.binary(*op, l, r, span),
            },
            ExprKind::Apply(..) => self.apply(e),
            ExprKind::Call(n, args) => self.call(n, args, span),
            ExprKind::Field(..) | ExprKind::Index(..) => self.component(e).into_eval(),
        }
    }

    /// `x.f` or `x[i]`: a [`Path`] when `x` and `i` are variables, constants or paths,
    /// otherwise code that takes the part of what `x` evaluates to.
    fn component(&mut self, e: &Expr) -> Operand {
        let span = e.span;
        match &e.kind {
            ExprKind::Field(x, f) => {
                let sym = symbols::intern(&f.text);
                let fspan = f.span;
                match self.operand(x) {
                    Operand::Access(a) => Operand::Path(Path::new(a).field(sym, fspan)),
                    Operand::Path(p) => Operand::Path(p.field(sym, fspan)),
                    Operand::Code(c) => Operand::Code(Box::new(move |m| Ok(field(&c(m)?, sym, fspan)?.clone()))),
                }
            }
            ExprKind::Index(x, i) => {
                let (x, i) = (self.operand(x), self.operand(i));
                let base = match x {
                    Operand::Access(a) => Ok(Path::new(a)),
                    Operand::Path(p) => Ok(p),
                    code => Err(code),
                };
                match (base, i) {
                    (Ok(p), Operand::Access(i)) => Operand::Path(p.index(Ok(i), span)),
                    (Ok(p), Operand::Path(i)) => Operand::Path(p.index(Err(i), span)),
                    (x, i) => {
                        let x = match x {
                            Ok(p) => Operand::Path(p).into_eval(),
                            Err(code) => code.into_eval(),
                        };
                        let i = i.into_eval();
                        Operand::Code(Box::new(move |m| {
                            let l = x(m)?;
                            let i = i(m)?;
                            Ok(element(&l, &i, span)?.clone())
                        }))
                    }
                }
            }
            _ => Operand::Code(self.expr_code(e)),
        }
    }

    fn unary(&mut self, op: UnOp, x: &Expr, span: Span) -> Eval {
        match op {
            UnOp::Prev => {
                let saved = std::mem::replace(&mut self.prev, true);
                let c = self.expr(x);
                self.prev = saved;
                c
            }
            UnOp::Not => {
                let b = self.bool_expr(x);
                Box::new(move |m| Ok(Value::Bool(!b(m)?)))
            }
            UnOp::Neg => match self.operand(x) {
                Operand::Access(a) => Box::new(move |m| negate(a.get(m), span)),
                Operand::Path(p) => Box::new(move |m| negate(p.get(m)?, span)),
                Operand::Code(c) => Box::new(move |m| negate(&c(m)?, span)),
            },
            UnOp::Head => {
                let c = self.operand(x);
                let head = move |v: &Value| match v {
                    Value::List(l) => l.head().cloned().ok_or_else(|| Trap::error(span, "head of an empty list")),
                    other => Err(confused(span, "a list", other)),
                };
                match c {
                    Operand::Access(a) => Box::new(move |m| head(a.get(m))),
                    Operand::Path(p) => Box::new(move |m| head(p.get(m)?)),
                    Operand::Code(c) => Box::new(move |m| head(&c(m)?)),
                }
            }
            UnOp::Tail => {
                let c = self.operand(x);
                let tail = move |v: &Value| match v {
                    Value::List(l) => {
                        l.tail().map(Value::List).ok_or_else(|| Trap::error(span, "tail of an empty list"))
                    }
                    other => Err(confused(span, "a list", other)),
                };
                match c {
                    Operand::Access(a) => Box::new(move |m| tail(a.get(m))),
                    Operand::Path(p) => Box::new(move |m| tail(p.get(m)?)),
                    Operand::Code(c) => Box::new(move |m| tail(&c(m)?)),
                }
            }
        }
    }

    fn binary(&mut self, op: BinOp, l: &Expr, r: &Expr, span: Span) -> Eval {
        let lo = self.operand(l);
        let ro = self.operand(r);
        match op {
            BinOp::Add => arith_code(lo, ro, op, span, i64::checked_add, |x, y| x + y),
            BinOp::Sub => arith_code(lo, ro, op, span, i64::checked_sub, |x, y| x - y),
            BinOp::Mul => arith_code(lo, ro, op, span, i64::checked_mul, |x, y| x * y),
            BinOp::Div => {
                arith_code(lo, ro, op, span, |x, y| if y == 0 { None } else { x.checked_div(y) }, |x, y| x / y)
            }
            BinOp::Rem => arith_code(
                lo,
                ro,
                op,
                span,
                |x, y| if y == 0 { None } else { Some(x.wrapping_rem(y)) },
                f64::rem_euclid,
            ),
            BinOp::Pow => arith_code(lo, ro, op, span, super::ops::int_pow, f64::powf),
            BinOp::Concat => {
                let (a, b) = (lo.into_eval(), ro.into_eval());
                Box::new(move |m| {
                    let x = a(m)?;
                    let y = b(m)?;
                    match (&x, &y) {
                        (Value::Str(p), Value::Str(q)) => {
                            m.reserve(p.len() + q.len(), span)?;
                            let mut s = String::with_capacity(p.len() + q.len());
                            s.push_str(p);
                            s.push_str(q);
                            Ok(Value::Str(Rc::from(s)))
                        }
                        _ => Err(confused(span, "strings", &x)),
                    }
                })
            }
            BinOp::Cons => {
                let (a, b) = (lo.into_eval(), ro.into_eval());
                // `x @ f ...` is how a recursive function builds its result, so this frame
                // sits on the host stack once per level: it holds only `x` while the tail
                // runs, and the cons itself happens out of line.
                Box::new(move |m| {
                    // (Both results are handed over as they are: unwrapping `x` here would
                    // copy it into a second slot of this frame.)
                    let x = a(m);
                    #[allow(clippy::question_mark)] // (`?` would move the value out: the copy this avoids)
                    if x.is_err() {
                        return x;
                    }
                    let tail = b(m);
                    cons_onto(m, x, tail, span)
                })
            }
            BinOp::Append => {
                let (a, b) = (lo.into_eval(), ro.into_eval());
                Box::new(move |m| match (a(m)?, b(m)?) {
                    (Value::List(x), Value::List(y)) => {
                        m.reserve_items(x.len() + y.len(), VALUE_BYTES, span)?;
                        Ok(Value::List(x.append(&y)))
                    }
                    (other, _) => Err(confused(span, "lists", &other)),
                })
            }
            BinOp::Merge => {
                let (a, b) = (lo.into_eval(), ro.into_eval());
                Box::new(move |m| match (a(m)?, b(m)?) {
                    (Value::Record(r), Value::Record(s)) => Ok(Value::Record(Rc::new(merge(&r, &s)))),
                    (other, _) => Err(confused(span, "records", &other)),
                })
            }
            _ => {
                // Boolean operators are compiled by bool_expr.
                let (a, b) = (lo.into_eval(), ro.into_eval());
                let _ = (a, b);
                Box::new(move |_| Err(Trap::error(span, "internal error: boolean operator compiled as a value")))
            }
        }
    }

    /// Compiles a boolean expression to code that returns a `bool` directly.
    pub(crate) fn bool_expr(&mut self, e: &Expr) -> EvalBool {
        let span = e.span;
        match &e.kind {
            ExprKind::Bool(b) => {
                let b = *b;
                Box::new(move |_| Ok(b))
            }
            ExprKind::Unary(UnOp::Not, _) => match self.flag(e) {
                Ok(Flag { cell, negated, span }) => Box::new(move |m| match &m.cells[cell as usize].val {
                    Value::Bool(v) => Ok(*v != negated),
                    other => Err(confused(span, "a boolean", other)),
                }),
                Err(code) => code,
            },
            // A flag on the left (`useful & m.type = K`, `!booting & ...`: the tile programs'
            // usual guards) is read in place.
            ExprKind::Binary(op @ (BinOp::And | BinOp::Or), l, r) => {
                let flag = self.flag(l);
                let b = self.bool_expr(r);
                match (op, flag) {
                    (BinOp::And, Ok(Flag { cell, negated, span })) => {
                        Box::new(move |m| match &m.cells[cell as usize].val {
                            Value::Bool(v) if *v != negated => b(m),
                            Value::Bool(_) => Ok(false),
                            other => Err(confused(span, "a boolean", other)),
                        })
                    }
                    (_, Ok(Flag { cell, negated, span })) => Box::new(move |m| match &m.cells[cell as usize].val {
                        Value::Bool(v) if *v != negated => Ok(true),
                        Value::Bool(_) => b(m),
                        other => Err(confused(span, "a boolean", other)),
                    }),
                    (BinOp::And, Err(a)) => Box::new(move |m| Ok(a(m)? && b(m)?)),
                    (_, Err(a)) => Box::new(move |m| Ok(a(m)? || b(m)?)),
                }
            }
            ExprKind::Binary(op @ (BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne), l, r) => {
                let fast = self.compare_fast(*op, l, r);
                let (lo, ro) = (self.operand(l), self.operand(r));
                let general = match op {
                    BinOp::Lt => compare_code(lo, ro, *op, span, |x, y| x < y, |x, y| x < y),
                    BinOp::Le => compare_code(lo, ro, *op, span, |x, y| x <= y, |x, y| x <= y),
                    BinOp::Gt => compare_code(lo, ro, *op, span, |x, y| x > y, |x, y| x > y),
                    BinOp::Ge => compare_code(lo, ro, *op, span, |x, y| x >= y, |x, y| x >= y),
                    BinOp::Eq => compare_code(lo, ro, *op, span, |x, y| x == y, |x, y| x == y),
                    _ => compare_code(lo, ro, *op, span, |x, y| x != y, |x, y| x != y),
                };
                let Some((a, b)) = fast else { return general };
                match op {
                    BinOp::Lt => fast_compare(a, b, general, |x, y| x < y, |x, y| x < y),
                    BinOp::Le => fast_compare(a, b, general, |x, y| x <= y, |x, y| x <= y),
                    BinOp::Gt => fast_compare(a, b, general, |x, y| x > y, |x, y| x > y),
                    BinOp::Ge => fast_compare(a, b, general, |x, y| x >= y, |x, y| x >= y),
                    BinOp::Eq => fast_compare(a, b, general, |x, y| x == y, |x, y| x == y),
                    _ => fast_compare(a, b, general, |x, y| x != y, |x, y| x != y),
                }
            }
            _ => {
                let o = self.operand(e);
                bool_of(o, span)
            }
        }
    }
}

/// A program variable read as a boolean, or its negation: `flag`, `!flag`.
struct Flag {
    cell: u32,
    negated: bool,
    /// Where a value that is not a boolean is reported (the variable's span, as the general
    /// code reports it).
    span: Span,
}

impl Compiler<'_> {
    /// `e` as a [`Flag`] when it is one, else its general code.
    fn flag(&mut self, e: &Expr) -> Result<Flag, EvalBool> {
        match &e.kind {
            ExprKind::Var(_) => match self.operand(e) {
                Operand::Access(Access::Cell(cell)) => Ok(Flag { cell, negated: false, span: e.span }),
                other => Err(bool_of(other, e.span)),
            },
            ExprKind::Unary(UnOp::Not, x) if matches!(x.kind, ExprKind::Var(_)) => match self.operand(x) {
                Operand::Access(Access::Cell(cell)) => Ok(Flag { cell, negated: true, span: x.span }),
                other => {
                    let c = bool_of(other, x.span);
                    Err(Box::new(move |m| Ok(!c(m)?)))
                }
            },
            ExprKind::Unary(UnOp::Not, x) => {
                let c = self.bool_expr(x);
                Err(Box::new(move |m| Ok(!c(m)?)))
            }
            _ => Err(self.bool_expr(e)),
        }
    }
}

/// Code reading operand `o` (at `span`) as a boolean.
fn bool_of(o: Operand, span: Span) -> EvalBool {
    match o {
        Operand::Access(Access::Cell(c)) => Box::new(move |m| match &m.cells[c as usize].val {
            Value::Bool(b) => Ok(*b),
            other => Err(confused(span, "a boolean", other)),
        }),
        Operand::Access(a) => Box::new(move |m| match a.get(m) {
            Value::Bool(b) => Ok(*b),
            other => Err(confused(span, "a boolean", other)),
        }),
        Operand::Path(p) => Box::new(move |m| match p.get(m)? {
            Value::Bool(b) => Ok(*b),
            other => Err(confused(span, "a boolean", other)),
        }),
        Operand::Code(c) => Box::new(move |m| match c(m)? {
            Value::Bool(b) => Ok(b),
            other => Err(confused(span, "a boolean", &other)),
        }),
    }
}

/// Compiled code with a result of type `T` ([`Eval`], [`EvalBool`]).
type Code<T> = Box<dyn Fn(&mut Machine) -> R<T>>;

/// Evaluates the two operands of a binary operator and hands them to `apply`. A variable or a
/// constant is read in place (no `Value` is built for it), and a constant right operand skips
/// even the access dispatch; general code is evaluated left to right. Monomorphised per
/// `apply`, so each operator keeps its own closures.
fn binary_code<T: 'static, A>(lo: Operand, ro: Operand, apply: A) -> Code<T>
where
    A: Fn(&Value, &Value) -> R<T> + Copy + 'static,
{
    match (lo, ro) {
        (Operand::Access(a), Operand::Access(Access::Const(k))) => Box::new(move |m| apply(a.get(m), &k)),
        (Operand::Access(a), Operand::Access(b)) => Box::new(move |m| apply(a.get(m), b.get(m))),
        (Operand::Code(a), Operand::Access(b)) => Box::new(move |m| {
            let x = a(m)?;
            apply(&x, b.get(m))
        }),
        // Reading a variable has no effects, so it may come after the right operand.
        (Operand::Access(a), Operand::Code(b)) => Box::new(move |m| {
            let y = b(m)?;
            apply(a.get(m), &y)
        }),
        (Operand::Code(a), Operand::Code(b)) => Box::new(move |m| {
            let x = a(m)?;
            let y = b(m)?;
            apply(&x, &y)
        }),
        // A path reads variables only, but it may fail: it keeps its place in the order.
        (Operand::Path(a), Operand::Access(Access::Const(k))) => Box::new(move |m| apply(a.get(m)?, &k)),
        (Operand::Path(a), Operand::Access(b)) => Box::new(move |m| apply(a.get(m)?, b.get(m))),
        (Operand::Access(a), Operand::Path(b)) => Box::new(move |m| apply(a.get(m), b.get(m)?)),
        (Operand::Path(a), Operand::Path(b)) => Box::new(move |m| apply(a.get(m)?, b.get(m)?)),
        (Operand::Code(a), Operand::Path(b)) => Box::new(move |m| {
            let x = a(m)?;
            apply(&x, b.get(m)?)
        }),
        (Operand::Path(a), Operand::Code(b)) => Box::new(move |m| {
            let x = a.get(m)?.clone();
            let y = b(m)?;
            apply(&x, &y)
        }),
    }
}

/// A comparison compiled for its operands: two integers or two reals compare directly; `=`
/// and `!=` on anything else compare values (lists element-wise, integers with reals).
fn compare_code<I, F>(lo: Operand, ro: Operand, op: BinOp, span: Span, int: I, real: F) -> EvalBool
where
    I: Fn(&i64, &i64) -> bool + Copy + 'static,
    F: Fn(&f64, &f64) -> bool + Copy + 'static,
{
    #[inline(always)]
    fn apply<I, F>(x: &Value, y: &Value, op: BinOp, span: Span, int: I, real: F) -> Result<bool, Trap>
    where
        I: Fn(&i64, &i64) -> bool,
        F: Fn(&f64, &f64) -> bool,
    {
        match (x, y) {
            (Value::Int(p), Value::Int(q)) => Ok(int(p, q)),
            (Value::Real(p), Value::Real(q)) => Ok(real(p, q)),
            _ => match op {
                BinOp::Eq => Ok(values_equal(x, y)),
                BinOp::Ne => Ok(!values_equal(x, y)),
                _ => compare(op, x, y, span),
            },
        }
    }
    binary_code(lo, ro, move |x, y| apply(x, y, op, span, int, real))
}

/// A numeric operator compiled for its operands: integers take `int` (checked; `None` means
/// the precise error is worked out by `int_arith`), two reals take `real`, anything else the
/// general path. Monomorphised per operator, so the common cases are a match and one
/// arithmetic instruction.
fn arith_code<I, F>(lo: Operand, ro: Operand, op: BinOp, span: Span, int: I, real: F) -> Eval
where
    I: Fn(i64, i64) -> Option<i64> + Copy + 'static,
    F: Fn(f64, f64) -> f64 + Copy + 'static,
{
    #[inline(always)]
    fn apply<I, F>(x: &Value, y: &Value, op: BinOp, span: Span, int: I, real: F) -> Result<Value, Trap>
    where
        I: Fn(i64, i64) -> Option<i64>,
        F: Fn(f64, f64) -> f64,
    {
        match (x, y) {
            (Value::Int(p), Value::Int(q)) => match int(*p, *q) {
                Some(v) => Ok(Value::Int(v)),
                None => int_arith(op, *p, *q, span).map(Value::Int),
            },
            (Value::Real(p), Value::Real(q)) if op != BinOp::Rem => Ok(Value::Real(real(*p, *q))),
            _ => arith(op, x, y, span),
        }
    }
    binary_code(lo, ro, move |x, y| apply(x, y, op, span, int, real))
}

/// Element `i` of `l`, or the out-of-range error.
#[inline]
pub(crate) fn index(l: &List, i: i64, span: Span) -> Result<&Value, Trap> {
    if i < 0 || i as usize >= l.len() {
        return Err(Trap::error(span, format!("index {i} out of range for a list of length {}", l.len())));
    }
    Ok(&l.as_slice()[i as usize])
}

/// `r << s`: every field of both; where both have one, `s` wins; r's fields first.
fn merge(r: &Record, s: &Record) -> Record {
    let mut fields: Vec<Sym> = r.fields.to_vec();
    let mut values = r.values.clone();
    for (f, v) in s.fields.iter().zip(s.values.iter()) {
        match fields.iter().position(|g| g == f) {
            Some(i) => values[i] = v.clone(),
            None => {
                fields.push(*f);
                values.push(v.clone());
            }
        }
    }
    Record { fields: fields.into(), values }
}
