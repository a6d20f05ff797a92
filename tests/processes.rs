//! Tiles as processes, end to end with the real binary: `ccl world` and one `ccl tile` per
//! tile started by hand on loopback make the run `ccl sim` makes with the same arguments, event
//! for event; a tile process killed mid-run and started again rejoins as a restarted tile and
//! the run completes, also when the new process claims the tile before the world has noticed
//! the old one died; a second process for a tile whose process is there is refused and gives
//! up; a world whose tiles do not come says which are missing. A process that stops answering
//! (SIGSTOP) is lost after `--step-timeout`, mid-run or while its tile boots, and a new one
//! rejoins. `ccl sim --processes` starts a killed tile process again, and the run completes.
//! The world's keep-alive pings hold a waiting tile process; a world that stops answering ends
//! its tile processes after their `--world-timeout`.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_ccl");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("processes-tests-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("create the test's temporary directory");
    d.join(name)
}

fn ccl() -> Command {
    let mut c = Command::new(BIN);
    c.current_dir(ROOT).env("NO_COLOR", "1");
    c
}

/// A `ccl world` listening on a free loopback port, and that port.
struct World {
    child: Child,
    addr: String,
    stderr: BufReader<std::process::ChildStderr>,
}

impl World {
    fn start(args: &[&str]) -> World {
        let mut child = ccl()
            .args(["world", "--listen", "127.0.0.1:0", "-q", "--json"])
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start ccl world");
        let mut stderr = BufReader::new(child.stderr.take().expect("the world's stderr"));
        let mut line = String::new();
        stderr.read_line(&mut line).expect("read the world's first line");
        // "ccl world: listening on 127.0.0.1:PORT, waiting for N tile processes"
        let addr = line
            .split_whitespace()
            .find(|w| w.starts_with("127.0.0.1:"))
            .unwrap_or_else(|| panic!("the world says where it listens: {line:?}"))
            .trim_end_matches(',')
            .to_string();
        World { child, addr, stderr }
    }

    /// Reads the world's stderr up to a line that contains `what` (the world ends, and its
    /// stderr with it, within its own bounds).
    fn wait_for(&mut self, what: &str) {
        let mut seen = String::new();
        loop {
            let mut line = String::new();
            let n = self.stderr.read_line(&mut line).expect("read the world's stderr");
            assert!(n > 0, "the world ended without saying {what:?}:\n{seen}");
            if line.contains(what) {
                return;
            }
            seen.push_str(&line);
        }
    }

    /// Starts the process of tile (r, c).
    fn tile(&self, r: i32, c: i32) -> Child {
        self.tile_with(r, c, &[])
    }

    /// Starts the process of tile (r, c) with more arguments.
    fn tile_with(&self, r: i32, c: i32, extra: &[&str]) -> Child {
        self.tile_command(r, c, extra).stderr(Stdio::null()).spawn().expect("start ccl tile")
    }

    /// Starts the process of tile (r, c) with more arguments, its stderr piped.
    fn tile_piped(&self, r: i32, c: i32, extra: &[&str]) -> Child {
        self.tile_command(r, c, extra).stderr(Stdio::piped()).spawn().expect("start ccl tile")
    }

