//! Number fast paths for arithmetic in assignments and comparisons.
//!
//! General code returns every intermediate result as an `R<Value>` through memory, and the
//! next operator reads it back: for `acc := acc + i * 3 % 1000` that is three round trips of
//! a 24-byte value (and, with the stores and loads of different widths, stalls of the
//! processor's store forwarding). Arithmetic over numeric literals, variables and paths
//! compiles a second time here to code that passes plain numbers and answers `None` whenever
//! the general rules would do anything but compute: an operand that is not a number, an
//! integer overflow, a division by zero, `%` of reals, a path that fails. The general code
//! then runs from the start and gives the result or the error it always gave. Both only read
//! variables, so running the general code after the fast one changes nothing.

use super::{Access, Compiler, EvalBool, Operand};
use crate::machine::Machine;
use crate::value::Value;
use ccl_lang::ast::{BinOp, Expr, ExprKind, UnOp};

/// A number as the fast path passes it: a kind and the bits of an `i64` or an `f64`. (Kept
/// as a scalar pair rather than an enum of the two, so `Option<Num>` comes back in two
/// registers instead of through memory.)
#[derive(Clone, Copy)]
pub(crate) struct Num {
    kind: Kind,
    bits: u64,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Int,
    Real,
}

/// What a number is, to match on.
pub(crate) enum NumView {
    Int(i64),
    Real(f64),
}

impl Num {
    #[inline(always)]
    fn int(i: i64) -> Num {
        Num { kind: Kind::Int, bits: i as u64 }
    }

    #[inline(always)]
    fn real(r: f64) -> Num {
        Num { kind: Kind::Real, bits: r.to_bits() }
    }

    #[inline(always)]
    pub(crate) fn view(self) -> NumView {
        match self.kind {
            Kind::Int => NumView::Int(self.bits as i64),
            Kind::Real => NumView::Real(f64::from_bits(self.bits)),
        }
    }

    #[inline(always)]
    fn of(v: &Value) -> Option<Num> {
        match v {
            Value::Int(i) => Some(Num::int(*i)),
            Value::Real(r) => Some(Num::real(*r)),
            _ => None,
        }
    }

    /// The value the general code would have made.
    #[inline(always)]
    pub(crate) fn value(self) -> Value {
        match self.view() {
            NumView::Int(i) => Value::Int(i),
            NumView::Real(r) => Value::Real(r),
        }
    }

    #[inline(always)]
    fn as_f64(self) -> f64 {
        match self.view() {
            NumView::Int(i) => i as f64,
            NumView::Real(r) => r,
        }
    }
}

/// Number code: the value, or `None` for "ask the general code".
pub(crate) type NumCode = Box<dyn Fn(&Machine) -> Option<Num>>;

/// An operand of an operator, read in place when it is a variable or a constant.
enum NumOperand {
    Const(Num),
    Access(Access),
    Code(NumCode),
}

impl NumOperand {
    #[inline(always)]
    fn get(&self, m: &Machine) -> Option<Num> {
        match self {
            NumOperand::Const(k) => Some(*k),
            NumOperand::Access(a) => Num::of(a.get(m)),
            NumOperand::Code(c) => c(m),
        }
    }

    fn into_code(self) -> NumCode {
        match self {
            NumOperand::Const(k) => Box::new(move |_| Some(k)),
            NumOperand::Access(a) => Box::new(move |m| Num::of(a.get(m))),
            NumOperand::Code(c) => c,
        }
    }
}

/// True for the expressions the fast path is for: arithmetic (a plain variable or constant
/// is read directly already).
fn is_arithmetic(e: &Expr) -> bool {
    matches!(
        e.kind,
        ExprKind::Binary(BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div | BinOp::Rem, ..)
            | ExprKind::Unary(UnOp::Neg, _)
    )
}

/// An operator on two numbers, as the general code computes it (`int` for two integers,
/// `real` for any other two numbers, `None` where the general code has more to say).
#[inline(always)]
fn apply<I, F>(x: Num, y: Num, int: I, real: F) -> Option<Num>
where
    I: Fn(i64, i64) -> Option<i64>,
    F: Fn(f64, f64) -> Option<f64>,
{
    match (x.view(), y.view()) {
        (NumView::Int(p), NumView::Int(q)) => int(p, q).map(Num::int),
        // A NaN result goes the general way: which operand's NaN (and sign) an addition
        // returns depends on the order the compiler chose, and `print` shows the sign.
        _ => real(x.as_f64(), y.as_f64()).filter(|r| !r.is_nan()).map(Num::real),
    }
}

