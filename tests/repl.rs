//! Tests of `ccl repl`.
//!
//! Transcripts: every `tests/repl/NAME.in` is piped through `ccl repl` (run in `tests/repl`,
//! with the arguments in `NAME.args` if there is one); its stdout must equal `NAME.out` and its
//! stderr `NAME.err` (empty when there is no `.err` file), and the exit status must be 0.
//! Regenerate the expectations after an intended change with
//! `REPL_BLESS=1 cargo test --test repl`.
//!
//! Terminal: `terminal_session` drives the REPL in a pseudo-terminal under tmux (completion,
//! multi-line input and its continuation prompt, type-ahead (also after `:reset`), a bracketed
//! paste of several statements, `:run p(2)`, Ctrl-C during a long `:run`, Ctrl-C at the
//! prompt, history, Ctrl-D). It
//! prints a note and passes when tmux is not installed or cannot start, unless `CCL_CI=1` (set
//! by `.ci/run` after installing tmux), where that is a failure.

use libtest_mimic::{Arguments, Failed, Trial};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn main() {
    let args = Arguments::from_args();
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/repl");
    let mut inputs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|e| e == "in")).collect()
        })
        .unwrap_or_default();
    inputs.sort();
    let mut trials: Vec<Trial> = inputs
        .into_iter()
        .map(|p| {
            let name =
                format!("transcript::{}", p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default());
            Trial::test(name, move || transcript(&p))
        })
        .collect();
    trials.push(Trial::test("transcript::fixtures_exist", {
        let dir = dir.clone();
        move || {
            if dir.join("values.in").is_file() {
                Ok(())
            } else {
                Err(format!("no transcripts in {}", dir.display()).into())
            }
        }
    }));
    trials.push(Trial::test("pipe::never_panics_on_odd_input", never_panics));
    trials.push(Trial::test("terminal::session_in_a_pty", terminal_session));
    libtest_mimic::run(&args, trials).exit();
}

fn ccl() -> &'static str {
    env!("CARGO_BIN_EXE_ccl")
}

/// A scratch directory for one test (the history file, the tmux socket).
fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("repl-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let _ = std::fs::create_dir_all(&d);
    d
}

/// Runs `ccl repl ARGS` in `cwd` with `input` on stdin; returns (status, stdout, stderr).
fn pipe(cwd: &Path, args: &[String], input: &[u8]) -> Result<(i32, String, String), String> {
    use std::io::Write;
    // Shared by concurrent tests, so created but never cleared; nothing is written there.
    let home = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("repl-pipe-home");
    let _ = std::fs::create_dir_all(&home);
    let mut child = Command::new(ccl())
        .arg("repl")
        .args(args)
        .current_dir(cwd)
        .env("NO_COLOR", "1")
        .env("HOME", &home)
        .env("XDG_DATA_HOME", &home)
        .env_remove("CCL_PATH")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", ccl()))?;
    let mut stdin = child.stdin.take().ok_or("no stdin")?;
    let data = input.to_vec();
    // Write on a thread so that a large output cannot deadlock against a full input pipe.
    let writer = std::thread::spawn(move || {
        let _ = stdin.write_all(&data);
    });
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    let _ = writer.join();
    Ok((
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    ))
}

fn diff(what: &str, want: &str, got: &str) -> String {
    let mut s = format!("{what} differs (- expected, + actual):\n");
    let w: Vec<&str> = want.lines().collect();
    let g: Vec<&str> = got.lines().collect();
    // A simple line diff: common prefix and suffix, then the differing middle.
    let pre = w.iter().zip(&g).take_while(|(a, b)| a == b).count();
    let suf = w[pre..].iter().rev().zip(g[pre..].iter().rev()).take_while(|(a, b)| a == b).count();
    for l in &w[pre.saturating_sub(3)..pre] {
        s.push_str(&format!("  {l}\n"));
    }
    for l in &w[pre..w.len() - suf] {
        s.push_str(&format!("- {l}\n"));
    }
    for l in &g[pre..g.len() - suf] {
        s.push_str(&format!("+ {l}\n"));
    }
    if want.ends_with('\n') != got.ends_with('\n') {
        s.push_str("(the final newline differs)\n");
    }
    s
}

