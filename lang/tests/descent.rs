//! The fast parser against the pest parser (the reference). On every input: when pest accepts,
//! the fast parser builds the same tree, spans included, or gives up; when pest rejects, it
//! gives up; and the public `parse_file`/`parse_expr` return exactly pest's answer. Inputs: every
//! `.ccl` file of the repository (where the fast parser must not give up at all), hand-picked
//! corners of the grammar, generated expressions and programs, token soup, seeded mutants of the
//! repository's files, and the benchmark's large generated file.

mod common;

use ccl_lang::ast::{Expr, Stmt};
use ccl_lang::source::FileId;
use ccl_lang::syntax::lexer::tokenize;
use ccl_lang::syntax::{parse_expr, parse_expr_fast, parse_expr_pest, parse_file, parse_file_fast, parse_file_pest};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

/// What happened to one input.
#[derive(Debug, PartialEq)]
enum Outcome {
    /// Pest accepted and the fast parser built the same tree.
    Same,
    /// Pest accepted and the fast parser gave up (allowed, but slow).
    GaveUp,
    /// Pest rejected and the fast parser gave up.
    Rejected,
}

/// Compares the two parsers on a file; `Err` describes a disagreement.
fn compare_file(text: &str, debug_too: bool) -> Result<Outcome, String> {
    let pest = parse_file_pest(FileId(0), text);
    let fast = parse_file_fast(FileId(0), text);
    let public = parse_file(FileId(0), text);
    let outcome = match (&pest, fast) {
        (Ok(a), Some(b)) => same_trees(a, &b, debug_too).map(|()| Outcome::Same),
        (Ok(_), None) => Ok(Outcome::GaveUp),
        (Err(d), Some(_)) => Err(format!("the fast parser accepts what pest rejects: {}", d.message)),
        (Err(_), None) => Ok(Outcome::Rejected),
    }?;
    if public != pest {
        return Err("parse_file does not return pest's answer".into());
    }
    Ok(outcome)
}

/// Compares the two parsers on an expression.
fn compare_expr(text: &str) -> Result<Outcome, String> {
    let pest = parse_expr_pest(FileId(0), text);
    let fast = parse_expr_fast(FileId(0), text);
    let public = parse_expr(FileId(0), text);
    let outcome = match (&pest, fast) {
        (Ok(a), Some(b)) => {
            same_trees::<Expr>(std::slice::from_ref(a), std::slice::from_ref(&b), true).map(|()| Outcome::Same)
        }
        (Ok(_), None) => Ok(Outcome::GaveUp),
        (Err(d), Some(_)) => Err(format!("the fast parser accepts what pest rejects: {}", d.message)),
        (Err(_), None) => Ok(Outcome::Rejected),
    }?;
    if public != pest {
        return Err("parse_expr does not return pest's answer".into());
    }
    Ok(outcome)
}

/// `PartialEq`, and optionally `Debug` too (which tells `-0.0` from `0.0`); trees carry spans.
fn same_trees<T: PartialEq + std::fmt::Debug>(a: &[T], b: &[T], debug_too: bool) -> Result<(), String> {
    if a != b {
        let (da, db) = (format!("{a:#?}"), format!("{b:#?}"));
        let line = da.lines().zip(db.lines()).position(|(x, y)| x != y).unwrap_or(0);
        let window = |s: &str| s.lines().skip(line.saturating_sub(8)).take(16).collect::<Vec<_>>().join("\n");
        return Err(format!("different trees:\n--- pest\n{}\n--- fast\n{}", window(&da), window(&db)));
    }
    if debug_too && format!("{a:?}") != format!("{b:?}") {
        return Err("trees equal but printed differently".into());
    }
    Ok(())
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every `.ccl` file under `dir`, sorted, skipping build output and hidden directories.
fn ccl_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if p.is_dir() {
            if !name.starts_with('.') && !name.starts_with("target") && name != "node_modules" {
                ccl_files(&p, out);
            }
        } else if name.ends_with(".ccl") {
            out.push(p);
        }
    }
}

fn repository_sources() -> Vec<(PathBuf, String)> {
    let mut files = Vec::new();
    ccl_files(&root(), &mut files);
    files.into_iter().filter_map(|f| std::fs::read_to_string(&f).ok().map(|t| (f, t))).collect()
}

