//! `ccl run --bus URI --node N`: CCL programs exchanging backbone messages through the `bus`
//! natives (stdlib/bus.ccl). Two real `ccl run` processes play ping-pong over cannelloni UDP on
//! 127.0.0.1; bad bus URIs fail with one line; without `--bus` the natives fail with a clear
//! message, and `ccl check` accepts programs including `bus` and `testbed`.

use std::io::Read;
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const CCL: &str = env!("CARGO_BIN_EXE_ccl");

/// Longest a ping-pong attempt may take (debug builds on a loaded 2-core machine).
const TIMEOUT: Duration = Duration::from_secs(60);

/// Node 0: sends { 1, 2, 3, 4 } with type 7 to node 1 every 50 ms until the reply (type 8)
/// arrives, prints it and exits; gives up after 400 tries.
const PING: &str = r#"include standard
include bus
program main() := {
    tries := 0;
    ok := false;
    tries < 400 : { ok := send(1, 7, { 1, 2, 3, 4 }), tries := tries + 1 };
    bus_wait(50) : {
        let m := recv() in print("node ", bus_node(), " got type ", m.type, " from ", m.src, ": ", m.data, "\n") end,
        exit()
    };
    tries >= 400 : { print("no reply\n"), exit() };
};
"#;

/// Node 1: waits for a type-7 message, replies to its sender with the sum of its data (type
/// 8), prints what it got and exits; gives up after 400 waits of 50 ms.
const PONG: &str = r#"include standard
include bus
program main() := {
    waits := 0;
    got := false;
    ok := false;
    m := [ src := 0, type := 0, data := { 0 } ];
    !got : { waits := waits + 1 };
    !got & bus_wait(50) : { m := recv(), got := m.type = 7 };
    got : {
        ok := send(m.src, 8, { sumlist(m.data) }),
        print("node ", bus_node(), " got type ", m.type, " from ", m.src, ": ", m.data, ", replied ", ok, "\n"),
        exit()
    };
    waits >= 400 : { print("no ping\n"), exit() };
};
"#;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ccl-bus-run-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn ccl(args: &[&str]) -> Output {
    Command::new(CCL).args(args).stdin(Stdio::null()).output().unwrap()
}

fn spawn(args: &[&str]) -> Child {
    Command::new(CCL).args(args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap()
}

/// Waits for `child` until `deadline`; kills it (and returns `None`) when time runs out.
fn wait_until(child: &mut Child, deadline: Instant) -> Option<Output> {
    loop {
        match child.try_wait() {
            Ok(Some(status)) => {
                let mut stdout = Vec::new();
                let mut stderr = Vec::new();
                if let Some(mut o) = child.stdout.take() {
                    let _ = o.read_to_end(&mut stdout);
                }
                if let Some(mut e) = child.stderr.take() {
                    let _ = e.read_to_end(&mut stderr);
                }
                return Some(Output { status, stdout, stderr });
            }
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(20)),
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                return None;
            }
        }
    }
}

