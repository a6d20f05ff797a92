//! The `bus` subcommands, in-process and as the `ccl-bus` binary (two processes over
//! cannelloni UDP on 127.0.0.1, one-line errors with a non-zero exit status).

use std::net::UdpSocket;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use ccl_bus::candump::{format_line, parse_log};
use ccl_bus::cannelloni::CannelloniUdp;
use ccl_bus::cli::{BusCommand, run};
use ccl_bus::sim::SimNetwork;
use ccl_bus::timing::BitTiming;
use ccl_bus::{CanBus, CanFrame, CanId};

const BIN: &str = env!("CARGO_BIN_EXE_ccl-bus");

fn ccl_bus(args: &[&str]) -> Output {
    Command::new(BIN).args(args).stdin(Stdio::null()).output().unwrap()
}

/// Runs the binary expecting failure; returns its one-line stderr.
fn fails(args: &[&str]) -> String {
    let out = ccl_bus(args);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert!(out.stdout.is_empty(), "{args:?} printed to stdout");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    err.trim_end().to_string()
}

fn temp_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("ccl-bus-{}-{name}", std::process::id()))
}

#[test]
fn errors_are_one_line_with_non_zero_exit() {
    assert_eq!(
        fails(&["dump", "--bus", "socketcan://nosuchcan0"]),
        "ccl-bus: socketcan interface 'nosuchcan0' does not exist"
    );
    assert_eq!(
        fails(&["send", "--bus", "sim://x", "123#00", "12G#00"]),
        "ccl-bus: bad frame '12G#00': 'G' is not a hex digit (column 3)"
    );
    assert_eq!(
        fails(&["dump", "--bus", "bogus://x"]),
        "ccl-bus: bad bus URI 'bogus://x': unknown scheme 'bogus' (expected sim, socketcan, \
         cannelloni or cannelloni+tcp)"
    );
    assert_eq!(
        fails(&["replay", "--bus", "sim://x", "/nonexistent/trace.log"]),
        "ccl-bus: cannot open '/nonexistent/trace.log': not found"
    );
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap();
    assert_eq!(
        fails(&["dump", "--bus", &format!("cannelloni://127.0.0.1:9?bind={addr}")]),
        format!("ccl-bus: cannelloni: cannot bind {addr}: address in use")
    );
    let log = temp_path("bad.log");
    std::fs::write(&log, "(1.000000) can0 123#00\n(2.000000) can0 1234#00\n").unwrap();
    let err = fails(&["replay", "--bus", "sim://x", log.to_str().unwrap()]);
    std::fs::remove_file(&log).unwrap();
    assert!(err.contains("bad.log:2:17: identifier has 4 hex digits"), "{err}");
}

#[test]
fn exit_statuses_tell_usage_data_open_and_io_errors_apart() {
    let status = |args: &[&str]| ccl_bus(args).status.code();
    assert_eq!(status(&["dump", "--bus", "bogus://x"]), Some(64));
    assert_eq!(status(&["send", "--bus", "sim://x", "12G#00"]), Some(64));
    assert_eq!(status(&["dump", "--bogus"]), Some(64));
    assert_eq!(status(&["replay", "--bus", "sim://x", "/nonexistent/trace.log"]), Some(66));
    assert_eq!(status(&["dump", "--bus", "socketcan://nosuchcan0"]), Some(74));
    let log = temp_path("bad2.log");
    std::fs::write(&log, "(1.000000) can0 1234#00\n").unwrap();
    assert_eq!(status(&["replay", "--bus", "sim://x", log.to_str().unwrap()]), Some(65));
    std::fs::remove_file(&log).unwrap();
}

#[test]
fn a_log_line_without_end_is_refused_in_bounded_memory() {
    // /dev/zero never ends its first line.
    let err = fails(&["replay", "--bus", "sim://x", "/dev/zero"]);
    assert!(err.contains("/dev/zero:1:1: the line is longer than 4096 bytes"), "{err}");
}

#[test]
fn another_process_sends_frames_to_us_over_udp() {
    let mut rx = CannelloniUdp::open(None, "127.0.0.1:0".parse().unwrap()).unwrap();
    let uri = format!("cannelloni://{}", rx.local_addr());
    let out = ccl_bus(&["send", "--bus", &uri, "123#DEADBEEF", "1ABCDE00#01", "7FF#R4"]);
    assert!(out.status.success(), "{out:?}");
    let got: Vec<String> = (0..3)
        .map(|_| {
            let r = rx.recv(Some(Duration::from_secs(5))).unwrap().unwrap();
            r.frame.to_string()
        })
        .collect();
    assert_eq!(got, ["123#DEADBEEF", "1ABCDE00#01", "7FF#R4"]);
}