#[test]
fn every_ccl_file_of_the_repository_parses_the_same_and_none_falls_back_needlessly() {
    let sources = repository_sources();
    assert!(
        sources.iter().any(|(f, _)| f.ends_with("stdlib/standard.ccl")),
        "no .ccl files under {}",
        root().display()
    );
    let (mut same, mut rejected, mut failures) = (0, 0, Vec::new());
    for (f, text) in &sources {
        match compare_file(text, true) {
            Ok(Outcome::Same) => same += 1,
            Ok(Outcome::Rejected) => rejected += 1,
            Ok(Outcome::GaveUp) => failures.push(format!("{}: the fast parser gave up on a valid file", f.display())),
            Err(e) => failures.push(format!("{}: {e}", f.display())),
        }
    }
    assert!(failures.is_empty(), "{} of {} files:\n{}", failures.len(), sources.len(), failures.join("\n\n"));
    eprintln!("{} files: {same} parsed the same, {rejected} refused by both", sources.len());
    assert!(same > 100 && rejected > 10, "{same} parsed, {rejected} rejected: the test reads the wrong files?");
}

/// Corners of the grammar where pest's character-level rules and logos's tokens could part.
#[test]
fn corners_of_the_grammar() {
    let files = [
        // Keywords and the names they prefix.
        "letter := 1; iffy := letter; endx := iffy; in_x := 1; includex := 2",
        // Field access, application of reals, index against record arguments.
        "x.y; x.5; x .5; x. y; 1.x; 1.5.5; .5.x; f [x := 1]; f []; L[0][1]; f [ a := 1, b := 2 ][0]",
        "x . 5",
        "L[x := 1]",
        "f [x]",
        // Reals and integers.
        "a := 1.5e3; b := 1.5E-3; c := .5; d := 1e3; e := 1.5e; f := 00012; g := 1e999",
        "n := 9223372036854775807",
        "n := 9223372036854775808",
        // Prefix operators, `'` (logos reads `'x` as one token), `!` against `!=`.
        "'x + y; 'head L; ' x; ''x; !a != b; ! a; - -1; a - -b; f -1; head tail L",
        "'lambda x . x",
        "!= a",
        "2 ^ -1",
        "a * - b",
        "1 + lambda x . x",
        // Lambdas: `\\x.5` is `\\x . 5` for pest but `\\x` `.5` for logos.
        "f := \\x . \\y . x = y; g := lambda x.x; h := \\x.y",
        "f := \\x.5",
        "fun f x.5",
        "fun f x y . x + y; fun g x . g x",
        "fun f . 1",
        // Strings and comments.
        "s := \"a\\tb\\\"c\\\\d\\qe\" // c\n/* b */ t := \"x//y\" /* */",
        "a//b\n+ c; d /* x */ - e; f /**/ g",
        "s := \"line\\\ncontinued\"",
        // Includes: the name runs to white space; only spaces, tabs and newlines may precede it.
        "include standard\ninclude ../lib/x-y.ccl include a;b\nx := 1",
        "include standard;",
        "include",
        "include ",
        "include/*c*/ x",
        "include//c\nx",
        "include\tx\r\ny := 2",
        "include\u{3000}x",
        "x := include y",
        // Sharing groups (ours): one member (the span keeps what follows), several, errors.
        "sharing g := a; sharing h := g, b /* c */ ; program p() := {} + {} sharing h",
        "sharing g := a /* c */",
        "sharing g :=",
        "sharing := a",
        "sharing g a, b",
        "sharing g := a, b program p() := {}",
        // Separators.
        ";;x := 1;; y := 2;",
        "x := 1 y := 2",
        "x := 1 := 2",
        // Assignment targets.
        "a[1].x := 2; (a).b := 3; (a.b)[0] := 1",
        "f x := 1",
        "1 := 2",
        // Records, lists, lets, ifs.
        "r := [ a := 1, b := [ c := {} ] ]; l := { 1, { 2 }, {} }; e := []",
        "r := [ a := 1, a := 2 ]",
        "l := { 1, }",
        "x := let a := 1, b := a in a + b end; y := if a then b else c end",
        "x := let a := 1 in a",
        // Externals and types.
        "external int f(int, real list, string -> int) \"m\" \"s\"",
        "external 'a list f('a, 'int, (int -> int) list, ...) \"m\" \"s\\n\"",
        "external [ a := int, b := [ ... ] ] f([ a := int, ... ], [], unit, bool) \"m\" \"s\"",
        "external (int) list f(((int)), (int -> int) -> (real)) \"m\" \"s\"",
        "external int f(..., int) \"m\" \"s\"",
        "external int f(...) \"m\" \"s\"",
        "external ' a f() \"m\" \"s\"",
        "external int f(int,) \"m\" \"s\"",
        "external list f() \"m\" \"s\"",
        // Programs.
        "program p(a) := { x := a; needs y; x < 10 : { x := x + 1, print(x) } ; };",
        "program main() := p(1) + p(2) sharing y + { y := 0; } sharing y;",
        "program c() := compose i in range 9 : p(i) sharing y",
        "program c() := compose i in range 9 : p(i) sharing + q() sharing",
        "program c() := (compose i in L : p(i)) + ((q()) + r(1, 2) sharing a, b)",
        "program p() := { x := 1 }; program q() := { g : { a := 1; b := 2; } }; program r() := {}",
        "program p() := { g : { a := 1,, } }",
        "program p() := { g : { } }",
        "program p() := { x; y := 1; z }",
        "program p() := { x y := 1 }",
        "program p() := { needs ; }",
        "program p() := p() + compose i in L : q(i)",
        "program p(a,) := {}",
        "program p() := { x :={ 1 } }",
        "program p() := { g : = { } }",
        // Calls.
        "f(x) y; f (x); f(); f(x, y)(z); g f(x); f (x := 1)",
        "f(x, )",
        // Bits that must be refused.
        "x := 1 ->",
        "x := a ! b",
        "x := ...",
        "x := a...b",
        "x := (",
        "x := $",
        "x := \"open",
        "/* open",
        "x := 1; fun",
    ];
    let mut failures = Vec::new();
    let mut outcomes = Vec::new();
    for src in files {
        match compare_file(src, true) {
            Ok(o) => outcomes.push((src, o)),
            Err(e) => failures.push(format!("{src:?}: {e}")),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    // Only the forms documented as handed to pest may fall back.
    let gave_up: Vec<_> = outcomes.iter().filter(|(_, o)| *o == Outcome::GaveUp).map(|(s, _)| *s).collect();
    assert_eq!(gave_up, vec!["f := \\x.5", "fun f x.5"], "unexpected fallbacks");
    for src in
        ["x", "'x", "- 2 ^ 2", "f [ x := 1 ]", "\\x . x", "\"a\" <> \"b\" = \"ab\"", "((1))", "(1 + 1) ^ 5 + 7 % 3"]
    {
        assert_eq!(compare_expr(src), Ok(Outcome::Same), "{src}");
    }
    for src in ["", "x;", "x := 1", "2 ^ -1", "(x", "x y)", "x // c", " x /* c */ "] {
        assert!(compare_expr(src).is_ok(), "{src}");
    }
}

#[test]
fn nesting_at_the_limit_and_past_the_fast_parser_depth() {
    let deep = format!("x := {}1{}", "(".repeat(200), ")".repeat(200));
    assert_eq!(compare_file(&deep, true), Ok(Outcome::Same));
    let too_deep = format!("x := {}1{}", "(".repeat(201), ")".repeat(201));
    assert_eq!(compare_file(&too_deep, true), Ok(Outcome::Rejected));
    // Nesting without brackets goes past the fast parser's depth: pest decides.
    let lets = format!("x := {} 1 {}", "let a := 1 in ".repeat(300), "end ".repeat(300));
    assert!(compare_file(&lets, true).is_ok());
}

/// A small seeded generator (SplitMix64), so that the mutants are the same on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Token texts inserted by the mutants (every kind of token, and some pairs).
const FRAGMENTS: &[&str] = &[
    "(",
    ")",
    "{",
    "}",
    "[",
    "]",
    ":=",
    ":",
    ";",
    ",",
    ".",
    "...",
    "'",
    "'a",
    "\\",
    "->",
    "lambda",
    "let",
    "in",
    "if",
    "then",
    "else",
    "end",
    "program",
    "fun",
    "external",
    "include",
    "sharing",
    "compose",
    "needs",
    "head",
    "tail",
    "int",
    "list",
    "true",
    "+",
    "-",
    "*",
    "/",
    "%",
    "^",
    "@",
    "#",
    "<<",
    "<>",
    "=",
    "!=",
    "<",
    ">=",
    "&",
    "|",
    "!",
    "0",
    ".5",
    "1.5",
    "1e3",
    "x",
    "f",
    "\"s\"",
    "// c\n",
    "/* c */",
    " ",
    "\n",
    "x :=",
    "[ a := 1 ]",
    "{ }",
];

/// One token-level edit of `text`: delete, insert, duplicate or swap tokens.
fn mutate(text: &str, rng: &mut Rng) -> String {
    let toks = tokenize(text);
    if toks.is_empty() {
        return FRAGMENTS[rng.below(FRAGMENTS.len())].to_string();
    }
    let i = rng.below(toks.len());
    let r = toks[i].range.clone();
    match rng.below(4) {
        0 => format!("{}{}", &text[..r.start], &text[r.end..]),
        1 => {
            let frag = FRAGMENTS[rng.below(FRAGMENTS.len())];
            let at = if rng.below(2) == 0 { r.start } else { r.end };
            format!("{}{frag}{}", &text[..at], &text[at..])
        }
        2 => format!("{}{}{}", &text[..r.end], &text[r.clone()], &text[r.end..]),
        _ => {
            let j = (i + 1 + rng.below(3)).min(toks.len() - 1);
            if j == i {
                return text[..r.start].to_string();
            }
            let s = toks[j].range.clone();
            format!("{}{}{}{}{}", &text[..r.start], &text[s.clone()], &text[r.end..s.start], &text[r], &text[s.end..])
        }
    }
}

#[test]
fn seeded_mutants_of_the_repository_files_parse_the_same_or_fall_back() {
    let cases: usize = std::env::var("CCL_DESCENT_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(3000);
    let seed: u64 = std::env::var("CCL_DESCENT_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(0x5eed);
    // Small files keep the debug-mode run short; the large ones are covered unmutated above.
    let sources: Vec<_> = repository_sources().into_iter().filter(|(_, t)| t.len() < 6000).collect();
    assert!(!sources.is_empty());
    let mut rng = Rng(seed);
    let mut counts = [0usize; 3];
    for case in 0..cases {
        let (f, text) = &sources[rng.below(sources.len())];
        let mut m = text.clone();
        for _ in 0..1 + rng.below(3) {
            m = mutate(&m, &mut rng);
        }
        match compare_file(&m, false) {
            Ok(o) => counts[o as usize] += 1,
            Err(e) => panic!("seed {seed}, case {case}, mutant of {}: {e}\n--- mutant\n{m}", f.display()),
        }
    }
    // Both kinds of mutant occur: the test reaches the accepting and the refusing paths.
    let [same, gave_up, rejected] = counts;
    eprintln!("{cases} mutants: {same} parsed the same, {gave_up} handed to pest although valid, {rejected} refused");
    assert!(same > cases / 20 && rejected > cases / 20, "{counts:?}");
}

#[test]
fn the_large_generated_benchmark_file_parses_the_same() {
    let lines: usize = std::env::var("CCL_DESCENT_BIG_LINES").ok().and_then(|s| s.parse().ok()).unwrap_or(20000);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("descent-big-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let gen_script = root().join("scripts/bench/parse/gen.py");
    let status = std::process::Command::new("python3").arg(&gen_script).arg(&dir).arg(lines.to_string()).status();
    let text = match status {
        Ok(s) if s.success() => std::fs::read_to_string(dir.join("big.ccl")).unwrap(),
        other => {
            assert!(std::env::var("CCL_CI").is_err(), "python3 {} failed: {other:?}", gen_script.display());
            eprintln!("skipped: python3 is needed to run {}", gen_script.display());
            return;
        }
    };
    let _ = std::fs::remove_dir_all(&dir);
    assert!(text.lines().count() >= lines);
    assert_eq!(compare_file(&text, false), Ok(Outcome::Same));
}

/// Statements and expressions as a tree, for the generated cases.
fn file_of(stmts: &[Stmt]) -> String {
    ccl_lang::format::format_stmts(stmts)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1500))]

    #[test]
    fn generated_expressions_parse_the_same(e in common::exprs::expr()) {
        let text = ccl_lang::pretty::expr_to_string(&e);
        prop_assert_eq!(compare_expr(&text).map_err(|m| TestCaseError::fail(format!("{text}: {m}")))?, Outcome::Same);
        let stmt = format!("x := {text}");
        prop_assert_eq!(compare_file(&stmt, true).map_err(|m| TestCaseError::fail(format!("{stmt}: {m}")))?, Outcome::Same);
    }

    #[test]
    fn generated_programs_with_comments_parse_the_same(
        stmts in prop::collection::vec(common::programs::stmt(), 0..5),
        noise in prop::collection::vec(any::<u8>(), 0..400),
    ) {
        let text = common::programs::sprinkle(&file_of(&stmts), &noise);
        let o = compare_file(&text, true).map_err(|m| TestCaseError::fail(format!("{text}\n{m}")))?;
        // Generated externals may put `...` before other parameters: pest's builder refuses them.
        prop_assert_ne!(o, Outcome::GaveUp, "{}", text);
    }

    #[test]
    fn token_soup_parses_the_same_or_is_refused_by_both(
        frags in prop::collection::vec((0..FRAGMENTS.len(), prop::sample::select(vec!["", " ", "\n", " /* */ "])), 0..24),
    ) {
        let text: String = frags.iter().map(|(i, sep)| format!("{}{sep}", FRAGMENTS[*i])).collect();
        compare_file(&text, true).map_err(|m| TestCaseError::fail(format!("{text:?}: {m}")))?;
        compare_expr(&text).map_err(|m| TestCaseError::fail(format!("{text:?} (expression): {m}")))?;
    }
}
