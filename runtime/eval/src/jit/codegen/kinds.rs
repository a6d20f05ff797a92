//! Which trees the code handles and what kind each value has there: the step's plan (which
//! points become machine code) and the kinds functions are compiled for.

use super::{Env, Kind, Kinds};
use crate::jit::Points;
use crate::jit::tree::{Arith, JitAssign, JitShape, Tree};

/// The kind of `t`'s value in `env`, or `None` when the general code would do anything but
/// compute with two numbers of one kind (or an integer and a real, which it computes as
/// reals) or with booleans: then the closure runs.
pub(in crate::jit) fn kind_of(t: &Tree, env: &Env) -> Option<Kind> {
    match t {
        Tree::Int(_) => Some(Kind::Int),
        Tree::Real(_) => Some(Kind::Real),
        Tree::Bool(_) => Some(Kind::Bool),
        Tree::Cell { cell, prev } => {
            let (v, p) = env.cells.get(*cell as usize)?;
            if *prev { *p } else { *v }
        }
        Tree::Elem { cell, prev, index } => {
            if kind_of(index, env)? != Kind::Int {
                return None;
            }
            let (v, p) = env.lists.get(*cell as usize)?;
            if *prev { *p } else { *v }
        }
        Tree::Param(i) => env.params.get(*i as usize).copied(),
        Tree::Neg(x) => match kind_of(x, env)? {
            Kind::Bool => None,
            k => Some(k),
        },
        Tree::Not(x) => (kind_of(x, env)? == Kind::Bool).then_some(Kind::Bool),
        Tree::Arith(op, a, b) => match (kind_of(a, env)?, kind_of(b, env)?) {
            (Kind::Int, Kind::Int) => Some(Kind::Int),
            (Kind::Bool, _) | (_, Kind::Bool) => None,
            // `%` of reals is the general code's error.
            _ if *op == Arith::Rem => None,
            _ => Some(Kind::Real),
        },
        Tree::Compare(_, a, b) => match (kind_of(a, env)?, kind_of(b, env)?) {
            (Kind::Int, Kind::Int) | (Kind::Real, Kind::Real) => Some(Kind::Bool),
            _ => None,
        },
        Tree::And(a, b) | Tree::Or(a, b) => {
            (kind_of(a, env)? == Kind::Bool && kind_of(b, env)? == Kind::Bool).then_some(Kind::Bool)
        }
        // (Branches of two kinds make a value whose kind only the run knows.)
        Tree::If(c, a, b) => {
            let k = kind_of(a, env)?;
            (kind_of(c, env)? == Kind::Bool && kind_of(b, env)? == k).then_some(k)
        }
        Tree::Call { global, args } => {
            let kinds = args.iter().map(|a| kind_of(a, env)).collect::<Option<Vec<Kind>>>()?;
            (env.calls)(*global, &kinds)
        }
    }
}

/// Every call `t` makes in `env`: the global called and its arguments' kinds.
pub(in crate::jit) fn calls_of(t: &Tree, env: &Env, out: &mut Vec<(u32, Vec<Kind>)>) {
    match t {
        Tree::Int(_) | Tree::Real(_) | Tree::Bool(_) | Tree::Cell { .. } | Tree::Param(_) => {}
        Tree::Neg(x) | Tree::Not(x) | Tree::Elem { index: x, .. } => calls_of(x, env, out),
        Tree::Arith(_, a, b) | Tree::Compare(_, a, b) | Tree::And(a, b) | Tree::Or(a, b) => {
            calls_of(a, env, out);
            calls_of(b, env, out);
        }
        Tree::If(c, a, b) => {
            calls_of(c, env, out);
            calls_of(a, env, out);
            calls_of(b, env, out);
        }
        Tree::Call { global, args } => {
            for a in args {
                calls_of(a, env, out);
            }
            if let Some(kinds) = args.iter().map(|a| kind_of(a, env)).collect::<Option<Vec<Kind>>>() {
                out.push((*global, kinds));
            }
        }
    }
}

/// True when every variable `t` reads is below `cells` (the code addresses them unchecked).
fn in_range(t: &Tree, cells: usize) -> bool {
    match t {
        Tree::Int(_) | Tree::Real(_) | Tree::Bool(_) | Tree::Param(_) => true,
        Tree::Cell { cell, .. } => (*cell as usize) < cells,
        Tree::Elem { cell, index, .. } => (*cell as usize) < cells && in_range(index, cells),
        Tree::Neg(x) | Tree::Not(x) => in_range(x, cells),
        Tree::Arith(_, a, b) | Tree::Compare(_, a, b) | Tree::And(a, b) | Tree::Or(a, b) => {
            in_range(a, cells) && in_range(b, cells)
        }
        Tree::If(c, a, b) => in_range(c, cells) && in_range(a, cells) && in_range(b, cells),
        Tree::Call { args, .. } => args.iter().all(|a| in_range(a, cells)),
    }
}

/// Which points of the step of `shapes` become machine code (a guard or an assignment whose
/// kinds the code handles), per point of `points`.
pub(in crate::jit) fn plan(shapes: &[&JitShape], points: &Points, kinds: &Kinds, lists: &Kinds) -> Vec<bool> {
    let env = Env::step(kinds, lists);
    let mut plan = vec![false; points.len()];
    for (i, shape) in shapes.iter().enumerate() {
        let i = i as u32;
        plan[points.guard(i) as usize] =
            shape.guard.as_ref().is_some_and(|t| kind_of(t, &env) == Some(Kind::Bool) && in_range(t, kinds.len()));
        for (j, assign) in shape.body.iter().enumerate() {
            plan[points.body(i, j as u32) as usize] = assign.as_ref().is_some_and(|a| compiles(a, &env));
        }
    }
    plan
}

/// True when the code handles assignment `a`: its value has the kind the variable (or, for
/// an element write, the list's elements) holds, its index is an integer.
fn compiles(a: &JitAssign, env: &Env) -> bool {
    let cells = env.cells.len();
    let k = kind_of(&a.value, env);
    let target = match &a.index {
        None => env.cells.get(a.cell as usize).map(|kc| kc.0),
        Some(i) => (kind_of(i, env) == Some(Kind::Int) && in_range(i, cells))
            .then(|| env.lists.get(a.cell as usize).map(|kl| kl.0))
            .flatten(),
    };
    k.is_some() && target == Some(k) && (a.cell as usize) < cells && in_range(&a.value, cells)
}
