//! When a guard that reads the host's clock can next be true ([`Due`]).
//!
//! A guard such as `now() % 50 = ME % 50` or `repairing & now() >= last_rep + 40` is
//! evaluated in every step, because the clock moves; but while the cells it reads stay, its
//! value is a function of the clock alone, and for these forms one can say from the cells'
//! values when it can next be true. A host that knows that nothing else in a program can
//! happen before then (see [`crate::sched::Run::idle_until`]) need not step it: a testbed's
//! tiles spend most ticks waiting so.
//!
//! The analysis is conservative: [`Due::next`] gives a tick before which the guard is false
//! and evaluates without error at every tick, as long as no cell, global or host signal other
//! than the clock changes. The parts it evaluates on their own ([`Due::Still`] and the
//! operands of a clock comparison) are only variables, constants, operators and pure
//! natives: evaluating them has no effect, and their value does not depend on the tick.

use super::{Compiler, Eval, EvalBool};
use crate::compile::ops::int_arith;
use crate::machine::Machine;
use crate::value::Value;
use ccl_lang::Span;
use ccl_lang::ast::{BinOp, Expr, ExprKind};

/// Ticks beyond this are "never" for the analysis (a run of 2^60 ticks is not one anyone
/// waits for), which keeps its arithmetic far from overflow.
const HORIZON: i64 = 1 << 60;

/// The longest period a `clock % k` comparison is searched over, tick by tick.
const MAX_PERIOD: i64 = 1 << 16;

/// The shape of a guard that reads the clock, for [`Due::next`].
pub enum Due {
    /// A part without the clock, made only of variables, constants, operators and pure
    /// natives: its value now is its value at every later tick while the cells stay.
    Still(EvalBool),
    /// A comparison of a clock term with a part without the clock (`op` as if the term were
    /// on the left).
    Cmp {
        /// The clock term.
        term: Term,
        /// The comparison.
        op: BinOp,
        /// The other side.
        rhs: Eval,
    },
    /// `a & b`.
    And(Box<Due>, Box<Due>),
    /// `a | b`.
    Or(Box<Due>, Box<Due>),
    /// Anything else: may be true, or fail, at any tick.
    Unknown,
}

/// The clock, then operations applied to it in order: `now() + e`, `e - now()`, `... % k`.
pub struct Term {
    steps: Vec<TermStep>,
    span: Span,
}

struct TermStep {
    op: BinOp,
    operand: Eval,
    /// The clock's side is the operator's left.
    term_left: bool,
}

/// What [`Due::next`] found out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Next {
    /// The first tick from the one asked about on which the expression may be true or fail
    /// (`None`: never, while the cells stay).
    pub first: Option<i64>,
    /// It fails at no tick (while the cells stay).
    pub exact: bool,
}

impl Next {
    const UNKNOWN_AT: fn(i64) -> Next = |u0| Next { first: Some(u0), exact: false };
    const NEVER: Next = Next { first: None, exact: true };
}

fn int_cmp(op: BinOp, x: i64, y: i64) -> bool {
    match op {
        BinOp::Lt => x < y,
        BinOp::Le => x <= y,
        BinOp::Gt => x > y,
        BinOp::Ge => x >= y,
        BinOp::Eq => x == y,
        _ => x != y,
    }
}

/// `y OP x` as `x OP' y`.
fn flip(op: BinOp) -> BinOp {
    match op {
        BinOp::Lt => BinOp::Gt,
        BinOp::Le => BinOp::Ge,
        BinOp::Gt => BinOp::Lt,
        BinOp::Ge => BinOp::Le,
        other => other,
    }
}

fn int_of(m: &mut Machine, e: &Eval) -> Option<i64> {
    match e(m) {
        Ok(Value::Int(i)) => Some(i),
        _ => None,
    }
}

impl Term {
    /// The term's value at tick `u` with the operands `ops` (the reference's arithmetic: an
    /// overflow or a remainder by zero fails).
    fn at(&self, u: i64, ops: &[i64]) -> Option<i64> {
        let mut v = u;
        for (s, &x) in self.steps.iter().zip(ops) {
            let (a, b) = if s.term_left { (v, x) } else { (x, v) };
            v = int_arith(s.op, a, b, self.span).ok()?;
        }
        Some(v)
    }
}

