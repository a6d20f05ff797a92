//! Native bodies for list functions of the bundled standard library.
//!
//! `standard.ccl` defines `map`, `foldl`, `rev`, ... in CCL, and their CCL text stays the
//! reference (it is what `:env` and printing show). Recursing through `head`/`tail` costs a call
//! per element and a frame per call, so when the *bundled* file is loaded these functions get a
//! Rust loop as their body instead. The loop applies the caller's function in the same order as
//! the CCL definition (first element first), so side effects and errors are the same; the one
//! difference is that the helper names inside the definitions (`head`, `tail`, `length`, the
//! recursive call) are no longer looked up dynamically, so a program variable that shadows them
//! cannot change what the library does. A file named `standard.ccl` found on the search path is
//! compiled as written.

use super::LambdaCode;
use crate::list::List;
use crate::machine::{Machine, R, Trap};
use crate::value::{Closure, Value, values_equal};
use ccl_lang::Span;
use std::rc::Rc;

/// A native body: reads its arguments from the frame (`stack[fp..fp + arity]`).
type Body = fn(&mut Machine, Span) -> R<Value>;

/// The functions with a native body, with their arity.
const TABLE: &[(&str, usize, Body)] = &[
    ("map", 2, map),
    ("foldl", 3, foldl),
    ("rev", 1, rev),
    ("makelist", 2, makelist),
    ("table", 3, table),
    ("range", 1, range),
    ("member", 2, member),
    ("remove", 2, remove),
    ("zip", 2, zip),
];

/// The closure `name` with a native body in place of `original`'s, when there is one.
pub fn replace(name: &str, original: &Value) -> Option<Value> {
    let Value::Closure(c) = original else { return None };
    let (_, arity, body) = TABLE.iter().find(|(n, a, _)| *n == name && *a == c.code.arity && c.env.is_empty())?;
    let span = c.code.span;
    let body = *body;
    let code = LambdaCode {
        arity: *arity,
        params: c.code.params.clone(),
        captures: Vec::new(),
        free_refs: Vec::new(),
        reads_cells: false,
        frame_size: *arity,
        body: Box::new(move |m| body(m, span)),
        body_ast: c.code.body_ast.clone(),
        span,
        jit: None,
    };
    Some(Value::Closure(Rc::new(Closure { code: Rc::new(code), env: Vec::new(), born: 0 })))
}

/// Moves argument `i` out of the frame (the frame is dropped after the body anyway).
fn arg(m: &mut Machine, i: usize) -> Value {
    std::mem::take(&mut m.stack[m.fp + i])
}

fn closure_arg(m: &mut Machine, i: usize, span: Span) -> R<Rc<Closure>> {
    match arg(m, i) {
        Value::Closure(c) => Ok(c),
        other => Err(Trap::error(span, format!("internal error: expected a function, found a {}", other.kind()))),
    }
}

fn list_arg(m: &mut Machine, i: usize, span: Span) -> R<List> {
    match arg(m, i) {
        Value::List(l) => Ok(l),
        other => Err(Trap::error(span, format!("internal error: expected a list, found a {}", other.kind()))),
    }
}

fn int_arg(m: &mut Machine, i: usize, span: Span) -> R<i64> {
    match arg(m, i) {
        Value::Int(n) => Ok(n),
        other => Err(Trap::error(span, format!("internal error: expected an integer, found a {}", other.kind()))),
    }
}

fn map(m: &mut Machine, span: Span) -> R<Value> {
    let f = closure_arg(m, 0, span)?;
    let l = list_arg(m, 1, span)?;
    let mut out = Vec::with_capacity(l.len());
    for x in l.iter() {
        out.push(m.apply1(&f, x.clone(), span)?);
    }
    Ok(Value::List(List::from_vec(out)))
}

fn foldl(m: &mut Machine, span: Span) -> R<Value> {
    let f = closure_arg(m, 0, span)?;
    let mut acc = arg(m, 1);
    let l = list_arg(m, 2, span)?;
    for x in l.iter() {
        acc = m.apply2(&f, acc, x.clone(), span)?;
    }
    Ok(acc)
}

fn rev(m: &mut Machine, span: Span) -> R<Value> {
    let l = list_arg(m, 0, span)?;
    Ok(Value::List(List::from_vec(l.iter().rev().cloned().collect())))
}

/// The longest list `makelist`, `table` and `range` build (their CCL definitions would reach the
/// depth limit long before; this keeps a typo from exhausting memory).
const MAX_BUILT: i64 = 1 << 27;

/// The bytes of one list element (for the memory budget).
const ITEM: usize = std::mem::size_of::<Value>();

fn too_long(span: Span, n: i64) -> Trap {
    Trap::error(span, format!("a list of {n} elements is too long (at most {MAX_BUILT})"))
}

fn makelist(m: &mut Machine, span: Span) -> R<Value> {
    let n = int_arg(m, 0, span)?;
    if n > MAX_BUILT {
        return Err(too_long(span, n));
    }
    m.reserve_items(n.max(0) as usize, ITEM, span)?;
    let d = arg(m, 1);
    Ok(Value::List(List::from_vec(vec![d; n.max(0) as usize])))
}

fn table(m: &mut Machine, span: Span) -> R<Value> {
    let f = closure_arg(m, 0, span)?;
    let (lo, hi) = (int_arg(m, 1, span)?, int_arg(m, 2, span)?);
    if hi.saturating_sub(lo) >= MAX_BUILT {
        return Err(too_long(span, hi.saturating_sub(lo).saturating_add(1)));
    }
    m.reserve_items(hi.saturating_sub(lo).saturating_add(1).max(0) as usize, ITEM, span)?;
    let mut out = Vec::with_capacity(hi.saturating_sub(lo).saturating_add(1).max(0) as usize);
    for i in lo..=hi {
        out.push(m.apply1(&f, Value::Int(i), span)?);
    }
    Ok(Value::List(List::from_vec(out)))
}

fn range(m: &mut Machine, span: Span) -> R<Value> {
    let n = int_arg(m, 0, span)?;
    if n > MAX_BUILT {
        return Err(too_long(span, n));
    }
    m.reserve_items(n.max(0) as usize, ITEM, span)?;
    Ok(Value::List(List::from_vec((0..n.max(0)).map(Value::Int).collect())))
}

fn member(m: &mut Machine, span: Span) -> R<Value> {
    let x = arg(m, 0);
    let l = list_arg(m, 1, span)?;
    Ok(Value::Bool(l.iter().any(|y| values_equal(y, &x))))
}

fn remove(m: &mut Machine, span: Span) -> R<Value> {
    let x = arg(m, 0);
    let l = list_arg(m, 1, span)?;
    Ok(Value::List(List::from_vec(l.iter().filter(|y| !values_equal(y, &x)).cloned().collect())))
}

fn zip(m: &mut Machine, span: Span) -> R<Value> {
    let a = list_arg(m, 0, span)?;
    let b = list_arg(m, 1, span)?;
    let pairs = a.iter().zip(b.iter()).map(|(x, y)| Value::List(List::from_vec(vec![x.clone(), y.clone()])));
    Ok(Value::List(List::from_vec(pairs.collect())))
}