#[test]
fn another_process_dumps_what_we_send_over_udp() {
    let mut tx = CannelloniUdp::open(None, "127.0.0.1:0".parse().unwrap()).unwrap();
    // A port that was free a moment ago for the child to bind.
    let child_addr = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap();
    tx.set_remote(child_addr);
    let uri = format!("cannelloni://{}?bind={child_addr}", tx.local_addr());
    let mut child = Command::new(BIN)
        .args(["dump", "--bus", &uri, "--count", "2", "--timeout", "20"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The child may not have bound yet: keep sending until it has seen two frames and exits.
    let frames =
        [CanFrame::new(CanId::Standard(0x111), &[1]).unwrap(), CanFrame::new(CanId::Extended(0x222), &[2, 2]).unwrap()];
    let start = Instant::now();
    let mut i = 0;
    while child.try_wait().unwrap().is_none() && start.elapsed() < Duration::from_secs(20) {
        tx.send(&frames[i % 2]).unwrap();
        i += 1;
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{out:?}");
    let entries = parse_log(&String::from_utf8(out.stdout).unwrap()).unwrap();
    assert_eq!(entries.len(), 2);
    assert!(entries.iter().all(|e| e.iface == "cannelloni0"));
    assert_ne!(entries[0].frame, entries[1].frame);
    assert!(entries.iter().all(|e| frames.contains(&e.frame)));
}

#[test]
fn replay_sends_a_log_to_another_endpoint() {
    let mut rx = CannelloniUdp::open(None, "127.0.0.1:0".parse().unwrap()).unwrap();
    let log = temp_path("replay.log");
    std::fs::write(&log, "(0.000000) can0 100#01\n(0.010000) can1 200#02\n(0.020000) can0 300#03\n").unwrap();
    let uri = format!("cannelloni://{}", rx.local_addr());
    let path = log.to_str().unwrap();
    let started = Instant::now();
    let out = ccl_bus(&["replay", "--bus", &uri, "--realtime", "--iface", "can0", path]);
    let took = started.elapsed();
    std::fs::remove_file(&log).unwrap();
    assert!(out.status.success(), "{out:?}");
    let a = rx.recv(Some(Duration::from_secs(5))).unwrap().unwrap();
    let b = rx.recv(Some(Duration::from_secs(5))).unwrap().unwrap();
    assert_eq!((a.frame.to_string(), b.frame.to_string()), ("100#01".into(), "300#03".into()));
    // --realtime waited out the 20 ms gap between the two can0 lines.
    assert!(took >= Duration::from_millis(20), "{took:?}");
}

#[test]
fn dump_prints_candump_lines_in_simulated_time() {
    let bus = SimNetwork::global().bus("cli-dump").unwrap();
    let mut tx = bus.endpoint();
    let f1 = CanFrame::new(CanId::Standard(0x123), &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap();
    let f2 = CanFrame::remote(CanId::Standard(0x7FF), 4).unwrap();
    tx.send(&f1).unwrap();
    tx.send(&f2).unwrap();
    let mut out = Vec::new();
    let cmd = BusCommand::Dump { bus: "sim://cli-dump".into(), count: None, timeout: Some(1.0) };
    run(cmd, &mut out).unwrap();
    let timing = BitTiming::default();
    let t1 = timing.frame_duration_ns(&f1) / 1000;
    let t2 = t1 + timing.frame_duration_ns(&f2) / 1000;
    let expected = format!("{}\n{}\n", format_line(t1, "cli-dump", &f1), format_line(t2, "cli-dump", &f2));
    assert_eq!(String::from_utf8(out).unwrap(), expected);
    assert!(expected.starts_with("(0.0000"));
    // The one-second timeout passed in simulated time.
    assert_eq!(bus.now_us(), 1_000_000);
}

#[test]
fn traces_convert_with_log2asc() {
    if Command::new("log2asc").arg("-h").output().is_err() {
        // CI installs can-utils and sets CCL_CI=1: there a missing tool is a failure.
        assert!(
            std::env::var_os("CCL_CI").is_none_or(|v| v != "1"),
            "log2asc (can-utils) is not installed, and CCL_CI=1 requires it"
        );
        eprintln!("note: log2asc (can-utils) not installed; conversion check not run (set CCL_CI=1 to fail instead)");
        return;
    }
    let log = temp_path("trace.log");
    let asc = temp_path("trace.asc");
    let frames = [
        CanFrame::new(CanId::Standard(0x123), &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap(),
        CanFrame::new(CanId::Extended(0x1ABCDE), &[1, 2]).unwrap(),
        CanFrame::remote(CanId::Standard(0x7FF), 4).unwrap(),
        CanFrame::new(CanId::Standard(0x000), &[]).unwrap(),
    ];
    let text: String =
        frames.iter().enumerate().map(|(i, f)| format_line(i as u64 * 1500, "backbone", f) + "\n").collect();
    std::fs::write(&log, &text).unwrap();
    let out = Command::new("log2asc")
        .args(["-I", log.to_str().unwrap(), "-O", asc.to_str().unwrap(), "backbone"])
        .output()
        .unwrap();
    let converted = std::fs::read_to_string(&asc).unwrap_or_default();
    let _ = std::fs::remove_file(&log);
    let _ = std::fs::remove_file(&asc);
    assert!(out.status.success(), "{out:?}");
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
    // One ASC line per frame, in order.
    let lines: Vec<&str> = converted
        .lines()
        .filter(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit()))
        .filter(|l| l.contains(" Rx ") || l.contains(" Tx "))
        .collect();
    assert_eq!(lines.len(), frames.len(), "{converted}");
    assert!(lines[0].contains("123"), "{converted}");
    assert!(lines[1].contains("1ABCDEx"), "{converted}");
    assert!(lines[2].contains(" r"), "{converted}");
}
