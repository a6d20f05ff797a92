//! `ccl sim`: arguments, the run with progress bars, and the outputs.

use crate::config::{DEFAULT_MAX_TICKS, Durations};
use crate::engine::{SimSetup, Simulation};
use crate::faults::Fault;
use crate::hil::HilSpec;
use crate::map::TestbedMap;
use crate::summary::Summary;
use crate::tile::ProgramSource;
use ccl_lang::diagnostic::Diagnostic;
use ccl_lang::source::SourceMap;
use std::cell::RefCell;
use std::io::Write;
use std::path::PathBuf;
use std::rc::Rc;

/// The bundled default structure (a two-floor structure for a 3x3 testbed).
pub const DEFAULT_STRUCTURE: (&str, &str) =
    ("programs/structures/default.grs", include_str!("../../../programs/structures/default.grs"));

/// `ccl sim` options.
#[derive(clap::Args, Debug, Clone, Default)]
#[command(
    after_help = "Examples:\n  ccl sim                                    3x3 testbed, bundled two-floor structure\n  ccl sim --structure programs/structures/tower.grs --testbed 4x2\n  ccl sim --fault remove:3000:0,1:3 --fault frame-loss:0.02 --seed 7\n  ccl sim --json --events run.jsonl --trace run.log --report run.html"
)]
pub struct SimArgs {
    /// The structure to build (`.grs`); default: the bundled two-floor structure.
    #[arg(long, value_name = "FILE")]
    pub structure: Option<PathBuf>,
    /// A rectangular testbed ROWSxCOLS (default: the size the structure is drawn for).
    #[arg(long, value_name = "RxC", conflicts_with = "map")]
    pub testbed: Option<String>,
    /// A testbed map drawn with `#` (tile) and `.` (none), one line per row.
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// The tile program (default: the bundled programs/tile.ccl).
    #[arg(long, value_name = "FILE")]
    pub program: Option<PathBuf>,
    /// The coordination rules of the bundled tile program: ours (per column) or the seed's
    /// (every tile of higher priority; every tile of lower priority is EP during a repair).
    #[arg(long, value_enum, default_value_t = crate::config::Rules::Column)]
    pub rules: crate::config::Rules,
    /// Seed of every random choice of the run.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Inject a fault (repeatable): remove:TICK:R,C:POS, drop:TICK:R,C:ARM,
    /// arm:TICK:R,C:ARM:TICKS, frame-loss:RATE, restart:TICK:R,C.
    #[arg(long, value_name = "SPEC")]
    pub fault: Vec<String>,
    /// Map a tile to hardware (repeatable): R,C:arm=URI,inputs=phidget:SERIAL[:hub=PORT]
    /// (URI: socketcan://IFACE or cannelloni://...; simulated time then follows the wall clock).
    #[arg(long, value_name = "SPEC")]
    pub hil: Vec<String>,
    /// Stop after this many ticks (10 ms each).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MAX_TICKS)]
    pub max_ticks: u64,
    /// End the run as stalled (or deadlock) after this many ticks without progress (no
    /// placement, lift, pass, C*, or a tile's first confirmation or lift request of a floor).
    #[arg(long, value_name = "N", default_value_t = crate::config::DEFAULT_STALL_TICKS)]
    pub stall_ticks: u64,
    /// Nodes per backbone segment: a testbed with more tiles is split into segments (whole
    /// columns each), joined by gateways on a trunk bus that forward only what the other side
    /// needs (broadcasts, frames for its tiles), one tick per hop.
    #[arg(long, value_name = "N", default_value_t = crate::segments::DEFAULT_SEGMENT_NODES)]
    pub segment_nodes: usize,
    /// Threads that step the tiles (default: one per core, and one per 32 tiles: a smaller
    /// testbed's ticks are too short to share). The run is the same with any number; with hardware, `--inspect`, `--profile`, `--tile-output` or tile processes the
    /// tiles are stepped on one thread.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=256))]
    pub threads: Option<u16>,
    /// Start even when the seed's preconditions fail, and leave them to the tiles (as on a
    /// testbed without a simulator: the tile program checks them itself and stops).
    #[arg(long)]
    pub no_precondition_check: bool,
    /// Run every tile's program in a process of its own (`ccl tile`), the world in this one,
    /// over loopback: the process boundary of the real testbed, and the same run.
    #[arg(long)]
    pub processes: bool,
    /// With tile processes (--processes, `ccl world`): how long a tile's process may take over
    /// one step (or loading its program), in seconds, before the world takes it for lost, as if
    /// it had died (a new `ccl tile` for it may rejoin); 0: no bound (a tile process under a
    /// debugger) [default: 30].
    #[arg(long, value_name = "SECS", conflicts_with = "inspect")]
    pub step_timeout: Option<u64>,
    /// Run to a moment, then open the REPL on a tile's session: R,C@TICK (after TICK ticks),
    /// R,C@line:N (right after the event on line N of the --events file), or line:N (that
    /// event's own tile). `:help` at the prompt lists the commands (docs/debugging.md).
    #[arg(long, value_name = "R,C@TICK", conflicts_with = "processes")]
    pub inspect: Option<String>,
    /// With --inspect: keep a checkpoint every N ticks, so that `:back` replays at most N
    /// ticks.
    #[arg(long, value_name = "N", default_value_t = 1000, requires = "inspect")]
    pub checkpoint_every: u64,
    /// Print one JSON object (the summary) as the last line of stdout.
    #[arg(long)]
    pub json: bool,
    /// Write every frame of every bus in candump log format.
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Write the event log (JSON lines).
    #[arg(long, value_name = "FILE")]
    pub events: Option<PathBuf>,
    /// Write a self-contained HTML report.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// No progress bars and no table (only --json, if given).
    #[arg(long, short)]
    pub quiet: bool,
    /// Show what tile programs print (on stderr).
    #[arg(long)]
    pub tile_output: bool,
    /// Time every guarded command of the tile program and print the costliest (on stderr).
    #[arg(long)]
    pub profile: bool,
    /// Evaluate every guard and assignment every step, as if nothing were cached (the same
    /// run, only slower: for measuring the guard cache).
    #[arg(long)]
    pub no_guard_cache: bool,
    /// Compile the tile program once per tile instead of once for all tiles (the same run,
    /// only slower: for measuring what sharing the code saves).
    #[arg(long)]
    pub no_shared_code: bool,
    /// Step every tile in every tick, even a tile that can do nothing before a message, a
    /// change of its arms or inputs, or a tick its clock guards wait for (the same run, only
    /// slower: for measuring what leaving those steps out saves).
    #[arg(long)]
    pub no_sleep: bool,
    /// Calls one tile may make in one tick; a tile that makes more stops with a tile error
    /// naming the guarded command (the others go on).
    #[arg(long, value_name = "N", default_value_t = crate::tile::DEFAULT_STEP_CALLS)]
    pub max_step_calls: u64,
    /// Memory the tiles' values may hold together, shared equally (e.g. 512M, 2G); a tile past
    /// its share stops with a "memory limit" tile error.
    #[arg(long, value_name = "SIZE", default_value = "1G", value_parser = ccl_runtime::machine::parse_size)]
    pub max_memory: usize,
    /// How arm actions take time: planned torque-minimising paths streamed at 60 Hz (their
    /// durations), or the fixed durations below.
    #[arg(long, value_enum, default_value_t = crate::armbus::ArmMotion::Planned)]
    pub arm_motion: crate::armbus::ArmMotion,
    /// Duration of a take, in ticks (with --arm-motion fixed).
    #[arg(long, default_value_t = Durations::default().take, hide_short_help = true)]
    pub take_ticks: u64,
    /// Duration of a pass, in ticks.
    #[arg(long, default_value_t = Durations::default().pass, hide_short_help = true)]
    pub pass_ticks: u64,
    /// Duration of a placement, in ticks.
    #[arg(long, default_value_t = Durations::default().place, hide_short_help = true)]
    pub place_ticks: u64,
    /// Duration of a lift, in ticks.
    #[arg(long, default_value_t = Durations::default().lift, hide_short_help = true)]
    pub lift_ticks: u64,
}

