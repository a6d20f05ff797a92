//! `ccl sim --inspect` end to end (issue 18): the REPL on a tile's session at a tick, moving
//! the testbed forward and back, switching tiles, what-ifs, and jumping to an event's line.
//!
//! `back_is_fast_on_a_20000_tick_run` is ignored (it measures time): run it with
//! `cargo test --release --test inspect -- --ignored --nocapture`; docs/debugging.md has the
//! numbers.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_ccl");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Runs `ccl sim ARGS` with `input` piped in; (status, stdout, stderr).
fn inspect(args: &[&str], input: &str) -> (i32, String, String) {
    let mut child = Command::new(BIN)
        .arg("sim")
        .args(args)
        .current_dir(ROOT)
        .env("NO_COLOR", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start ccl");
    child.stdin.take().expect("stdin").write_all(input.as_bytes()).expect("write the input");
    let out = child.wait_with_output().expect("wait for ccl");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The `:vars` lines of a transcript (`instance: name = value  'name = value`).
fn var_lines(out: &str) -> Vec<&str> {
    out.lines().filter(|l| l.starts_with("main/") && l.contains(" = ")).collect()
}

#[test]
fn where_tick_back_vars_tile_and_an_expression() {
    let (status, out, err) = inspect(
        &["--inspect", "1,1@5000"],
        ":where\n:tick 100\n:where\n:back 50\n:vars\n:tile 0,1\nME * 10 + MYCOL\n:where\n",
    );
    assert_eq!(status, 0, "{err}");
    assert!(err.is_empty(), "{err}");
    let wheres: Vec<&str> = out.lines().filter(|l| l.starts_with("tile (")).collect();
    assert_eq!(
        wheres,
        [
            "tile (1,1) at tick 5000", // on arrival
            "tile (1,1) at tick 5000", // :where
            "tile (1,1) at tick 5100", // :tick 100
            "tile (1,1) at tick 5100", // :where
            "tile (1,1) at tick 5050", // :back 50
            "tile (0,1) at tick 5050", // :tile 0,1
            "tile (0,1) at tick 5050", // :where
        ],
        "{out}"
    );
    let back = var_lines(&out);
    assert!(back.len() > 100, "too few variables: {out}");
    // The expression ran in tile (0,1)'s session: its id is 1.
    assert!(out.lines().any(|l| l == "11 : integer"), "no expression result of tile (0,1): {out}");

    // Going back is exact: the variables equal those of inspecting tick 5050 directly, and
    // differ from those of tick 5100.
    let (status, direct, err) = inspect(&["--inspect", "1,1@5050"], ":vars\n");
    assert_eq!(status, 0, "{err}");
    assert_eq!(var_lines(&direct), back);
    let (_, later, _) = inspect(&["--inspect", "1,1@5100"], ":vars\n");
    assert_ne!(var_lines(&later), back, "the variables at 5100 equal those at 5050: the check cannot fail");
}

#[test]
fn what_if_is_marked_and_going_back_undoes_it() {
    let (status, out, err) =
        inspect(&["--inspect", "1,1@3000"], "main/inbox/receiver.nb_floor := 7\n:where\n:tick 10\n:back 10\n:where\n");
    assert_eq!(status, 0, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert!(lines.contains(&"main/inbox/receiver.nb_floor = 7  (modified)"), "{out}");
    assert!(lines.contains(&"tile (1,1) at tick 3000 (modified)"), "{out}");
    assert!(lines.contains(&"tile (1,1) at tick 3010 (modified)"), "{out}");
    assert_eq!(lines.last(), Some(&"tile (1,1) at tick 3000"), "{out}");
    // A value of the wrong kind is refused.
    let (_, _, err) = inspect(&["--inspect", "1,1@3000"], "main/inbox/receiver.nb_floor := \"x\"\n");
    assert!(err.contains("is not of its type"), "{err}");
}

#[test]
fn jump_to_an_event_line_and_until() {
    // The first time tile 4 (1,1) became Floor Complete, from the golden event log of the
    // default run (the events of an inspected run are the same).
    let golden = std::fs::read_to_string(Path::new(ROOT).join("tests/sim/default.events.jsonl")).expect("golden log");
    let (line, tick) = golden
        .lines()
        .enumerate()
        .find_map(|(i, l)| {
            let v: serde_json::Value = serde_json::from_str(l).ok()?;
            (v["tile"] == 4 && v["kind"] == "job" && v["detail"] == "FC").then(|| (i + 1, v["tick"].as_u64().unwrap()))
        })
        .expect("tile 4 becomes FC in the default run");
    let spec = format!("line:{line}");
    let (status, out, err) = inspect(&["--inspect", &spec], ":where\n:events 1\n:until place\n:world\n");
    assert_eq!(status, 0, "{err}");
    assert!(out.contains(&format!("event on line {line}: tick {tick}, tile 4: job FC")), "{out}");
    assert!(out.contains(&format!("tile (1,1) at tick {}", tick + 1)), "{out}");
    assert!(out.contains(&format!("line {line:<5} tick {tick:<7} job FC")), "{out}");
    // The next placement of tile 4 is in the log too.
    let next_place = golden
        .lines()
        .enumerate()
        .skip(line)
        .find(|(_, l)| l.contains("\"tile\":4,\"kind\":\"place\""))
        .map(|(i, _)| i + 1)
        .expect("tile 4 places again");
    assert!(out.contains(&format!("line {next_place}: tick ")), "{out}");
    for arm in ["arm A: ", "arm B: ", "arm C: ", "cradles filled: ", "inbox: "] {
        assert!(out.contains(arm), "no {arm:?} in :world: {out}");
    }
}

#[test]
fn bad_specs_are_refused() {
    for (spec, needle) in [
        ("1,1", "expected R,C@TICK"),
        ("9,9@10", "there is no tile (9,9)"),
        ("1,1@soon", "is not a tick"),
        ("line:0", "1 or more"),
    ] {
        let (status, _, err) = inspect(&["--inspect", spec], "");
        assert_eq!(status, 65, "{spec}: {err}");
        assert!(err.contains(needle), "{spec}: {err}");
    }
}

/// Reads stdout lines until one starts with `tile (`; the time it took.
fn until_where(r: &mut impl BufRead) -> (String, Duration) {
    let start = Instant::now();
    let mut line = String::new();
    loop {
        line.clear();
        if r.read_line(&mut line).unwrap_or(0) == 0 {
            panic!("ccl ended before printing where it is");
        }
        if line.starts_with("tile (") {
            return (line.trim_end().to_string(), start.elapsed());
        }
    }
}

/// `:back` to ticks of a 20,000-tick 3x3 run (an arm fault keeps it going to its tick limit):
/// each is a replay of at most `--checkpoint-every` (1000) ticks from a parked checkpoint.
#[test]
#[ignore = "measures time; run with --release --ignored --nocapture"]
fn back_is_fast_on_a_20000_tick_run() {
    let mut child = Command::new(BIN)
        .args(["sim", "--max-ticks", "20000", "--fault", "arm:5000:1,1:A:100000", "--inspect", "1,1@20000"])
        .current_dir(ROOT)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start ccl");
    let mut stdin = child.stdin.take().expect("stdin");
    let mut out = BufReader::new(child.stdout.take().expect("stdout"));
    let (first, t) = until_where(&mut out);
    eprintln!("run to 20000: {:.3} s ({first})", t.as_secs_f64());
    let mut worst = Duration::ZERO;
    // From tick 20000 back to 19999 (999 ticks after the checkpoint at 19000), to 10500, to 1,
    // then forward again and back to the latest ticks.
    for (cmd, expect) in [
        (":back 1", 19_999),
        (":back 9499", 10_500),
        (":back 10499", 1),
        (":tick 19998", 19_999),
        (":back 999", 19_000),
        (":back 1", 18_999),
    ] {
        writeln!(stdin, "{cmd}").expect("write");
        let (line, t) = until_where(&mut out);
        assert_eq!(line, format!("tile (1,1) at tick {expect}"));
        eprintln!("{cmd:<12} -> {expect:>6}: {:.3} s", t.as_secs_f64());
        if cmd.starts_with(":back") {
            worst = worst.max(t);
        }
    }
    drop(stdin);
    let _ = child.wait();
    eprintln!("slowest :back: {:.3} s", worst.as_secs_f64());
    assert!(worst < Duration::from_secs(1), "a :back took {:.3} s", worst.as_secs_f64());
}

/// On a terminal the prompt is the REPL's line editor, `:back` (a copy of the process taking
/// over the terminal) goes on with it, and Ctrl-C interrupts a long `:tick`. Driven in tmux; skipped with a note when tmux
/// is missing, a failure then under `CCL_CI=1`.
#[test]
fn terminal_session_goes_back_in_a_pty() {
    let tmux_ok = Command::new("tmux").arg("-V").output().is_ok_and(|o| o.status.success());
    if !tmux_ok {
        assert!(std::env::var("CCL_CI").as_deref() != Ok("1"), "tmux is not installed, and CCL_CI=1 requires it");
        eprintln!("note: tmux not installed; the terminal session was not tested");
        return;
    }
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("inspect-pty-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let socket = format!("ccl-inspect-test-{}", std::process::id());
    let tmux = |args: &[&str]| Command::new("tmux").args(["-L", &socket]).args(args).output();
    let script = format!(
        "cd '{ROOT}' && env NO_COLOR=1 XDG_DATA_HOME='{}' TERM=xterm '{BIN}' sim --max-ticks 1000000 --stall-ticks 1000000 --fault arm:100:1,1:A:2000000 --inspect 1,1@2000; echo \"exit status $?\"; sleep 60",
        dir.display()
    );
    let started = tmux(&["new-session", "-d", "-s", "inspect", "-x", "120", "-y", "40", &script]);
    if !started.as_ref().is_ok_and(|o| o.status.success()) {
        assert!(std::env::var("CCL_CI").as_deref() != Ok("1"), "tmux cannot start a session: {started:?}");
        eprintln!("note: tmux cannot start a session here; the terminal session was not tested");
        return;
    }
    let screen = || {
        tmux(&["capture-pane", "-p", "-t", "inspect"])
            .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
            .unwrap_or_default()
    };
    let wait = |what: &str, f: &dyn Fn(&str) -> bool| {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let s = screen();
            if f(&s) {
                return Ok(());
            }
            if Instant::now() > deadline {
                return Err(format!("waited for {what}:\n{s}"));
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    };
    let send = |keys: &str| {
        let _ = tmux(&["send-keys", "-t", "inspect", "-l", keys]);
        let _ = tmux(&["send-keys", "-t", "inspect", "Enter"]);
    };
    let prompts = |s: &str, n: usize| s.matches("ccl>").count() >= n;
    let result = (|| {
        wait("the first prompt", &|s| s.contains("tile (1,1) at tick 2000") && prompts(s, 1))?;
        // The inspector's commands complete like the REPL's own.
        let _ = tmux(&["send-keys", "-t", "inspect", "-l", ":wh"]);
        let _ = tmux(&["send-keys", "-t", "inspect", "Tab"]);
        wait("completion of :wh", &|s| s.contains("ccl> :where"))?;
        let _ = tmux(&["send-keys", "-t", "inspect", "Enter"]);
        wait(":where", &|s| s.matches("tile (1,1) at tick 2000").count() == 2 && prompts(s, 2))?;
        send(":tick 50");
        wait(":tick", &|s| s.contains("tile (1,1) at tick 2050") && prompts(s, 3))?;
        send(":back 20");
        wait(":back", &|s| s.contains("tile (1,1) at tick 2030") && prompts(s, 4))?;
        send("ME * 10 + MYCOL");
        wait("an expression", &|s| s.contains("41 : integer") && prompts(s, 5))?;
        // Ctrl-C stops a long :tick (the arm fault keeps the run going) at the next tick.
        // A Ctrl-C that arrives before the line editor handed the line over is taken as
        // input (and the :tick runs on): send it again until the run is interrupted.
        send(":tick 900000");
        let deadline = Instant::now() + Duration::from_secs(60);
        while !screen().contains("interrupted at tick") {
            std::thread::sleep(Duration::from_millis(700));
            let _ = tmux(&["send-keys", "-t", "inspect", "C-c"]);
            if Instant::now() > deadline {
                return Err(format!("Ctrl-C did not interrupt :tick:\n{}", screen()));
            }
        }
        wait("the prompt after the interrupt", &|s| prompts(s, 6))?;
        let _ = tmux(&["send-keys", "-t", "inspect", "C-d"]);
        wait("the end", &|s| s.contains("exit status 0"))
    })();
    let _ = tmux(&["kill-server"]);
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = result {
        panic!("{e}");
    }
}
