//! Golden-output program tests: `ccl test`, and the same mechanism behind the project's own
//! language tests (`tests/golden.rs`).
//!
//! A test is one `.ccl` file with its expectations inside it (or in a sibling `NAME.out`):
//!
//! ```text
//! print(1 + 1, "\n");   // expect: 2
//! // error: division by zero      (a line of the rendered diagnostic contains this text)
//! // exit: 70                     (the exit status; default 0, or non-zero with // error:)
//! // args: a b                    (ARGV after the file)
//! // steps: 10                    (stop after 10 steps; without it, 100000 steps is a failure)
//! // scheduler: random-epoch      (and // seed: N)
//! ```
//!
//! Files with no expectation at all (libraries meant to be included) are not tests.

use crate::cli::{SchedulerArg, TestArgs};
use crate::run_cmd::{RunSpec, execute};
use std::cell::RefCell;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Steps a test may take when it does not say `// steps:`.
pub const DEFAULT_STEP_LIMIT: u64 = 100_000;

/// The expectations of one test file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Expectations {
    /// Expected stdout lines.
    pub stdout: Vec<String>,
    /// True when they come from a sibling `.out` file.
    pub from_out_file: bool,
    /// Texts that must each appear in some line of the rendered diagnostic.
    pub errors: Vec<String>,
    /// Expected exit status.
    pub exit: Option<i32>,
    /// Program arguments.
    pub args: Vec<String>,
    /// Step limit.
    pub steps: Option<u64>,
    /// Scheduler.
    pub scheduler: SchedulerArg,
    /// Seed.
    pub seed: u64,
    /// Whether the file declares any expectation.
    pub is_test: bool,
}

/// Reads the directives of a test file.
pub fn parse_expectations(path: &Path, text: &str) -> Result<Expectations, String> {
    let mut e = Expectations::default();
    for (n, line) in text.lines().enumerate() {
        let Some(pos) = line.find("//") else { continue };
        let comment = line[pos + 2..].trim_start();
        let Some((key, rest)) = comment.split_once(':') else { continue };
        let value = rest.strip_prefix(' ').unwrap_or(rest);
        let bad = |what: &str| format!("{}:{}: bad {what} directive: {value:?}", path.display(), n + 1);
        match key {
            "expect" => {
                e.stdout.push(value.trim_end().to_string());
                e.is_test = true;
            }
            "error" => {
                e.errors.push(value.trim().to_string());
                e.is_test = true;
            }
            "exit" => {
                e.exit = Some(value.trim().parse().map_err(|_| bad("exit"))?);
                e.is_test = true;
            }
            "args" => e.args = value.split_whitespace().map(str::to_string).collect(),
            "steps" => e.steps = Some(value.trim().parse().map_err(|_| bad("steps"))?),
            "seed" => e.seed = value.trim().parse().map_err(|_| bad("seed"))?,
            "scheduler" => {
                e.scheduler = match value.trim() {
                    "ordered" => SchedulerArg::Ordered,
                    "random-epoch" => SchedulerArg::RandomEpoch,
                    _ => return Err(bad("scheduler")),
                }
            }
            _ => {}
        }
    }
    let out = path.with_extension("out");
    if out.is_file() {
        let text = std::fs::read_to_string(&out).map_err(|err| format!("cannot read {}: {err}", out.display()))?;
        if !e.stdout.is_empty() {
            return Err(format!("{}: has both // expect: lines and {}", path.display(), out.display()));
        }
        e.stdout = text.lines().map(str::to_string).collect();
        e.from_out_file = true;
        e.is_test = true;
    }
    Ok(e)
}

/// What running a test produced.
#[derive(Clone, Debug)]
pub struct Actual {
    /// Stdout.
    pub stdout: String,
    /// Rendered diagnostic (no colour).
    pub error: Option<String>,
    /// Its message line.
    pub message: Option<String>,
    /// Exit status.
    pub status: i32,
    /// The run reached its step limit.
    pub hit_step_limit: bool,
}

#[derive(Clone, Default)]
struct SharedBuf(Rc<RefCell<Vec<u8>>>);

