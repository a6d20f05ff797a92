//! One tile's runtime: a CCL session running the tile program against the tile bindings.

use crate::natives::{SIGNAL_ARMS, SIGNAL_CLOCK, SIGNAL_INBOX, SIGNAL_INPUTS, TileCtx};
use ccl_lang::diagnostic::Diagnostic;
use ccl_runtime::machine::Limits;
use ccl_runtime::natives::NativeModule;
use ccl_runtime::sched::{Run, SchedulerKind};
use ccl_runtime::session::{Session, SessionOptions, Stop};
use std::cell::RefCell;
use std::io::Write;
use std::path::PathBuf;
use std::rc::Rc;

/// The tile program: a file on disk, or the bundled default.
#[derive(Clone, Debug)]
pub enum ProgramSource {
    /// `--program FILE`.
    File(PathBuf),
    /// The bundled `programs/tile.ccl` and its parts.
    Bundled,
}

/// The bundled tile program: (include name, text); the first is the root.
pub const BUNDLED: &[(&str, &str)] = &[
    ("programs/tile.ccl", include_str!("../../../programs/tile.ccl")),
    ("programs/tile/common.ccl", include_str!("../../../programs/tile/common.ccl")),
    ("programs/tile/preconditions.ccl", include_str!("../../../programs/tile/preconditions.ccl")),
    ("programs/tile/state.ccl", include_str!("../../../programs/tile/state.ccl")),
    ("programs/tile/comms.ccl", include_str!("../../../programs/tile/comms.ccl")),
    ("programs/tile/builder.ccl", include_str!("../../../programs/tile/builder.ccl")),
    ("programs/tile/passer.ccl", include_str!("../../../programs/tile/passer.ccl")),
    ("programs/tile/feeder.ccl", include_str!("../../../programs/tile/feeder.ccl")),
    ("programs/tile/repairer.ccl", include_str!("../../../programs/tile/repairer.ccl")),
    ("programs/tile/floor.ccl", include_str!("../../../programs/tile/floor.ccl")),
];

/// Where tile programs' `print` goes.
pub type TileOutput = Rc<RefCell<Box<dyn Write>>>;

/// A running tile.
pub struct TileRuntime {
    /// The interpreter instance.
    pub session: Session,
    /// The started main program.
    pub run: Run,
    /// Set when the tile stopped on a run-time error (the rendered diagnostic).
    pub stopped: Option<String>,
    /// Set when the program called exit().
    pub exited: bool,
}

/// The signals a tile raises before a step: three at most (no allocation for them, once per
/// stepped tile).
pub type Touched = smallvec::SmallVec<[u8; 3]>;

/// The host state behind the `tile` module's signals, as the tile program can see it: whether
/// a message waits, each arm's state and load, and how often the world changed the inputs.
/// When it differs from what the last step ended with, the machine is told, so guards and
/// assignments reading `arm_state`, `arm_holding`, `has_msg` or `sense` run again; otherwise
/// they stay cached.
#[derive(Clone, Copy)]
pub struct Signals {
    inbox: bool,
    arms: [(&'static str, &'static str); 3],
    /// The world's count of changes to the tile's inputs.
    inputs: u64,
}

impl Signals {
    /// Before a step: whether a message waits, taking the frames that arrived off the bus.
    pub fn before_step(ctx: &TileCtx) -> Signals {
        let inbox = ctx.backbone.lock().has_msg().unwrap_or(false);
        Signals::with_inbox(ctx, inbox)
    }

    /// After a step: no frame arrives during a tile's step and `before_step` took every
    /// earlier one off the bus, so what waits is what the endpoint holds.
    pub fn after_step(ctx: &TileCtx) -> Signals {
        let inbox = ctx.backbone.lock().queued() > 0;
        Signals::with_inbox(ctx, inbox)
    }

    fn with_inbox(ctx: &TileCtx, inbox: bool) -> Signals {
        let w = ctx.world.lock();
        let arm = |i: usize| {
            let a = &w.tiles[ctx.slot].arms[i];
            (a.state_name(), a.held.map_or("", crate::geometry::Resource::name))
        };
        Signals { inbox, arms: [arm(0), arm(1), arm(2)], inputs: w.tiles[ctx.slot].inputs_changed }
    }