/// A failure before the run, rendered.
pub struct BadInput {
    /// What to print.
    pub text: String,
    /// Exit status.
    pub code: i32,
}

fn bad(map: &SourceMap, d: &Diagnostic, color: bool) -> BadInput {
    BadInput { text: ccl_lang::render(map, d, ccl_lang::RenderOptions { color }), code: 65 }
}

/// The largest structure or map file read (1 MiB; the largest testbed has 511 tiles).
pub const MAX_INPUT_BYTES: u64 = 1 << 20;

fn read(path: &std::path::Path) -> Result<String, BadInput> {
    let bytes = ccl_runtime::loader::read_capped(path, MAX_INPUT_BYTES)
        .map_err(|d| BadInput { text: format!("ccl sim: {}\n", d.message), code: d.exit_code() })?;
    String::from_utf8(bytes)
        .map_err(|_| BadInput { text: format!("ccl sim: '{}' is not UTF-8 text\n", path.display()), code: 65 })
}

/// Reads and checks every input; nothing runs yet.
pub fn setup(a: &SimArgs, color: bool) -> Result<SimSetup, BadInput> {
    let mut map_src = SourceMap::new();
    let (sname, stext) = match &a.structure {
        Some(p) => (p.display().to_string(), read(p)?),
        None => (DEFAULT_STRUCTURE.0.to_string(), DEFAULT_STRUCTURE.1.to_string()),
    };
    let sid = map_src.add(sname, stext.clone());
    let mut grs = crate::grs::parse(sid, &stext).map_err(|d| bad(&map_src, &d, color))?;
    let header = header_span(sid, &stext);
    let (map, map_span) = match (&a.map, &a.testbed) {
        (Some(p), _) => {
            let text = read(p)?;
            let mid = map_src.add(p.display().to_string(), text.clone());
            let m = TestbedMap::parse(mid, &text).map_err(|d| bad(&map_src, &d, color))?;
            (m, Some(ccl_lang::Span::new(mid, 0, text.len().min(1))))
        }
        (None, Some(t)) => {
            let (r, c) = TestbedMap::parse_dims(t)
                .map_err(|m| BadInput { text: format!("ccl sim: --testbed: {m}\n"), code: 65 })?;
            (TestbedMap::rect(r, c), None)
        }
        (None, None) => (TestbedMap::rect(grs.rows, grs.cols), None),
    };
    let preconditions = crate::preconditions::check(&map, &grs, header, map_span);
    let preconditions_ok = preconditions.is_ok();
    // From here on the structure is one of the real testbed (drawn at its back-left).
    (grs.rows, grs.cols) = (grs.rows.max(map.rows), grs.cols.max(map.cols));
    if !a.no_precondition_check {
        preconditions.map_err(|d| bad(&map_src, &d, color))?;
    }
    let mut faults = Vec::new();
    for f in &a.fault {
        faults.push(Fault::parse(f).map_err(|m| BadInput { text: format!("ccl sim: --fault: {m}\n"), code: 65 })?);
    }
    let mut hil = Vec::new();
    for h in &a.hil {
        hil.push(HilSpec::parse(h).map_err(|m| BadInput { text: format!("ccl sim: --hil: {m}\n"), code: 65 })?);
    }
    let program = match &a.program {
        Some(p) => {
            if let Err(d) = std::fs::File::open(p).and_then(|f| f.metadata()).and_then(|m| {
                if m.is_dir() { Err(std::io::Error::from(std::io::ErrorKind::IsADirectory)) } else { Ok(()) }
            }) {
                return Err(BadInput {
                    text: format!(
                        "ccl sim: --program: cannot open input '{}': {}\n",
                        p.display(),
                        ccl_runtime::loader::io_reason(&d)
                    ),
                    code: 66,
                });
            }
            ProgramSource::File(p.clone())
        }
        None => ProgramSource::Bundled,
    };
    let tile_output: Option<crate::tile::TileOutput> = a.tile_output.then(|| {
        let w: Box<dyn Write> = Box::new(std::io::stderr());
        Rc::new(RefCell::new(w))
    });
    let threads = a.threads.map_or_else(|| default_threads(map.tile_count()), usize::from);
    Ok(SimSetup {
        map,
        grs: std::sync::Arc::new(grs),
        program,
        seed: a.seed,
        faults,
        hil,
        // Simulated time is counted in microseconds in a u64.
        max_ticks: a.max_ticks.min(u64::MAX / crate::config::TICK_US - 1),
        stall_ticks: a.stall_ticks,
        rules: a.rules,
        preconditions_ok,
        trace: a.trace.is_some(),
        durations: Durations { take: a.take_ticks, pass: a.pass_ticks, place: a.place_ticks, lift: a.lift_ticks },
        arm_motion: a.arm_motion,
        tile_output,
        color,
        profile: a.profile,
        guard_cache: !a.no_guard_cache,
        share_code: !a.no_shared_code,
        keep_checkers: a.inspect.is_some(),
        sleep: !a.no_sleep,
        tile_limits: crate::tile::TileLimits { step_calls: a.max_step_calls, memory: a.max_memory },
        real_time: false,
        backbone_uri: None,
        record: a.report.is_some() && a.inspect.is_none(),
        segment_nodes: a.segment_nodes,
        threads,
    })
}

