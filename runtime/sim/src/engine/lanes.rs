//! Stepping the tiles of a tick on several threads (`--threads`), with the same run as on one.
//!
//! The tiles are dealt to lanes by column: lane `k` steps the tiles of every column `c` with
//! `c % lanes == k`, in tile-id order, and the engine's thread is lane 0. A lane's thread owns
//! its tiles' runtimes for the whole run (they are booted there: a runtime's values cannot
//! cross threads); the world, the arm buses and the backbone nodes are [`Shared`], taken by
//! whichever thread steps the tile they belong to.
//!
//! Why the run is the one a single thread makes, event for event and frame for frame: during
//! the steps of a tick a tile changes only its own state in the world (arms, last error, lift
//! request), its own arm bus and backbone node, and, for a pass, the same arm and arm bus of
//! the tile behind or in front, which is in its column and so in its lane, stepped before or
//! after it in the same order as on one thread. What it reads of the rest (the placed
//! elements, the lift, the floor, the clock) changes only between the steps, in
//! [`World::advance`](crate::world::World::advance). Its frames go into its own transmit
//! queue of its segment; the bus arbitrates by identifier and each identifier names its
//! sender, so the order in which two lanes queue frames does not decide which goes first.
//! Counters only add up. Events are held per tile while the lanes step
//! ([`EventLog::stage`](crate::events::EventLog::stage)) and logged in tile order after; tile
//! errors are recorded in tile order. `tests/threads.rs` compares the events, frames and
//! summaries of runs on one and several threads.

use super::setup::{BootSpec, SetupError, boot_local};
use crate::natives::TileCtx;
use crate::slot::Tile;
use crate::tile::Signals;
use crate::world::Wakes;
use ccl_bus::sim::SimBus;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The lane that steps the tiles of column `col` when there are `lanes`.
pub(super) fn lane_of(col: i32, lanes: usize) -> usize {
    col.rem_euclid(i32::try_from(lanes.max(1)).unwrap_or(i32::MAX)) as usize
}

/// What one tile's turn in a tick came to.
pub(super) enum Turn {
    /// Its step would have done nothing: left out.
    LeftOut,
    /// It stopped or exited before: nothing to do.
    Passed,
    /// It stepped; `Err` with the rendered diagnostic when it stopped on an error.
    Stepped(Result<(), String>),
}

/// What a tile's turn reads and keeps besides the tile: the signals its last step ended with,
/// the tick it sleeps until, its wake flag.
pub(super) struct TurnState<'a> {
    pub seen: &'a mut Option<Signals>,
    pub asleep: &'a mut u64,
    pub wake: &'a AtomicBool,
}

/// One tile's turn in tick `tick`: stepped unless it sleeps and nothing it can see changed.
/// `sleep` lets a tile sleep until its clock guards are due ([`super::SimSetup::sleep`]).
pub(super) fn take_turn(t: &mut Tile, ctx: &TileCtx, st: TurnState, tick: u64, sleep: bool, color: bool) -> Turn {
    // Asleep, and nothing it can see changed (no frame arrived, the world did not touch its
    // arms or inputs): its signals are as its last step left them, so the look below would
    // find nothing to raise.
    if tick < *st.asleep && !st.wake.load(Ordering::Relaxed) {
        #[cfg(debug_assertions)]
        {
            let touch = Signals::before_step(ctx).touches(st.seen.as_ref(), ctx.inputs.is_some());
            debug_assert!(touch.is_empty(), "tile {} changed without a wake: {touch:?}", ctx.id);
        }
        return Turn::LeftOut;
    }
    st.wake.store(false, Ordering::Relaxed);
    if t.stopped().is_some() || t.exited() {
        return Turn::Passed;
    }
    // The world moved since this tile's last step (arms finished, frames arrived, other tiles
    // passed to it): the guards reading what changed must look again.
    let touch = Signals::before_step(ctx).touches(st.seen.as_ref(), ctx.inputs.is_some());
    // Nothing the tile reads changed and no guard of its clock is due: its step would do
    // nothing.
    if touch.is_empty() && tick < *st.asleep {
        return Turn::LeftOut;
    }
    let r = t.step(&touch, tick, color);
    *st.asleep = if sleep && r.is_ok() { t.idle_until(tick + 1) } else { 0 };
    // A tile that stopped is passed over above; one with real inputs is looked at in every
    // tick (they change without the world knowing).
    if t.exited() || ctx.inputs.is_some() {
        *st.asleep = 0;
    }
    *st.seen = Some(Signals::after_step(ctx));
    Turn::Stepped(r)
}