    fn tile_command(&self, r: i32, c: i32, extra: &[&str]) -> Command {
        let mut cmd = ccl();
        cmd.args(["tile", "--id", &format!("{r},{c}"), "--world", &self.addr])
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::null());
        cmd
    }

    /// Waits for the world to end (bounded), returning its exit status, JSON summary and the
    /// rest of its stderr.
    fn finish(mut self, tiles: Vec<Child>) -> (Option<i32>, serde_json::Value, String) {
        let deadline = Instant::now() + Duration::from_secs(600);
        let status = loop {
            if let Some(s) = self.child.try_wait().expect("wait for the world") {
                break s;
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                panic!("the world did not end within 600 s");
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        let mut rest = String::new();
        let _ = std::io::Read::read_to_string(&mut self.stderr, &mut rest);
        let mut out = String::new();
        let _ = std::io::Read::read_to_string(self.child.stdout.as_mut().expect("stdout"), &mut out);
        for mut t in tiles {
            // The world said goodbye: every tile process ends by itself.
            let deadline = Instant::now() + Duration::from_secs(20);
            while t.try_wait().expect("wait for a tile").is_none() {
                assert!(Instant::now() < deadline, "a tile process did not end after the world's goodbye");
                std::thread::sleep(Duration::from_millis(20));
            }
        }
        let json =
            serde_json::from_str(&out).unwrap_or_else(|e| panic!("the world prints its summary: {e}\n{out}\n{rest}"));
        (status.code(), json, rest)
    }
}

fn tiles_of(rows: i32, cols: i32) -> Vec<(i32, i32)> {
    (0..rows).flat_map(|r| (0..cols).map(move |c| (r, c))).collect()
}

/// Runs `args` in `ccl sim` and with a world and one tile process per tile, and checks that
/// both write the same events, byte for byte.
fn check_same_as_sim(name: &str, rows: i32, cols: i32, args: &[&str]) {
    let sim_events = tmp(&format!("{name}.sim.jsonl"));
    let o =
        ccl().args(["sim", "-q", "--events", sim_events.to_str().unwrap()]).args(args).output().expect("run ccl sim");
    assert_eq!(o.status.code(), Some(0), "ccl sim completes\n{}", String::from_utf8_lossy(&o.stderr));

    let world_events = tmp(&format!("{name}.world.jsonl"));
    let mut world_args = vec!["--clock", "lockstep", "--events", world_events.to_str().unwrap()];
    world_args.extend_from_slice(args);
    let world = World::start(&world_args);
    let tiles = tiles_of(rows, cols).into_iter().map(|(r, c)| world.tile(r, c)).collect();
    let (code, json, stderr) = world.finish(tiles);
    assert_eq!(code, Some(0), "the world's run completes\n{stderr}");
    assert_eq!(json["complete"], true, "{json}");
    assert!(json["pacing"].is_null(), "lockstep is not paced: {json}");
    let a = std::fs::read(&sim_events).unwrap();
    let b = std::fs::read(&world_events).unwrap();
    assert!(!a.is_empty());
    assert!(
        a == b,
        "the world's events differ from ccl sim's: {} and {}",
        sim_events.display(),
        world_events.display()
    );
}

#[test]
fn a_2x4_world_with_a_removal_and_frame_loss_makes_the_run_ccl_sim_makes() {
    check_same_as_sim(
        "wall",
        2,
        4,
        &[
            "--structure",
            "programs/structures/wall.grs",
            "--fault",
            "remove:2000:0,1:1",
            "--fault",
            "frame-loss:0.05",
            "--seed",
            "3",
        ],
    );
}

#[test]
fn a_3x3_world_with_a_drop_and_frame_loss_makes_the_run_ccl_sim_makes() {
    check_same_as_sim(
        "default",
        3,
        3,
        &["--fault", "drop:3000:1,1:A", "--fault", "restart:5000:0,2", "--fault", "frame-loss:0.1", "--seed", "10"],
    );
}

#[test]
fn a_tile_process_killed_mid_run_rejoins_and_the_run_completes() {
    let events = tmp("killed.jsonl");
    let mut world =
        World::start(&["--structure", "programs/structures/wall.grs", "--events", events.to_str().unwrap()]);
    let mut tiles: Vec<Child> = tiles_of(2, 4).into_iter().map(|(r, c)| world.tile(r, c)).collect();
    // The run takes several seconds with processes (thousands of ticks): shortly after it
    // starts, tile (1,1) is mid-run. (Before, on a busy machine, a fixed delay could end
    // before every tile had booted: that is not this test's case.)
    world.wait_for("the run starts");
    std::thread::sleep(Duration::from_millis(200));
    let victim = 4 + 1; // (1,1) in a 2x4 testbed
    tiles[victim].kill().expect("SIGKILL the process of tile (1,1)");
    let _ = tiles[victim].wait();
    tiles[victim] = world.tile(1, 1);
    let (code, json, stderr) = world.finish(tiles);
    assert_eq!(json["complete"], true, "{json}\n{stderr}");
    assert_eq!(code, Some(0), "a lost process that rejoined does not fail the run\n{stderr}");
    let lost = the_lost_process(&json);
    assert_eq!((lost["row"].as_i64(), lost["col"].as_i64()), (Some(1), Some(1)));
    assert!(lost["rejoined"].as_u64() > lost["tick"].as_u64(), "{json}");
    events_say_it_was_lost_and_rejoined(&events);
    assert!(json["tile_errors"].as_array().is_some_and(|e| e.is_empty()), "{json}");
}

/// The summary's lost tile process, which must be the only one.
fn the_lost_process(json: &serde_json::Value) -> &serde_json::Value {
    let lost = json["tile_processes_lost"].as_array().expect("the summary lists the lost process");
    assert_eq!(lost.len(), 1, "{json}");
    &lost[0]
}

/// The event log at `events` says a tile's process went away and that it rejoined.
fn events_say_it_was_lost_and_rejoined(events: &std::path::Path) {
    let log = std::fs::read_to_string(events).unwrap();
    assert!(log.contains("\"tile_process_lost\""), "the events say the process went away");
    assert!(log.contains("\"tile_rejoined\""), "the events say it rejoined");
}

/// Sends `signal` to `child`.
#[cfg(unix)]
fn signal(child: &Child, signal: nix::sys::signal::Signal) {
    let pid = nix::unistd::Pid::from_raw(child.id() as i32);
    nix::sys::signal::kill(pid, signal).expect("signal a process");
}

#[cfg(unix)]
#[test]
fn a_process_that_claims_a_tile_before_the_world_saw_its_old_one_die_takes_over() {
    use nix::sys::signal::Signal;
    // The world cannot notice the death of (1,1)'s process while it waits for (1,2)'s step:
    // stopped, (1,2) holds the world in the middle of a tick, after (1,1) has stepped. The new
    // process of (1,1) knocks meanwhile; when (1,2) goes on, the world judges the claim before
    // it steps (1,1) again, with the old connection still in place (it used to refuse the new
    // process: "tile (1,1) has a process already").
    let mut world = World::start(&["--structure", "programs/structures/wall.grs"]);
    let mut tiles: Vec<Child> = tiles_of(2, 4).into_iter().map(|(r, c)| world.tile(r, c)).collect();
    world.wait_for("the run starts");
    std::thread::sleep(Duration::from_millis(200));
    let (victim, holder) = (4 + 1, 4 + 2);
    signal(&tiles[holder], Signal::SIGSTOP);
    std::thread::sleep(Duration::from_millis(300));
    tiles[victim].kill().expect("SIGKILL the process of tile (1,1)");
    let _ = tiles[victim].wait();
    tiles[victim] = world.tile(1, 1);
    std::thread::sleep(Duration::from_millis(700));
    signal(&tiles[holder], Signal::SIGCONT);
    let (code, json, stderr) = world.finish(tiles);
    assert_eq!(json["complete"], true, "{json}\n{stderr}");
    assert_eq!(code, Some(0), "{json}\n{stderr}");
    let lost = the_lost_process(&json);
    assert!(lost["rejoined"].as_u64() > lost["tick"].as_u64(), "{json}");
}

/// Kills a process (SIGKILL) that is still there after a bound, unless dropped first: a world
/// that hangs ends the test (its stderr closes) instead of holding it for ever.
#[cfg(unix)]
struct Watchdog(std::sync::Arc<std::sync::atomic::AtomicBool>);

#[cfg(unix)]
impl Watchdog {
    fn new(child: &Child, after: Duration) -> Watchdog {
        use std::sync::atomic::Ordering;
        let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let seen = done.clone();
        let pid = nix::unistd::Pid::from_raw(child.id() as i32);
        std::thread::spawn(move || {
            let deadline = Instant::now() + after;
            while Instant::now() < deadline {
                if seen.load(Ordering::SeqCst) {
                    return;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            if !seen.load(Ordering::SeqCst) {
                let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGKILL);
            }
        });
        Watchdog(done)
    }
}

#[cfg(unix)]
impl Drop for Watchdog {
    fn drop(&mut self) {
        self.0.store(true, std::sync::atomic::Ordering::SeqCst);
    }
}

/// Waits (bounded) for `child` to end; its exit status and stderr.
#[cfg(unix)]
fn ended(mut child: Child, within: Duration) -> (Option<i32>, String) {
    let deadline = Instant::now() + within;
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait for a process") {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("a process did not end within {within:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut text = String::new();
    if let Some(e) = child.stderr.as_mut() {
        let _ = std::io::Read::read_to_string(e, &mut text);
    }
    (status.code(), text)
}

/// Two processes for one tile: waits (30 s at most) until one of them ends, the one refused;
/// returns it first and the one that kept the tile second.
fn first_to_end(mut a: Child, mut b: Child) -> (Child, Child) {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        if a.try_wait().expect("wait for a tile").is_some() {
            return (a, b);
        }
        if b.try_wait().expect("wait for a tile").is_some() {
            return (b, a);
        }
        assert!(Instant::now() < deadline, "neither process of the tile gave up");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[cfg(unix)]
#[test]
fn a_tile_process_that_stops_answering_is_lost_after_the_step_timeout_and_a_new_one_rejoins() {
    use nix::sys::signal::Signal;
    // Stopped, (1,1)'s process keeps its connection open but never answers: the world gives up
    // on its step after --step-timeout (it used to wait for ever), logs the lost process and
    // goes on; woken, the process finds its connection closed and exits; a new one rejoins.
    let events = tmp("hung.jsonl");
    let mut world = World::start(&[
        "--structure",
        "programs/structures/wall.grs",
        "--step-timeout",
        "2",
        "--events",
        events.to_str().unwrap(),
    ]);
    let victim = 4 + 1; // (1,1) in a 2x4 testbed
    let mut tiles: Vec<Child> = tiles_of(2, 4)
        .into_iter()
        .map(|(r, c)| if (r, c) == (1, 1) { world.tile_piped(r, c, &[]) } else { world.tile(r, c) })
        .collect();
    let dog = Watchdog::new(&world.child, Duration::from_secs(120));
    world.wait_for("the run starts");
    std::thread::sleep(Duration::from_millis(200));
    let stopped = Instant::now();
    signal(&tiles[victim], Signal::SIGSTOP);
    world.wait_for("the process of tile (1,1) went away");
    let took = stopped.elapsed();
    assert!(took > Duration::from_secs(1), "the world waited for the step timeout: {took:?}");
    assert!(took < Duration::from_secs(60), "the world gave up on the stopped process within bounds: {took:?}");
    drop(dog);
    let old = std::mem::replace(&mut tiles[victim], world.tile(1, 1));
    signal(&old, Signal::SIGCONT);
    let (code, text) = ended(old, Duration::from_secs(30));
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("the world closed the connection without a goodbye"), "{text}");
    assert!(text.contains("--step-timeout"), "{text}");
    let (code, json, stderr) = world.finish(tiles);
    assert_eq!(json["complete"], true, "{json}\n{stderr}");
    assert_eq!(code, Some(0), "a lost process that rejoined does not fail the run\n{stderr}");
    let lost = the_lost_process(&json);
    assert_eq!((lost["row"].as_i64(), lost["col"].as_i64()), (Some(1), Some(1)));
    assert!(lost["why"].as_str().is_some_and(|w| w.contains("did not answer within 2 s")), "{json}");
    assert!(lost["rejoined"].as_u64() > lost["tick"].as_u64(), "{json}");
    assert!(json["tile_errors"].as_array().is_some_and(|e| e.is_empty()), "{json}");
    events_say_it_was_lost_and_rejoined(&events);
}

#[cfg(unix)]
#[test]
fn a_tile_process_lost_while_its_tile_boots_is_a_lost_process_and_a_new_one_rejoins() {
    use nix::sys::signal::Signal;
    // The process of (0,0) is welcomed (a second one for the tile is refused: the first
    // answers), then stopped before the world boots the tiles: its boot does not answer within
    // --step-timeout, no new process comes within --wait, and the tile is a lost process at
    // tick 0 (it used to be a tile error), which a process that comes once the run has started
    // rejoins.
    let events = tmp("bootlost.jsonl");
    let mut world = World::start(&[
        "--structure",
        "programs/structures/beam.grs",
        "--step-timeout",
        "2",
        "--wait",
        "8",
        "--events",
        events.to_str().unwrap(),
    ]);
    let dog = Watchdog::new(&world.child, Duration::from_secs(120));
    let a = world.tile_with(0, 0, &["--connect-timeout", "1"]);
    let b = world.tile_with(0, 0, &["--connect-timeout", "1"]);
    let (mut refused, mut holder) = first_to_end(a, b);
    assert_eq!(refused.wait().expect("wait for the refused tile").code(), Some(1));
    signal(&holder, Signal::SIGSTOP);
    let mut tiles = vec![world.tile(0, 1), world.tile(0, 2)];
    world.wait_for("no new process came for tile (0,0)");
    world.wait_for("the run starts");
    drop(dog);
    tiles.push(world.tile(0, 0));
    let (code, json, stderr) = world.finish(tiles);
    let _ = holder.kill();
    let _ = holder.wait();
    assert_eq!(json["complete"], true, "{json}\n{stderr}");
    assert_eq!(code, Some(0), "{json}\n{stderr}");
    let lost = the_lost_process(&json);
    assert_eq!((lost["row"].as_i64(), lost["col"].as_i64(), lost["tick"].as_u64()), (Some(0), Some(0), Some(0)));
    assert!(lost["why"].as_str().is_some_and(|w| w.contains("did not answer within 2 s")), "{json}");
    assert!(lost["rejoined"].as_u64().is_some(), "{json}");
    assert!(json["tile_errors"].as_array().is_some_and(|e| e.is_empty()), "not a tile error: {json}");
    let log = std::fs::read_to_string(&events).unwrap();
    let first =
        log.lines().find(|l| l.contains("\"tile_process_lost\"")).expect("the events say the process went away");
    assert!(first.contains("\"tick\":0,"), "{first}");
    assert!(!log.contains("\"tile_error\""), "not a tile error");
    assert!(log.contains("\"tile_rejoined\""), "the events say it rejoined");
}

#[test]
fn a_tile_process_killed_before_the_run_is_replaced_and_the_run_is_undisturbed() {
    // (1,1)'s first process joins and dies while the world still waits for the other tiles;
    // a new one for (1,1) takes its place (it used to be refused), and the run is the one
    // with no process lost.
    let world = World::start(&["--structure", "programs/structures/wall.grs"]);
    let mut first = world.tile(1, 1);
    std::thread::sleep(Duration::from_millis(500));
    first.kill().expect("SIGKILL the first process of tile (1,1)");
    let _ = first.wait();
    let again = world.tile(1, 1);
    std::thread::sleep(Duration::from_millis(300));
    let mut tiles: Vec<Child> =
        tiles_of(2, 4).into_iter().filter(|&rc| rc != (1, 1)).map(|(r, c)| world.tile(r, c)).collect();
    tiles.push(again);
    let (code, json, stderr) = world.finish(tiles);
    assert_eq!(json["complete"], true, "{json}\n{stderr}");
    assert_eq!(code, Some(0), "{json}\n{stderr}");
    assert!(json["tile_processes_lost"].as_array().is_none_or(|l| l.is_empty()), "{json}");
    assert!(json["tile_errors"].as_array().is_some_and(|e| e.is_empty()), "{json}");
}

#[test]
fn a_second_process_for_a_tile_whose_process_answers_is_refused_and_gives_up() {
    let mut world = World::start(&["--structure", "programs/structures/beam.grs", "--wait", "20"]);
    let start = |w: &World| {
        ccl()
            .args(["tile", "--id", "0,0", "--world", &w.addr, "--connect-timeout", "2"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start ccl tile")
    };
    let a = start(&world);
    std::thread::sleep(Duration::from_millis(500));
    let b = start(&world);
    // One of the two has the tile (the first, unless it came late); the other is refused, tries
    // again for its 2 s, and gives up.
    let (mut refused, mut kept) = first_to_end(a, b);
    let status = refused.wait().expect("wait for the refused tile");
    let mut text = String::new();
    let _ = std::io::Read::read_to_string(refused.stderr.as_mut().unwrap(), &mut text);
    assert_eq!(status.code(), Some(1), "{text}");
    assert!(text.contains("tile (0,0) has a process already"), "{text}");
    assert!(text.contains("gave up joining after 2 s"), "{text}");
    assert!(kept.try_wait().expect("wait for a tile").is_none(), "the process that has the tile stays");
    for c in [&mut kept, &mut world.child] {
        let _ = c.kill();
        let _ = c.wait();
    }
}

#[test]
fn a_world_whose_tiles_do_not_come_names_the_missing_ones() {
    let world = World::start(&["--structure", "programs/structures/beam.grs", "--wait", "2"]);
    let tiles = vec![world.tile(0, 0)];
    let started = Instant::now();
    let mut child = world.child;
    let status = child.wait().expect("wait for the world");
    assert!(started.elapsed() < Duration::from_secs(30), "the wait is bounded");
    let mut rest = String::new();
    let mut stderr = world.stderr;
    let _ = std::io::Read::read_to_string(&mut stderr, &mut rest);
    assert_eq!(status.code(), Some(1), "{rest}");
    assert!(rest.contains("no tile process came for 2 of 3 tiles"), "{rest}");
    assert!(rest.contains("(0,1) (0,2)"), "{rest}");
    for mut t in tiles {
        let _ = t.kill();
        let _ = t.wait();
    }
}

#[test]
fn ccl_sim_processes_makes_the_same_events_as_ccl_sim() {
    let a = tmp("inproc.jsonl");
    let b = tmp("procs.jsonl");
    let args = ["--structure", "programs/structures/column.grs", "--fault", "restart:400:0,0"];
    for (file, extra) in [(&a, None), (&b, Some("--processes"))] {
        let mut c = ccl();
        c.args(["sim", "-q", "--events", file.to_str().unwrap()]).args(args);
        if let Some(x) = extra {
            c.arg(x);
        }
        let o = c.output().expect("run ccl sim");
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn a_world_on_the_real_clock_paces_every_tick_to_10_ms_and_completes() {
    let world = World::start(&["--clock", "real", "--structure", "programs/structures/single.grs"]);
    let started = Instant::now();
    let tiles = vec![world.tile(0, 0)];
    let (code, json, stderr) = world.finish(tiles);
    let took = started.elapsed();
    assert_eq!(code, Some(0), "{json}\n{stderr}");
    assert_eq!(json["complete"], true, "{json}");
    let ticks = json["ticks"].as_u64().unwrap();
    assert_eq!(json["pacing"]["ticks"].as_u64(), Some(ticks), "every tick paced: {json}");
    let simulated = Duration::from_millis(ticks * 10);
    assert!(took >= simulated, "{ticks} ticks ({simulated:?}) took only {took:?} of wall-clock time");
}

#[test]
fn a_tile_late_for_its_ticks_on_the_real_clock_is_counted_and_no_tick_is_skipped() {
    // Every step of this program takes several ticks' worth of time in a debug build.
    let slow = tmp("slow.ccl");
    std::fs::write(
        &slow,
        "include standard\n\nprogram slow() := {\n    k := 0;\n    true : { k := k + foldl (lambda acc . lambda x . acc + x) 0 (makelist 2000000 1) };\n};\n\nprogram main() := slow();\n",
    )
    .unwrap();
    let slow = slow.to_str().unwrap();
    let world = World::start(&[
        "--clock",
        "real",
        "--structure",
        "programs/structures/single.grs",
        "--program",
        slow,
        "--max-ticks",
        "30",
    ]);
    let tiles = vec![world.tile_with(0, 0, &["--program", slow])];
    let (_, json, stderr) = world.finish(tiles);
    assert_eq!(json["ending"], "tick_limit", "{json}\n{stderr}");
    assert_eq!(json["ticks"], 30, "{json}");
    let pacing = &json["pacing"];
    assert_eq!(pacing["ticks"], 30, "no tick skipped: {json}");
    let late = pacing["late_tiles"].as_array().expect("the late tile is reported");
    assert_eq!(late.len(), 1, "{json}");
    assert_eq!(
        (late[0]["tile"].as_u64(), late[0]["row"].as_i64(), late[0]["col"].as_i64()),
        (Some(0), Some(0), Some(0))
    );
    assert!(late[0]["late_steps"].as_u64().unwrap() >= 10, "{json}");
    assert!(pacing["late_ticks"].as_u64().unwrap() >= 10, "{json}");
}

/// The pid of a child of `parent` whose command line contains `marker` (Linux's /proc).
#[cfg(target_os = "linux")]
fn child_process(parent: u32, marker: &str) -> Option<i32> {
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|d| {
        let pid: i32 = d.file_name().to_str()?.parse().ok()?;
        let stat = std::fs::read_to_string(d.path().join("stat")).ok()?;
        // "pid (comm) state ppid ...": the name may hold spaces, the fields after ')' do not.
        let ppid: u32 = stat.rsplit_once(')')?.1.split_whitespace().nth(1)?.parse().ok()?;
        let cmdline = std::fs::read(d.path().join("cmdline")).ok()?;
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        (ppid == parent && cmdline.contains(marker)).then_some(pid)
    })
}

#[cfg(target_os = "linux")]
#[test]
fn ccl_sim_processes_starts_a_killed_tile_process_again_and_the_run_completes() {
    let summary = tmp("respawn.json");
    let child = ccl()
        .args(["sim", "-q", "--processes", "--structure", "programs/structures/wall.grs", "--json"])
        .stdout(std::fs::File::create(&summary).expect("create the summary file"))
        .stderr(Stdio::piped())
        .spawn()
        .expect("start ccl sim --processes");
    let deadline = Instant::now() + Duration::from_secs(30);
    let victim = loop {
        if let Some(pid) = child_process(child.id(), "--id 1,1") {
            break pid;
        }
        assert!(Instant::now() < deadline, "ccl sim started no process for tile (1,1)");
        std::thread::sleep(Duration::from_millis(10));
    };
    // The run takes seconds with processes: shortly after the process started, it is booting or
    // mid-run; either way the supervisor starts it again.
    std::thread::sleep(Duration::from_millis(300));
    let pid = nix::unistd::Pid::from_raw(victim);
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGKILL).expect("SIGKILL the process of tile (1,1)");
    let (code, stderr) = ended(child, Duration::from_secs(120));
    assert!(
        stderr.contains("the process of tile (1,1) ended (signal 9); starting it again"),
        "the supervisor says what it did\n{stderr}"
    );
    assert_eq!(code, Some(0), "{stderr}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).expect("read the summary")).expect("JSON summary");
    assert_eq!(json["complete"], true, "{json}\n{stderr}");
    // Killed mid-run, the tile is a lost process that rejoined; killed before the world had
    // every tile (rare), the new process simply took its place.
    for lost in json["tile_processes_lost"].as_array().expect("the summary lists lost processes") {
        assert_eq!((lost["row"].as_i64(), lost["col"].as_i64()), (Some(1), Some(1)), "{json}");
        assert!(lost["rejoined"].as_u64() > lost["tick"].as_u64(), "{json}");
    }
}

#[cfg(unix)]
#[test]
fn tile_processes_outlive_a_long_wait_for_the_others_and_end_when_their_world_stops_answering() {
    use nix::sys::signal::Signal;
    let mut world = World::start(&["--structure", "programs/structures/wall.grs"]);
    let silence = ["--world-timeout", "7"];
    // The world pings a tile process it has not written to for 5 s: waiting longer than the
    // process's --world-timeout for the other tiles to come does not end it.
    let mut first = world.tile_piped(0, 0, &silence);
    std::thread::sleep(Duration::from_secs(9));
    assert!(first.try_wait().expect("look at the first tile").is_none(), "a waiting tile process was kept alive");
    let mut tiles = vec![first];
    tiles.extend(tiles_of(2, 4).into_iter().skip(1).map(|(r, c)| world.tile_piped(r, c, &silence)));
    world.wait_for("the run starts");
    // A world that stops (SIGSTOP: its connections stay open) ends its tile processes after
    // their --world-timeout, each with a clear reason, instead of leaving them waiting for ever.
    signal(&world.child, Signal::SIGSTOP);
    let started = Instant::now();
    for t in tiles {
        let (code, stderr) = ended(t, Duration::from_secs(60));
        assert_eq!(code, Some(1), "{stderr}");
        assert!(stderr.contains("the world said nothing for 7 s (--world-timeout)"), "{stderr}");
    }
    assert!(started.elapsed() >= Duration::from_secs(6), "not before their timeout: {:?}", started.elapsed());
    signal(&world.child, Signal::SIGKILL);
    let _ = world.child.wait();
}
