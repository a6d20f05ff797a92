//! What a run is built from ([`SimSetup`]), the errors before it starts, and how its tiles are
//! booted: in this process, or one here and the rest elsewhere ([`TileHost`]).

use crate::armbus::ArmMotion;
use crate::config::{DEFAULT_MAX_TICKS, DEFAULT_STALL_TICKS, Durations};
use crate::faults::Fault;
use crate::grs::Grs;
use crate::hil::HilSpec;
use crate::map::TestbedMap;
use crate::natives::TileCtx;
use crate::slot::Tile;
use crate::tile::{ProgramSource, TileOutput, TileRuntime};
use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;

/// Everything a run depends on.
#[derive(Clone)]
pub struct SimSetup {
    /// The testbed.
    pub map: TestbedMap,
    /// The structure.
    pub grs: Arc<Grs>,
    /// The tile program.
    pub program: ProgramSource,
    /// Seed of every random choice (faults, bus losses, tile rand()).
    pub seed: u64,
    /// Injected faults.
    pub faults: Vec<Fault>,
    /// Tiles mapped to hardware.
    pub hil: Vec<HilSpec>,
    /// Stop after this many ticks.
    pub max_ticks: u64,
    /// End as stalled (or deadlocked) after this many ticks without progress.
    pub stall_ticks: u64,
    /// Record every frame for `--trace`.
    pub trace: bool,
    /// The coordination rules the tile program follows.
    pub rules: crate::config::Rules,
    /// The simulator's own check of the preconditions held (`preconditions_ok()`).
    pub preconditions_ok: bool,
    /// Action durations (with `ArmMotion::Fixed`).
    pub durations: Durations,
    /// How arm actions take time.
    pub arm_motion: ArmMotion,
    /// Where tile programs' `print` goes.
    pub tile_output: Option<TileOutput>,
    /// Colour in rendered diagnostics.
    pub color: bool,
    /// Time every guarded command of every tile (`--profile`).
    pub profile: bool,
    /// Tiles reuse guard values and skip assignments whose inputs did not change (the
    /// default; off only to measure what that saves, as `benches/sim.rs` does).
    pub guard_cache: bool,
    /// Tiles run one compiled copy of the tile program (the default; off only to measure).
    pub share_code: bool,
    /// Keep each tile's type checker after its program started: `--inspect` evaluates
    /// expressions in a tile's session, which needs the globals' names and types. Off
    /// otherwise (it is about half of a tile's memory on 20x20).
    pub keep_checkers: bool,
    /// A tile whose next step can do nothing before a tick its clock guards wait for is not
    /// stepped before it, unless a message or a change of its arms or inputs comes first
    /// (the default; off only to measure: the run is the same).
    pub sleep: bool,
    /// Each tile's budget per tick: calls, and memory (see [`crate::tile::TileLimits`]).
    pub tile_limits: crate::tile::TileLimits,
    /// Hold every tick to 10 ms of wall-clock time (`ccl world --clock real`; always when
    /// `hil` maps a tile to hardware).
    pub real_time: bool,
    /// A real backbone bus (URI) joined to the simulated one: every frame a tile of this
    /// process sends is sent on it too, every frame received on it is delivered to them
    /// (`ccl tile --backbone URI`).
    pub backbone_uri: Option<String>,
    /// Sample the testbed's state for the report's viewer (`--report`).
    pub record: bool,
    /// Nodes per backbone segment (`--segment-nodes`): more tiles are split into segments
    /// joined by gateways (`crate::segments`).
    pub segment_nodes: usize,
    /// Threads that step the tiles (`--threads`; 1 steps them all on the calling thread).
    /// Only a run whose tiles all run here, without hardware, `--inspect`, `--profile` or
    /// tile output uses more than one (see `engine::lanes`); the run is the same either way.
    pub threads: usize,
}

impl SimSetup {
    /// A setup with defaults for everything but the testbed and structure.
    pub fn new(map: TestbedMap, grs: Grs) -> SimSetup {
        SimSetup {
            map,
            grs: Arc::new(grs),
            program: ProgramSource::Bundled,
            seed: 0,
            faults: Vec::new(),
            hil: Vec::new(),
            max_ticks: DEFAULT_MAX_TICKS,
            stall_ticks: DEFAULT_STALL_TICKS,
            rules: crate::config::Rules::Column,
            preconditions_ok: true,
            trace: false,
            durations: Durations::default(),
            arm_motion: ArmMotion::default(),
            tile_output: None,
            color: false,
            profile: false,
            guard_cache: true,
            share_code: true,
            keep_checkers: false,
            sleep: true,
            tile_limits: crate::tile::TileLimits::default(),
            real_time: false,
            backbone_uri: None,
            record: false,
            segment_nodes: crate::segments::DEFAULT_SEGMENT_NODES,
            threads: 1,
        }
    }
}

/// An error before the run starts.
pub struct SetupError {
    /// The diagnostic.
    pub diagnostic: Box<ccl_lang::diagnostic::Diagnostic>,
    /// Rendered against the tile program's sources when it came from there.
    pub rendered: Option<String>,
    /// The command line or an input file is wrong (exit status 65), as opposed to a failure of
    /// the environment such as hardware that cannot be opened.
    pub bad_input: bool,
}

