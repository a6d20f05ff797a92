//! Parser tests: precedence table, error positions, and the print/re-parse property.

use ccl_lang::ast::*;
use ccl_lang::pretty::expr_to_string;
use ccl_lang::source::FileId;
use ccl_lang::syntax::{parse_expr, parse_file};

mod common;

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
    use crate::common::exprs::{expr, strip};
    use ccl_lang::source::FileId;
    use proptest::prelude::*;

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