    /// The arms may look different: compared by address, which is enough for the fixed
    /// strings of the world (two equal texts at different addresses only cost a needless
    /// re-evaluation).
    fn arms_differ(&self, other: &Signals) -> bool {
        let same = |a: &str, b: &str| std::ptr::eq(a, b);
        self.arms.iter().zip(&other.arms).any(|((s, h), (t, g))| !same(s, t) || !same(h, g))
    }

    /// The signals a tile must raise before its step, when `self` is what the world holds now
    /// and `seen` what its last step ended with (none before its first step). A hardware
    /// tile's inputs (`real_inputs`) change without the world knowing: they count as changed.
    pub fn touches(&self, seen: Option<&Signals>, real_inputs: bool) -> Touched {
        let Some(seen) = seen else { return Touched::new() };
        let mut t = Touched::new();
        if seen.inbox != self.inbox {
            t.push(SIGNAL_INBOX);
        }
        if seen.arms_differ(self) {
            t.push(SIGNAL_ARMS);
        }
        if seen.inputs != self.inputs || real_inputs {
            t.push(SIGNAL_INPUTS);
        }
        t
    }
}

/// What each tile may use: calls per tick (counted, so a runaway tile stops at the same call
/// in every run) and a share of the memory budget.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileLimits {
    /// Calls one tile may make in one tick (`--max-step-calls`).
    pub step_calls: u64,
    /// Memory all tiles' values may hold together (`--max-memory`); each tile gets an equal
    /// share.
    pub memory: usize,
}

impl Default for TileLimits {
    fn default() -> Self {
        TileLimits { step_calls: DEFAULT_STEP_CALLS, memory: ccl_runtime::machine::DEFAULT_MEMORY }
    }
}

/// The default call budget of a tile per tick: the bundled tile program makes a few thousand
/// calls in its busiest tick; this is thousands of times that, a fraction of a second.
pub const DEFAULT_STEP_CALLS: u64 = 10_000_000;

/// The smallest memory share of a tile (a tile program holds kilobytes).
const MIN_TILE_MEMORY: usize = 4 << 20;

impl TileLimits {
    /// The limits of one tile's machine when `tiles` tiles share the budget.
    pub fn for_tiles(&self, tiles: usize) -> Limits {
        Limits {
            step_calls: Some(self.step_calls),
            memory: (self.memory / tiles.max(1)).max(MIN_TILE_MEMORY),
            ..Limits::default()
        }
    }
}

/// Why a tile could not start.
pub struct BootError {
    /// The diagnostic.
    pub diagnostic: Box<Diagnostic>,
    /// It rendered against the tile's sources.
    pub rendered: String,
    /// The program called `exit()` while loading.
    pub exited: bool,
}

impl BootError {
    /// The program failed while running on this tile (a top-level statement or initializer
    /// stopped with a run-time error, or called `exit()`), not because the program itself is
    /// wrong: that tile stops, the others go on.
    pub fn is_tile_error(&self) -> bool {
        self.diagnostic.phase == ccl_lang::diagnostic::Phase::Run || self.exited
    }
}

impl TileRuntime {
    /// A tile whose program failed while loading ([`BootError::is_tile_error`]): stopped
    /// from the start with `message`, running an empty program (`None` only if that could not
    /// start).
    pub fn failed(message: String) -> Option<TileRuntime> {
        let out: TileOutput = Rc::new(RefCell::new(Box::new(std::io::sink())));
        let mut session = Session::new(&SessionOptions::default(), out, Limits::default());
        session.echo = false;
        session.load_source("<stopped tile>", "program main() := { };").ok()?;
        let run = session.start("main", SchedulerKind::Ordered).ok()?;
        Some(TileRuntime { session, run, stopped: Some(message), exited: false })
    }