/// One closure per operator and operand shape.
fn binary<I, F>(l: NumOperand, r: NumOperand, int: I, real: F) -> NumCode
where
    I: Fn(i64, i64) -> Option<i64> + Copy + 'static,
    F: Fn(f64, f64) -> Option<f64> + Copy + 'static,
{
    match (l, r) {
        (NumOperand::Access(a), NumOperand::Const(k)) => Box::new(move |m| apply(Num::of(a.get(m))?, k, int, real)),
        (NumOperand::Access(a), NumOperand::Access(b)) => {
            Box::new(move |m| apply(Num::of(a.get(m))?, Num::of(b.get(m))?, int, real))
        }
        (NumOperand::Code(a), NumOperand::Const(k)) => Box::new(move |m| apply(a(m)?, k, int, real)),
        (l, r) => Box::new(move |m| apply(l.get(m)?, r.get(m)?, int, real)),
    }
}

/// A comparison of two numbers: two integers or two reals compared directly, anything else
/// decided by the `general` code.
pub(crate) fn fast_compare(
    a: NumCode,
    b: NumCode,
    general: EvalBool,
    int: impl Fn(i64, i64) -> bool + 'static,
    real: impl Fn(f64, f64) -> bool + 'static,
) -> EvalBool {
    Box::new(move |m| match (a(m).map(Num::view), b(m).map(Num::view)) {
        (Some(NumView::Int(x)), Some(NumView::Int(y))) => Ok(int(x, y)),
        (Some(NumView::Real(x)), Some(NumView::Real(y))) => Ok(real(x, y)),
        _ => general(m),
    })
}

impl Compiler<'_> {
    /// The fast path of `e` as the right side of an assignment: for arithmetic only (a
    /// variable or constant is read directly already).
    pub(crate) fn assigned_fast(&mut self, e: &Expr) -> Option<NumCode> {
        if is_arithmetic(e) { self.num_code(e) } else { None }
    }

    /// The fast paths of the two sides of a comparison, when one of them is arithmetic and
    /// both have one.
    pub(crate) fn compare_fast(&mut self, l: &Expr, r: &Expr) -> Option<(NumCode, NumCode)> {
        if !is_arithmetic(l) && !is_arithmetic(r) {
            return None;
        }
        let a = self.num_code(l)?;
        Some((a, self.num_code(r)?))
    }

    /// `e` as number code when it is `+ - * / %` and unary minus over numeric literals,
    /// variables (`'x` too) and paths; `None` for any other shape.
    pub(crate) fn num_code(&mut self, e: &Expr) -> Option<NumCode> {
        self.num_operand(e).map(NumOperand::into_code)
    }

    fn num_operand(&mut self, e: &Expr) -> Option<NumOperand> {
        match &e.kind {
            ExprKind::Int(v) => Some(NumOperand::Const(Num::int(*v))),
            ExprKind::Real(v) => Some(NumOperand::Const(Num::real(*v))),
            ExprKind::Var(_) | ExprKind::Field(..) | ExprKind::Index(..) => match self.operand(e) {
                Operand::Access(Access::Const(v)) => Num::of(&v).map(NumOperand::Const),
                Operand::Access(a) => Some(NumOperand::Access(a)),
                Operand::Path(p) => Some(NumOperand::Code(Box::new(move |m| Num::of(p.get(m).ok()?)))),
                Operand::Code(_) => None,
            },
            ExprKind::Unary(UnOp::Prev, x) => {
                let saved = std::mem::replace(&mut self.prev, true);
                let r = self.num_operand(x);
                self.prev = saved;
                r
            }
            ExprKind::Unary(UnOp::Neg, x) => {
                let x = self.num_operand(x)?;
                Some(NumOperand::Code(Box::new(move |m| match x.get(m)?.view() {
                    NumView::Int(i) => i.checked_neg().map(Num::int),
                    NumView::Real(r) if !r.is_nan() => Some(Num::real(-r)),
                    NumView::Real(_) => None,
                })))
            }
            ExprKind::Binary(op @ (BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div | BinOp::Rem), l, r) => {
                let (l, r) = (self.num_operand(l)?, self.num_operand(r)?);
                // (Division and remainder by zero, `%` of reals: the general code's errors.)
                Some(NumOperand::Code(match op {
                    BinOp::Add => binary(l, r, i64::checked_add, |x, y| Some(x + y)),
                    BinOp::Sub => binary(l, r, i64::checked_sub, |x, y| Some(x - y)),
                    BinOp::Mul => binary(l, r, i64::checked_mul, |x, y| Some(x * y)),
                    BinOp::Div => binary(l, r, |x, y| if y == 0 { None } else { x.checked_div(y) }, |x, y| Some(x / y)),
                    _ => binary(l, r, |x, y| if y == 0 { None } else { Some(x.wrapping_rem(y)) }, |_, _| None),
                }))
            }
            _ => None,
        }
    }
}
