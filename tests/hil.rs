//! Hardware in the loop, end to end with the real binary over cannelloni on 127.0.0.1 (this
//! machine's stand-in for a CAN gateway): a silent arm bus is refused before the run starts,
//! naming the tile and the bus; a run against virtual servos that lag, jitter and lose frames
//! (`ccl bus ckbot-sim`) completes on the wall clock; modules that go silent mid-run fault their
//! arms and end the run with an error naming the tile and the bus; `ccl tile` in hardware mode
//! (`--backbone URI --arm URI`, no world process) builds its structure on those buses, and
//! receives and answers backbone messages from the real bus.
//!
//! Every run here is bounded (a one-tile structure, a few seconds of real time) and every
//! process is one this file started, ended by its handle.

use std::net::UdpSocket;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_ccl");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn ccl() -> Command {
    let mut c = Command::new(BIN);
    c.current_dir(ROOT).env("NO_COLOR", "1");
    c
}

/// Two UDP ports free on 127.0.0.1 right now (the OS picks them).
fn two_ports() -> (u16, u16) {
    let a = UdpSocket::bind("127.0.0.1:0").expect("bind a loopback UDP port");
    let b = UdpSocket::bind("127.0.0.1:0").expect("bind a loopback UDP port");
    (a.local_addr().unwrap().port(), b.local_addr().unwrap().port())
}

/// The simulator's end of a cannelloni link (`sim` binds, sends to `peer`) and the peer's.
fn link() -> (String, String) {
    let (sim, peer) = two_ports();
    (
        format!("cannelloni://127.0.0.1:{peer}?bind=127.0.0.1:{sim}"),
        format!("cannelloni://127.0.0.1:{sim}?bind=127.0.0.1:{peer}"),
    )
}