impl Write for SharedBuf {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Runs one test file in-process (call on a thread with a large stack).
pub fn run_test_file(path: &Path, include: &[PathBuf], exp: &Expectations) -> Actual {
    let buf = SharedBuf::default();
    let out: Box<dyn Write> = Box::new(buf.clone());
    let spec = RunSpec {
        file: path.to_path_buf(),
        args: exp.args.clone(),
        steps: Some(exp.steps.unwrap_or(DEFAULT_STEP_LIMIT)),
        scheduler: exp.scheduler,
        seed: exp.seed,
        include: include.to_vec(),
        max_depth: 20_000,
        max_memory: ccl_runtime::machine::DEFAULT_MEMORY,
        max_step_time: None,
        max_step_calls: None,
        trace: false,
        bus: None,
        node: 0,
    };
    let r = execute(&spec, Rc::new(RefCell::new(out)), false, Arc::new(AtomicBool::new(false)));
    let stdout = String::from_utf8_lossy(&buf.0.borrow()).into_owned();
    Actual { stdout, error: r.error, message: r.message, status: r.status, hit_step_limit: r.hit_step_limit }
}

/// Compares; `Err` holds a readable report with a diff.
pub fn compare(exp: &Expectations, act: &Actual, hit_limit: bool) -> Result<(), String> {
    compare_with(exp, act, hit_limit, false)
}

/// A line diff of `want` against `got` with three lines of context, each line with its line
/// number in the expected (`-`, ` `) or the actual (`+`) output; coloured when `color`.
pub fn line_diff(want: &[&str], got: &[&str], color: bool) -> String {
    let mut want_text = want.join("\n");
    let mut got_text = got.join("\n");
    // Every line ends with a newline, so the last one is not a change of its own.
    if !want.is_empty() {
        want_text.push('\n');
    }
    if !got.is_empty() {
        got_text.push('\n');
    }
    let diff = similar::TextDiff::from_lines(&want_text, &got_text);
    let (red, green, dim, reset) =
        if color { ("\x1b[31m", "\x1b[32m", "\x1b[2m", "\x1b[0m") } else { ("", "", "", "") };
    let mut s = String::new();
    for (i, group) in diff.grouped_ops(3).iter().enumerate() {
        if i > 0 {
            s.push_str(&format!("{dim}   ...{reset}\n"));
        }
        for op in group {
            for ch in diff.iter_changes(op) {
                let line = ch.value().strip_suffix('\n').unwrap_or(ch.value());
                let (sign, n, c) = match ch.tag() {
                    similar::ChangeTag::Delete => ("-", ch.old_index(), red),
                    similar::ChangeTag::Insert => ("+", ch.new_index(), green),
                    similar::ChangeTag::Equal => (" ", ch.new_index(), ""),
                };
                let n = n.map_or(String::new(), |n| (n + 1).to_string());
                let r = if c.is_empty() { "" } else { reset };
                s.push_str(&format!("{c}{n:>4} {sign} {line}{r}\n"));
            }
        }
    }
    s
}

/// [`compare`], with the diff coloured when `color`.
pub fn compare_with(exp: &Expectations, act: &Actual, hit_limit: bool, color: bool) -> Result<(), String> {
    let mut problems = Vec::new();
    let actual_lines: Vec<&str> = act.stdout.lines().collect();
    let expected_lines: Vec<&str> = exp.stdout.iter().map(String::as_str).collect();
    if actual_lines != expected_lines {
        let mut s = String::from("stdout differs (- expected, + actual; line numbers of each):\n");
        s.push_str(&line_diff(&expected_lines, &actual_lines, color));
        problems.push(s);
    }
    let want_status = exp.exit.unwrap_or(if exp.errors.is_empty() { 0 } else { -1 });
    let status_ok = if want_status == -1 { act.status != 0 } else { act.status == want_status };
    if !status_ok {
        let want = if want_status == -1 { "non-zero".to_string() } else { want_status.to_string() };
        problems.push(format!("exit status {} (expected {want})", act.status));
    }
    let rendered = act.error.clone().unwrap_or_default();
    for e in &exp.errors {
        if !rendered.lines().any(|l| l.contains(e.as_str())) {
            problems.push(format!("no diagnostic line contains {e:?}"));
        }
    }
    if exp.errors.is_empty() && act.status != 0 && exp.exit.is_none() {
        problems.push(format!("unexpected error:\n{rendered}"));
    } else if !exp.errors.is_empty() && !problems.is_empty() && !rendered.is_empty() {
        problems.push(format!("the diagnostic was:\n{rendered}"));
    }
    if hit_limit && exp.steps.is_none() && act.status == 0 {
        problems.push(format!("did not stop within {DEFAULT_STEP_LIMIT} steps (add // steps: N if that is intended)"));
    }
    if problems.is_empty() { Ok(()) } else { Err(problems.join("\n")) }
}

/// Runs one test completely: read, run (on a big-stack thread), compare; bless if asked.
pub fn check_test(path: &Path, include: &[PathBuf], bless: bool) -> Result<TestOutcome, String> {
    check_test_with(path, include, bless, false)
}

/// [`check_test`], with a coloured report when `color`.
pub fn check_test_with(path: &Path, include: &[PathBuf], bless: bool, color: bool) -> Result<TestOutcome, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let exp = parse_expectations(path, &text)?;
    if !exp.is_test {
        return Ok(TestOutcome::NotATest);
    }
    let p = path.to_path_buf();
    let inc = include.to_vec();
    let exp2 = exp.clone();
    let act = std::thread::Builder::new()
        .stack_size(crate::STACK_SIZE)
        .spawn(move || run_test_file(&p, &inc, &exp2))
        .map_err(|e| e.to_string())?
        .join()
        .map_err(|_| "the interpreter panicked (a bug)".to_string())?;
    let hit_limit = act.hit_step_limit;
    match compare_with(&exp, &act, hit_limit, color) {
        Ok(()) => Ok(TestOutcome::Passed),
        // A run that did not finish has no output worth keeping: its expectation stays.
        Err(report) if bless && hit_limit && exp.steps.is_none() => {
            Err(format!("{report}\nnot blessed: the test did not finish"))
        }
        Err(report) if bless => {
            bless_file(path, &text, &exp, &act)?;
            let _ = report;
            Ok(TestOutcome::Blessed)
        }
        Err(report) => Err(report),
    }
}