impl From<String> for SetupError {
    fn from(s: String) -> SetupError {
        SetupError { diagnostic: Box::new(ccl_lang::diagnostic::Diagnostic::bare(s)), rendered: None, bad_input: false }
    }
}

impl SetupError {
    /// A setup error caused by bad input.
    pub(super) fn bad_input(s: String) -> SetupError {
        SetupError { bad_input: true, ..SetupError::from(s) }
    }
}

/// A tile booted: its runtime, or a stopped one and the rendered error when its program failed
/// while loading on this tile (a tile error; the other tiles go on).
pub type Booted = Result<Tile, (Tile, String)>;

/// How a simulation gets its tiles' runtimes: in this process ([`LocalTiles`]), or in tile
/// processes of their own (`crate::remote::world`).
pub trait TileHost {
    /// Boots the tile of `ctx`, at the start or again after a restart fault; an `Err` stops the
    /// whole run (a program that does not load, a tile process that cannot be reached).
    fn boot(&mut self, ctx: &Arc<TileCtx>, setup: &SimSetup) -> Result<Booted, SetupError>;

    /// The slots whose runtime came back since the last call (a tile process started again
    /// after it died): the engine boots them as restarted tiles. Asked before every tick.
    fn rejoined(&mut self) -> Vec<usize> {
        Vec::new()
    }

    /// Every tile's runtime is booted by [`boot_tile`] in this process, so that other threads
    /// may boot and step some of them (`--threads`).
    fn in_process(&self) -> bool {
        false
    }
}

/// Every tile runtime in this process (`ccl sim`).
pub struct LocalTiles;

impl TileHost for LocalTiles {
    fn boot(&mut self, ctx: &Arc<TileCtx>, setup: &SimSetup) -> Result<Booted, SetupError> {
        boot_tile(ctx.clone(), setup)
    }

    fn in_process(&self) -> bool {
        true
    }
}

/// One tile's runtime in this process, every other tile elsewhere ([`Tile::Elsewhere`]): a
/// hardware tile process (`ccl tile --backbone URI`).
pub struct OneTile {
    /// The tile that runs here.
    pub rc: (i32, i32),
}

impl TileHost for OneTile {
    fn boot(&mut self, ctx: &Arc<TileCtx>, setup: &SimSetup) -> Result<Booted, SetupError> {
        if ctx.rc == self.rc { boot_tile(ctx.clone(), setup) } else { Ok(Ok(Tile::Elsewhere)) }
    }
}

/// Boots a tile in this process; a program that fails on this tile while loading gives a
/// stopped tile and its rendered error instead (`Err` inside), any other failure stops the
/// whole run.
fn boot_tile(ctx: Arc<TileCtx>, setup: &SimSetup) -> Result<Booted, SetupError> {
    boot_local(ctx, &BootSpec::of(setup), setup.tile_output.clone())
}

/// What booting a tile in this process needs of a [`SimSetup`]: it can go to another thread.
#[derive(Clone)]
pub(super) struct BootSpec {
    program: ProgramSource,
    seed: u64,
    color: bool,
    limits: ccl_runtime::machine::Limits,
    guard_cache: bool,
    keep_checkers: bool,
}

impl BootSpec {
    pub(super) fn of(setup: &SimSetup) -> BootSpec {
        BootSpec {
            program: setup.program.clone(),
            seed: setup.seed,
            color: setup.color,
            limits: setup.tile_limits.for_tiles(setup.map.tile_count()),
            guard_cache: setup.guard_cache,
            keep_checkers: setup.keep_checkers,
        }
    }
}

/// Boots a tile in this process on the calling thread (see [`boot_tile`]); `out` is where its
/// `print` goes (nowhere without).
pub(super) fn boot_local(ctx: Arc<TileCtx>, spec: &BootSpec, out: Option<TileOutput>) -> Result<Booted, SetupError> {
    let out: TileOutput = out.unwrap_or_else(|| Rc::new(RefCell::new(Box::new(std::io::sink()))));
    let local = |t: TileRuntime| Tile::Local(Box::new(t));
    match TileRuntime::boot(
        crate::natives::module(ctx.clone()),
        ctx.id,
        &spec.program,
        spec.seed,
        out,
        spec.color,
        spec.limits.clone(),
    ) {
        Ok(mut t) => {
            t.run.set_guard_cache(spec.guard_cache);
            // Loaded and started: unless an inspector will check expressions in this
            // session, the checker's state is of no more use (half a tile's memory on 20x20).
            if !spec.keep_checkers {
                t.session.release_checker();
            }
            t.session.trim();
            t.run.trim();
            Ok(Ok(local(t)))
        }
        Err(e) if e.is_tile_error() => match TileRuntime::failed(e.rendered.clone()) {
            Some(t) => Ok(Err((local(t), e.rendered))),
            None => Err(SetupError { diagnostic: e.diagnostic, rendered: Some(e.rendered), bad_input: true }),
        },
        Err(e) => Err(SetupError { diagnostic: e.diagnostic, rendered: Some(e.rendered), bad_input: true }),
    }
}