impl Due {
    /// From tick `u0` on, the first tick on which the expression may be true or fail, with
    /// the cells as they are (see the module's documentation).
    pub fn next(&self, m: &mut Machine, u0: i64) -> Next {
        match self {
            Due::Unknown => Next::UNKNOWN_AT(u0),
            Due::Still(c) => match c(m) {
                Ok(true) => Next { first: Some(u0), exact: true },
                Ok(false) => Next::NEVER,
                Err(_) => Next::UNKNOWN_AT(u0),
            },
            Due::And(a, b) => {
                let na = a.next(m, u0);
                let Some(fa) = na.first else { return Next::NEVER };
                if !na.exact {
                    // `a` may fail from `fa` on, whatever `b` is.
                    return na;
                }
                // Where `a` is false, `b` is not evaluated.
                let nb = b.next(m, fa);
                match nb.first {
                    None => Next::NEVER,
                    Some(fb) => Next { first: Some(fa.max(fb)), exact: nb.exact },
                }
            }
            Due::Or(a, b) => {
                let (na, nb) = (a.next(m, u0), b.next(m, u0));
                let first = match (na.first, nb.first) {
                    (Some(x), Some(y)) => Some(x.min(y)),
                    (x, y) => x.or(y),
                };
                Next { first, exact: na.exact && nb.exact }
            }
            Due::Cmp { term, op, rhs } => Self::cmp(m, u0, term, *op, rhs).unwrap_or(Next::UNKNOWN_AT(u0)),
        }
    }

    fn cmp(m: &mut Machine, u0: i64, term: &Term, op: BinOp, rhs: &Eval) -> Option<Next> {
        if !(0..HORIZON).contains(&u0) {
            return None;
        }
        let r = int_of(m, rhs)?;
        // (Asked after every step a tile runs: no allocation for the usual one or two steps.)
        let mut ops: smallvec::SmallVec<[i64; 4]> = smallvec::SmallVec::new();
        for s in &term.steps {
            ops.push(int_of(m, &s.operand)?);
        }
        if let Some(k) = term.steps.iter().position(|s| s.op == BinOp::Rem) {
            // Periodic: the part before the remainder must be the clock plus a constant, and
            // not negative, so that the remainder repeats every |modulus| ticks.
            let lin = &term.steps[..k];
            if lin.iter().any(|s| !(s.op == BinOp::Add || (s.op == BinOp::Sub && s.term_left)))
                || term.steps[k + 1..].iter().any(|s| s.op == BinOp::Rem)
                || !term.steps[k].term_left
            {
                return None;
            }
            let mut v0 = u0;
            for (s, &x) in lin.iter().zip(&ops) {
                v0 = int_arith(s.op, v0, x, term.span).ok()?;
            }
            let period = ops[k].checked_abs()?;
            if v0 < 0 || period == 0 || period > MAX_PERIOD || v0 > HORIZON {
                return None;
            }
            // The tile programs' usual shape, `now() % k = j` (the remainder last, `=` or
            // `!=`), in closed form: every tile asks it after every step it runs, and the
            // search below walks up to a whole period.
            if k + 1 == term.steps.len()
                && matches!(op, BinOp::Eq | BinOp::Ne)
                && let Some(first) = first_remainder(op, term.at(u0, &ops)?, period, r)
            {
                return Some(Next { first: first.map(|d| u0 + d), exact: true });
            }
            return search_period(u0, period, |u| term.at(u, &ops).map(|v| int_cmp(op, v, r)));
        }
        // Linear: the clock plus or minus constants, or a constant minus it.
        let v0 = term.at(u0, &ops)?;
        let mut sign = 1i64;
        for s in &term.steps {
            match (s.op, s.term_left) {
                (BinOp::Add, _) | (BinOp::Sub, true) => {}
                (BinOp::Sub, false) => sign = -sign,
                _ => return None,
            }
        }
        if v0.checked_abs()? > HORIZON || r.checked_abs()? > HORIZON {
            return None;
        }
        // v(u) = v0 + sign * (u - u0): with w = sign * v, the comparison `w OP' sign*r`.
        let (op, r) = if sign > 0 { (op, r) } else { (flip(op), -r) };
        let w0 = sign * v0;
        // w(u) = w0 + (u - u0): the first u >= u0 where `w OP r` holds.
        let at = |d: i64| u0 + d;
        let first = match op {
            BinOp::Ge => Some(at((r - w0).max(0))),
            BinOp::Gt => Some(at((r + 1 - w0).max(0))),
            BinOp::Le => (w0 <= r).then_some(u0),
            BinOp::Lt => (w0 < r).then_some(u0),
            BinOp::Eq => (r >= w0).then(|| at(r - w0)),
            _ => Some(if w0 == r { u0 + 1 } else { u0 }),
        };
        Some(Next { first: first.filter(|f| *f < HORIZON), exact: true })
    }
}

