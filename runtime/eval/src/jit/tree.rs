//! What the JIT compiles: the number and boolean expressions of guards and whole-variable
//! assignments, with every name resolved as the closure compiler resolves it.
//!
//! A [`Tree`] is built next to the closures, from the same checked expression and by the
//! same [`Compiler`] (so a name means the cell, constant or global it means there), and only
//! for the shapes the JIT handles: numeric and boolean literals, program variables and their
//! memory (`'x`), elements `L[i]` of lists of numbers or booleans held by program variables,
//! `+ - * / %`, unary minus, comparisons, `& | !`, `if` expressions, and, in a lambda's body,
//! its parameters and saturated calls of global functions ([`super::fun`]). Anything else
//! (a whole list, a record, a string, a native, a let) has no tree: that guard, command or
//! function always runs its closure.

use crate::compile::{Compiler, Place};
use crate::value::Value;
use ccl_lang::ast::{Accessor, BinOp, Command, Expr, ExprKind, UnOp};

/// An arithmetic operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Arith {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
}

/// A comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Compare {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

/// An expression the JIT can compile.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Tree {
    Int(i64),
    Real(f64),
    Bool(bool),
    /// Program variable `cell`: its value, or its memory (`'x`) when `prev`.
    Cell {
        cell: u32,
        prev: bool,
    },
    /// `L[index]` where `L` is program variable `cell` (or its memory, when `prev`).
    Elem {
        cell: u32,
        prev: bool,
        index: Box<Tree>,
    },
    Neg(Box<Tree>),
    Not(Box<Tree>),
    Arith(Arith, Box<Tree>, Box<Tree>),
    Compare(Compare, Box<Tree>, Box<Tree>),
    /// `&` and `|`: the right side is evaluated only when the left does not decide.
    And(Box<Tree>, Box<Tree>),
    Or(Box<Tree>, Box<Tree>),
    /// `if c then a else b end`.
    If(Box<Tree>, Box<Tree>, Box<Tree>),
    /// Parameter `i` of the lambda whose body this is (its frame slot).
    Param(u32),
    /// `f a1 .. an` where `f` is global `global` (looked up when applied, as the closures do:
    /// [`super::fun`] checks at entry that it still holds the function compiled for it).
    Call {
        global: u32,
        args: Vec<Tree>,
    },
}

/// An assignment the JIT can compile: `x := value`, or `L[index] := value` when `index` is
/// set (an element write, which leaves `'L` alone).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct JitAssign {
    pub(crate) cell: u32,
    pub(crate) index: Option<Tree>,
    pub(crate) value: Tree,
}

/// The JIT's view of one guarded command: its guard and, per command of its body, the
/// assignment (`None`: run the closure).
#[derive(Clone, Debug, Default)]
pub struct JitShape {
    pub(crate) guard: Option<Tree>,
    pub(crate) body: Vec<Option<JitAssign>>,
}

impl JitShape {
    /// True when nothing of the command can be compiled.
    pub(crate) fn is_opaque(&self) -> bool {
        self.guard.is_none() && self.body.iter().all(Option::is_none)
    }
}