/// Tiles per thread below which another thread costs more than it saves: a tick of 3x3 is a
/// few microseconds of work, about what handing it to another thread and back costs.
const TILES_PER_THREAD: usize = 32;

/// `--threads` when not given: one per core, at most one per [`TILES_PER_THREAD`] tiles.
fn default_threads(tiles: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    cores.min(tiles / TILES_PER_THREAD).max(1)
}

fn header_span(file: ccl_lang::FileId, text: &str) -> ccl_lang::Span {
    let mut off = 0;
    for l in text.split_inclusive('\n') {
        if l.trim_start().starts_with("testbed") {
            let start = off + (l.len() - l.trim_start().len());
            return ccl_lang::Span::new(file, start, start + l.trim_end().trim_start().len());
        }
        off += l.len();
    }
    ccl_lang::Span::new(file, 0, 0)
}

/// Runs `ccl sim`; returns the exit status (0 complete with every invariant, 1 otherwise,
/// 65 on bad input, 64 for `--step-timeout` without `--processes`).
pub fn run(a: &SimArgs, color: bool, progress_bars: bool) -> i32 {
    if a.step_timeout.is_some() && !a.processes {
        eprintln!("ccl sim: --step-timeout is for tiles in processes of their own: add --processes");
        return 64;
    }
    let setup = match setup(a, color) {
        Ok(s) => s,
        Err(b) => {
            eprint!("{}", b.text);
            return b.code;
        }
    };
    if a.processes {
        return crate::remote::world::run_processes(a, setup, progress_bars);
    }
    run_setup(a, setup, progress_bars, Box::new(crate::engine::LocalTiles), "ccl sim")
}