/// Waits for `child` at most `limit`, killing it (by its handle) if it is still running.
fn wait_bounded(mut child: Child, limit: Duration) -> (Output, Duration) {
    let t0 = Instant::now();
    loop {
        if child.try_wait().expect("wait for ccl").is_some() {
            break;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().expect("collect ccl's output");
            panic!("ccl did not end within {limit:?}: {}", String::from_utf8_lossy(&out.stderr));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let took = t0.elapsed();
    (child.wait_with_output().expect("collect ccl's output"), took)
}

/// A virtual servo peer on `uri` for `secs` seconds.
struct Peer(Child);

impl Peer {
    fn start(uri: &str, extra: &[&str], secs: u32) -> Peer {
        let child = ccl()
            .args(["bus", "ckbot-sim", "--bus", uri, "--duration", &secs.to_string()])
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start ccl bus ckbot-sim");
        // Its socket is bound before the simulator's first frame matters: the simulator waits
        // up to 3 s for the modules' first heartbeats anyway.
        Peer(child)
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn sim_json(args: &[&str], limit: Duration) -> (Option<i32>, serde_json::Value, String, Duration) {
    let child = ccl()
        .args(["sim", "-q", "--json"])
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start ccl sim");
    let (out, took) = wait_bounded(child, limit);
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let json = serde_json::from_str(stdout.trim())
        .unwrap_or_else(|e| panic!("ccl sim prints its JSON summary ({e}): {stdout}\n{stderr}"));
    (out.status.code(), json, stderr, took)
}

#[test]
fn a_silent_arm_bus_is_refused_within_10_s_naming_the_tile_and_the_bus() {
    let (uri, _) = link();
    let child = ccl()
        .args(["sim", "--hil", &format!("1,1:arm={uri}")])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start ccl sim");
    let (out, took) = wait_bounded(child, Duration::from_secs(30));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(took < Duration::from_secs(10), "refused after {took:?}");
    assert!(err.contains("hardware tile (1,1)"), "names the tile: {err}");
    assert!(err.contains(&uri), "names the bus: {err}");
    assert!(err.contains("no CKBot module answered"), "says why: {err}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(out.stdout.is_empty(), "nothing ran: {}", String::from_utf8_lossy(&out.stdout));
}

#[test]
fn a_run_against_lagging_noisy_lossy_servos_completes_on_the_wall_clock() {
    let (uri, peer_uri) = link();
    let _peer = Peer::start(
        &peer_uri,
        &["--lag-ms", "80", "--noise-deg", "0.5", "--loss", "0.05", "--command-loss", "0.05", "--seed", "7"],
        120,
    );
    let (code, j, err, took) = sim_json(
        &["--structure", "programs/structures/single.grs", "--hil", &format!("0,0:arm={uri}")],
        Duration::from_secs(90),
    );
    assert_eq!(code, Some(0), "{err}\n{j}");
    assert_eq!(j["ending"], "complete", "{j}");
    assert!(j["hardware_errors"].is_null(), "{j}");
    // The clock was real: every tick paced, and the run took at least its simulated time.
    let ticks = j["ticks"].as_u64().unwrap();
    let pacing = &j["pacing"];
    assert_eq!(pacing["ticks"].as_u64(), Some(ticks), "{j}");
    assert!(pacing["late_ticks"].is_u64() && pacing["max_late_us"].is_u64(), "{j}");
    let simulated = Duration::from_millis(ticks * 10);
    assert!(took >= simulated, "{ticks} ticks ({simulated:?}) took only {took:?} of wall-clock time");
    // Frames went both ways over the link, on the tile's arm bus.
    let arm = j["buses"].as_array().unwrap().iter().find(|b| b["bus"] == "arm0").expect("arm0 in buses");
    assert_eq!(arm["uri"], uri.as_str(), "{j}");
    assert!(arm["frames"].as_u64().unwrap() > 1000, "{j}");
}

#[test]
fn modules_that_go_silent_mid_run_fault_their_arms_and_end_the_run_naming_tile_and_bus() {
    let (uri, peer_uri) = link();
    // The peer answers for 3 s, then goes away: the run is refused nothing, then loses it.
    let _peer = Peer::start(&peer_uri, &["--lag-ms", "40"], 3);
    let (code, j, err, took) = sim_json(
        &["--structure", "programs/structures/single.grs", "--hil", &format!("0,0:arm={uri}")],
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(1), "{err}\n{j}");
    assert_eq!(j["ending"], "hardware_fault", "{j}");
    assert!(took < Duration::from_secs(20), "ended after {took:?}");
    let errors = j["hardware_errors"].as_array().expect("hardware_errors");
    assert!(!errors.is_empty(), "{j}");
    for e in errors {
        let m = e["message"].as_str().unwrap();
        assert!(m.starts_with(&format!("hardware tile (0,0): arm bus {uri}: arm ")), "{m}");
        assert!(m.contains("stopped answering"), "{m}");
        assert!(err.contains(m), "each is on stderr too: {err}");
    }
    // The tile program sees its arms as "fault" (what arm_state() returns).
    let arms = j["diagnosis"]["tiles"][0]["arms"].as_array().expect("diagnosis of the tile");
    assert!(arms.iter().all(|a| a["state"] == "fault"), "{arms:?}");
}

#[test]
fn the_tile_program_reads_fault_from_an_arm_whose_modules_went_silent() {
    let (uri, peer_uri) = link();
    let _peer = Peer::start(&peer_uri, &[], 2);
    let events =
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("hil-watch-{}.jsonl", std::process::id()));
    let (code, j, err, _) = sim_json(
        &[
            "--structure",
            "programs/structures/single.grs",
            "--program",
            "tests/hil/watch_arm.ccl",
            "--hil",
            &format!("0,0:arm={uri}"),
            "--events",
            events.to_str().unwrap(),
        ],
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(1), "{err}\n{j}");
    assert_eq!(j["ending"], "hardware_fault", "{j}");
    let log = std::fs::read_to_string(&events).expect("the event log");
    let fault = log.lines().position(|l| l.contains("\"hardware_fault\"") && l.contains("arm A"));
    let saw = log.lines().position(|l| l.contains("\"saw\"") && l.contains("arm A fault"));
    assert!(fault.is_some() && saw.is_some(), "the program saw the fault after the bus reported it:\n{log}");
    assert!(saw > fault, "{log}");
}

/// `ccl tile` in hardware mode (no world process): this tile's program on real buses.
fn hardware_tile(args: &[&str]) -> Child {
    ccl()
        .args(["tile", "--id", "0,0", "--structure", "programs/structures/single.grs"])
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start ccl tile")
}

#[test]
fn a_hardware_tile_process_builds_its_structure_on_real_arm_and_backbone_buses() {
    let (arm, arm_peer) = link();
    let (backbone, backbone_peer) = link();
    let _peer = Peer::start(&arm_peer, &["--lag-ms", "80", "--noise-deg", "0.5", "--loss", "0.05"], 120);
    // The other end of the backbone: whatever the tile sends waits in this socket's buffer.
    let mut other = ccl_bus::open_bus(&backbone_peer).expect("open the other end of the backbone");
    let child = hardware_tile(&["--backbone", &backbone, "--arm", &arm, "--json", "-q"]);
    let (out, took) = wait_bounded(child, Duration::from_secs(90));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}\n{stdout}");
    let j: serde_json::Value = serde_json::from_str(stdout.trim()).expect("the tile prints its JSON summary");
    assert_eq!(j["ending"], "complete", "{j}");
    let ticks = j["ticks"].as_u64().unwrap();
    assert!(took >= Duration::from_millis(ticks * 10), "real time: {ticks} ticks in {took:?}");
    let buses = j["buses"].as_array().unwrap();
    assert!(buses.iter().any(|b| b["bus"] == "backbone" && b["uri"] == backbone.as_str()), "{j}");
    assert!(buses.iter().any(|b| b["bus"] == "arm0" && b["uri"] == arm.as_str()), "{j}");
    // The tile program's backbone messages went out on the real bus.
    let mut frames = 0;
    while let Ok(Some(rx)) = other.recv(Some(Duration::from_millis(200))) {
        assert!(rx.frame.id().is_extended(), "backbone frames have extended ids: {rx:?}");
        frames += 1;
    }
    assert!(frames > 10, "only {frames} backbone frames reached the other end");
}

#[test]
fn a_hardware_tile_process_receives_backbone_messages_and_answers_them() {
    let (backbone, backbone_peer) = link();
    let other = ccl_bus::open_bus(&backbone_peer).expect("open the other end of the backbone");
    let mut node = ccl_bus::backbone::BackboneNode::new(other, 5).expect("tile 5 on the backbone");
    let child = hardware_tile(&["--backbone", &backbone, "--program", "tests/hil/echo.ccl", "-q"]);
    // Sent again until answered (the tile process may not be listening yet).
    let deadline = Instant::now() + Duration::from_secs(30);
    let reply = loop {
        assert!(Instant::now() < deadline, "no answer from the tile within 30 s");
        node.send(0, 42, 3, &[7, -8]).expect("send to tile 0");
        std::thread::sleep(Duration::from_millis(100));
        if let Some(m) = node.recv().expect("read the backbone") {
            break m;
        }
    };
    assert_eq!((reply.id.source, reply.id.msg_type, reply.values.clone()), (0, 43, vec![7, -8]));
    // The program exits once it answered: the process ends by itself.
    let (out, _) = wait_bounded(child, Duration::from_secs(30));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[path = "../runtime/bus/tests/support/phidget_wheel.rs"]
mod phidget_wheel;

/// `ccl sim` with tile (0,0)'s inputs on the Phidget device `device`, libphidget22 from `lib`
/// (`None`: the system's): its exit status and stderr.
fn sim_with_phidget(device: &str, lib: Option<&std::path::Path>) -> (Option<i32>, String) {
    let mut c = ccl();
    c.args(["sim", "--structure", "programs/structures/single.grs", "--hil", &format!("0,0:inputs=phidget:{device}")]);
    match lib {
        Some(l) => c.env("CCL_PHIDGET_LIB", l),
        None => c.env_remove("CCL_PHIDGET_LIB"),
    };
    let child = c.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("start ccl sim");
    let (out, _) = wait_bounded(child, Duration::from_secs(30));
    assert!(out.stdout.is_empty(), "nothing ran: {}", String::from_utf8_lossy(&out.stdout));
    (out.status.code(), String::from_utf8_lossy(&out.stderr).to_string())
}

#[test]
fn a_missing_phidget_board_is_one_line_naming_the_tile_and_the_device() {
    let Some(lib) = phidget_wheel::library() else { return };
    let (code, err) = sim_with_phidget("424242", lib.as_deref());
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(
        err,
        "ccl sim: hardware tile (0,0): Phidget digital input (serial 424242, channel 0): no device attached within 2000 ms\n"
    );
    let (code, err) = sim_with_phidget("424243:hub=2", lib.as_deref());
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(
        err,
        "ccl sim: hardware tile (0,0): Phidget digital input (hub 424243 port 2, channel 0): no device attached within 2000 ms\n"
    );
}

#[test]
fn a_missing_phidget_library_is_one_line_saying_how_to_give_it() {
    let missing = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("no-such-dir").join("libphidget22.so");
    let (code, err) = sim_with_phidget("424242", Some(&missing));
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.starts_with(&format!(
            "ccl sim: hardware tile (0,0): cannot load libphidget22 (tried {})",
            missing.display()
        )),
        "{err}"
    );
    assert!(err.ends_with("install it or set CCL_PHIDGET_LIB to its path\n"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}
