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
//!
//! Each operator is compiled once per pair of operand shapes ([`Read`]: a constant, a program
//! variable, a global, a path, a variable with a constant such as `i % 2` or `n + 1`, other
//! code), so the common forms (`i % 2 = 0`, `acc > 0`, `n := n + 1`, `m.type = MSG_ARMS`)
//! are one closure each that reads its operands in place, with no call per operand. (A
//! per-unit register machine was tried first and measured slower: for a guard of three
//! instructions its setup and dispatch cost more than the calls it saved, see
//! docs/performance.md.)

use super::path::Path;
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

/// An operand of an operator, read in place when it is a variable, a constant, a part of a
/// variable, or a variable with a constant (`i + 1`, `i % 2`): the operator's code then reads
/// it with no call (see [`Read`]).
pub(crate) enum NumOperand {
    Const(Num),
    Cell(u32),
    /// `cell op k`.
    CellK(u32, Op, Num),
    Path(Path),
    Global(u32),
    /// A frame slot (a lambda's parameter, a let binding).
    Slot(usize),
    Access(Access),
    Code(NumCode),
}

/// The arithmetic operators of number code.
#[derive(Clone, Copy)]
pub(crate) enum Op {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
}

impl Op {
    /// `x op y` as the general code computes it (`None`: ask it).
    #[inline(always)]
    fn apply(self, x: Num, y: Num) -> Option<Num> {
        match self {
            Op::Add => apply(x, y, i64::checked_add, |x, y| Some(x + y)),
            Op::Sub => apply(x, y, i64::checked_sub, |x, y| Some(x - y)),
            Op::Mul => apply(x, y, i64::checked_mul, |x, y| Some(x * y)),
            Op::Div => apply(x, y, |x, y| if y == 0 { None } else { x.checked_div(y) }, |x, y| Some(x / y)),
            // (Division and remainder by zero, `%` of reals: the general code's errors.)
            Op::Rem => apply(x, y, |x, y| if y == 0 { None } else { Some(x.wrapping_rem(y)) }, |_, _| None),
        }
    }
}

/// An operand shape an operator's code reads inline: each operator is compiled once per pair
/// of shapes, so reading a variable or a constant costs no call and no dispatch.
trait Read: 'static {
    fn read(&self, m: &Machine) -> Option<Num>;
}

struct ConstRead(Num);
struct CellRead(u32);
struct CellKRead(u32, Op, Num);
struct PathRead(Path);
struct GlobalRead(u32);
struct SlotRead(usize);
struct AccessRead(Access);
struct CodeRead(NumCode);

impl Read for ConstRead {
    #[inline(always)]
    fn read(&self, _: &Machine) -> Option<Num> {
        Some(self.0)
    }
}

impl Read for CellRead {
    #[inline(always)]
    fn read(&self, m: &Machine) -> Option<Num> {
        Num::of(&m.cells.get(self.0 as usize)?.val)
    }
}

impl Read for CellKRead {
    #[inline(always)]
    fn read(&self, m: &Machine) -> Option<Num> {
        self.1.apply(Num::of(&m.cells.get(self.0 as usize)?.val)?, self.2)
    }
}

impl Read for PathRead {
    #[inline(always)]
    fn read(&self, m: &Machine) -> Option<Num> {
        Num::of(self.0.get(m).ok()?)
    }
}

impl Read for GlobalRead {
    #[inline(always)]
    fn read(&self, m: &Machine) -> Option<Num> {
        Num::of(&m.globals.get(self.0 as usize)?.val)
    }
}

impl Read for SlotRead {
    #[inline(always)]
    fn read(&self, m: &Machine) -> Option<Num> {
        Num::of(m.stack.get(m.fp + self.0)?)
    }
}

impl Read for AccessRead {
    #[inline(always)]
    fn read(&self, m: &Machine) -> Option<Num> {
        Num::of(self.0.get(m))
    }
}

impl Read for CodeRead {
    #[inline(always)]
    fn read(&self, m: &Machine) -> Option<Num> {
        (self.0)(m)
    }
}

impl NumOperand {
    fn into_code(self) -> NumCode {
        match self {
            NumOperand::Const(k) => Box::new(move |_| Some(k)),
            NumOperand::Cell(c) => Box::new(move |m| CellRead(c).read(m)),
            NumOperand::CellK(c, op, k) => Box::new(move |m| op.apply(Num::of(&m.cells.get(c as usize)?.val)?, k)),
            NumOperand::Path(p) => Box::new(move |m| Num::of(p.get(m).ok()?)),
            NumOperand::Global(g) => Box::new(move |m| GlobalRead(g).read(m)),
            NumOperand::Slot(s) => Box::new(move |m| SlotRead(s).read(m)),
            NumOperand::Access(a) => Box::new(move |m| Num::of(a.get(m))),
            NumOperand::Code(c) => c,
        }
    }

