//! Printing the AST back as CCL source, with the minimal parentheses that preserve the parse.
//!
//! `parse(print(e)) == e` (spans aside) holds for every tree the parser can produce; a property
//! test checks it. The formatter builds on this for expressions.

use crate::ast::*;
use std::fmt::Write as _;

/// The syntactic shape of printed text, as seen by whatever is printed around it.
#[derive(Clone, Copy)]
struct Shape {
    /// Form level: 1 lambda, 10..50 binary levels and prefix forms, 60 application, 70 atom.
    level: u8,
    /// The lowest operand power of a prefix form left open at the right edge (it would take in
    /// any operator binding tighter than this). 255 when the right edge is closed.
    absorb: u8,
}

const ATOM: Shape = Shape { level: 70, absorb: 255 };
const APP: Shape = Shape { level: 60, absorb: 255 };

/// Prints an expression as source text.
pub fn expr_to_string(e: &Expr) -> String {
    let mut s = String::new();
    print(e, &Cx { source: None }, &mut s);
    s
}

/// Prints an expression like [`expr_to_string`], but keeps two spellings of `source` (the text
/// the expression was parsed from, indexed by its spans) that the tree does not record: each
/// number and string literal as written when its span still covers exactly that literal
/// (`1.5e3` stays `1.5e3`, `"a\qb"` keeps its escapes), and the space of a one-argument call
/// written `f (x)`. Anything else (generated trees, parenthesised literals) prints as
/// [`expr_to_string`] would.
pub fn expr_to_string_in(e: &Expr, source: &str) -> String {
    let mut s = String::new();
    let cx = Cx { source: Some(source) };
    print(e, &cx, &mut s);
    s
}

/// What the printer knows besides the tree.
struct Cx<'a> {
    /// The text the tree was parsed from, to keep literals as written.
    source: Option<&'a str>,
}

impl Cx<'_> {
    /// True when the source writes the one-argument call `n(x)` as `n (x)`: the same tree,
    /// but it reads as an application, so the space is kept.
    fn spaced_call(&self, n: &Name) -> bool {
        let rest = self.source.and_then(|s| s.get(n.span.end as usize..)).unwrap_or("");
        rest.starts_with(char::is_whitespace) && rest.trim_start().starts_with('(')
    }

    /// The literal as written, when `e`'s span covers exactly one token of kind `want`.
    fn written(&self, e: &Expr, want: crate::syntax::lexer::Token) -> Option<&str> {
        let text = self.source?.get(e.span.range())?;
        let toks = crate::syntax::lexer::tokenize(text);
        match toks.as_slice() {
            [t] if t.token == Some(want) && t.range == (0..text.len()) => Some(text),
            _ => None,
        }
    }
}

fn print(e: &Expr, cx: &Cx<'_>, out: &mut String) -> Shape {
    use crate::syntax::lexer::Token;
    match &e.kind {
        ExprKind::Int(v) => {
            match cx.written(e, Token::Int) {
                Some(w) => out.push_str(w),
                None => {
                    let _ = write!(out, "{v}");
                }
            }
            ATOM
        }
        ExprKind::Real(v) => {
            match cx.written(e, Token::Real) {
                Some(w) => out.push_str(w),
                None => out.push_str(&real_literal(*v)),
            }
            ATOM
        }
        ExprKind::Str(s) => {
            match cx.written(e, Token::Str) {
                Some(w) => out.push_str(w),
                None => out.push_str(&string_literal(s)),
            }
            ATOM
        }
        ExprKind::Bool(b) => {
            out.push_str(if *b { "true" } else { "false" });
            ATOM
        }
        ExprKind::Var(n) => {
            out.push_str(&n.text);
            ATOM
        }
        ExprKind::List(items) => {
            if items.is_empty() {
                out.push_str("{ }");
            } else {
                out.push_str("{ ");
                for (i, x) in items.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    print(x, cx, out);
                }
                out.push_str(" }");
            }
            ATOM
        }
        ExprKind::Record(fields) => {
            if fields.is_empty() {
                out.push_str("[ ]");
            } else {
                out.push_str("[ ");
                for (i, (n, x)) in fields.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    out.push_str(&n.text);
                    out.push_str(" := ");
                    print(x, cx, out);
                }
                out.push_str(" ]");
            }
            ATOM
        }
        ExprKind::Lambda(x, body) => {
            out.push_str("lambda ");
            out.push_str(&x.text);
            out.push_str(" . ");
            print(body, cx, out);
            Shape { level: 1, absorb: 0 }
        }
        ExprKind::Let(binds, body) => {
            out.push_str("let ");
            for (i, (n, x)) in binds.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                out.push_str(&n.text);
                out.push_str(" := ");
                print(x, cx, out);
            }
            out.push_str(" in ");
            print(body, cx, out);
            out.push_str(" end");
            ATOM
        }
        ExprKind::If(c, a, b) => {
            out.push_str("if ");
            print(c, cx, out);
            out.push_str(" then ");
            print(a, cx, out);
            out.push_str(" else ");
            print(b, cx, out);
            out.push_str(" end");
            ATOM
        }
        ExprKind::Unary(op, x) => {
            let (level, power) = match op {
                UnOp::Not => (20, 29),
                UnOp::Neg | UnOp::Prev => (40, 39),
                UnOp::Head | UnOp::Tail => (50, 49),
            };
            out.push_str(op.symbol());
            if matches!(op, UnOp::Head | UnOp::Tail) {
                out.push(' ');
            }
            let inner = operand(x, cx, out, |s| s.level <= power);
            Shape { level, absorb: power.min(inner.absorb) }
        }
        ExprKind::Binary(op, l, r) => {
            let p = op.level() * 10;
            operand(l, cx, out, |s| s.level < p || s.absorb < p);
            out.push(' ');
            out.push_str(op.symbol());
            out.push(' ');
            let right = operand(r, cx, out, |s| s.level <= p);
            Shape { level: p, absorb: right.absorb }
        }
        ExprKind::Apply(f, x) => {
            // `f (x)` would read back as a call; write `(f) (x)` in that rare case.
            let head_is_name = matches!(f.kind, ExprKind::Var(_));
            let mut arg = String::new();
            let arg_shape = print(x, cx, &mut arg);
            let arg_parens = arg_shape.level < 70;
            if head_is_name && (arg_parens || arg.starts_with('(')) {
                out.push('(');
                print(f, cx, out);
                out.push(')');
            } else {
                operand(f, cx, out, |s| s.level < 60);
            }
            out.push(' ');
            if arg_parens {
                out.push('(');
                out.push_str(&arg);
                out.push(')');
            } else {
                out.push_str(&arg);
            }
            APP
        }
        ExprKind::Call(n, args) => {
            out.push_str(&n.text);
            if args.len() == 1 && cx.spaced_call(n) {
                out.push(' ');
            }
            out.push('(');
            for (i, a) in args.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                print(a, cx, out);
            }
            out.push(')');
            APP
        }
        ExprKind::Field(x, f) => {
            operand(x, cx, out, |s| s.level < 60);
            out.push('.');
            out.push_str(&f.text);
            APP
        }
        ExprKind::Index(x, i) => {
            operand(x, cx, out, |s| s.level < 60);
            out.push('[');
            print(i, cx, out);
            out.push(']');
            APP
        }
    }
}