/// What a lane did in one tick.
#[derive(Default)]
pub(super) struct LaneReport {
    /// Steps left out because they would have done nothing.
    pub steps_left_out: u64,
    /// Tiles that stopped on an error: (slot, rendered diagnostic). Their `tile_error` events
    /// are logged.
    pub errors: Vec<(usize, String)>,
    /// Tiles whose program called `exit()`.
    pub exited: Vec<usize>,
}

/// How a tile of a lane came up: stopped with the rendered error (a tile error), or running.
pub(super) type LaneBoot = Vec<(usize, Option<String>)>;

enum Job {
    Boot,
    Step(u64),
    Buses { tick: u64, end_us: u64 },
    Reboot(usize),
    Exit,
}

enum Answer {
    Booted(Result<LaneBoot, (usize, SetupError)>),
    Stepped(LaneReport),
    Moved,
    Rebooted(Result<(), String>),
    Exited,
}

/// The tiles one thread steps.
struct Lane {
    /// Its slots, ascending.
    slots: Vec<usize>,
    /// The backbone segments it advances ([`Lanes::owns_segment`]).
    segments: Vec<SimBus>,
    /// Every slot's tile: its own, [`Tile::Elsewhere`] for the others'.
    tiles: Vec<Tile>,
    seen: Vec<Option<Signals>>,
    asleep: Vec<u64>,
    cfg: LaneSetup,
}

impl Lane {
    /// The lane of `slots` and `segments`, its tiles not booted yet (on its own thread: a
    /// tile's runtime never leaves the thread it was made on).
    fn new(slots: Vec<usize>, segments: Vec<SimBus>, cfg: LaneSetup) -> Lane {
        let n = cfg.ctxs.len();
        Lane {
            slots,
            segments,
            tiles: (0..n).map(|_| Tile::Elsewhere).collect(),
            seen: vec![None; n],
            asleep: vec![0; n],
            cfg,
        }
    }

    fn run(&mut self, job: Job) -> Answer {
        match job {
            Job::Boot => Answer::Booted(self.boot()),
            Job::Step(tick) => Answer::Stepped(self.step(tick)),
            Job::Buses { tick, end_us } => {
                for bus in &self.segments {
                    bus.advance_to(end_us);
                }
                for &slot in &self.slots {
                    if !self.cfg.arm_rests.rests(slot, tick) {
                        self.cfg.ctxs[slot].arm_buses[slot].lock().advance(tick);
                    }
                }
                Answer::Moved
            }
            Job::Reboot(slot) => Answer::Rebooted(self.reboot(slot)),
            Job::Exit => Answer::Exited,
        }
    }

    fn boot(&mut self) -> Result<LaneBoot, (usize, SetupError)> {
        let mut out = Vec::new();
        let mut lender: Option<usize> = None;
        for &slot in &self.slots {
            let (mut t, error) = match boot_local(self.cfg.ctxs[slot].clone(), &self.cfg.spec, None) {
                Ok(Ok(t)) => (t, None),
                Ok(Err((t, message))) => (t, Some(message)),
                Err(e) => return Err((slot, e)),
            };
            // One compiled copy of the program per lane (see `Simulation::with_host`).
            if self.cfg.share_code && t.share_code_of(lender.map(|i| &self.tiles[i])) {
                lender = Some(slot);
            }
            self.tiles[slot] = t;
            out.push((slot, error));
        }
        Ok(out)
    }

    fn step(&mut self, tick: u64) -> LaneReport {
        let mut report = LaneReport::default();
        for &slot in &self.slots {
            let ctx = &self.cfg.ctxs[slot];
            let st =
                TurnState { seen: &mut self.seen[slot], asleep: &mut self.asleep[slot], wake: &self.cfg.wakes[slot] };
            match take_turn(&mut self.tiles[slot], ctx, st, tick, self.cfg.sleep, self.cfg.color) {
                Turn::LeftOut => report.steps_left_out += 1,
                Turn::Passed => {}
                Turn::Stepped(Ok(())) => {
                    if self.tiles[slot].exited() {
                        report.exited.push(slot);
                    }
                }
                Turn::Stepped(Err(msg)) => {
                    ctx.world.lock().events.push(tick, Some(ctx.id), "tile_error", super::first_line(&msg));
                    report.errors.push((slot, msg));
                }
            }
        }
        report
    }