/// The first tick of `u0..u0 + period` at which `holds`, or never; `None` when it fails (the
/// term's arithmetic) at a tick before.
fn search_period(u0: i64, period: i64, holds: impl Fn(i64) -> Option<bool>) -> Option<Next> {
    for u in u0..u0 + period {
        if holds(u)? {
            return Some(Next { first: Some(u), exact: true });
        }
    }
    Some(Next::NEVER)
}

/// For a term `v(u) = (u + c) % k` (`c + u0 >= 0`, so `v` counts up by one modulo `period =
/// |k|` from `v(u0) = rem0`): how many ticks after `u0` `v OP r` first holds, `Some(None)` when
/// never; `None` for an operator other than `=` and `!=`. The same as [`search_period`] over
/// one period, without the walk.
fn first_remainder(op: BinOp, rem0: i64, period: i64, r: i64) -> Option<Option<i64>> {
    Some(match op {
        BinOp::Eq if (0..period).contains(&r) => Some((r - rem0).rem_euclid(period)),
        BinOp::Eq => None,
        // `v` differs from `r` now, or in the next tick unless it never moves (a period of 1).
        BinOp::Ne if rem0 != r => Some(0),
        BinOp::Ne if period > 1 => Some(1),
        BinOp::Ne => None,
        _ => return None,
    })
}