fn transcript(input: &Path) -> Result<(), Failed> {
    let dir = input.parent().ok_or("no directory")?;
    let text = std::fs::read(input).map_err(|e| e.to_string())?;
    let args_file = input.with_extension("args");
    let args: Vec<String> = std::fs::read_to_string(&args_file)
        .map(|s| s.split_whitespace().map(str::to_string).collect())
        .unwrap_or_default();
    let (status, out, err) = pipe(dir, &args, &text)?;
    let out_file = input.with_extension("out");
    let err_file = input.with_extension("err");
    if std::env::var_os("REPL_BLESS").is_some() {
        std::fs::write(&out_file, &out).map_err(|e| e.to_string())?;
        if err.is_empty() {
            let _ = std::fs::remove_file(&err_file);
        } else {
            std::fs::write(&err_file, &err).map_err(|e| e.to_string())?;
        }
    }
    let want_out = std::fs::read_to_string(&out_file)
        .map_err(|e| format!("{}: {e} (bless with REPL_BLESS=1)", out_file.display()))?;
    let want_err = std::fs::read_to_string(&err_file).unwrap_or_default();
    let mut problems = Vec::new();
    if status != 0 {
        problems.push(format!("exit status {status}, expected 0"));
    }
    if out != want_out {
        problems.push(diff("stdout", &want_out, &out));
    }
    if err != want_err {
        problems.push(diff("stderr", &want_err, &err));
    }
    if problems.is_empty() { Ok(()) } else { Err(problems.join("\n").into()) }
}