    /// Boots tile `slot` again (the engine logged the restart and emptied its inbox); `Err`
    /// with the rendered error when its program cannot start again (the tile stops).
    fn reboot(&mut self, slot: usize) -> Result<(), String> {
        self.seen[slot] = None;
        self.asleep[slot] = 0;
        match boot_local(self.cfg.ctxs[slot].clone(), &self.cfg.spec, None) {
            Ok(Ok(mut t)) => {
                // (The other lanes' tiles are placeholders here: a lender is one of this lane's.)
                if self.cfg.share_code {
                    t.share_code_of(crate::slot::code_lender(&self.tiles, slot));
                }
                self.tiles[slot] = t;
                Ok(())
            }
            Ok(Err((_, rendered))) => {
                self.tiles[slot].stop(rendered.clone());
                Err(rendered)
            }
            Err(e) => {
                let msg = e.rendered.unwrap_or_else(|| e.diagnostic.message.clone());
                self.tiles[slot].stop(msg.clone());
                Err(msg)
            }
        }
    }
}

/// Where the engine's thread and a lane's meet: the job posted, the answer, how far each got.
#[derive(Default)]
struct Link {
    /// Jobs posted so far.
    posted: AtomicU64,
    /// Jobs answered so far.
    answered: AtomicU64,
    job: crate::shared::Shared<Option<Job>>,
    answer: crate::shared::Shared<Option<Answer>>,
    /// Set when the lane's thread panicked (a bug): its message.
    panicked: crate::shared::Shared<Option<String>>,
}

/// A lane on a thread of its own.
struct Worker {
    link: Arc<Link>,
    thread: Option<JoinHandle<()>>,
    posted: u64,
}

/// How long a waiting thread spins before it yields, and yields before it sleeps: a tick's
/// work between two waits is tens of microseconds, far below what waking a sleeping thread
/// costs.
const SPIN: Duration = Duration::from_micros(100);
const YIELD: Duration = Duration::from_millis(5);

/// Waits until `ready`; `park` lets the waiting thread sleep (a lane's, woken by the next job).
fn wait_until(ready: impl Fn() -> bool, park: bool) {
    let start = Instant::now();
    let mut n: u32 = 0;
    while !ready() {
        n = n.wrapping_add(1);
        if !n.is_multiple_of(64) {
            std::hint::spin_loop();
            continue;
        }
        let waited = start.elapsed();
        if waited < SPIN {
            std::hint::spin_loop();
        } else if waited < YIELD || !park {
            std::thread::yield_now();
        } else {
            std::thread::park_timeout(Duration::from_millis(1));
        }
    }
}

