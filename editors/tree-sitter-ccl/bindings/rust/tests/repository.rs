//! The grammar against the repository: every `.ccl` file that ccl's own parser accepts must
//! parse here with no ERROR or MISSING node, and some plainly broken inputs must not.
//!
//! Which files are valid is decided by `ccl_lang::syntax::parse_file` (what `ccl check` and
//! `ccl fmt` parse with), not by a list of names: the syntax-error fixtures of `tests/` are
//! skipped because ccl refuses them, and a new valid file is checked as soon as it exists.
//! Type errors are not syntax errors, so files that `ccl check` refuses only for their types
//! are checked too.

use tree_sitter::{Node, Parser, Tree};

mod common;

fn parser() -> Parser {
    let mut parser = Parser::new();
    parser.set_language(&tree_sitter_ccl::LANGUAGE.into()).expect("the generated parser's ABI is supported");
    parser
}

/// The first ERROR or MISSING node of the tree, as `line:column: what` (1-based), if any.
fn first_error(tree: &Tree, text: &str) -> Option<String> {
    fn find<'t>(node: Node<'t>) -> Option<Node<'t>> {
        if node.is_error() || node.is_missing() {
            return Some(node);
        }
        if !node.has_error() {
            return None;
        }
        let mut cursor = node.walk();
        node.children(&mut cursor).find_map(find)
    }
    let node = find(tree.root_node())?;
    let p = node.start_position();
    let what = if node.is_missing() {
        format!("MISSING {}", node.kind())
    } else {
        let excerpt: String = text[node.byte_range()].chars().take(40).collect();
        format!("ERROR at {excerpt:?}")
    };
    Some(format!("{}:{}: {what}", p.row + 1, p.column + 1))
}

#[test]
fn every_ccl_file_that_ccl_accepts_parses_without_errors() {
    let files = common::repository_files();
    let mut parser = parser();
    let (mut checked, mut refused) = (0, 0);
    let mut failures = Vec::new();
    for file in &files {
        if !file.valid {
            refused += 1; // a syntax-error fixture: ccl refuses it too
            continue;
        }
        checked += 1;
        let tree = parser.parse(&file.text, None).expect("the parser has a language");
        if let Some(e) = first_error(&tree, &file.text) {
            failures.push(format!("{}:{e}", file.name));
        }
    }
    eprintln!("{checked} .ccl files parsed ({refused} refused by ccl's parser and skipped)");
    // The syntax-error fixtures are a minority; if most files were skipped, parse_file or the
    // walk went wrong and the test would prove nothing.
    assert!(checked > 10 * refused.max(1), "only {checked} files checked, {refused} skipped");
    assert!(failures.is_empty(), "{} of {checked} files do not parse:\n{}", failures.len(), failures.join("\n"));
}

/// The grammar is not so permissive that it accepts anything: inputs that break the grammar
/// of the reference (not just a placement rule of ccl's operator parser) are errors.
#[test]
fn broken_programs_are_errors() {
    let mut parser = parser();
    for text in [
        "if a then b end",                     // `if` needs `else`
        "let x := 1 in x",                     // `let` needs `end`
        "x := 1 y := 2",                       // statements need `;`
        "program main() := { x := 0 x := 1 }", // so do initializers
        "program main() := { true : { } }",    // a guarded command needs a command
        "program p() := { needs x }",          // `needs` ends with `;`
        "fun f . x",                           // a function needs a parameter
        "external int f ( int ) \"std\"",      // library and symbol
        "print(\"unterminated)",               // a string needs its closing quote
        "x := /* unterminated",                // a comment too
        "p() + q() sharing x",                 // a program only after `program`
        "sharing g := ;",                      // a group needs a member
        "{ 1, 2 ",                             // an open list
        "[ a := 1, b ]",                       // a record's fields need values
        "int := 3",                            // type names are keywords
    ] {
        let tree = parser.parse(text, None).unwrap();
        assert!(tree.root_node().has_error(), "{text:?} parses without an error:\n{}", tree.root_node().to_sexp());
    }
}

