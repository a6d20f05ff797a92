//! The tile processes `ccl sim --processes` starts, and their supervisor: a tile process that
//! ends while the run goes on (killed, crashed, out of memory, or cut off by the world after
//! `--step-timeout`: any status but 0, which `ccl tile` exits with when the world ended the run)
//! is started again, as a tile computer's init system would, and rejoins the world as a
//! restarted tile (`tile_process_lost`, then `tile_rejoined`). A tile whose process keeps ending
//! is given up after [`MAX_RESTARTS`] starts; the world then handles it as a tile whose process
//! never came back (the run stalls or completes without it, and says so).

use std::ffi::OsString;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How often one tile's process is started again, at most, in one run.
pub const MAX_RESTARTS: u32 = 5;

/// How often the supervisor looks at its children.
const LOOK_EVERY: Duration = Duration::from_millis(20);

/// How long a child that got the world's goodbye has to exit before it is killed.
const EXIT_GRACE: Duration = Duration::from_secs(5);

/// How to start one tile's process.
struct Recipe {
    exe: PathBuf,
    args: Vec<OsString>,
    label: String,
}

impl Recipe {
    fn start(&self) -> std::io::Result<Child> {
        Command::new(&self.exe).args(&self.args).stdin(Stdio::null()).spawn()
    }
}

/// One tile's process, and how often it was started again.
struct Supervised {
    recipe: Recipe,
    child: Option<Child>,
    restarts: u32,
}

/// The running tile processes; [`TileProcesses::finish`] stops supervising and reaps them.
pub struct TileProcesses {
    stop: Arc<AtomicBool>,
    supervisor: Option<JoinHandle<Vec<Supervised>>>,
}

impl TileProcesses {
    /// Starts `ccl tile` for every `(row, col)` against the world at `world`; `extra`: arguments
    /// every tile gets (`--program F`, `--tile-output`). On an error no child is left running.
    pub fn start(exe: &Path, world: SocketAddr, tiles: &[(i32, i32)], extra: &[OsString]) -> Result<Self, String> {
        let mut all: Vec<Supervised> = Vec::new();
        for &(r, c) in tiles {
            let mut args: Vec<OsString> = vec![
                "tile".into(),
                "--id".into(),
                format!("{r},{c}").into(),
                "--world".into(),
                world.to_string().into(),
            ];
            args.extend(extra.iter().cloned());
            let recipe = Recipe { exe: exe.to_path_buf(), args, label: format!("({r},{c})") };
            match recipe.start() {
                Ok(child) => all.push(Supervised { recipe, child: Some(child), restarts: 0 }),
                Err(e) => {
                    reap(all, Duration::ZERO);
                    return Err(format!("cannot start the process of tile {}: {e}", recipe.label));
                }
            }
        }
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let supervisor = std::thread::Builder::new()
            .name("tile-supervisor".into())
            .spawn(move || supervise(all, &flag))
            .map_err(|e| format!("cannot start the supervisor of the tile processes: {e}"))?;
        Ok(TileProcesses { stop, supervisor: Some(supervisor) })
    }

    /// Stops starting processes again, then waits a little for each child (they got the world's
    /// goodbye) and kills the ones still there.
    pub fn finish(mut self) {
        self.stop_and_reap(EXIT_GRACE);
    }

    /// Stops the supervisor (once) and reaps its children, waiting up to `grace` for them.
    fn stop_and_reap(&mut self, grace: Duration) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(h) = self.supervisor.take()
            && let Ok(all) = h.join()
        {
            reap(all, grace);
        }
    }
}

impl Drop for TileProcesses {
    fn drop(&mut self) {
        // Not finished (an early return): no child outlives the world.
        self.stop_and_reap(Duration::ZERO);
    }
}

/// Until `stop`: starts again every child that ended, up to [`MAX_RESTARTS`] times each.
fn supervise(mut all: Vec<Supervised>, stop: &AtomicBool) -> Vec<Supervised> {
    while !stop.load(Ordering::SeqCst) {
        for s in all.iter_mut() {
            let Some(status) = s.child.as_mut().and_then(|c| c.try_wait().ok().flatten()) else { continue };
            s.child = None;
            // Status 0: the world ended the run and said goodbye (`ccl tile`'s exit statuses);
            // and after `stop`, the run is over whatever the status.
            if status.success() || stop.load(Ordering::SeqCst) {
                continue;
            }
            if s.restarts >= MAX_RESTARTS {
                eprintln!(
                    "ccl sim: the process of tile {} ended ({}) after {} restarts: not started again",
                    s.recipe.label,
                    describe(status),
                    s.restarts
                );
                continue;
            }
            s.restarts += 1;
            eprintln!(
                "ccl sim: the process of tile {} ended ({}); starting it again",
                s.recipe.label,
                describe(status)
            );
            match s.recipe.start() {
                Ok(c) => s.child = Some(c),
                Err(e) => eprintln!("ccl sim: cannot start the process of tile {} again: {e}", s.recipe.label),
            }
        }
        std::thread::sleep(LOOK_EVERY);
    }
    all
}

/// Waits up to `grace` for every child to exit, then kills the rest.
fn reap(all: Vec<Supervised>, grace: Duration) {
    let deadline = Instant::now() + grace;
    for mut child in all.into_iter().filter_map(|s| s.child) {
        while Instant::now() < deadline {
            if let Ok(Some(_)) = child.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = child.kill();
        let _ = child.wait();
    }
}

/// An exit status in words: its code, or the signal that ended it.
fn describe(status: ExitStatus) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(sig) = status.signal() {
            return format!("signal {sig}");
        }
    }
    match status.code() {
        Some(c) => format!("exit status {c}"),
        None => "no exit status".into(),
    }
}
