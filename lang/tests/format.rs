//! Formatter properties: idempotence, meaning and comments preserved, over every `.ccl` file of
//! the repository and over generated programs with comments and blank lines sprinkled in.

use ccl_lang::format::{FormatOptions, WIDTH, format_source, format_source_with, format_stmts};
use ccl_lang::source::FileId;
use ccl_lang::syntax::lexer::{Token, tokenize};
use ccl_lang::syntax::parse_file;
use std::path::{Path, PathBuf};

mod common;

/// The statements of `text` with spans erased, as comparable text.
fn shape(text: &str) -> Result<String, String> {
    let stmts = parse_file(FileId(0), text).map_err(|d| d.message)?;
    Ok(strip_spans(&format!("{stmts:?}")))
}

/// Removes the `Debug` form of spans (`FILE@START..END`).
fn strip_spans(s: &str) -> String {
    let mut out = String::new();
    for word in s.split_inclusive([' ', ',', '(', ')', '{', '}', '[', ']']) {
        let (body, sep) = match word.char_indices().last() {
            Some((i, c)) if " ,(){}[]".contains(c) => (&word[..i], &word[i..]),
            _ => (word, ""),
        };
        let is_span = body.split_once('@').is_some_and(|(f, r)| {
            !f.is_empty()
                && f.bytes().all(|b| b.is_ascii_digit())
                && r.split_once("..").is_some_and(|(a, b)| {
                    !a.is_empty() && !b.is_empty() && a.bytes().chain(b.bytes()).all(|c| c.is_ascii_digit())
                })
        });
        if !is_span {
            out.push_str(body);
        }
        out.push_str(sep);
    }
    out
}

fn comments(text: &str) -> Vec<String> {
    tokenize(text)
        .into_iter()
        .filter(|t| t.token.is_some_and(Token::is_comment))
        .map(|t| text[t.range].trim_end().to_string())
        .collect()
}

/// Checks every property on one input that parses; returns the formatted text.
fn check_properties(name: &str, text: &str) -> Result<String, String> {
    check_properties_with(name, text, FormatOptions::default(), false)
}

/// The same, with layout options; `tidy` also asks for no trailing white space and no runs of
/// blank lines (which comments and strings of real files may have inside them).
fn check_properties_with(name: &str, text: &str, opts: FormatOptions, tidy: bool) -> Result<String, String> {
    let format_source = |t: &str| format_source_with(t, opts);
    let before = shape(text).map_err(|m| format!("{name}: does not parse: {m}"))?;
    let out = format_source(text).map_err(|d| format!("{name}: {}", d.message))?;
    let after = shape(&out).map_err(|m| format!("{name}: formatted text does not parse: {m}\n{out}"))?;
    if after != before {
        return Err(format!("{name}: formatting changed the meaning:\n--- input\n{text}\n--- output\n{out}"));
    }
    let again = format_source(&out).map_err(|d| format!("{name}: second run: {}", d.message))?;
    if again != out {
        return Err(format!("{name}: not idempotent:\n--- first\n{out}\n--- second\n{again}"));
    }
    // Every comment of the input appears in the output, in order.
    let mut rest = out.as_str();
    for c in comments(text) {
        match rest.find(&c) {
            Some(i) => rest = &rest[i + c.len()..],
            None => {
                return Err(format!("{name}: comment {c:?} lost or out of order:\n{out}"));
            }
        }
    }
    if tidy && (out.lines().any(|l| l.ends_with(' ') || l.ends_with('\t')) || out.contains("\n\n\n")) {
        return Err(format!("{name}: trailing white space or a run of blank lines:\n{out}"));
    }
    Ok(out)
}

/// True when a line of `ccl fmt`'s output is over the width although no single token of it
/// (a long comment or string) is what makes it so: the line without its longest token fits.
fn too_wide(line: &str) -> bool {
    let width = line.chars().count();
    if width <= WIDTH {
        return false;
    }
    let longest = tokenize(line).iter().map(|t| line[t.range.clone()].chars().count()).max().unwrap_or(0);
    width - longest > WIDTH
}

fn ccl_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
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

/// Also: no line of the output is over [`WIDTH`] columns unless a single token is longer.
#[test]
fn every_ccl_file_of_the_repository_formats_idempotently_and_keeps_its_meaning() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = Vec::new();
    for d in ["tests", "stdlib", "programs", "lang", "runtime", "editors", "docs"] {
        ccl_files(&root.join(d), &mut files);
    }
    assert!(files.iter().any(|f| f.ends_with("stdlib/standard.ccl")), "no .ccl files found under {}", root.display());
    let mut failures = Vec::new();
    let mut checked = 0;
    for f in &files {
        let Ok(text) = std::fs::read_to_string(f) else {
            continue;
        };
        // Fixtures kept as written still exercise the formatter here.
        let text: String = if ccl_lang::format::formatting_off(&text) {
            text.lines().filter(|l| l.trim() != ccl_lang::format::OFF_DIRECTIVE).map(|l| format!("{l}\n")).collect()
        } else {
            text
        };
        if parse_file(FileId(0), &text).is_err() {
            continue; // syntax-error fixtures: the formatter refuses them, which is tested elsewhere
        }
        checked += 1;
        match check_properties(&f.display().to_string(), &text) {
            Ok(out) => {
                if let Some(l) = out.lines().find(|l| too_wide(l)) {
                    failures.push(format!("{}: a line over {WIDTH} columns: {l}", f.display()));
                }
            }
            Err(e) => failures.push(e),
        }
    }
    assert!(checked > 0);
    assert!(failures.is_empty(), "{} of {checked} files failed:\n{}", failures.len(), failures.join("\n\n"));
}

