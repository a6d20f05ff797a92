//! Generated statements and programs (shared by the formatter and parser tests), printed with
//! `format_stmts`, and `sprinkle`, which puts comments and white space between their tokens.

use ccl_lang::ast::*;
use ccl_lang::source::Span;
use ccl_lang::syntax::lexer::{Token, tokenize};
use proptest::prelude::*;
use std::rc::Rc;

pub fn name(s: &str) -> Name {
    Name { text: Rc::from(s), span: Span::default() }
}

pub fn names() -> impl Strategy<Value = Name> {
    prop::sample::select(vec!["x", "y", "f", "L", "count", "r"]).prop_map(name)
}

pub fn leaf() -> impl Strategy<Value = Expr> {
    prop_oneof![
        (0i64..1000).prop_map(ExprKind::Int),
        (0u32..1000).prop_map(|v| ExprKind::Real(v as f64 / 8.0)),
        "[a-z \\\\\"]{0,4}".prop_map(|s| ExprKind::Str(Rc::from(s))),
        any::<bool>().prop_map(ExprKind::Bool),
        names().prop_map(ExprKind::Var),
    ]
    .prop_map(|k| Expr::new(k, Span::default()))
}

pub fn expr() -> impl Strategy<Value = Expr> {
    leaf().prop_recursive(4, 24, 3, |inner| {
        let bx = Box::new;
        prop_oneof![
            (
                prop::sample::select(vec![
                    BinOp::And,
                    BinOp::Or,
                    BinOp::Concat,
                    BinOp::Lt,
                    BinOp::Eq,
                    BinOp::Add,
                    BinOp::Sub,
                    BinOp::Merge,
                    BinOp::Mul,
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
            (names(), inner.clone()).prop_map(move |(n, b)| ExprKind::Lambda(n, bx(b))),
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

pub fn lvalue() -> impl Strategy<Value = LValue> {
    let acc = prop_oneof![Just(Accessor::Field(name("f"))), leaf().prop_map(Accessor::Index)];
    (names(), prop::collection::vec(acc, 0..2)).prop_map(|(root, path)| LValue { root, path, span: Span::default() })
}

pub fn command() -> impl Strategy<Value = Command> {
    prop_oneof![(lvalue(), expr()).prop_map(|(l, e)| Command::Assign(l, e)), expr().prop_map(Command::Expr),]
}

pub fn pstat() -> impl Strategy<Value = ProgStat> {
    prop_oneof![
        command().prop_map(ProgStat::Init),
        prop::collection::vec(names(), 1..3).prop_map(ProgStat::Needs),
        (expr(), prop::collection::vec(command(), 1..5))
            .prop_map(|(guard, body)| { ProgStat::Guarded(GuardedCommand { guard, body, span: Span::default() }) }),
    ]
}

pub fn prog() -> impl Strategy<Value = Prog> {
    let atomic = prop::collection::vec(pstat(), 0..4).prop_map(|s| Prog::Atomic(s.into(), Span::default()));
    let instance = (prop::sample::select(vec!["p", "q"]), prop::collection::vec(leaf(), 0..3))
        .prop_map(|(n, a)| Prog::Instance(name(n), a, Span::default()))
        .boxed();
    let compose = (expr(), prop::collection::vec(names(), 0..2)).prop_map(|(list, sharing)| {
        Prog::Compose(Box::new(ComposeProg {
            var: name("i"),
            list,
            program: name("p"),
            args: vec![Expr::new(ExprKind::Var(name("i")), Span::default())],
            sharing,
            span: Span::default(),
        }))
    });
    prop_oneof![atomic, instance.clone(), compose].prop_recursive(2, 6, 2, move |inner| {
        (inner.clone(), prop_oneof![inner.clone(), instance.clone()], prop::collection::vec(names(), 0..3))
            .prop_map(|(l, r, s)| Prog::Plus(Box::new(l), Box::new(r), s, Span::default()))
    })
}

pub fn ty() -> impl Strategy<Value = TypeExpr> {
    let t = |k| TypeExpr { kind: k, span: Span::default() };
    let leaf = prop_oneof![
        Just(TypeExprKind::Int),
        Just(TypeExprKind::Real),
        Just(TypeExprKind::Str),
        Just(TypeExprKind::Var(Rc::from("a")))
    ]
    .prop_map(t);
    leaf.prop_recursive(2, 6, 2, move |inner| {
        prop_oneof![
            inner.clone().prop_map(|x| TypeExprKind::List(Box::new(x))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| TypeExprKind::Fun(Box::new(a), Box::new(b))),
            (inner, any::<bool>()).prop_map(|(x, open)| TypeExprKind::Record(vec![(name("k"), x)], open)),
        ]
        .prop_map(move |k| TypeExpr { kind: k, span: Span::default() })
    })
}

pub fn stmt() -> impl Strategy<Value = Stmt> {
    let d = Span::default();
    prop_oneof![
        prop::sample::select(vec!["standard", "lib/a.ccl", "x-y"])
            .prop_map(move |n| { Stmt::Include { name: n.to_string(), span: d, file: None } }),
        expr().prop_map(Stmt::Expr),
        (lvalue(), expr()).prop_map(|(l, e)| Stmt::Assign(l, e)),
        (prop::collection::vec(names(), 1..3), expr())
            .prop_map(move |(params, body)| { Stmt::Fun(FunDecl { name: name("fn1"), params, body, span: d }) }),
        (ty(), prop::collection::vec(ty(), 0..3), any::<bool>()).prop_map(move |(ret, params, varargs)| {
            Stmt::External(ExternalDecl {
                ret,
                name: name("ext"),
                params,
                varargs,
                module: "std".into(),
                symbol: "s\"y".into(),
                module_span: d,
                symbol_span: d,
                span: d,
            })
        }),
        (prop::collection::vec(names(), 0..3), prog()).prop_map(move |(params, body)| {
            Stmt::Program(ProgramDecl { name: name("prog1"), params, body, span: d })
        }),
    ]
}

/// Inserts comments, blank lines and spaces at token boundaries chosen by `noise`.
pub fn sprinkle(text: &str, noise: &[u8]) -> String {
    let toks = tokenize(text);
    let mut out = String::new();
    let mut at = 0;
    for (i, t) in toks.iter().enumerate() {
        out.push_str(&text[at..t.range.start]);
        let after_include = i > 0 && toks[i - 1].token == Some(Token::Include);
        if !after_include {
            match noise.get(i).copied().unwrap_or(0) % 16 {
                0 => out.push_str(&format!(" /* c{i} */ ")),
                1 => out.push_str(&format!(" // l{i}\n")),
                2 => out.push_str("\n\n\n"),
                3 => out.push_str(&format!("\n  // own{i}\n")),
                4 => out.push_str("  \t"),
                _ => {}
            }
        }
        out.push_str(&text[t.range.clone()]);
        at = t.range.end;
    }
    out.push_str(&text[at..]);
    if noise.first().is_some_and(|n| n % 3 == 0) {
        out.push_str("\n// the end");
    }
    out
}
