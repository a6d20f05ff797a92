//! The queries against the language: they compile, a sample program gets the captures an
//! editor should show, captures never overlap (so the order of patterns, which Helix and
//! Neovim read differently, does not matter), every keyword of ccl's lexer is a keyword here,
//! every token of the repository's files is coloured, and every capture name is one Helix
//! themes style.

use ccl_lang::syntax::lexer::KEYWORDS;
use std::collections::BTreeMap;
use std::ops::Range;
use tree_sitter::{Language, Node, Parser, Query, QueryCursor, StreamingIterator, Tree};
use tree_sitter_ccl::{HIGHLIGHTS_QUERY, INDENTS_QUERY, LANGUAGE, LOCALS_QUERY};

mod common;

fn language() -> Language {
    LANGUAGE.into()
}

fn parse(text: &str) -> Tree {
    let mut parser = Parser::new();
    parser.set_language(&language()).unwrap();
    parser.parse(text, None).unwrap()
}

fn highlights() -> Query {
    Query::new(&language(), HIGHLIGHTS_QUERY).unwrap_or_else(|e| panic!("highlights.scm: {e}"))
}

/// The highlight captures of `text`: capture names by byte range, in query order.
fn captures(query: &Query, text: &str) -> BTreeMap<(usize, usize), Vec<String>> {
    let tree = parse(text);
    assert!(!tree.root_node().has_error(), "the text does not parse: {}", tree.root_node().to_sexp());
    let mut cursor = QueryCursor::new();
    let mut matches = cursor.matches(query, tree.root_node(), text.as_bytes());
    let mut out: BTreeMap<(usize, usize), Vec<String>> = BTreeMap::new();
    while let Some(m) = matches.next() {
        for c in m.captures() {
            let name = query.capture_names()[c.index as usize].to_string();
            out.entry((c.node.start_byte(), c.node.end_byte())).or_default().push(name);
        }
    }
    out
}

#[test]
fn the_queries_compile_against_the_language() {
    highlights();
    Query::new(&language(), LOCALS_QUERY).unwrap_or_else(|e| panic!("locals.scm: {e}"));
    Query::new(&language(), INDENTS_QUERY).unwrap_or_else(|e| panic!("indents.scm: {e}"));
}

const SAMPLE: &str = r#"// a comment
include standard
/* block */
fun twice f x . f (f x);
external real cos ( real ) "math" "ccl_cos";
r := [ a := 1, b := 2.5 ];
program counter(n) := {
    x := 0;
    x < n : { print("x = " <> tostring(x), "\n"), x := 'x + r.a };
    true : { skip() }
};
program main() := compose i in range 2 : counter(i) sharing r;
"#;

/// The byte range of `needle` inside `context`, which occurs once in the sample: its first
/// occurrence there that is a whole word if `needle` is a word (the `n` of `counter(n)` is not
/// the one in `counter`).
fn at(context: &str, needle: &str) -> Range<usize> {
    let mut found = SAMPLE.match_indices(context);
    let (start, _) = found.next().unwrap_or_else(|| panic!("{context:?} is not in the sample"));
    assert!(found.next().is_none(), "{context:?} occurs more than once in the sample");
    let word = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let is_word = needle.chars().all(word);
    let (offset, _) = context
        .match_indices(needle)
        .find(|&(i, _)| !is_word || (!context[..i].ends_with(word) && !context[i + needle.len()..].starts_with(word)))
        .unwrap_or_else(|| panic!("{needle:?} is not in {context:?}"));
    start + offset..start + offset + needle.len()
}

#[test]
fn a_sample_program_gets_the_expected_captures() {
    let caps = captures(&highlights(), SAMPLE);
    // (where, what, capture): `what` is the first occurrence of that text inside `where`.
    for (context, needle, capture) in [
        ("// a comment", "// a comment", "comment"),
        ("/* block */", "/* block */", "comment"),
        ("include standard", "include", "keyword.control.import"),
        ("include standard", "standard", "string.special.path"),
        ("fun twice", "fun", "keyword.function"),
        ("fun twice", "twice", "function"),
        ("twice f x", "f", "variable.parameter"),
        ("twice f x", "x", "variable.parameter"),
        (". f (f x)", "f", "function"),
        ("(f x)", "f", "function"),
        ("(f x)", "x", "variable"),
        ("external real", "external", "keyword.storage.modifier"),
        ("external real", "real", "type.builtin"),
        ("cos (", "cos", "function"),
        ("\"math\"", "\"math\"", "string"),
        ("[ a := 1", "a", "variable.other.member"),
        ("[ a := 1", ":=", "operator"),
        ("[ a := 1", "1", "constant.numeric.integer"),
        ("2.5", "2.5", "constant.numeric.float"),
        ("program counter", "program", "keyword.function"),
        ("program counter", "counter", "namespace"),
        ("counter(n)", "n", "variable.parameter"),
        ("x < n", "<", "operator"),
        ("x < n", "x", "variable"),
        ("print(", "print", "function"),
        ("\"x = \"", "\"x = \"", "string"),
        ("<> tostring", "<>", "operator"),
        ("\"\\n\"", "\\n", "constant.character.escape"),
        ("'x", "'", "operator"),
        ("'x", "x", "variable"),
        ("r.a", "r", "variable"),
        ("r.a", ".", "punctuation.delimiter"),
        ("r.a", "a", "variable.other.member"),
        ("true :", "true", "constant.builtin.boolean"),
        ("true :", ":", "punctuation.delimiter"),
        ("{ skip", "{", "punctuation.bracket"),
        ("compose i in", "compose", "keyword"),
        ("compose i in", "i", "variable.parameter"),
        ("compose i in", "in", "keyword"),
        ("range 2", "range", "function"),
        ("counter(i)", "counter", "namespace"),
        ("sharing r", "sharing", "keyword"),
        ("sharing r", "r", "variable"),
    ] {
        let r = at(context, needle);
        let got = caps.get(&(r.start, r.end)).map(Vec::as_slice);
        assert_eq!(got, Some(&[capture.to_string()][..]), "{needle:?} in {context:?}: expected @{capture}");
    }
}

/// No two captures fall on one range: a highlighter that lets the first pattern win (Helix
/// before 25.07) and one that lets the last win (Helix since, Neovim, the tree-sitter CLI)
/// colour every file alike. Checked over the sample and every valid file of the repository.
#[test]
fn no_two_captures_fall_on_one_range() {
    let query = highlights();
    let mut texts = vec![("sample".to_string(), SAMPLE.to_string())];
    texts.extend(valid_files());
    for (name, text) in &texts {
        for ((start, end), names) in captures(&query, text) {
            assert!(names.len() == 1, "{name}: {:?} is captured as {names:?}", &text[start..end]);
        }
    }
}

/// Every keyword of ccl's lexer is a keyword of the grammar (a word the grammar took as an
/// identifier would colour as a variable), and the repository's files use each one (or the
/// next test would not cover it).
#[test]
fn every_keyword_is_a_keyword_of_the_grammar() {
    let language = language();
    for kw in KEYWORDS {
        assert!(language.id_for_node_kind(kw, false) != 0, "{kw:?} is not a token of the grammar");
    }
    let mut seen = std::collections::BTreeSet::new();
    for (_, text) in valid_files() {
        let tree = parse(&text);
        let mut leaves = Vec::new();
        collect_leaves(tree.root_node(), &mut leaves);
        seen.extend(leaves.iter().filter(|l| !l.is_named()).map(|l| l.kind().to_string()));
    }
    let unseen: Vec<_> = KEYWORDS.iter().filter(|k| !seen.contains(**k)).collect();
    assert!(unseen.is_empty(), "keywords no .ccl file of the repository uses: {unseen:?}");
}

/// Every token of every valid file of the repository is coloured: each leaf of the tree (a
/// keyword, an operator, a bracket, a literal, an identifier wherever it stands) lies inside a
/// capture (`int` inside `(primitive_type)`, a quote inside `(string)`). An identifier in a
/// position the position-by-position patterns forgot would fail here.
#[test]
fn every_token_of_the_repository_is_coloured() {
    let query = highlights();
    for (name, text) in valid_files() {
        let caps = captures(&query, &text);
        let tree = parse(&text);
        let mut leaves = Vec::new();
        collect_leaves(tree.root_node(), &mut leaves);
        for leaf in leaves {
            let covered = caps.keys().any(|&(s, e)| s <= leaf.start_byte() && leaf.end_byte() <= e);
            let p = leaf.start_position();
            assert!(
                covered,
                "{name}:{}:{}: {} {:?} is not coloured",
                p.row + 1,
                p.column + 1,
                leaf.kind(),
                &text[leaf.byte_range()]
            );
        }
    }
}

fn collect_leaves<'t>(node: Node<'t>, out: &mut Vec<Node<'t>>) {
    if node.child_count() == 0 {
        out.push(node);
    }
    let mut cursor = node.walk();
    for child in node.children(&mut cursor) {
        collect_leaves(child, out);
    }
}