/// Two UDP ports on 127.0.0.1 that were free a moment ago.
fn free_ports() -> (u16, u16) {
    let a = UdpSocket::bind("127.0.0.1:0").unwrap();
    let b = UdpSocket::bind("127.0.0.1:0").unwrap();
    let ports = (a.local_addr().unwrap().port(), b.local_addr().unwrap().port());
    drop((a, b));
    ports
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn bind_collision(o: &Output) -> bool {
    o.status.code() == Some(74) && text(&o.stderr).contains("cannot bind")
}

#[test]
fn two_processes_play_ping_pong_over_cannelloni() {
    let dir = scratch("pingpong");
    let ping = write(&dir, "ping.ccl", PING);
    let pong = write(&dir, "pong.ccl", PONG);
    let (ping, pong) = (ping.to_str().unwrap(), pong.to_str().unwrap());
    for attempt in 1..=3 {
        let (pa, pb) = free_ports();
        let bus_a = format!("cannelloni://127.0.0.1:{pb}?bind=127.0.0.1:{pa}");
        let bus_b = format!("cannelloni://127.0.0.1:{pa}?bind=127.0.0.1:{pb}");
        let deadline = Instant::now() + TIMEOUT;
        let mut a = spawn(&["run", "--bus", &bus_a, "--node", "0", ping]);
        let mut b = spawn(&["run", "--bus", &bus_b, "--node", "1", pong]);
        let out_a = wait_until(&mut a, deadline);
        let out_b = wait_until(&mut b, deadline);
        let (Some(out_a), Some(out_b)) = (out_a, out_b) else {
            panic!("ping-pong did not finish within {TIMEOUT:?}");
        };
        if (bind_collision(&out_a) || bind_collision(&out_b)) && attempt < 3 {
            eprintln!("attempt {attempt}: a port was taken meanwhile; retrying with new ports");
            continue;
        }
        let report = format!(
            "ping: {:?}\n{}{}\npong: {:?}\n{}{}",
            out_a.status,
            text(&out_a.stdout),
            text(&out_a.stderr),
            out_b.status,
            text(&out_b.stdout),
            text(&out_b.stderr)
        );
        assert!(out_a.status.success() && out_b.status.success(), "{report}");
        assert_eq!(text(&out_b.stdout), "node 1 got type 7 from 0: { 1, 2, 3, 4 }, replied true\n", "{report}");
        assert_eq!(text(&out_a.stdout), "node 0 got type 8 from 1: { 10 }\n", "{report}");
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
}

/// Runs `ccl run --bus URI prog` expecting one line on stderr and a non-zero status.
fn bad_bus(uri: &str, prog: &str) -> (i32, String) {
    let out = ccl(&["run", "--bus", uri, prog]);
    let err = text(&out.stderr);
    assert!(!out.status.success(), "{uri}: succeeded");
    assert!(out.stdout.is_empty(), "{uri}: the program ran: {}", text(&out.stdout));
    assert_eq!(err.lines().count(), 1, "{uri}: {err}");
    (out.status.code().unwrap_or(-1), err.trim_end().to_string())
}

#[test]
fn bad_bus_uris_fail_with_one_line() {
    let dir = scratch("bad");
    let prog = write(&dir, "hello.ccl", "include standard\nprint(\"ran\\n\");\n");
    let prog = prog.to_str().unwrap();
    let (code, err) = bad_bus("nosuch://x", prog);
    assert_eq!(code, 64);
    assert!(err.starts_with("ccl run: bad bus URI 'nosuch://x'"), "{err}");
    let (code, err) = bad_bus("cannelloni://127.0.0.1:notaport", prog);
    assert_eq!(code, 64);
    assert!(err.contains("notaport"), "{err}");
    let (code, err) = bad_bus("socketcan://nosuchcan0", prog);
    assert_eq!(code, 74);
    assert_eq!(err, "ccl run: socketcan interface 'nosuchcan0' does not exist");
    // A port in use.
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let (code, err) = bad_bus(&format!("cannelloni://127.0.0.1:9?bind=127.0.0.1:{port}"), prog);
    assert_eq!(code, 74);
    assert!(err.contains(&format!("cannot bind 127.0.0.1:{port}")), "{err}");
    drop(taken);
    // A node id out of range.
    let out = ccl(&["run", "--bus", "sim://x", "--node", "511", prog]);
    assert_eq!(out.status.code(), Some(64));
    assert_eq!(text(&out.stderr), "ccl run: --node 511 is not a node id 0..510\n");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn without_a_bus_the_natives_fail_clearly_and_programs_still_check() {
    let dir = scratch("stub");
    let prog =
        write(&dir, "send.ccl", "include standard\ninclude bus\nprint(\"before\\n\");\nok := send(1, 7, { 1 });\n");
    let prog = prog.to_str().unwrap();
    let out = ccl(&["run", prog]);
    assert_eq!(out.status.code(), Some(70), "{}", text(&out.stderr));
    assert_eq!(text(&out.stdout), "before\n");
    assert!(text(&out.stderr).contains("send: no bus attached: run with --bus URI"), "{}", text(&out.stderr));
    let out = ccl(&["check", prog]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // With a bus (an in-process simulated one), the same program runs.
    let out = ccl(&["run", "--bus", "sim://solo", prog]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn check_accepts_the_tile_program_and_the_arm_library() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tile = root.join("programs/tile.ccl");
    let out = ccl(&["check", tile.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let dir = scratch("check");
    let prog = write(&dir, "all.ccl", "include standard\ninclude testbed\ninclude arm\nq := arm_fk({ 0, 0, 0, 0 });\n");
    let out = ccl(&["check", prog.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // A tile binding outside `ccl sim` fails at run time with the reason.
    let prog = write(&dir, "tile.ccl", "include testbed\nn := tile_id();\n");
    let out = ccl(&["run", prog.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(70));
    assert!(
        text(&out.stderr).contains("the tile bindings are only available inside `ccl sim`"),
        "{}",
        text(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_language_server_accepts_tile_bus_and_arm_programs() {
    use ccl_lsp::analysis::{Overlay, analyze};
    use ccl_runtime::session::SessionOptions;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tile = root.join("programs/tile.ccl");
    let text = std::fs::read_to_string(&tile).unwrap();
    let a = analyze(Some(&tile), &text, &SessionOptions::default(), &Overlay::new());
    let messages: Vec<_> = a.diagnostics.iter().map(|d| d.message.clone()).collect();
    assert!(messages.is_empty(), "{messages:?}");
    for text in [PING, PONG, "include arm\nq := arm_ik(0.1, 0, 0.02, ARM_PITCH_DOWN);\n"] {
        let a = analyze(None, text, &SessionOptions::default(), &Overlay::new());
        let messages: Vec<_> = a.diagnostics.iter().map(|d| d.message.clone()).collect();
        assert!(messages.is_empty(), "{text}: {messages:?}");
    }
}
