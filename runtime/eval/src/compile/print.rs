//! How lambda values print: `( lambda y . (10=y) )`, with captured values and already-applied
//! arguments written in place of their names, and binary operations parenthesised.

use super::LambdaCode;
use crate::value::{Style, Value, format_real, write_value};
use ccl_lang::ast::*;
use std::rc::Rc;

impl LambdaCode {
    /// Writes the closure with environment `env` (captures, then applied arguments).
    pub fn write_closure(&self, env: &[Value], style: Style, out: &mut String) {
        let sp = style == Style::Spaced;
        let mut subst: Vec<(Rc<str>, &Value)> = Vec::new();
        for (n, v) in self.captures.iter().zip(env.iter()) {
            subst.push((n.clone(), v));
        }
        let applied = env.len().saturating_sub(self.captures.len());
        for (n, v) in self.params.iter().zip(env.iter().skip(self.captures.len())) {
            subst.push((n.clone(), v));
        }
        out.push_str(if sp { "( " } else { "(" });
        for p in self.params.iter().skip(applied) {
            out.push_str("lambda ");
            out.push_str(p);
            out.push_str(if sp { " . " } else { "." });
        }
        // Parameters not yet applied shadow captured names of the same spelling.
        let shadow: Vec<Rc<str>> = self.params[applied.min(self.params.len())..].to_vec();
        write_expr(&self.body_ast, &subst, &shadow, style, out);
        out.push_str(if sp { " )" } else { ")" });
    }
}

fn write_expr(e: &Expr, subst: &[(Rc<str>, &Value)], bound: &[Rc<str>], style: Style, out: &mut String) {
    let sp = style == Style::Spaced;
    let bound_ext = |extra: &Rc<str>| {
        let mut b = bound.to_vec();
        b.push(extra.clone());
        b
    };
    match &e.kind {
        ExprKind::Int(v) => out.push_str(&v.to_string()),
        ExprKind::Real(v) => format_real(*v, out),
        ExprKind::Str(s) => write_value(&Value::Str(s.clone()), style, out),
        ExprKind::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        ExprKind::Var(n) => {
            let value = if bound.contains(&n.text) { None } else { subst.iter().rev().find(|(m, _)| *m == n.text) };
            match value {
                Some((_, v)) => write_value(v, style, out),
                None => out.push_str(&n.text),
            }
        }
        ExprKind::List(xs) => {
            if xs.is_empty() {
                out.push_str(if sp { "{ }" } else { "{}" });
                return;
            }
            out.push_str(if sp { "{ " } else { "{" });
            for (i, x) in xs.iter().enumerate() {
                if i > 0 {
                    out.push_str(if sp { ", " } else { "," });
                }
                write_expr(x, subst, bound, style, out);
            }
            out.push_str(if sp { " }" } else { "}" });
        }
        ExprKind::Record(fs) => {
            out.push_str(if sp { "[ " } else { "[" });
            for (i, (n, x)) in fs.iter().enumerate() {
                if i > 0 {
                    out.push_str(if sp { ", " } else { "," });
                }
                out.push_str(&n.text);
                out.push_str(if sp { " := " } else { ":=" });
                write_expr(x, subst, bound, style, out);
            }
            out.push_str(if sp { " ]" } else { "]" });
        }
        ExprKind::Lambda(x, b) => {
            out.push_str("lambda ");
            out.push_str(&x.text);
            out.push_str(if sp { " . " } else { "." });
            write_expr(b, subst, &bound_ext(&x.text), style, out);
        }
        ExprKind::Let(binds, body) => {
            out.push_str("let ");
            let mut b = bound.to_vec();
            for (i, (n, x)) in binds.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                out.push_str(&n.text);
                out.push_str(" := ");
                write_expr(x, subst, &b, style, out);
                b.push(n.text.clone());
            }
            out.push_str(" in ");
            write_expr(body, subst, &b, style, out);
            out.push_str(" end");
        }
        ExprKind::If(c, a, b) => {
            out.push_str("if ");
            write_expr(c, subst, bound, style, out);
            out.push_str(" then ");
            write_expr(a, subst, bound, style, out);
            out.push_str(" else ");
            write_expr(b, subst, bound, style, out);
            out.push_str(" end");
        }
        ExprKind::Unary(op, x) => {
            out.push_str(op.symbol());
            if matches!(op, UnOp::Head | UnOp::Tail) {
                out.push(' ');
            }
            write_expr(x, subst, bound, style, out);
        }
        ExprKind::Binary(op, l, r) => {
            out.push('(');
            write_expr(l, subst, bound, style, out);
            out.push_str(op.symbol());
            write_expr(r, subst, bound, style, out);
            out.push(')');
        }
        ExprKind::Apply(f, x) => {
            out.push('(');
            write_expr(f, subst, bound, style, out);
            out.push(' ');
            write_expr(x, subst, bound, style, out);
            out.push(')');
        }
        ExprKind::Call(n, args) => {
            out.push_str(&n.text);
            out.push('(');
            for (i, a) in args.iter().enumerate() {
                if i > 0 {
                    out.push_str(if sp { ", " } else { "," });
                }
                write_expr(a, subst, bound, style, out);
            }
            out.push(')');
        }
        ExprKind::Field(x, f) => {
            write_expr(x, subst, bound, style, out);
            out.push('.');
            out.push_str(&f.text);
        }
        ExprKind::Index(x, i) => {
            write_expr(x, subst, bound, style, out);
            out.push('[');
            write_expr(i, subst, bound, style, out);
            out.push(']');
        }
    }
}