/// The result of one test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TestOutcome {
    /// Output as expected.
    Passed,
    /// Output differed and the expectation was rewritten.
    Blessed,
    /// The file has no expectations.
    NotATest,
}

/// Writes the actual output as the new expectation.
fn bless_file(path: &Path, text: &str, exp: &Expectations, act: &Actual) -> Result<(), String> {
    if exp.from_out_file {
        let out = path.with_extension("out");
        return std::fs::write(&out, &act.stdout).map_err(|e| format!("cannot write {}: {e}", out.display()));
    }
    let actual: Vec<&str> = act.stdout.lines().collect();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let expect_at: Vec<usize> =
        lines.iter().enumerate().filter(|(_, l)| l.contains("// expect:")).map(|(i, _)| i).collect();
    // The expectations stay where they are, in order: the first lines of output go to the
    // existing `// expect:` lines; more output goes after the last one, less removes the
    // trailing ones (a line's code stays, only its comment goes).
    for (i, a) in expect_at.iter().zip(actual.iter()) {
        let pos = lines[*i].find("// expect:").unwrap_or(0);
        lines[*i] = format!("{}// expect: {a}", &lines[*i][..pos]);
    }
    if actual.len() > expect_at.len() {
        let at = expect_at.last().map_or(lines.len(), |i| i + 1);
        let extra: Vec<String> = actual[expect_at.len()..].iter().map(|a| format!("// expect: {a}")).collect();
        lines.splice(at..at, extra);
    } else {
        for &i in expect_at[actual.len()..].iter().rev() {
            let pos = lines[i].find("// expect:").unwrap_or(0);
            if lines[i][..pos].trim().is_empty() {
                lines.remove(i);
            } else {
                lines[i] = lines[i][..pos].trim_end().to_string();
            }
        }
    }
    lines.retain(|l| !l.trim_start().starts_with("// error:") && !l.trim_start().starts_with("// exit:"));
    if let Some(m) = &act.message {
        lines.push(format!("// error: {m}"));
    }
    if act.status != 0 {
        lines.push(format!("// exit: {}", act.status));
    }
    let mut s = lines.join("\n");
    s.push('\n');
    std::fs::write(path, s).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// All `.ccl` files under `paths`, sorted.
pub fn discover(paths: &[PathBuf]) -> Vec<PathBuf> {
    fn walk(p: &Path, out: &mut Vec<PathBuf>) {
        if p.is_dir() {
            let Ok(rd) = std::fs::read_dir(p) else { return };
            let mut entries: Vec<_> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
            entries.sort();
            for e in entries {
                walk(&e, out);
            }
        } else if p.extension().is_some_and(|e| e == "ccl") {
            out.push(p.to_path_buf());
        }
    }
    let mut out = Vec::new();
    for p in paths {
        walk(p, &mut out);
    }
    out
}

/// `ccl test`: exit 0 when every test passes, 1 otherwise, 64 when a path does not exist.
pub fn run_cli(a: &TestArgs) -> i32 {
    for p in &a.paths {
        if !p.exists() {
            eprintln!("ccl test: no such file or directory: {}", p.display());
            return 64;
        }
    }
    let (mut passed, mut failed, mut blessed) = (0, 0, 0);
    let color = crate::term::stdout_color();
    for f in discover(&a.paths) {
        if a.filter.as_ref().is_some_and(|t| !f.display().to_string().contains(t.as_str())) {
            continue;
        }
        match check_test_with(&f, &a.load.include, a.bless, color) {
            Ok(TestOutcome::Passed) => {
                passed += 1;
                println!("PASS {}", f.display());
            }
            Ok(TestOutcome::Blessed) => {
                blessed += 1;
                println!("BLESS {}", f.display());
            }
            // A file named on the command line was meant as a test.
            Ok(TestOutcome::NotATest) if a.paths.contains(&f) => {
                eprintln!(
                    "ccl test: warning: {} has no expectations (// expect:, // error: or // exit:), so it is not a test",
                    f.display()
                );
            }
            Ok(TestOutcome::NotATest) => {}
            Err(report) => {
                failed += 1;
                println!("FAIL {}\n{}", f.display(), indent(&report));
            }
        }
    }
    println!(
        "\n{passed} passed, {failed} failed{}",
        if blessed > 0 { format!(", {blessed} blessed") } else { String::new() }
    );
    if failed > 0 { 1 } else { 0 }
}

fn indent(s: &str) -> String {
    s.lines().map(|l| format!("    {l}\n")).collect()
}
