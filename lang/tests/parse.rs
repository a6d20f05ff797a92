//! Parser tests: precedence table, error positions, and the print/re-parse property.

use ccl_lang::ast::*;
use ccl_lang::pretty::expr_to_string;
use ccl_lang::source::{FileId, Span};
use ccl_lang::syntax::{parse_expr, parse_file};

fn parse(src: &str) -> Expr {
    parse_expr(FileId(0), src).unwrap_or_else(|d| panic!("{src}: {}", d.message))
}

/// Fully parenthesised rendering, to see the tree's shape.
fn shape(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Int(v) => v.to_string(),
        ExprKind::Real(v) => format!("{v}"),
        ExprKind::Str(s) => format!("{s:?}"),
        ExprKind::Bool(b) => b.to_string(),
        ExprKind::Var(n) => n.text.to_string(),
        ExprKind::Unary(op, x) => {
            let sep = if matches!(op, UnOp::Head | UnOp::Tail) { " " } else { "" };
            format!("({}{sep}{})", op.symbol(), shape(x))
        }
        ExprKind::Binary(op, l, r) => format!("({} {} {})", shape(l), op.symbol(), shape(r)),
        ExprKind::Apply(f, x) => format!("({} {})", shape(f), shape(x)),
        ExprKind::Call(n, a) => format!("{}({})", n.text, a.iter().map(shape).collect::<Vec<_>>().join(", ")),
        ExprKind::Field(x, f) => format!("{}.{}", shape(x), f.text),
        ExprKind::Index(x, i) => format!("{}[{}]", shape(x), shape(i)),
        ExprKind::Lambda(x, b) => format!("(\\{}. {})", x.text, shape(b)),
        ExprKind::List(xs) => format!("{{{}}}", xs.iter().map(shape).collect::<Vec<_>>().join(", ")),
        _ => expr_to_string(e),
    }
}

#[test]
fn the_odd_precedences_of_the_reference() {
    let cases = [
        ("f 10 - 11", "((f 10) - 11)"),
        ("- 2 ^ 2", "(-(2 ^ 2))"),
        ("2 ^ 3 ^ 2", "((2 ^ 3) ^ 2)"),
        ("10 - 3 - 2", "((10 - 3) - 2)"),
        ("1 < 2 = true", "((1 < 2) = true)"),
        ("\"a\" <> \"b\" = \"ab\"", "(\"a\" <> (\"b\" = \"ab\"))"),
        ("! a < b", "((!a) < b)"),
        ("! a + b", "(!(a + b))"),
        ("head L + 1", "((head L) + 1)"),
        ("1 @ 2 @ {}", "((1 @ 2) @ {})"),
        ("-a * b", "(-(a * b))"),
        ("a + -b", "(a + (-b))"),
        ("lambda x . x + 1", "(\\x. (x + 1))"),
        ("\\x . \\y . x = y", "(\\x. (\\y. (x = y)))"),
        ("f x.y", "(f x).y"),
        ("L[0][1]", "L[0][1]"),
        ("f(x) y", "(f(x) y)"),
        ("g x (y)", "((g x) y)"),
        ("a & b | c", "((a & b) | c)"),
        ("'x + y", "(('x) + y)"),
        ("(1 + 1) ^ 5 + 7 % 3", "(((1 + 1) ^ 5) + (7 % 3))"),
        ("f [ x := 1 ]", "(f [ x := 1 ])"),
    ];
    for (src, want) in cases {
        assert_eq!(shape(&parse(src)), want, "{src}");
    }
}

#[test]
fn prefix_operators_that_bind_loosely_are_syntax_errors_after_tighter_operators() {
    for src in ["2 ^ -1", "a * -b", "1 + lambda x . x", "- !a"] {
        let e = parse_expr(FileId(0), src).unwrap_err();
        assert!(e.message.contains("cannot appear here"), "{src}: {}", e.message);
    }
    assert_eq!(shape(&parse("2 ^ (-1)")), "(2 ^ (-1))");
}

#[test]
fn syntax_errors_point_at_the_offending_token() {
    let e = parse_file(FileId(0), "x := 1;\ny := (2 + ;\n").unwrap_err();
    let span = e.primary_span().unwrap();
    assert_eq!(span.start, 18, "{e:?}");
    assert!(e.message.starts_with("syntax error: expected"), "{}", e.message);
}

#[test]
fn keywords_are_not_prefixes_of_names() {
    let stmts = parse_file(FileId(0), "letter := 1; iffy := letter; endx := iffy").unwrap();
    assert_eq!(stmts.len(), 3);
}

#[test]
fn programs_compositions_and_guards() {
    let src = r#"
        program p(a) := { x := a; needs y; x < 10 : { x := x + 1, print(x) } ; };
        program main() := p(1) + p(2) sharing y + { y := 0; } sharing y;
        program c() := compose i in range 9 : p(i) sharing y
    "#;
    let stmts = parse_file(FileId(0), src).unwrap();
    assert_eq!(stmts.len(), 3);
    let Stmt::Program(main) = &stmts[1] else { panic!() };
    let Prog::Plus(left, _, sharing, _) = &main.body else { panic!() };
    assert_eq!(sharing[0].text.as_ref(), "y");
    assert!(matches!(**left, Prog::Plus(..)));
}

#[test]
fn strings_process_escapes() {
    let e = parse(r#""a\tb\"c\\d\qe""#);
    assert_eq!(e.kind, ExprKind::Str("a\tb\"c\\d\\qe".into()));
}

mod roundtrip {
    use super::*;
    use ccl_lang::source::FileId;
    use proptest::prelude::*;
    use std::rc::Rc;

    fn name(s: &str) -> Name {
        Name { text: Rc::from(s), span: Span::default() }
    }

    fn leaf() -> impl Strategy<Value = Expr> {
        prop_oneof![
            (0i64..1000).prop_map(ExprKind::Int),
            (0u32..1000).prop_map(|v| ExprKind::Real(v as f64 / 8.0)),
            "[a-z]{0,3}".prop_map(|s| ExprKind::Str(Rc::from(s))),
            any::<bool>().prop_map(ExprKind::Bool),
            prop::sample::select(vec!["x", "y", "f", "L"]).prop_map(|s| ExprKind::Var(name(s))),
        ]
        .prop_map(|k| Expr::new(k, Span::default()))
    }

    fn expr() -> impl Strategy<Value = Expr> {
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
                (inner.clone(), inner.clone(), inner.clone()).prop_map(move |(c, a, b)| ExprKind::If(
                    bx(c),
                    bx(a),
                    bx(b)
                )),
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

    fn strip(e: &mut Expr) {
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

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        #[test]
        fn printed_expressions_reparse_to_the_same_tree(e in expr()) {
            let text = expr_to_string(&e);
            let mut back = parse_expr(FileId(0), &text).map_err(|d| TestCaseError::fail(format!("{text}: {}", d.message)))?;
            strip(&mut back);
            prop_assert_eq!(back, e, "{}", text);
        }
    }
}
