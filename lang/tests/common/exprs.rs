//! Generated expressions over every operator (shared by the parser tests): printed with
//! `expr_to_string`, they must parse back to themselves; `strip` erases the spans of a parse.

use ccl_lang::ast::*;
use ccl_lang::source::Span;
use proptest::prelude::*;
use std::rc::Rc;

pub fn name(s: &str) -> Name {
    Name { text: Rc::from(s), span: Span::default() }
}

pub fn leaf() -> impl Strategy<Value = Expr> {
    prop_oneof![
        (0i64..1000).prop_map(ExprKind::Int),
        (0u32..1000).prop_map(|v| ExprKind::Real(v as f64 / 8.0)),
        "[a-z]{0,3}".prop_map(|s| ExprKind::Str(Rc::from(s))),
        any::<bool>().prop_map(ExprKind::Bool),
        prop::sample::select(vec!["x", "y", "f", "L"]).prop_map(|s| ExprKind::Var(name(s))),
    ]
    .prop_map(|k| Expr::new(k, Span::default()))
}

pub fn expr() -> impl Strategy<Value = Expr> {
    leaf().prop_recursive(5, 48, 4, |inner| {
        let bx = |e: Expr| Box::new(e);
        prop_oneof![
            (
                prop::sample::select(vec![
                    BinOp::And,
                    BinOp::Or,
                    BinOp::Concat,
                    BinOp::Lt,
                    BinOp::Le,
                    BinOp::Gt,
                    BinOp::Ge,
                    BinOp::Eq,
                    BinOp::Ne,
                    BinOp::Add,
                    BinOp::Sub,
                    BinOp::Merge,
                    BinOp::Mul,
                    BinOp::Div,
                    BinOp::Rem,
                    BinOp::Append,
                    BinOp::Cons,
                    BinOp::Pow
                ]),
                inner.clone(),
                inner.clone()
            )
                .prop_map(move |(op, l, r)| ExprKind::Binary(op, bx(l), bx(r))),
            (prop::sample::select(vec![UnOp::Not, UnOp::Neg, UnOp::Prev, UnOp::Head, UnOp::Tail]), inner.clone())
                .prop_map(move |(op, x)| ExprKind::Unary(op, bx(x))),
            (inner.clone(), inner.clone()).prop_map(move |(f, x)| ExprKind::Apply(bx(f), bx(x))),
            inner.clone().prop_map(move |b| ExprKind::Lambda(name("x"), bx(b))),
            (inner.clone(), inner.clone(), inner.clone()).prop_map(move |(c, a, b)| ExprKind::If(bx(c), bx(a), bx(b))),
            prop::collection::vec(inner.clone(), 0..3).prop_map(ExprKind::List),
            prop::collection::vec(inner.clone(), 0..3).prop_map(|xs| ExprKind::Call(name("g"), xs)),
            inner.clone().prop_map(move |x| ExprKind::Field(bx(x), name("fld"))),
            (inner.clone(), inner.clone()).prop_map(move |(x, i)| ExprKind::Index(bx(x), bx(i))),
            (inner.clone(), inner.clone()).prop_map(move |(a, b)| ExprKind::Let(vec![(name("y"), a)], bx(b))),
            (inner.clone(), inner).prop_map(|(a, b)| ExprKind::Record(vec![(name("a"), a), (name("b"), b)])),
        ]
        .prop_map(|k| Expr::new(k, Span::default()))
    })
}

pub fn strip(e: &mut Expr) {
    e.span = Span::default();
    match &mut e.kind {
        ExprKind::Var(n) => n.span = Span::default(),
        ExprKind::List(xs) => xs.iter_mut().for_each(strip),
        ExprKind::Call(n, xs) => {
            n.span = Span::default();
            xs.iter_mut().for_each(strip)
        }
        ExprKind::Record(fs) => fs.iter_mut().for_each(|(n, x)| {
            n.span = Span::default();
            strip(x)
        }),
        ExprKind::Lambda(n, b) => {
            n.span = Span::default();
            strip(b)
        }
        ExprKind::Let(bs, b) => {
            bs.iter_mut().for_each(|(n, x)| {
                n.span = Span::default();
                strip(x)
            });
            strip(b)
        }
        ExprKind::If(a, b, c) => {
            strip(a);
            strip(b);
            strip(c)
        }
        ExprKind::Unary(_, x) => strip(x),
        ExprKind::Binary(_, a, b) | ExprKind::Apply(a, b) | ExprKind::Index(a, b) => {
            strip(a);
            strip(b)
        }
        ExprKind::Field(x, f) => {
            f.span = Span::default();
            strip(x)
        }
        _ => {}
    }
}