    /// Loads the program into a fresh session with `tile` as the tile bindings (the world's
    /// own, or a tile process's that forward every call to the world) and starts `main`.
    /// `id` is the tile's id (it seeds the tile's own random numbers).
    #[allow(clippy::too_many_arguments)]
    pub fn boot(
        tile: NativeModule,
        id: u16,
        program: &ProgramSource,
        seed: u64,
        out: TileOutput,
        color: bool,
        limits: Limits,
    ) -> Result<TileRuntime, BootError> {
        let argv = vec![match program {
            ProgramSource::File(p) => p.display().to_string(),
            ProgramSource::Bundled => BUNDLED[0].0.to_string(),
        }];
        let opts = SessionOptions {
            argv,
            seed: seed ^ (id as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            use_ccl_path: true,
            ..Default::default()
        };
        let mut session = Session::new(&opts, out, limits);
        session.echo = false;
        session.registry_mut().insert("tile", tile);
        session.loader.extra.extend(BUNDLED.iter().skip(1).map(|(n, t)| (n.trim_start_matches("programs/"), *t)));
        let fail = |session: &Session, stop: Stop| {
            let exited = matches!(stop, Stop::Exit);
            let d = match stop {
                Stop::Error(d) => *d,
                Stop::Exit => Diagnostic::bare("the tile program called exit() while loading"),
                Stop::Interrupt => Diagnostic::bare("interrupted"),
            };
            BootError { rendered: session.render(&d, color), diagnostic: Box::new(d), exited }
        };
        let loaded = match program {
            ProgramSource::File(p) => session.load_file(p),
            ProgramSource::Bundled => session.load_bundled(BUNDLED[0].0, BUNDLED[0].1).map(|_| ()),
        };
        if let Err(stop) = loaded {
            return Err(fail(&session, stop));
        }
        if !session.has_program("main") {
            let d = Diagnostic::bare("the tile program declares no `program main()`");
            return Err(BootError { rendered: session.render(&d, color), diagnostic: Box::new(d), exited: false });
        }
        match session.start("main", SchedulerKind::Ordered) {
            Ok(run) => Ok(TileRuntime { session, run, stopped: None, exited: false }),
            Err(stop) => Err(fail(&session, stop)),
        }
    }

    /// Runs `other`'s compiled program and functions instead of this tile's own copies when
    /// both tiles loaded the same program alike (see [`Run::share_code`]), and shares the
    /// values both hold alike; says whether the guarded commands are shared.
    pub fn share_code_with(&mut self, other: &TileRuntime) -> bool {
        self.session.share_functions(&other.session);
        // The tables both computed alike are kept once (see `Machine::share_values_with`).
        self.session.machine.share_values_with(&other.session.machine);
        self.run.share_code(&other.run)
    }

    /// After a step at tick `next - 1`: the first tick from `next` on at which the tile's
    /// next step can do anything if none of its signals but the clock changes (no message,
    /// no change of its arms or inputs; see [`Signals`]), `next` itself when it may do
    /// something then, `u64::MAX` when only a signal can wake it (see
    /// [`ccl_runtime::sched::Run::idle_until`]). A stopped or exited tile does nothing.
    pub fn idle_until(&mut self, next: u64) -> u64 {
        if self.stopped.is_some() || self.exited {
            return u64::MAX;
        }
        let Ok(at) = i64::try_from(next) else { return next };
        match self.run.idle_until(&mut self.session.machine, at, SIGNAL_CLOCK) {
            Some(u) => u64::try_from(u).unwrap_or(next),
            None => next,
        }
    }

    /// Performs one step of the tile program at `tick` (nothing once it stopped), after
    /// raising the signals in `touch` (see [`Signals::touches`]).
    pub fn step(&mut self, touch: &[u8], tick: u64, color: bool) -> Result<(), String> {
        if self.stopped.is_some() || self.exited {
            return Ok(());
        }
        // The world moved since this tile's last step (arms finished, frames arrived, other
        // tiles passed to it): the guards reading what changed must look again.
        for s in touch {
            self.session.machine.touch_signal(*s);
        }
        // Every step is at a later tick.
        self.session.machine.touch_clock(SIGNAL_CLOCK, i64::try_from(tick).unwrap_or(i64::MAX));
        let r = self.run.step_unobserved(&mut self.session.machine);
        match r {
            Ok(()) => Ok(()),
            Err(t) => match ccl_runtime::session::trap_to_stop(t) {
                Stop::Exit => {
                    self.exited = true;
                    Ok(())
                }
                Stop::Interrupt => Err("interrupted".into()),
                Stop::Error(d) => {
                    let text = self.session.render(&d, color);
                    self.stopped = Some(text.clone());
                    Err(text)
                }
            },
        }
    }
}