/// Runs a checked setup with the tiles `host` boots, and writes every output `a` asks for (the
/// table, `--json`, `--events`, `--trace`, `--report`); `name` prefixes error messages.
/// Returns the exit status of `ccl sim`.
pub fn run_setup(
    a: &SimArgs,
    setup: SimSetup,
    progress_bars: bool,
    host: Box<dyn crate::engine::TileHost>,
    name: &str,
) -> i32 {
    let mut sim = match Simulation::with_host(setup, host) {
        Ok(s) => s,
        Err(e) => {
            let code = if e.bad_input { 65 } else { 1 };
            match e.rendered {
                Some(r) => eprint!("{name}: the tile program cannot start:\n{r}"),
                None => eprintln!("{name}: {}", e.diagnostic.message),
            }
            return code;
        }
    };
    // Every output file is created before the run, so that a path that cannot be written is
    // found before a run of minutes, not after it (74, as any output that cannot be written).
    let create = |p: &PathBuf| {
        std::fs::File::create(p).map_err(|e| {
            eprintln!("{name}: cannot write '{}': {}", p.display(), ccl_bus::io_reason(&e));
            OUTPUT_ERROR
        })
    };
    let mut ok = true;
    // The trace goes to its file as the run makes it.
    if let Some(p) = &a.trace {
        match create(p) {
            Ok(f) => sim.stream_trace(Box::new(std::io::BufWriter::with_capacity(1 << 16, f))),
            Err(code) => return code,
        }
    }
    // So do the events.
    if let Some(p) = &a.events {
        match create(p) {
            Ok(f) => sim.world.lock().events.stream_to(Box::new(std::io::BufWriter::with_capacity(1 << 16, f))),
            Err(code) => return code,
        }
    }
    // The report is written at the end, into the file made now.
    let report_file = match a.report.as_ref().map(create).transpose() {
        Ok(f) => f,
        Err(code) => return code,
    };
    let bars = (progress_bars && !a.quiet).then(|| Bars::new(&sim));
    let ending = sim.run(&mut |s| {
        if let Some(b) = &bars {
            b.update(s);
        }
    });
    if let Some(b) = &bars {
        b.finish();
    }
    if let (Some(p), Err(e)) = (&a.trace, sim.finish_trace()) {
        eprintln!("{name}: cannot write '{}': {}", p.display(), ccl_bus::io_reason(&e));
        ok = false;
    }
    if a.profile {
        eprint!(
            "{}",
            sim.profile_report(std::env::var("CCL_PROFILE_TOP").ok().and_then(|s| s.parse().ok()).unwrap_or(25))
        );
        eprintln!("list elements copied on write: {}", ccl_runtime::list::COPIES.with(|c| c.get()));
    }
    let summary = Summary::of(&sim, ending);
    // Hardware in the loop: every hardware fault is also one line on stderr (docs/deployment.md).
    for e in &summary.hardware_errors {
        eprintln!("{name}: {}", e.message);
    }
    if let Some(e) = sim.bridge.as_ref().and_then(|b| b.first_error.as_ref()) {
        let n = sim.bridge.as_ref().map_or(0, |b| b.errors);
        eprintln!("{name}: {e} ({n} failures in all)");
    }
    let mut out = std::io::stdout().lock();
    if !a.quiet {
        let _ = write!(out, "{}", summary.table());
    }
    if let (Some(p), Err(e)) = (&a.events, sim.world.lock().events.finish()) {
        eprintln!("{name}: cannot write '{}': {}", p.display(), ccl_bus::io_reason(&e));
        ok = false;
    }
    if let (Some(p), Some(mut f)) = (&a.report, report_file) {
        let text = crate::report::render(&sim, &summary);
        if let Err(e) = f.write_all(text.as_bytes()).and_then(|()| f.flush()) {
            eprintln!("{name}: cannot write '{}': {}", p.display(), ccl_bus::io_reason(&e));
            ok = false;
        }
    }
    if a.json {
        let _ = writeln!(out, "{}", serde_json::to_string(&summary).unwrap_or_else(|_| "{}".into()));
    }
    if !ok {
        OUTPUT_ERROR
    } else if summary.success() {
        0
    } else {
        1
    }
}

