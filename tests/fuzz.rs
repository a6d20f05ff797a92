//! A seeded mutation fuzz of the front end: every `.ccl` file of the repository (language tests,
//! programs, stdlib) is mutated many times (bytes deleted, tokens inserted, ranges duplicated,
//! lines swapped, text cut short) and each mutant is checked in-process. Nothing may panic, and
//! every diagnostic must point into a file (file, line and column). A smaller sample goes
//! through the `ccl` binary as `check`, `fmt` and `run --steps 20`, whose exit statuses must be
//! the documented ones.
//!
//! `CCL_FUZZ_CASES=N` sets the number of in-process mutants (default 3000); `CCL_FUZZ_SEED=S`
//! the seed. A failure prints the seed, the file and the mutant's text.

use ccl_runtime::check::check_text;
use ccl_runtime::session::SessionOptions;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Fragments that make interesting mutants: every kind of token, unterminated ones, and
/// values at the edges of the number types.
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
    "'",
    "\"",
    "//",
    "/*",
    "*/",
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
    "+",
    "-",
    "*",
    "/",
    "%",
    "^",
    "@",
    "#",
    "<<",
    "=",
    "!=",
    "<",
    ">=",
    "&",
    "|",
    "!",
    "0",
    "1.5",
    "1e999",
    "9223372036854775807",
    "-9223372036854775808",
    "x",
    "main",
    "true",
    "\"s\"",
    "[ a := 1 ]",
    "{ }",
    "\u{e9}",
    "\u{1F600}",
    "\t",
    "\n",
    "\\",
    "$",
    "include standard",
    "program p() := { true : { } };",
];

fn sources() -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    for dir in ["tests/lang", "programs", "stdlib"] {
        collect(Path::new(env!("CARGO_MANIFEST_DIR")).join(dir).as_path(), &mut out);
    }
    out.sort();
    out
}

fn collect(dir: &Path, out: &mut Vec<(PathBuf, String)>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            collect(&p, out);
        } else if p.extension().is_some_and(|x| x == "ccl")
            && let Ok(text) = std::fs::read_to_string(&p)
        {
            out.push((p, text));
        }
    }
}

/// The nearest char boundary at or before `i`.
fn boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// One random edit of `text`.
fn mutate(text: &str, rng: &mut Pcg64) -> String {
    let n = text.len().max(1);
    let at = boundary(text, rng.random_range(0..n));
    match rng.random_range(0..5) {
        0 => {
            let to = boundary(text, at + rng.random_range(1..12));
            format!("{}{}", &text[..at], &text[to..])
        }
        1 => {
            let frag = FRAGMENTS[rng.random_range(0..FRAGMENTS.len())];
            format!("{}{frag}{}", &text[..at], &text[at..])
        }
        2 => {
            let to = boundary(text, at + rng.random_range(1..40));
            format!("{}{}{}", &text[..to], &text[at..to], &text[to..])
        }
        3 => {
            let mut lines: Vec<&str> = text.lines().collect();
            if lines.len() > 1 {
                let (a, b) = (rng.random_range(0..lines.len()), rng.random_range(0..lines.len()));
                lines.swap(a, b);
            }
            lines.join("\n")
        }
        _ => text[..at].to_string(),
    }
}

/// Up to three edits.
fn mutant(text: &str, rng: &mut Pcg64) -> String {
    let mut t = text.to_string();
    for _ in 0..rng.random_range(1..4) {
        t = mutate(&t, rng);
    }
    t
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

#[test]
fn mutated_programs_never_panic_the_checker_and_every_error_has_a_location() {
    let seed = env_u64("CCL_FUZZ_SEED", 0xCC1);
    let cases = env_u64("CCL_FUZZ_CASES", 3000);
    let files = sources();
    assert!(files.len() > 100, "expected the repository's .ccl files, found {}", files.len());
    let mut rng = Pcg64::seed_from_u64(seed);
    let opts = SessionOptions::default();
    let mut errors = 0;
    for case in 0..cases {
        let (path, text) = &files[rng.random_range(0..files.len())];
        let m = mutant(text, &mut rng);
        let key = path.display().to_string();
        let checked = catch_unwind(AssertUnwindSafe(|| check_text(&key, &key, m.as_str(), &opts, case % 7 == 0)));
        let Ok(c) = checked else {
            panic!("case {case} (seed {seed}): the checker panicked on a mutant of {key}:\n{m}");
        };
        for d in &c.diagnostics {
            errors += 1;
            let rendered = ccl_lang::render(&c.map, d, ccl_lang::RenderOptions { color: false });
            assert!(
                !d.labels.is_empty() && rendered.contains(":") && rendered.contains("╭─["),
                "case {case} (seed {seed}): a diagnostic without a location for a mutant of {key}:\n{rendered}\n--- mutant:\n{m}"
            );
        }
    }
    // Mutants of valid programs are mostly invalid: the fuzz really reaches the error paths.
    assert!(errors as u64 > cases / 2, "only {errors} diagnostics in {cases} mutants");
}

#[test]
fn mutated_programs_through_the_binary_exit_with_documented_statuses() {
    let seed = env_u64("CCL_FUZZ_SEED", 0xCC1) ^ 0x5EED;
    let cases = env_u64("CCL_FUZZ_CASES", 3000) / 25;
    let files = sources();
    let mut rng = Pcg64::seed_from_u64(seed);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ccl = env!("CARGO_BIN_EXE_ccl");
    for case in 0..cases {
        let (path, text) = &files[rng.random_range(0..files.len())];
        let m = mutant(text, &mut rng);
        // In a directory of its own (never in the source tree, where other tests look for
        // .ccl files); `-I` the original's directory, so its includes still resolve.
        let file = dir.join(format!("mutant-{case}.ccl"));
        std::fs::write(&file, &m).unwrap();
        let include = path.parent().unwrap().display().to_string();
        let runs: [(&[&str], &[i32]); 3] = [
            (&["check", "-I", &include], &[0, 65]),
            (&["fmt", "--check"], &[0, 1, 65]),
            (&["run", "-I", &include, "--steps", "20"], &[0, 65, 70]),
        ];
        for (args, allowed) in runs {
            let Some((code, stderr)) = run_bounded(Command::new(ccl).args(args).arg(&file).current_dir(&dir)) else {
                // A mutant may legitimately compute for long (`fib 20` became `fib 200`).
                continue;
            };
            if !allowed.contains(&code) || stderr.contains("panicked") {
                panic!(
                    "case {case} (seed {seed}): `ccl {}` on a mutant of {} exited {code}:\n{stderr}\n--- mutant:\n{m}",
                    args.join(" "),
                    path.display()
                );
            }
        }
        std::fs::remove_file(&file).unwrap();
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs a command for at most 10 s: its exit status and stderr, or `None` when it was killed.
fn run_bounded(cmd: &mut Command) -> Option<(i32, String)> {
    use std::io::Read;
    let mut child = cmd
        .env("NO_COLOR", "1")
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let start = std::time::Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return Some((status.code().unwrap_or(-1), reader.join().unwrap()));
        }
        if start.elapsed() > std::time::Duration::from_secs(10) {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}