/// Prints `e`, wrapped in parentheses when `needs` says its shape does not fit the position.
fn operand(e: &Expr, cx: &Cx<'_>, out: &mut String, needs: impl Fn(Shape) -> bool) -> Shape {
    let mut s = String::new();
    let shape = print(e, cx, &mut s);
    if needs(shape) {
        out.push('(');
        out.push_str(&s);
        out.push(')');
        ATOM
    } else {
        out.push_str(&s);
        shape
    }
}

/// A real as a literal that reads back to the same value (`1.0`, `0.5`, `1.0e-7`).
pub fn real_literal(v: f64) -> String {
    if v.is_infinite() {
        return "1.0e999".to_string();
    }
    let s = format!("{v:?}");
    match s.split_once('e') {
        Some((m, e)) if !m.contains('.') => format!("{m}.0e{e}"),
        _ if !s.contains('.') && !s.contains('e') => format!("{s}.0"),
        _ => s,
    }
}

/// A string as a literal with escapes for quotes, backslashes and control characters.
pub fn string_literal(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            '\u{7}' => out.push_str("\\a"),
            '\u{8}' => out.push_str("\\b"),
            '\u{b}' => out.push_str("\\v"),
            '\u{c}' => out.push_str("\\f"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Prints a type expression as written in `external` declarations.
pub fn type_expr_to_string(t: &TypeExpr) -> String {
    fn go(t: &TypeExpr, arrow_left: bool, out: &mut String) {
        match &t.kind {
            TypeExprKind::Var(v) => {
                out.push('\'');
                out.push_str(v);
            }
            TypeExprKind::Unit => out.push_str("unit"),
            TypeExprKind::Bool => out.push_str("bool"),
            TypeExprKind::Int => out.push_str("int"),
            TypeExprKind::Real => out.push_str("real"),
            TypeExprKind::Str => out.push_str("string"),
            TypeExprKind::List(x) => {
                let paren = matches!(x.kind, TypeExprKind::Fun(..));
                if paren {
                    out.push('(');
                }
                go(x, false, out);
                if paren {
                    out.push(')');
                }
                out.push_str(" list");
            }
            TypeExprKind::Fun(a, b) => {
                if arrow_left {
                    out.push('(');
                }
                go(a, true, out);
                out.push_str(" -> ");
                go(b, false, out);
                if arrow_left {
                    out.push(')');
                }
            }
            TypeExprKind::Record(fields, open) => {
                out.push_str("[ ");
                for (i, (n, x)) in fields.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    out.push_str(&n.text);
                    out.push_str(" := ");
                    go(x, false, out);
                }
                if *open {
                    out.push_str(if fields.is_empty() { "..." } else { ", ..." });
                }
                out.push_str(" ]");
            }
        }
    }
    let mut s = String::new();
    go(t, false, &mut s);
    s
}