/// The highlight names Helix's themes style (its book, "Themes": syntax highlighting scopes).
/// A misspelt capture would leave its tokens uncoloured without any error.
const HELIX_SCOPES: &[&str] = &[
    "attribute",
    "type",
    "type.builtin",
    "type.parameter",
    "type.enum",
    "type.enum.variant",
    "constructor",
    "constant",
    "constant.builtin",
    "constant.builtin.boolean",
    "constant.character",
    "constant.character.escape",
    "constant.numeric",
    "constant.numeric.integer",
    "constant.numeric.float",
    "string",
    "string.regexp",
    "string.special",
    "string.special.path",
    "string.special.url",
    "string.special.symbol",
    "comment",
    "comment.line",
    "comment.block",
    "comment.block.documentation",
    "variable",
    "variable.builtin",
    "variable.parameter",
    "variable.other",
    "variable.other.member",
    "label",
    "punctuation",
    "punctuation.delimiter",
    "punctuation.bracket",
    "punctuation.special",
    "keyword",
    "keyword.control",
    "keyword.control.conditional",
    "keyword.control.repeat",
    "keyword.control.import",
    "keyword.control.return",
    "keyword.control.exception",
    "keyword.operator",
    "keyword.directive",
    "keyword.function",
    "keyword.storage",
    "keyword.storage.type",
    "keyword.storage.modifier",
    "operator",
    "function",
    "function.builtin",
    "function.method",
    "function.macro",
    "function.special",
    "tag",
    "namespace",
    "special",
];

#[test]
fn every_capture_name_is_a_helix_scope() {
    for name in highlights().capture_names() {
        assert!(HELIX_SCOPES.contains(name), "@{name} is not a highlight scope of Helix");
    }
    // The locals query's definitions carry the highlight their uses get.
    let locals = Query::new(&language(), LOCALS_QUERY).unwrap();
    for name in locals.capture_names() {
        let ok = ["local.scope", "local.reference"].contains(name)
            || name.strip_prefix("local.definition.").is_some_and(|h| HELIX_SCOPES.contains(&h));
        assert!(ok, "@{name} is not a locals capture with a Helix scope");
    }
}

/// `(file name, text)` of every `.ccl` file of the repository that ccl's parser accepts.
fn valid_files() -> Vec<(String, String)> {
    common::repository_files().into_iter().filter(|f| f.valid).map(|f| (f.name, f.text)).collect()
}