/// Every keyword of ccl's lexer is reserved here as there: none can name a parameter (nor
/// anything else), even where no keyword could stand.
#[test]
fn keywords_are_reserved_as_in_ccl() {
    let mut parser = parser();
    for kw in ccl_lang::syntax::lexer::KEYWORDS {
        for text in [format!("fun f {kw} . 1"), format!("program p({kw}) := {{ }}"), format!("x := r.{kw}")] {
            assert!(
                ccl_lang::syntax::parse_file(ccl_lang::FileId(0), &text).is_err(),
                "ccl accepts {text:?}: the test's premise is wrong"
            );
            let tree = parser.parse(&text, None).unwrap();
            assert!(tree.root_node().has_error(), "{text:?} parses without an error: {}", tree.root_node().to_sexp());
        }
    }
}

/// Precedence and associativity follow the reference's table (spec section 3), as ccl's Pratt
/// parser applies it.
#[test]
fn expressions_group_as_the_reference_says() {
    let mut parser = parser();
    // Each input with the same expression fully parenthesised: both must give one tree once
    // the parentheses are dropped.
    for (text, grouped) in [
        ("f 10 - 11", "(f 10) - 11"),
        ("- 2 ^ 2", "-(2 ^ 2)"),
        ("2 ^ 3 ^ 2", "(2 ^ 3) ^ 2"),
        ("10 - 3 - 2", "(10 - 3) - 2"),
        ("1 < 2 = true", "(1 < 2) = true"),
        ("\"a\" <> \"b\" = \"ab\"", "\"a\" <> (\"b\" = \"ab\")"),
        ("! a < b", "(!a) < b"),
        ("! a + b", "!(a + b)"),
        ("- 1 @ { 2 }", "-(1 @ { 2 })"),
        ("head L + 1", "(head L) + 1"),
        ("head L ^ 2", "head (L ^ 2)"),
        ("'x + y", "('x) + y"),
        ("a & b | c", "(a & b) | c"),
        ("1 + 2 * 3", "1 + (2 * 3)"),
        ("1 * 2 @ L", "(1 * 2) @ L"),
        ("r << s + t", "(r << s) + t"),
        ("lambda x . x + 1", "lambda x . (x + 1)"),
        ("\\ x . \\ y . x = y", "\\ x . (\\ y . (x = y))"),
        ("f x y", "(f x) y"),
        ("f r.x", "(f r).x"),
        ("f L[0]", "(f L)[0]"),
        ("g(x) y", "(g(x)) y"),
    ] {
        let a = shape(&mut parser, text);
        let b = shape(&mut parser, grouped);
        assert_eq!(a, b, "{text:?} is not grouped as {grouped:?}");
    }
}

/// The tree of an expression statement as an s-expression with parenthesised expressions
/// replaced by their content, so that `(a + b) * c` and its tree compare equal.
fn shape(parser: &mut Parser, text: &str) -> String {
    let tree = parser.parse(text, None).unwrap();
    assert!(!tree.root_node().has_error(), "{text:?}: {}", tree.root_node().to_sexp());
    fn walk(node: Node, out: &mut String) {
        if node.kind() == "parenthesized_expression" {
            return walk(node.named_child(0).unwrap(), out);
        }
        out.push('(');
        out.push_str(node.kind());
        let mut cursor = node.walk();
        for (i, child) in node.children(&mut cursor).enumerate() {
            if child.is_named() {
                out.push(' ');
                walk(child, out);
            } else if let Some(field) = node.field_name_for_child(i as u32) {
                // Anonymous operators are kept (`+` and `*` must not compare equal).
                out.push_str(&format!(" {field}:{}", child.kind()));
            }
        }
        out.push(')');
    }
    let mut out = String::new();
    walk(tree.root_node(), &mut out);
    out
}
