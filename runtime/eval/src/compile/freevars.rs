//! Free names of expressions, for lambda captures and for `'e`.

use ccl_lang::ast::*;
use std::rc::Rc;

/// Names occurring free in `e` (not bound by a lambda or let inside it), in first-occurrence
/// order, without duplicates; `bound` are names already bound around `e`.
pub fn free_vars(e: &Expr, bound: &[Rc<str>]) -> Vec<Rc<str>> {
    let mut out = Vec::new();
    let mut scope: Vec<Rc<str>> = bound.to_vec();
    walk(e, &mut scope, &mut out);
    out
}

fn walk(e: &Expr, scope: &mut Vec<Rc<str>>, out: &mut Vec<Rc<str>>) {
    let note = |n: &Rc<str>, scope: &Vec<Rc<str>>, out: &mut Vec<Rc<str>>| {
        if !scope.contains(n) && !out.contains(n) {
            out.push(n.clone());
        }
    };
    match &e.kind {
        ExprKind::Int(_) | ExprKind::Real(_) | ExprKind::Str(_) | ExprKind::Bool(_) => {}
        ExprKind::Var(n) => note(&n.text, scope, out),
        ExprKind::Call(n, args) => {
            note(&n.text, scope, out);
            for a in args {
                walk(a, scope, out);
            }
        }
        ExprKind::List(xs) => xs.iter().for_each(|x| walk(x, scope, out)),
        ExprKind::Record(fs) => fs.iter().for_each(|(_, x)| walk(x, scope, out)),
        ExprKind::Lambda(x, b) => {
            scope.push(x.text.clone());
            walk(b, scope, out);
            scope.pop();
        }
        ExprKind::Let(binds, body) => {
            let depth = scope.len();
            for (n, x) in binds {
                walk(x, scope, out);
                scope.push(n.text.clone());
            }
            walk(body, scope, out);
            scope.truncate(depth);
        }
        ExprKind::If(c, a, b) => {
            walk(c, scope, out);
            walk(a, scope, out);
            walk(b, scope, out);
        }
        ExprKind::Unary(_, x) | ExprKind::Field(x, _) => walk(x, scope, out),
        ExprKind::Binary(_, a, b) | ExprKind::Apply(a, b) | ExprKind::Index(a, b) => {
            walk(a, scope, out);
            walk(b, scope, out);
        }
    }
}

/// Free names of `e` that are read under `'` (so their cells must keep a memory).
pub fn prev_reads(e: &Expr, out: &mut Vec<Rc<str>>) {
    fn go(e: &Expr, under: bool, scope: &mut Vec<Rc<str>>, out: &mut Vec<Rc<str>>) {
        match &e.kind {
            ExprKind::Var(n) if under && !scope.contains(&n.text) && !out.contains(&n.text) => {
                out.push(n.text.clone());
            }
            ExprKind::Unary(UnOp::Prev, x) => go(x, true, scope, out),
            ExprKind::Lambda(x, b) => {
                scope.push(x.text.clone());
                go(b, under, scope, out);
                scope.pop();
            }
            ExprKind::Let(binds, body) => {
                let depth = scope.len();
                for (n, x) in binds {
                    go(x, under, scope, out);
                    scope.push(n.text.clone());
                }
                go(body, under, scope, out);
                scope.truncate(depth);
            }
            ExprKind::Call(_, args) => args.iter().for_each(|a| go(a, under, scope, out)),
            ExprKind::List(xs) => xs.iter().for_each(|x| go(x, under, scope, out)),
            ExprKind::Record(fs) => fs.iter().for_each(|(_, x)| go(x, under, scope, out)),
            ExprKind::If(c, a, b) => {
                go(c, under, scope, out);
                go(a, under, scope, out);
                go(b, under, scope, out);
            }
            ExprKind::Unary(_, x) | ExprKind::Field(x, _) => go(x, under, scope, out),
            ExprKind::Binary(_, a, b) | ExprKind::Apply(a, b) | ExprKind::Index(a, b) => {
                go(a, under, scope, out);
                go(b, under, scope, out);
            }
            _ => {}
        }
    }
    go(e, false, &mut Vec::new(), out);
}

/// How often `name` can be read in one evaluation of `e` (the maximum over paths through `if`),
/// or `None` when a nested lambda mentions it (it is captured, so it may be read any number of
/// times). A frame variable read at most once can be moved out of its slot instead of copied.
pub fn max_uses(e: &Expr, name: &str) -> Option<u32> {
    fn go(e: &Expr, name: &str) -> Option<u32> {
        let sum = |xs: &mut dyn Iterator<Item = &Expr>| -> Option<u32> {
            let mut n = 0u32;
            for x in xs {
                n = n.saturating_add(go(x, name)?);
            }
            Some(n)
        };
        match &e.kind {
            ExprKind::Int(_) | ExprKind::Real(_) | ExprKind::Str(_) | ExprKind::Bool(_) => Some(0),
            ExprKind::Var(n) => Some(u32::from(&*n.text == name)),
            ExprKind::Call(n, args) => Some(u32::from(&*n.text == name).saturating_add(sum(&mut args.iter())?)),
            ExprKind::List(xs) => sum(&mut xs.iter()),
            ExprKind::Record(fs) => sum(&mut fs.iter().map(|(_, x)| x)),
            ExprKind::Lambda(x, b) => {
                if &*x.text == name || !free_vars(b, std::slice::from_ref(&x.text)).iter().any(|v| &**v == name) {
                    Some(0)
                } else {
                    None
                }
            }
            ExprKind::Let(binds, body) => {
                let mut n = 0u32;
                for (b, x) in binds {
                    n = n.saturating_add(go(x, name)?);
                    if &*b.text == name {
                        return Some(n);
                    }
                }
                Some(n.saturating_add(go(body, name)?))
            }
            ExprKind::If(c, a, b) => Some(go(c, name)?.saturating_add(go(a, name)?.max(go(b, name)?))),
            ExprKind::Unary(_, x) | ExprKind::Field(x, _) => go(x, name),
            ExprKind::Binary(_, a, b) | ExprKind::Apply(a, b) | ExprKind::Index(a, b) => {
                Some(go(a, name)?.saturating_add(go(b, name)?))
            }
        }
    }
    go(e, name)
}