impl Compiler<'_> {
    /// True when `e` calls a clock native anywhere (lambdas written in it included).
    pub(super) fn has_clock(&self, e: &Expr) -> bool {
        match &e.kind {
            ExprKind::Int(_) | ExprKind::Real(_) | ExprKind::Str(_) | ExprKind::Bool(_) | ExprKind::Var(_) => false,
            ExprKind::Call(n, args) => self.is_clock(&n.text) || args.iter().any(|x| self.has_clock(x)),
            ExprKind::List(es) => es.iter().any(|x| self.has_clock(x)),
            ExprKind::Record(fs) => fs.iter().any(|(_, x)| self.has_clock(x)),
            ExprKind::Let(bs, body) => bs.iter().any(|(_, x)| self.has_clock(x)) || self.has_clock(body),
            ExprKind::If(c, a, b) => self.has_clock(c) || self.has_clock(a) || self.has_clock(b),
            ExprKind::Lambda(_, x) | ExprKind::Unary(_, x) | ExprKind::Field(x, _) => self.has_clock(x),
            ExprKind::Binary(_, l, r) | ExprKind::Index(l, r) | ExprKind::Apply(l, r) => {
                self.has_clock(l) || self.has_clock(r)
            }
        }
    }

    fn is_clock(&self, name: &str) -> bool {
        match self.place(name) {
            super::expr::Place::Native(id) => {
                self.global_native(ccl_lang::types::GlobalId(id)).is_some_and(|(_, d)| d.clock)
            }
            _ => false,
        }
    }

    /// Only variables, constants, operators and pure natives, with no clock: evaluating it has
    /// no effect and gives the same at every tick while the cells stay.
    fn is_still(&self, e: &Expr) -> bool {
        use super::expr::Place;
        match &e.kind {
            ExprKind::Int(_) | ExprKind::Real(_) | ExprKind::Str(_) | ExprKind::Bool(_) => true,
            ExprKind::Var(n) => matches!(self.place(&n.text), Place::Const(_) | Place::Cell(_) | Place::Global(_)),
            ExprKind::List(es) => es.iter().all(|x| self.is_still(x)),
            ExprKind::Record(fs) => fs.iter().all(|(_, x)| self.is_still(x)),
            ExprKind::If(c, a, b) => self.is_still(c) && self.is_still(a) && self.is_still(b),
            ExprKind::Unary(_, x) | ExprKind::Field(x, _) => self.is_still(x),
            ExprKind::Binary(_, l, r) | ExprKind::Index(l, r) => self.is_still(l) && self.is_still(r),
            ExprKind::Call(n, args) => {
                let pure = match self.place(&n.text) {
                    Place::Native(id) => {
                        self.global_native(ccl_lang::types::GlobalId(id)).is_some_and(|(_, d)| d.pure && !d.clock)
                    }
                    _ => false,
                };
                pure && args.iter().all(|x| self.is_still(x))
            }
            ExprKind::Lambda(..) | ExprKind::Let(..) | ExprKind::Apply(..) => false,
        }
    }

    /// The clock term `e`, if it is one.
    fn clock_term(&mut self, e: &Expr) -> Option<Term> {
        match &e.kind {
            ExprKind::Call(n, args) if args.is_empty() && self.is_clock(&n.text) => {
                Some(Term { steps: Vec::new(), span: e.span })
            }
            ExprKind::Binary(op @ (BinOp::Add | BinOp::Sub | BinOp::Rem), l, r) => {
                let (t, other, term_left) = if self.has_clock(l) { (l, r, true) } else { (r, l, false) };
                if self.has_clock(other) || !self.is_still(other) {
                    return None;
                }
                if *op == BinOp::Rem && !term_left {
                    return None;
                }
                let mut term = self.clock_term(t)?;
                let operand = self.expr(other);
                term.steps.push(TermStep { op: *op, operand, term_left });
                term.span = e.span;
                Some(term)
            }
            _ => None,
        }
    }

    /// The [`Due`] of guard `e` (which reads the clock).
    pub(crate) fn due(&mut self, e: &Expr) -> Due {
        if !self.has_clock(e) {
            return if self.is_still(e) { Due::Still(self.bool_expr(e)) } else { Due::Unknown };
        }
        match &e.kind {
            ExprKind::Binary(BinOp::And, l, r) => Due::And(Box::new(self.due(l)), Box::new(self.due(r))),
            ExprKind::Binary(BinOp::Or, l, r) => Due::Or(Box::new(self.due(l)), Box::new(self.due(r))),
            ExprKind::Binary(op @ (BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne), l, r) => {
                let (t, other, op) = if self.has_clock(l) { (l, r, *op) } else { (r, l, flip(*op)) };
                if self.has_clock(other) || !self.is_still(other) {
                    return Due::Unknown;
                }
                match self.clock_term(t) {
                    Some(term) => Due::Cmp { term, op, rhs: self.expr(other) },
                    None => Due::Unknown,
                }
            }
            _ => Due::Unknown,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The closed form of `(u + c) % k OP r` gives what the walk over one period gives.
        #[test]
        fn the_remainder_in_closed_form_is_the_search(
            u0 in 0i64..1_000_000,
            c in -1000i64..1000,
            k in prop_oneof![1i64..20, -20i64..-1, 1i64..70_000],
            r in -25i64..25,
            eq in any::<bool>(),
        ) {
            prop_assume!(u0 + c >= 0);
            let op = if eq { BinOp::Eq } else { BinOp::Ne };
            let period = k.abs();
            let term = |u: i64| (u + c).wrapping_rem(k);
            let walked = search_period(u0, period, |u| Some(int_cmp(op, term(u), r)));
            let closed = first_remainder(op, term(u0), period, r).expect("= and != have a closed form");
            prop_assert_eq!(walked, Some(Next { first: closed.map(|d| u0 + d), exact: true }));
        }
    }
}