/// The repository keeps every `.ccl` file in the canonical layout (`ccl fmt` over
/// `git ls-files '*.ccl'` fixes a failure); fixtures whose point is their surface syntax carry
/// a `// fmt: off` line.
#[test]
fn every_ccl_file_of_the_repository_is_formatted() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = Vec::new();
    for d in ["tests", "stdlib", "programs", "lang", "runtime", "editors", "docs", "scripts", "benches"] {
        ccl_files(&root.join(d), &mut files);
    }
    let unformatted: Vec<String> = files
        .iter()
        .filter(|f| {
            let text = std::fs::read_to_string(f).unwrap_or_default();
            !ccl_lang::format::is_formatted(&text).unwrap_or(false)
        })
        .map(|f| f.display().to_string())
        .collect();
    assert!(unformatted.is_empty(), "not formatted (run `ccl fmt FILE...`):\n{}", unformatted.join("\n"));
}

#[test]
fn a_file_with_a_syntax_error_is_refused() {
    let e = format_source("program p() := { x := ; }").unwrap_err();
    assert!(e.message.contains("syntax error"), "{}", e.message);
}

/// A comment just inside the parentheses of a one-argument call written with a space, `g (0)`,
/// when the application around it is broken: it goes after the argument. At the end of `g`'s
/// line it would come between `g` and `(`, and the next run would read the call `g(0)` and lay
/// it out differently (a case the property test below found).
#[test]
fn a_comment_inside_a_call_written_with_a_space_stays_after_its_argument() {
    let messy = concat!(
        " /* c0 */ g\n\n\n( /* c2 */ 0 /* c3 */ )  /* c4 */ let  /* c5 */ y  /* c6 */ :=  /* c7 */ 0  /* c8 */ ",
        "in  /* c9 */ 0  /* c10 */ end /* c11 */ ;\n",
    );
    let want = concat!(
        "/* c0 */\n",
        "g\n",
        "    (0) /* c2 */ /* c3 */ /* c4 */\n",
        "    let /* c5 */\n",
        "        y := 0 /* c6 */ /* c7 */ /* c8 */\n",
        "    in /* c9 */\n",
        "        0 /* c10 */\n",
        "    end; /* c11 */\n",
    );
    // Parses to the same statements, formats idempotently, keeps the comments in order.
    let out = check_properties_with("spaced call", messy, FormatOptions { width: 100 }, true)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(out, want);
    let kept: Vec<String> = [0, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11].iter().map(|i| format!("/* c{i} */")).collect();
    assert_eq!(comments(messy), kept);
    assert_eq!(comments(&out), kept);
    // The same with the comment before the call and a line comment inside the parentheses.
    let out = check_properties("spaced call", "x := /* c0 */ g ( // c1\n 0) let y := 0 in /* c2 */ y end;")
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(out, "x := g\n    (0) /* c0 */ // c1\n    let y := 0 in /* c2 */\n        y\n    end;\n");
}

/// A comment inside the parentheses around a list, record, call, `let` or `if`, after it, is
/// not between its parts: it does not break it, whether or not the parentheses are printed.
#[test]
fn a_comment_after_a_parenthesised_construct_does_not_break_it() {
    let out = check_properties("parenthesised", "fun f x . g(x) (if x then 1 else 2 end // after\n);")
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(out, "fun f x . g(x) if x then 1 else 2 end; // after\n");
    let out = check_properties("parenthesised", "x := ({1, 2} /* c */) + ([a := 1] /* d */).a + (g(1, 2) /* e */);");
    assert_eq!(
        out.unwrap_or_else(|e| panic!("{e}")),
        "x := { 1, 2 } + [ a := 1 ].a + g(1, 2); /* c */ /* d */ /* e */\n"
    );
    let out =
        check_properties("parenthesised", "x := f (let y := 1 in y end /* c */) 2;").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(out, "x := f (let y := 1 in y end) 2; /* c */\n");
}

mod generated {
    use super::*;
    use crate::common::programs::{sprinkle, stmt};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]
        #[test]
        fn generated_programs_with_comments_format_well(
            stmts in prop::collection::vec(stmt(), 0..5),
            noise in prop::collection::vec(any::<u8>(), 0..400),
            width in prop::sample::select(vec![100usize, 40, 10]),
        ) {
            let text = format_stmts(&stmts);
            let parsed = parse_file(FileId(0), &text).map_err(|d| TestCaseError::fail(format!("{text}\n{}", d.message)))?;
            prop_assert_eq!(strip_spans(&format!("{parsed:?}")), strip_spans(&format!("{stmts:?}")), "{}", text);
            prop_assert_eq!(format_source(&text).map_err(|d| TestCaseError::fail(d.message))?, text.clone());
            let messy = sprinkle(&text, &noise);
            check_properties_with("generated", &messy, FormatOptions { width }, true).map_err(|e| TestCaseError::fail(format!("{e}\n--- messy input\n{messy}")))?;
        }
    }
}
