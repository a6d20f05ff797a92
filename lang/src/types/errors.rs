//! Building type-error diagnostics: both types, both origins, and what clashed inside.

use super::arena::{TypeArena, TypeId, UnifyError};
use super::display::TypeNamer;
use crate::diagnostic::Diagnostic;
use crate::source::{SourceMap, Span};

/// One side of a type clash: where it comes from and its type.
#[derive(Clone, Copy, Debug)]
pub struct Side {
    /// The expression (or declaration) the type belongs to.
    pub span: Span,
    /// Its type.
    pub ty: TypeId,
}

/// A short, one-line rendering of the source of `span` for messages.
pub fn snippet(map: &SourceMap, span: Span) -> String {
    let text = map.snippet(span);
    let mut s = String::new();
    let mut last_space = false;
    for c in text.chars() {
        if c.is_whitespace() {
            if !last_space && !s.is_empty() {
                s.push(' ');
            }
            last_space = true;
        } else {
            s.push(c);
            last_space = false;
        }
    }
    let s = s.trim_end().to_string();
    if s.chars().count() > 40 {
        let cut: String = s.chars().take(37).collect();
        format!("{cut}...")
    } else {
        s
    }
}

/// Explains a unification failure between `a` and `b`.
///
/// `title` is the first part of the message, e.g. "could not apply function to argument"; the
/// message goes on with "X has type A, while Y has type B" (or `joiner` instead of ", while").
pub fn clash(
    map: &SourceMap,
    arena: &TypeArena,
    title: &str,
    joiner: &str,
    a: Side,
    b: Side,
    err: &UnifyError,
) -> Diagnostic {
    let mut namer = TypeNamer::new();
    let ta = namer.show(arena, a.ty);
    let tb = namer.show(arena, b.ty);
    let (sa, sb) = (snippet(map, a.span), snippet(map, b.span));
    let message = format!("{title}; {sa} has type {ta}{joiner} {sb} has type {tb}");
    let mut d = Diagnostic::error(b.span, message).with_primary_message(format!("this has type {tb}"));
    if a.span != b.span {
        d = d.with_label(a.span, format!("this has type {ta}"));
    }
    explain(d, arena, &mut namer, err, a.ty, b.ty)
}

/// Adds a note saying what clashed inside two larger types.
pub fn explain(
    d: Diagnostic,
    arena: &TypeArena,
    namer: &mut TypeNamer,
    err: &UnifyError,
    outer_a: TypeId,
    outer_b: TypeId,
) -> Diagnostic {
    match err {
        UnifyError::Mismatch(x, y) => {
            let (fx, fy) = (arena.find(*x), arena.find(*y));
            let outer = [arena.find(outer_a), arena.find(outer_b)];
            if outer.contains(&fx) && outer.contains(&fy) {
                d
            } else {
                let (sx, sy) = (namer.show(arena, *x), namer.show(arena, *y));
                d.with_note(format!("{sx} is not compatible with {sy}"))
            }
        }
        UnifyError::Occurs => d.with_note("this would need an infinite type (a value containing itself)"),
        UnifyError::MissingField(f) => d.with_note(format!("the record has no field '{f}'")),
        UnifyError::NotComparable(t) => {
            let st = namer.show(arena, *t);
            d.with_note(format!("values of type {st} cannot be compared: functions and records have no ="))
        }
        UnifyError::NotInteger => d.with_note(
            "a real is used where an integer is required (operands of %, list indices, int arguments of natives)",
        ),
    }
}