impl Compiler<'_> {
    /// The tree of `e`, if the JIT can compile it.
    pub(crate) fn jit_tree(&self, e: &Expr) -> Option<Tree> {
        self.tree_of(e, false)
    }

    /// `cmd` as the JIT sees it, when it assigns a program variable, or one element of the
    /// list it holds, a value the JIT can compile.
    pub(crate) fn jit_assignment(&self, cmd: &Command) -> Option<JitAssign> {
        let Command::Assign(lv, e) = cmd else { return None };
        let index = match lv.path.as_slice() {
            [] => None,
            [Accessor::Index(i)] => Some(self.jit_tree(i)?),
            _ => return None,
        };
        let Place::Cell(cell) = self.place(&lv.root.text) else { return None };
        Some(JitAssign { cell, index, value: self.jit_tree(e)? })
    }

    fn tree_of(&self, e: &Expr, prev: bool) -> Option<Tree> {
        let two = |l: &Expr, r: &Expr| Some((Box::new(self.tree_of(l, prev)?), Box::new(self.tree_of(r, prev)?)));
        Some(match &e.kind {
            ExprKind::Int(i) => Tree::Int(*i),
            ExprKind::Real(r) => Tree::Real(*r),
            ExprKind::Bool(b) => Tree::Bool(*b),
            ExprKind::Var(n) => match self.place(&n.text) {
                Place::Cell(cell) => Tree::Cell { cell, prev },
                // (A slot is a lambda's parameter here: trees have no lets.)
                Place::Slot(s, _) if !prev && self.in_lambda() => Tree::Param(s as u32),
                Place::Const(Value::Int(i)) => Tree::Int(i),
                Place::Const(Value::Real(r)) => Tree::Real(r),
                Place::Const(Value::Bool(b)) => Tree::Bool(b),
                _ => return None,
            },
            ExprKind::Index(l, i) => {
                let ExprKind::Var(n) = &l.kind else { return None };
                let Place::Cell(cell) = self.place(&n.text) else { return None };
                Tree::Elem { cell, prev, index: Box::new(self.tree_of(i, prev)?) }
            }
            // `'e`: the memory of every variable of `e`.
            ExprKind::Unary(UnOp::Prev, x) => self.tree_of(x, true)?,
            ExprKind::Unary(UnOp::Neg, x) => Tree::Neg(Box::new(self.tree_of(x, prev)?)),
            ExprKind::Unary(UnOp::Not, x) => Tree::Not(Box::new(self.tree_of(x, prev)?)),
            ExprKind::Binary(op, l, r) => {
                let (a, b) = two(l, r)?;
                match op {
                    BinOp::Add => Tree::Arith(Arith::Add, a, b),
                    BinOp::Sub => Tree::Arith(Arith::Sub, a, b),
                    BinOp::Mul => Tree::Arith(Arith::Mul, a, b),
                    BinOp::Div => Tree::Arith(Arith::Div, a, b),
                    BinOp::Rem => Tree::Arith(Arith::Rem, a, b),
                    BinOp::Lt => Tree::Compare(Compare::Lt, a, b),
                    BinOp::Le => Tree::Compare(Compare::Le, a, b),
                    BinOp::Gt => Tree::Compare(Compare::Gt, a, b),
                    BinOp::Ge => Tree::Compare(Compare::Ge, a, b),
                    BinOp::Eq => Tree::Compare(Compare::Eq, a, b),
                    BinOp::Ne => Tree::Compare(Compare::Ne, a, b),
                    BinOp::And => Tree::And(a, b),
                    BinOp::Or => Tree::Or(a, b),
                    _ => return None,
                }
            }
            ExprKind::If(c, a, b) => {
                let c = self.tree_of(c, prev)?;
                let (a, b) = two(a, b)?;
                Tree::If(Box::new(c), a, b)
            }
            ExprKind::Apply(..) if !prev && self.in_lambda() => {
                let mut args = Vec::new();
                let mut head = e;
                while let ExprKind::Apply(f, x) = &head.kind {
                    args.push(self.tree_of(x, false)?);
                    head = f;
                }
                // (`f (x) y` is `f(x)` applied to `y`.)
                let f = match &head.kind {
                    ExprKind::Var(f) => f,
                    ExprKind::Call(f, first) if first.len() == 1 => {
                        args.push(self.tree_of(&first[0], false)?);
                        f
                    }
                    _ => return None,
                };
                args.reverse();
                let Place::Global(global) = self.place(&f.text) else { return None };
                Tree::Call { global, args }
            }
            // `f(x)` on a lambda is `f x`.
            ExprKind::Call(f, args) if !prev && self.in_lambda() && args.len() == 1 => {
                let Place::Global(global) = self.place(&f.text) else { return None };
                Tree::Call { global, args: vec![self.tree_of(&args[0], false)?] }
            }
            _ => return None,
        })
    }
}