    /// True when the operand is a number constant.
    fn is_const(&self) -> bool {
        matches!(self, NumOperand::Const(_))
    }
}

/// Calls `f` with `x` as one of the shapes [`Read`] inlines (anything else as code).
macro_rules! with_read {
    ($x:expr, |$r:ident| $f:expr) => {
        match $x {
            NumOperand::Const(k) => {
                let $r = ConstRead(k);
                $f
            }
            NumOperand::Cell(c) => {
                let $r = CellRead(c);
                $f
            }
            NumOperand::CellK(c, op, k) => {
                let $r = CellKRead(c, op, k);
                $f
            }
            NumOperand::Path(p) => {
                let $r = PathRead(p);
                $f
            }
            NumOperand::Slot(s) => {
                let $r = SlotRead(s);
                $f
            }
            NumOperand::Access(a) => {
                let $r = AccessRead(a);
                $f
            }
            other => {
                let $r = CodeRead(other.into_code());
                $f
            }
        }
    };
}

/// Calls `f` with `x` as a constant, a variable or code (the right operand: no paths or
/// variables with a constant, as each left shape is compiled with each right one).
macro_rules! with_right_read {
    ($x:expr, |$r:ident| $f:expr) => {
        match $x {
            NumOperand::Const(k) => {
                let $r = ConstRead(k);
                $f
            }
            NumOperand::Cell(c) => {
                let $r = CellRead(c);
                $f
            }
            NumOperand::Global(g) => {
                let $r = GlobalRead(g);
                $f
            }
            NumOperand::Slot(s) => {
                let $r = SlotRead(s);
                $f
            }
            NumOperand::Access(a) => {
                let $r = AccessRead(a);
                $f
            }
            other => {
                let $r = CodeRead(other.into_code());
                $f
            }
        }
    };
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

/// The code of `l op r`: a `cell op k` stays an operand, read inline by its user.
fn binary(l: NumOperand, op: Op, r: NumOperand) -> NumOperand {
    if let (NumOperand::Cell(c), NumOperand::Const(k)) = (&l, &r) {
        return NumOperand::CellK(*c, op, *k);
    }
    fn code<L: Read, R: Read>(l: L, op: Op, r: R) -> NumCode {
        match op {
            Op::Add => Box::new(move |m| Op::Add.apply(l.read(m)?, r.read(m)?)),
            Op::Sub => Box::new(move |m| Op::Sub.apply(l.read(m)?, r.read(m)?)),
            Op::Mul => Box::new(move |m| Op::Mul.apply(l.read(m)?, r.read(m)?)),
            Op::Div => Box::new(move |m| Op::Div.apply(l.read(m)?, r.read(m)?)),
            Op::Rem => Box::new(move |m| Op::Rem.apply(l.read(m)?, r.read(m)?)),
        }
    }
    NumOperand::Code(with_read!(l, |a| with_right_read!(r, |b| code(a, op, b))))
}

/// A comparison of two numbers: two integers or two reals compared directly, anything else
/// decided by the `general` code.
pub(crate) fn fast_compare<I, F>(a: NumOperand, b: NumOperand, general: EvalBool, int: I, real: F) -> EvalBool
where
    I: Fn(i64, i64) -> bool + Copy + 'static,
    F: Fn(f64, f64) -> bool + Copy + 'static,
{
    fn code<L: Read, R: Read, I, F>(a: L, b: R, general: EvalBool, int: I, real: F) -> EvalBool
    where
        I: Fn(i64, i64) -> bool + 'static,
        F: Fn(f64, f64) -> bool + 'static,
    {
        Box::new(move |m| match (a.read(m).map(Num::view), b.read(m).map(Num::view)) {
            (Some(NumView::Int(x)), Some(NumView::Int(y))) => Ok(int(x, y)),
            (Some(NumView::Real(x)), Some(NumView::Real(y))) => Ok(real(x, y)),
            _ => general(m),
        })
    }
    with_read!(a, |x| with_right_read!(b, |y| code(x, y, general, int, real)))
}

/// The code of an assignment `x := e` of number code to program variable `cell`, with the
/// general code `rhs` behind it.
pub(crate) fn assign_num(cell: u32, fast: NumOperand, rhs: super::Eval) -> super::Exec {
    fn code<R: Read>(c: u32, fast: R, rhs: super::Eval) -> super::Exec {
        Box::new(move |m| {
            match fast.read(m).map(Num::view) {
                Some(NumView::Int(i)) => m.write_int(c, i),
                Some(NumView::Real(r)) => m.write_real(c, r),
                None => {
                    let v = rhs(m)?;
                    m.write_cell(c, v);
                }
            }
            Ok(())
        })
    }
    match fast {
        NumOperand::CellK(c, op, k) => code(cell, CellKRead(c, op, k), rhs),
        other => code(cell, CodeRead(other.into_code()), rhs),
    }
}

impl Compiler<'_> {
    /// The fast path of `e` as the right side of an assignment: for arithmetic only (a
    /// variable or constant is read directly already).
    pub(crate) fn assigned_fast(&mut self, e: &Expr) -> Option<NumOperand> {
        if is_arithmetic(e) { self.num_operand(e) } else { None }
    }

    /// The fast paths of the two sides of comparison `op`, when both have one and they are
    /// certainly numbers: the operands of `<`, `<=`, `>` and `>=` always are (by their types),
    /// those of `=` and `!=` when one of them is arithmetic, a number constant or a global
    /// of a number type.
    pub(crate) fn compare_fast(&mut self, op: BinOp, l: &Expr, r: &Expr) -> Option<(NumOperand, NumOperand)> {
        let numeric = |e: &Expr| is_arithmetic(e) || self.is_number(e);
        let ordering = matches!(op, BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge);
        if !ordering && !numeric(l) && !numeric(r) {
            return None;
        }
        let a = self.num_operand(l)?;
        let b = self.num_operand(r)?;
        // (Two constants: the general code is as quick.)
        if a.is_const() && b.is_const() {
            return None;
        }
        Some((a, b))
    }

    /// True when `e` is certainly a number: a numeric literal, or a name the code reads as a
    /// global whose checked type is a number.
    fn is_number(&self, e: &Expr) -> bool {
        match &e.kind {
            ExprKind::Int(_) | ExprKind::Real(_) => true,
            ExprKind::Var(n) => {
                self.fns.last().and_then(|f| f.lookup(&n.text)).is_none()
                    && self.consts.and_then(|c| c.get(&*n.text)).is_none()
                    && self.prog.and_then(|p| p.lookup(&n.text)).is_none()
                    && self.env.checker.lookup_global(&n.text).is_some_and(|id| {
                        let g = self.env.checker.global(id);
                        matches!(g.kind, ccl_lang::types::GlobalKind::Value) && self.env.checker.types.is_num(g.ty)
                    })
            }
            _ => false,
        }
    }

    /// [`Compiler::num_code`] of an arithmetic `e` (the value of an element or field
    /// assignment).
    pub(crate) fn num_code_if_arithmetic(&mut self, e: &Expr) -> Option<NumCode> {
        if is_arithmetic(e) { self.num_code(e) } else { None }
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
                Operand::Access(Access::Cell(c)) => Some(NumOperand::Cell(c)),
                Operand::Access(Access::Global(g)) => Some(NumOperand::Global(g)),
                // (A slot read for the last time is only read here, not moved: a number needs
                // no move, and the general code behind still finds it.)
                Operand::Access(Access::Slot(s) | Access::SlotMove(s)) => Some(NumOperand::Slot(s)),
                Operand::Access(a) => Some(NumOperand::Access(a)),
                Operand::Path(p) => Some(NumOperand::Path(p)),
                Operand::Code(_) => None,
            },
            ExprKind::Unary(UnOp::Prev, x) => {
                let saved = std::mem::replace(&mut self.prev, true);
                let r = self.num_operand(x);
                self.prev = saved;
                r
            }
            ExprKind::Unary(UnOp::Neg, x) => {
                let x = self.num_operand(x)?.into_code();
                Some(NumOperand::Code(Box::new(move |m| match x(m)?.view() {
                    NumView::Int(i) => i.checked_neg().map(Num::int),
                    NumView::Real(r) if !r.is_nan() => Some(Num::real(-r)),
                    NumView::Real(_) => None,
                })))
            }
            ExprKind::Binary(op @ (BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div | BinOp::Rem), l, r) => {
                let (l, r) = (self.num_operand(l)?, self.num_operand(r)?);
                let op = match op {
                    BinOp::Add => Op::Add,
                    BinOp::Sub => Op::Sub,
                    BinOp::Mul => Op::Mul,
                    BinOp::Div => Op::Div,
                    _ => Op::Rem,
                };
                Some(binary(l, op, r))
            }
            _ => None,
        }
    }
}