/// Odd input must give diagnostics, never a crash (a panic exits with 101).
fn never_panics() -> Result<(), Failed> {
    let dir = scratch("odd");
    let mut cases: Vec<Vec<u8>> = [
        "",
        "\n\n",
        ";",
        ";;;",
        ":",
        "::",
        ": run",
        ":run  ",
        ":step 99999999999999999999999",
        ":run x -1",
        ":load /",
        ":load .",
        ":type )",
        ":type ;",
        "}",
        "{ }",
        "end",
        "in",
        "then",
        "'",
        "''x",
        "\\",
        "lambda",
        "program",
        "program p",
        "program p() :=",
        "program p() := { }",
        "program q() := q()",
        ":run q",
        "external",
        "external int f ( ) \"std\" \"nosuch\"",
        "include",
        "include nosuchfile",
        "include /",
        "fun",
        "fun f",
        "fun f . 1",
        "x := x",
        "x[0] := 1",
        "{ 1 }[5]",
        "head { }",
        "\"unterminated",
        "/* unterminated",
        "9999999999999999999999",
        "2 ^ 64",
        "9223372036854775807 + 1",
        "1 / 0",
        "1.0 / 0",
        "fun loop x . loop x + 1",
        "loop 1",
        "exit",
        "\u{0}",
        "é",
        "\u{feff}x := 1",
        "x := \"\\q\"",
        "[ a := 1 ].b",
        "[ a := 1 ] << 1",
        ":guards",
        ":vars",
        ":env all",
        ":reset",
        ":reload",
        ":trace on",
        ":run q 2",
    ]
    .iter()
    .map(|s| s.as_bytes().to_vec())
    .collect();
    cases.push(vec![0xff, 0xfe, b'\n', b'1', b'\n']);
    cases.push("(".repeat(500).into_bytes());
    cases.push(format!("x := {}1{}", "[ a := ".repeat(300), " ]".repeat(300)).into_bytes());
    for case in cases {
        let mut input = case.clone();
        input.extend_from_slice(b"\n1 + 1\n");
        let (status, out, err) = pipe(&dir, &[], &input)?;
        if status != 0 || err.contains("panicked") || err.contains("internal error") {
            return Err(format!(
                "input {:?}: status {status}\nstdout:\n{out}\nstderr:\n{err}",
                String::from_utf8_lossy(&case)
            )
            .into());
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// The terminal test, under tmux.

struct Tmux {
    socket: String,
    dir: PathBuf,
}

impl Tmux {
    fn cmd(&self, args: &[&str]) -> Result<String, String> {
        let out = Command::new("tmux")
            .arg("-L")
            .arg(&self.socket)
            .arg("-f")
            .arg("/dev/null")
            .args(args)
            .env_remove("TMUX")
            .stdin(Stdio::null())
            .output()
            .map_err(|e| format!("tmux: {e}"))?;
        if out.status.success() {
            Ok(String::from_utf8_lossy(&out.stdout).into_owned())
        } else {
            Err(format!("tmux {args:?}: {}", String::from_utf8_lossy(&out.stderr).trim()))
        }
    }

    /// Types text literally.
    fn type_text(&self, text: &str) -> Result<(), String> {
        self.cmd(&["send-keys", "-t", "repl", "-l", text]).map(|_| ())
    }

    /// Presses a key (`Enter`, `Tab`, `C-c`, `C-d`).
    fn key(&self, key: &str) -> Result<(), String> {
        self.cmd(&["send-keys", "-t", "repl", key]).map(|_| ())
    }

    /// The whole pane, scroll-back included, as plain text.
    fn screen(&self) -> String {
        self.cmd(&["capture-pane", "-p", "-J", "-t", "repl", "-S", "-1000"]).unwrap_or_default()
    }

    /// Waits (polling, up to `secs`) until `pred` holds for the screen.
    fn wait(&self, what: &str, secs: u64, pred: impl Fn(&str) -> bool) -> Result<String, String> {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            let s = self.screen();
            if pred(&s) {
                return Ok(s);
            }
            if Instant::now() > deadline {
                return Err(format!("timed out waiting for {what}; the screen was:\n{s}"));
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Waits until the last non-empty line of the screen is a fresh prompt, `n` prompts in all.
    fn wait_prompt(&self, n: usize) -> Result<String, String> {
        self.wait(&format!("prompt number {n}"), 30, |s| {
            s.lines().filter(|l| l.starts_with("ccl>")).count() >= n && last_line(s).trim_end() == "ccl>"
        })
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.cmd(&["kill-server"]);
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn last_line(s: &str) -> &str {
    s.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("")
}

fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// Skips the terminal test with a note, or fails it under `CCL_CI=1` (CI installs tmux).
fn skip(why: &str) -> Result<(), Failed> {
    if std::env::var_os("CCL_CI").is_some_and(|v| v == "1") {
        return Err(format!("{why}, and CCL_CI=1 requires the terminal test to run").into());
    }
    println!("note: {why}; the terminal test is skipped (set CCL_CI=1 to fail instead)");
    Ok(())
}

fn terminal_session() -> Result<(), Failed> {
    if Command::new("tmux")
        .arg("-V")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| !s.success())
        .unwrap_or(true)
    {
        return skip("tmux is not installed");
    }
    let dir = scratch("pty");
    let data = dir.join("data");
    let t = Tmux { socket: format!("ccl-repl-test-{}", std::process::id()), dir: dir.clone() };
    let script = format!(
        "cd {} && env -u NO_COLOR XDG_DATA_HOME={} TERM=xterm {} repl; echo \"exit status $?\"; sleep 600",
        shell_quote(&dir.display().to_string()),
        shell_quote(&data.display().to_string()),
        shell_quote(ccl())
    );
    if let Err(e) = t.cmd(&["new-session", "-d", "-s", "repl", "-x", "160", "-y", "50", &script]) {
        return skip(&format!("tmux cannot start a session here ({e})"));
    }
    let mut prompts = 1;
    t.wait_prompt(prompts)?;
    // A one-line banner says how to get help.
    t.wait("the banner", 20, |s| s.contains(":help for help, Ctrl-D leaves."))?;

    // Tab completion of a stdlib name, then of a command.
    t.type_text("x := makel")?;
    t.key("Tab")?;
    t.wait("completion of makel", 20, |s| last_line(s).contains("x := makelist"))?;
    t.type_text(" 3 0")?;
    t.key("Enter")?;
    t.wait("the value of x", 20, |s| s.contains("x : integer list = { 0, 0, 0 }"))?;
    prompts += 1;
    t.wait_prompt(prompts)?;
    t.type_text(":prog")?;
    t.key("Tab")?;
    t.wait("completion of :prog", 20, |s| last_line(s).contains(":programs"))?;
    t.key("Enter")?;
    t.wait(":programs output", 20, |s| s.contains("(no programs declared)"))?;
    prompts += 1;
    t.wait_prompt(prompts)?;

    // Multi-line input: the first line is incomplete, so Enter continues it, at a continuation
    // prompt.
    t.type_text("let a := 2 in")?;
    t.key("Enter")?;
    t.wait("the continuation prompt", 20, |s| last_line(s).trim_end() == "...>")?;
    let s = t.screen();
    if s.contains("Error") || s.contains("42 : integer") {
        return Err(format!("an incomplete line was evaluated:\n{s}").into());
    }
    t.type_text("a * 21 end")?;
    t.key("Enter")?;
    t.wait("the multi-line result", 20, |s| s.contains("42 : integer"))?;
    prompts += 1;
    t.wait_prompt(prompts)?;

    // Type-ahead: three inputs sent at once, before the next prompt is drawn, are all evaluated.
    t.cmd(&["send-keys", "-t", "repl", "101", "Enter", "102", "Enter", "103", "Enter"])?;
    t.wait("the typed-ahead inputs", 20, |s| {
        ["101 : integer", "102 : integer", "103 : integer"].iter().all(|w| s.contains(w))
    })?;
    prompts += 3;
    t.wait_prompt(prompts)?;
    // And so are inputs typed right after :reset.
    t.cmd(&["send-keys", "-t", "repl", ":reset", "Enter", "y := 7", "Enter", "y + 1", "Enter"])?;
    t.wait("the inputs after :reset", 20, |s| s.contains("y : integer = 7") && s.contains("8 : integer"))?;
    prompts += 3;
    t.wait_prompt(prompts)?;

    // A bracketed paste of three statements on three lines is three inputs.
    t.cmd(&["set-buffer", "-b", "block", "a1 := 1\na2 := a1 + 1\na3 := a2 + 1"])?;
    t.cmd(&["paste-buffer", "-p", "-d", "-b", "block", "-t", "repl"])?;
    t.wait("the pasted block", 20, |s| s.contains("a3 := a2 + 1"))?;
    t.key("Enter")?;
    t.wait("the pasted inputs", 20, |s| {
        ["a1 : integer = 1", "a2 : integer = 2", "a3 : integer = 3"].iter().all(|w| s.contains(w))
    })?;
    prompts += 1;
    t.wait_prompt(prompts)?;
    // A pasted block whose last statement is unfinished: the complete ones run, the last one
    // continues at a continuation prompt.
    t.cmd(&["set-buffer", "-b", "block", "b1 := 10\nb2 := { 1,"])?;
    t.cmd(&["paste-buffer", "-p", "-d", "-b", "block", "-t", "repl"])?;
    t.wait("the second pasted block", 20, |s| s.contains("b2 := { 1,"))?;
    t.key("Enter")?;
    t.wait("the continuation prompt", 20, |s| s.contains("b1 : integer = 10") && last_line(s).trim_end() == "...>")?;
    t.type_text("2 }")?;
    t.key("Enter")?;
    t.wait("the continued input", 20, |s| s.contains("b2 : integer list = { 1, 2 }"))?;
    prompts += 1;
    t.wait_prompt(prompts)?;

    // :run with arguments.
    t.type_text("program count(k) := { c := 0; c < k : { c := c + 1 } }")?;
    t.key("Enter")?;
    prompts += 1;
    t.wait_prompt(prompts)?;
    t.type_text(":run count(2) 5")?;
    t.key("Enter")?;
    t.wait("the run of an instance", 20, |s| s.contains("[count(2): 5 steps]"))?;
    prompts += 1;
    t.wait_prompt(prompts)?;

    // Completion of a record's fields after `.`.
    t.type_text("rec := [ size := 1, inner := [ depth := 2 ] ]")?;
    t.key("Enter")?;
    prompts += 1;
    t.wait_prompt(prompts)?;
    t.type_text("rec.inner.de")?;
    t.key("Tab")?;
    t.wait("completion of a field", 20, |s| last_line(s).contains("rec.inner.depth"))?;
    t.key("Enter")?;
    t.wait("the field's value", 20, |s| s.contains("\n2 : integer"))?;
    prompts += 1;
    t.wait_prompt(prompts)?;

    // Ctrl-C during a long :run returns to the prompt, and the session goes on.
    t.type_text("program spin() := { i := 0; true : { i := i + 1 } }")?;
    t.key("Enter")?;
    t.wait("the program declaration", 20, |s| s.contains("program spin\n"))?;
    prompts += 1;
    t.wait_prompt(prompts)?;
    t.type_text(":run spin 1000000000000")?;
    t.key("Enter")?;
    std::thread::sleep(Duration::from_millis(500));
    // Retry: a Ctrl-C that arrives before the run has started is taken as input.
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        t.key("C-c")?;
        if t.wait("the interrupt", 5, |s| s.contains("[spin: interrupted in step")).is_ok() {
            break;
        }
        if Instant::now() > deadline {
            return Err(format!("Ctrl-C did not interrupt the run:\n{}", t.screen()).into());
        }
    }
    prompts += 1;
    t.wait_prompt(prompts)?;
    t.type_text(":vars")?;
    t.key("Enter")?;
    t.wait(":vars after the interrupt", 20, |s| s.lines().any(|l| l.starts_with("spin: i = ")))?;
    prompts += 1;
    t.wait_prompt(prompts)?;
    t.type_text("1 + 1")?;
    t.key("Enter")?;
    t.wait("evaluation after the interrupt", 20, |s| s.contains("2 : integer"))?;
    prompts += 1;
    t.wait_prompt(prompts)?;

    // Ctrl-C at the prompt drops the line being typed.
    t.type_text("this is dropped")?;
    t.wait("the typed line", 20, |s| last_line(s).contains("this is dropped"))?;
    t.key("C-c")?;
    prompts += 1;
    t.wait_prompt(prompts)?;
    t.type_text("\"still here\"")?;
    t.key("Enter")?;
    t.wait("evaluation after Ctrl-C at the prompt", 20, |s| s.contains("\"still here\" : string"))?;
    prompts += 1;
    t.wait_prompt(prompts)?;

    // Ctrl-D leaves with status 0 and the history is saved.
    t.key("C-d")?;
    let s = t.wait("the end of the session", 20, |s| s.contains("exit status"))?;
    if !s.contains("exit status 0") {
        return Err(format!("bad exit status:\n{s}").into());
    }
    let history = std::fs::read_to_string(data.join("ccl/history")).map_err(|e| format!("no history file: {e}"))?;
    for want in ["x := makelist 3 0", ":programs", ":run spin 1000000000000"] {
        if !history.contains(want) {
            return Err(format!("history lacks {want:?}:\n{history}").into());
        }
    }
    if history.contains("this is dropped") {
        return Err(format!("a dropped line is in the history:\n{history}").into());
    }
    Ok(())
}