impl Worker {
    fn spawn(index: usize, slots: Vec<usize>, segments: Vec<SimBus>, cfg: LaneSetup) -> std::io::Result<Worker> {
        let link = Arc::new(Link::default());
        let theirs = link.clone();
        let body = move || {
            let mut lane = Lane::new(slots, segments, cfg);
            let mut done = 0;
            loop {
                wait_until(|| theirs.posted.load(Ordering::Acquire) > done, true);
                done += 1;
                let Some(job) = theirs.job.lock().take() else {
                    // (Every job is answered before the next is posted: never here.)
                    theirs.answered.store(done, Ordering::Release);
                    continue;
                };
                let exit = matches!(job, Job::Exit);
                match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| lane.run(job))) {
                    Ok(answer) => *theirs.answer.lock() = Some(answer),
                    Err(payload) => {
                        let msg = payload
                            .downcast_ref::<String>()
                            .cloned()
                            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                            .unwrap_or_else(|| "a lane panicked".to_string());
                        *theirs.panicked.lock() = Some(msg);
                        theirs.answered.store(done, Ordering::Release);
                        return;
                    }
                }
                theirs.answered.store(done, Ordering::Release);
                if exit {
                    return;
                }
            }
        };
        let thread =
            std::thread::Builder::new().name(format!("ccl-lane-{index}")).stack_size(LANE_STACK).spawn(body)?;
        Ok(Worker { link, thread: Some(thread), posted: 0 })
    }

    fn post(&mut self, job: Job) {
        *self.link.job.lock() = Some(job);
        self.posted += 1;
        self.link.posted.store(self.posted, Ordering::Release);
        if let Some(t) = &self.thread {
            t.thread().unpark();
        }
    }

    /// The answer to the last job posted. A lane that panicked is a bug: the panic goes on
    /// here, where the engine's caller reports it as it would on one thread.
    fn answer(&self) -> Answer {
        wait_until(|| self.link.answered.load(Ordering::Acquire) >= self.posted, false);
        if let Some(msg) = self.link.panicked.lock().take() {
            panic!("{msg}");
        }
        self.link.answer.lock().take().unwrap_or(Answer::Exited)
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        if self.link.panicked.lock().is_none() {
            self.post(Job::Exit);
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A lane's stack: a tile program's evaluation may recurse as deeply as on the main thread
/// (`ccl`'s own is as big; only what is used is committed).
const LANE_STACK: usize = 1 << 30;

/// The lanes besides the engine's own (lane 0).
pub(super) struct Lanes {
    workers: Vec<Worker>,
    /// Each slot's lane.
    pub lane_of_slot: Vec<usize>,
}

/// What every lane is built with.
#[derive(Clone)]
pub(super) struct LaneSetup {
    pub ctxs: Arc<[Arc<TileCtx>]>,
    pub wakes: Wakes,
    pub spec: BootSpec,
    pub sleep: bool,
    pub color: bool,
    pub share_code: bool,
    /// When each arm bus rests.
    pub arm_rests: crate::armbus::RestMarks,
}

impl Lanes {
    /// `lanes` lanes (at least 2) for the tiles of `setup.ctxs` and the backbone's `segments`
    /// (segment `s` on lane `s % lanes`), the threads started and booting their tiles
    /// ([`Lanes::booted`] waits for them).
    pub(super) fn start(lanes: usize, setup: &LaneSetup, segments: &[SimBus]) -> std::io::Result<Lanes> {
        let lane_of_slot: Vec<usize> = setup.ctxs.iter().map(|c| lane_of(c.rc.1, lanes)).collect();
        let mut workers = Vec::new();
        for k in 1..lanes {
            let slots: Vec<usize> = (0..lane_of_slot.len()).filter(|&s| lane_of_slot[s] == k).collect();
            let mine = segments.iter().enumerate().filter(|(s, _)| s % lanes == k).map(|(_, b)| b.clone());
            let mut w = Worker::spawn(k, slots, mine.collect(), setup.clone())?;
            w.post(Job::Boot);
            workers.push(w);
        }
        Ok(Lanes { workers, lane_of_slot })
    }

    /// Every lane's tiles as they came up, in slot order; the first fatal boot error (by slot).
    pub(super) fn booted(&mut self) -> Result<LaneBoot, (usize, SetupError)> {
        let mut all = Vec::new();
        let mut fatal: Option<(usize, SetupError)> = None;
        for w in &self.workers {
            match w.answer() {
                Answer::Booted(Ok(b)) => all.extend(b),
                Answer::Booted(Err((slot, e))) if fatal.as_ref().is_none_or(|(s, _)| slot < *s) => {
                    fatal = Some((slot, e));
                }
                _ => {}
            }
        }
        if let Some(f) = fatal {
            return Err(f);
        }
        all.sort_by_key(|(slot, _)| *slot);
        Ok(all)
    }

    /// Starts tick `tick`'s steps on every lane.
    pub(super) fn start_step(&mut self, tick: u64) {
        for w in &mut self.workers {
            w.post(Job::Step(tick));
        }
    }

    /// Waits for every lane's steps of the tick; their reports.
    pub(super) fn finish_step(&mut self) -> Vec<LaneReport> {
        self.workers
            .iter()
            .map(|w| match w.answer() {
                Answer::Stepped(r) => r,
                _ => LaneReport::default(),
            })
            .collect()
    }

    /// Starts advancing every lane's backbone segments to `end_us` and its tiles' arm buses
    /// to the end of tick `tick` (each is a bus of its own: they advance in any order).
    pub(super) fn start_buses(&mut self, tick: u64, end_us: u64) {
        for w in &mut self.workers {
            w.post(Job::Buses { tick, end_us });
        }
    }

    /// Waits for every lane's buses.
    pub(super) fn finish_buses(&mut self) {
        for w in &self.workers {
            w.answer();
        }
    }

    /// Boots tile `slot` again on its lane (not lane 0's).
    pub(super) fn reboot(&mut self, slot: usize) -> Result<(), String> {
        let Some(w) = self.lane_of_slot.get(slot).and_then(|&k| self.workers.get_mut(k.wrapping_sub(1))) else {
            return Ok(());
        };
        w.post(Job::Reboot(slot));
        match w.answer() {
            Answer::Rebooted(r) => r,
            _ => Ok(()),
        }
    }

    /// Whether backbone segment `s` is advanced by the engine's thread (lane 0).
    pub(super) fn owns_segment(&self, s: usize) -> bool {
        s.is_multiple_of(self.workers.len() + 1)
    }

    /// Whether slot `slot` is stepped by another thread than the engine's.
    pub(super) fn elsewhere(&self, slot: usize) -> bool {
        self.lane_of_slot.get(slot).is_some_and(|&k| k != 0)
    }
}