/// The exit status when an output file (`--trace`, `--events`, `--report`) cannot be written.
const OUTPUT_ERROR: i32 = 74;

/// One progress bar per floor (placements of that floor).
struct Bars {
    multi: indicatif::MultiProgress,
    bars: Vec<indicatif::ProgressBar>,
}

impl Bars {
    fn new(sim: &Simulation) -> Bars {
        let multi = indicatif::MultiProgress::with_draw_target(indicatif::ProgressDrawTarget::stderr());
        let style = indicatif::ProgressStyle::with_template("floor {prefix} [{bar:30}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> ");
        let w = sim.world.lock();
        let bars = w
            .grs
            .floors
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let b = multi.add(indicatif::ProgressBar::new(f.len() as u64));
                b.set_style(style.clone());
                b.set_prefix(format!("{}", i + 1));
                b
            })
            .collect();
        Bars { multi, bars }
    }

    fn update(&self, sim: &Simulation) {
        let w = sim.world.lock();
        for (i, b) in self.bars.iter().enumerate() {
            let n = if i < w.built.len() {
                w.built[i].len()
            } else if i == w.floor {
                w.placed.len()
            } else {
                0
            };
            b.set_position(n as u64);
            if i < w.built.len() {
                b.set_message("lifted");
            } else if i == w.floor {
                b.set_message(format!("tick {}", sim.tick));
            }
        }
    }

    fn finish(&self) {
        for b in &self.bars {
            b.finish();
        }
        let _ = self.multi.clear();
    }
}
