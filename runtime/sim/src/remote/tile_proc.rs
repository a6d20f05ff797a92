//! `ccl tile`: one tile's program as its own process. It connects to the world, says which
//! tile it is, and then does what the world asks: load the program (again, after a restart
//! fault), step it, stop. Every `tile` binding it calls is answered by the world.
//!
//! In hardware mode (`--backbone URI` instead of `--world`) there is no world process: the tile
//! program talks to real buses directly, with the same `tile` natives as in `ccl sim`. The
//! process models the testbed of `--structure` but runs only its own tile ([`crate::engine::OneTile`]); its
//! arm bus is `--arm URI` and its inputs `--inputs phidget:SERIAL` (a `--hil` mapping of this
//! tile), the backbone frames it sends and receives cross to `--backbone URI`
//! ([`crate::hil::BackboneBridge`]), and its ticks are 10 ms of wall-clock time.

use super::wire::{self, Outcome, ToTile, ToWorld, WireValue};
use crate::tile::{ProgramSource, TileOutput, TileRuntime};
use ccl_runtime::machine::Limits;
use ccl_runtime::natives::testbed_stub::TILE_SIGNATURES;
use ccl_runtime::natives::{NativeError, NativeModule};
use ccl_runtime::value::Value;
use std::cell::RefCell;
use std::io::{BufReader, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::path::PathBuf;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// `ccl tile` options.
#[derive(clap::Args, Debug, Clone)]
pub struct TileArgs {
    /// Which tile this process is: ROW,COL.
    #[arg(long, value_name = "R,C")]
    pub id: String,
    /// The world to join (`ccl world --listen HOST:PORT`).
    #[arg(long, value_name = "HOST:PORT", required_unless_present = "backbone")]
    pub world: Option<String>,
    /// Hardware mode: the real backbone bus (any bus URI: socketcan://can0, cannelloni://...).
    #[arg(long, value_name = "URI", conflicts_with = "world", requires = "structure")]
    pub backbone: Option<String>,
    /// Hardware mode: the tile's arm bus (CKBot modules), any bus URI.
    #[arg(long, value_name = "URI", requires = "backbone")]
    pub arm: Option<String>,
    /// Hardware mode: the tile's inputs, phidget:SERIAL or phidget:SERIAL:hub=PORT.
    #[arg(long, value_name = "DEVICE", requires = "backbone")]
    pub inputs: Option<String>,
    /// Hardware mode: the structure to build (its testbed, unless --testbed or --map).
    #[arg(long, value_name = "FILE", requires = "backbone")]
    pub structure: Option<PathBuf>,
    /// Hardware mode: the testbed's size, ROWSxCOLS.
    #[arg(long, value_name = "RxC", requires = "backbone")]
    pub testbed: Option<String>,
    /// Hardware mode: the testbed's map file.
    #[arg(long, value_name = "FILE", requires = "backbone", conflicts_with = "testbed")]
    pub map: Option<PathBuf>,
    /// Hardware mode: the seed of the tile's random choices.
    #[arg(long, value_name = "S", requires = "backbone")]
    pub seed: Option<u64>,
    /// Hardware mode: stop after this many ticks (10 ms each).
    #[arg(long, value_name = "N", requires = "backbone")]
    pub max_ticks: Option<u64>,
    /// Hardware mode: print the run's summary as JSON.
    #[arg(long, requires = "backbone")]
    pub json: bool,
    /// Hardware mode: no table at the end.
    #[arg(short, long, requires = "backbone")]
    pub quiet: bool,
    /// Hardware mode: write the tile's events (JSON lines) to FILE.
    #[arg(long, value_name = "FILE", requires = "backbone")]
    pub events: Option<PathBuf>,
    /// The tile program (default: the bundled programs/tile.ccl); the world must run the same.
    #[arg(long, value_name = "FILE")]
    pub program: Option<PathBuf>,
    /// How long to keep trying to join the world, in seconds: to reach it, to be answered, and
    /// while it says the tile's old process is still there.
    #[arg(long, value_name = "SECS", default_value_t = 30)]
    pub connect_timeout: u64,
    /// How long the world may say nothing before this process takes it for gone (stopped, hung,
    /// or on a computer that went away without closing the connection) and exits with status 1,
    /// in seconds; 0: wait for ever. The world writes to every tile process at least every 5 s
    /// (a step, or a keep-alive ping), but may be held by another tile's process for up to its
    /// --step-timeout, so keep this well above that.
    #[arg(long, value_name = "SECS", default_value_t = DEFAULT_WORLD_TIMEOUT)]
    pub world_timeout: u64,
    /// Show what the tile program prints (on stderr).
    #[arg(long)]
    pub tile_output: bool,
}

/// `ccl tile --world-timeout`'s default, in seconds: ten times the world's default
/// `--step-timeout`, so that a world held by a few stopped tile processes in a row is not taken
/// for gone, while a world that is gone ends its tiles within minutes, not never.
pub const DEFAULT_WORLD_TIMEOUT: u64 = 300;

/// The connection to the world, shared by the forwarding bindings and the step loop.
struct World {
    reader: BufReader<TcpStream>,
    writer: TcpStream,
    /// Once welcomed: how long the world may be silent (`--world-timeout`; `None`: no bound).
    silence: Option<Duration>,
    /// The first failure of the connection: the process exits with it (a binding call that
    /// failed on it stops the step, whose report cannot be sent either).
    broken: Option<String>,
}

/// Why the world closed the connection without a goodbye.
const CLOSED: &str = "the world closed the connection without a goodbye: it stopped, or it took this process \
                      for lost (a step or boot that took longer than its --step-timeout, e.g. while this \
                      process was stopped)";

impl World {
    fn send(&mut self, m: &ToWorld) -> Result<(), String> {
        let sent = wire::send(&mut self.writer, m).map_err(|e| match e.kind() {
            std::io::ErrorKind::BrokenPipe | std::io::ErrorKind::ConnectionReset => CLOSED.to_string(),
            _ => format!("the world went away: {e}"),
        });
        self.note(sent)
    }

    fn recv(&mut self) -> Result<ToTile, String> {
        let got = match wire::recv(&mut self.reader) {
            Ok(Some(m)) => Ok(m),
            Ok(None) => Err(CLOSED.to_string()),
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => Err(CLOSED.to_string()),
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
                Err(match self.silence {
                    Some(b) => format!(
                        "the world said nothing for {} s (--world-timeout): it stopped, hangs, or its computer went away",
                        b.as_secs()
                    ),
                    None => "the world did not answer".to_string(),
                })
            }
            Err(e) => Err(format!("the world went away: {e}")),
        };
        self.note(got)
    }

    /// Keeps the first failure of the connection.
    fn note<T>(&mut self, r: Result<T, String>) -> Result<T, String> {
        if let (Err(m), None) = (&r, &self.broken) {
            self.broken = Some(m.clone());
        }
        r
    }

    /// Calls binding `name` in the world.
    fn call(
        &mut self,
        name: &str,
        args: &[ccl_runtime::value::Value],
    ) -> Result<ccl_runtime::value::Value, NativeError> {
        let args = args.iter().map(WireValue::from_value).collect::<Result<Vec<_>, _>>().map_err(NativeError::msg)?;
        self.send(&ToWorld::Call { name: name.to_string(), args }).map_err(NativeError::msg)?;
        match self.recv().map_err(NativeError::msg)? {
            ToTile::Reply { result: Ok(v) } => Ok(v.to_value()),
            ToTile::Reply { result: Err(m) } => Err(NativeError::msg(m)),
            other => Err(NativeError::msg(format!("protocol error: {other:?} in answer to a call"))),
        }
    }
}

/// What a tile process knows of the world during a step without asking it: the tick and how
/// many messages wait (the world sends both with the step).
#[derive(Default)]
struct StepState {
    tick: u64,
    inbox: usize,
}

/// The `tile` module of a tile process: every binding forwards its call to the world, with the
/// same guard-cache marks as the world's own, except `now()` and `has_msg()`, which the step's
/// state answers (the same answers the world would give: neither changes during a step but by
/// this tile's own `recv()`).
fn forwarding_module(world: &Rc<RefCell<World>>, state: &Rc<RefCell<StepState>>) -> NativeModule {
    let mut m = NativeModule::new();
    for (name, arity) in TILE_SIGNATURES {
        let w = world.clone();
        match *name {
            "now" => {
                let st = state.clone();
                m.add(name, *arity, move |_| Ok(Value::Int(st.borrow().tick as i64)));
            }
            "has_msg" => {
                let st = state.clone();
                m.add(name, *arity, move |_| Ok(Value::Bool(st.borrow().inbox > 0)));
            }
            "recv" => {
                let st = state.clone();
                m.add(name, *arity, move |args| {
                    let v = w.borrow_mut().call(name, args)?;
                    let mut st = st.borrow_mut();
                    st.inbox = st.inbox.saturating_sub(1);
                    Ok(v)
                });
            }
            _ => {
                m.add(name, *arity, move |args| w.borrow_mut().call(name, args));
            }
        }
    }
    crate::natives::mark(&mut m);
    m
}

fn parse_rc(s: &str) -> Result<(i32, i32), String> {
    let (r, c) = s.split_once(',').ok_or_else(|| format!("--id '{s}': expected ROW,COL, e.g. 1,2"))?;
    let num = |v: &str| v.trim().parse::<i32>().map_err(|_| format!("--id '{s}': '{v}' is not a number"));
    Ok((num(r)?, num(c)?))
}

/// The world's first answer, or why there is none.
enum Answer {
    /// Welcomed: the connection and the welcome.
    Welcome(World, ToTile),
    /// Refused: why, and whether the tile has a process that answers (try again later).
    Refused(String, bool),
    /// No answer (cannot connect, the connection closed, the bound passed): why.
    Nothing(String),
}

/// One attempt to join: connects to `addr`, says `hello` and waits for the answer, all before
/// `deadline`.
fn knock(addr: &str, hello: &ToWorld, deadline: Instant) -> Answer {
    let left = || deadline.saturating_duration_since(Instant::now()).max(Duration::from_millis(1));
    let addrs: Vec<SocketAddr> = match addr.to_socket_addrs() {
        Ok(a) => a.collect(),
        Err(e) => return Answer::Nothing(format!("cannot reach the world at {addr}: {e}")),
    };
    let mut last = format!("cannot reach the world at {addr}: no address");
    let mut stream = None;
    for a in &addrs {
        match TcpStream::connect_timeout(a, left()) {
            Ok(s) => {
                stream = Some(s);
                break;
            }
            Err(e) => last = format!("cannot reach the world at {addr}: {e}"),
        }
    }
    let Some(stream) = stream else { return Answer::Nothing(last) };
    let _ = stream.set_nodelay(true);
    let _ = stream.set_read_timeout(Some(left()));
    let reader = match stream.try_clone() {
        Ok(r) => BufReader::new(r),
        Err(e) => return Answer::Nothing(e.to_string()),
    };
    let mut world = World { reader, writer: stream, silence: None, broken: None };
    if let Err(m) = world.send(hello) {
        return Answer::Nothing(m);
    }
    match world.recv() {
        Ok(welcome @ ToTile::Welcome { .. }) => {
            // From now on the world speaks when it steps the tile: no bound.
            let _ = world.writer.set_read_timeout(None);
            Answer::Welcome(world, welcome)
        }
        Ok(ToTile::Refused { why, taken }) => Answer::Refused(why, taken),
        Ok(other) => Answer::Refused(format!("protocol error: {other:?} instead of a welcome"), false),
        Err(_) if Instant::now() >= deadline => Answer::Nothing(format!("the world at {addr} did not answer")),
        Err(m) if m == CLOSED => Answer::Nothing(format!("the world at {addr} closed the connection")),
        Err(m) => Answer::Nothing(m),
    }
}

/// Joins the world at `addr` as tile `rc`, trying again with a growing pause (50 ms to 1 s)
/// while the world cannot be reached, drops the connection, or says the tile's old process is
/// still there, for at most `timeout` in all; a final refusal (another program, no such tile)
/// ends it at once.
fn join(addr: &str, rc: (i32, i32), hello: &ToWorld, timeout: Duration) -> Result<(World, ToTile), String> {
    let refused = |why: &str| format!("the world refused tile ({},{}): {why}", rc.0, rc.1);
    let deadline = Instant::now() + timeout;
    let mut pause = Duration::from_millis(50);
    let mut said = false;
    loop {
        let why = match knock(addr, hello, deadline) {
            Answer::Welcome(world, welcome) => return Ok((world, welcome)),
            Answer::Refused(why, false) => return Err(refused(&why)),
            Answer::Refused(why, true) => {
                if !said {
                    eprintln!("ccl tile: {}; trying again for up to {} s", refused(&why), timeout.as_secs());
                    said = true;
                }
                refused(&why)
            }
            Answer::Nothing(why) => why,
        };
        if Instant::now() + pause >= deadline {
            return Err(format!("{why} (gave up joining after {} s)", timeout.as_secs()));
        }
        std::thread::sleep(pause);
        pause = (pause * 2).min(Duration::from_secs(1));
    }
}

/// Runs `ccl tile`; returns the exit status (0 when the world ended the run, 1 when the world
/// went away or refused this tile, 64 for bad arguments, 66 for a program that cannot be read).
pub fn run(a: &TileArgs) -> i32 {
    let fail = |code: i32, m: String| {
        eprintln!("ccl tile: {m}");
        code
    };
    let rc = match parse_rc(&a.id) {
        Ok(rc) => rc,
        Err(m) => return fail(64, m),
    };
    let Some(world_addr) = &a.world else { return run_hardware(a, rc) };
    let program = match &a.program {
        Some(p) => ProgramSource::File(p.clone()),
        None => ProgramSource::Bundled,
    };
    let digest = match super::program_digest(&program) {
        Ok(d) => d,
        Err(m) => return fail(66, format!("--program: {m}")),
    };
    let hello = ToWorld::Hello { version: wire::VERSION, row: rc.0, col: rc.1, program: digest };
    let (mut world, welcome) = match join(world_addr, rc, &hello, Duration::from_secs(a.connect_timeout)) {
        Ok(w) => w,
        Err(m) => return fail(1, m),
    };
    world.silence = (a.world_timeout > 0).then(|| Duration::from_secs(a.world_timeout));
    if let Err(e) = world.writer.set_read_timeout(world.silence) {
        return fail(1, format!("cannot bound the wait for the world: {e}"));
    }
    let world = Rc::new(RefCell::new(world));
    let (id, seed, color, limits, guard_cache) = match welcome {
        ToTile::Welcome { id, seed, color, step_calls, memory, no_guard_cache } => {
            let limits = Limits { step_calls: Some(step_calls), memory, ..Limits::default() };
            (id, seed, color, limits, !no_guard_cache)
        }
        other => return fail(1, format!("protocol error: {other:?} instead of a welcome")),
    };
    let out: TileOutput = if a.tile_output {
        Rc::new(RefCell::new(Box::new(std::io::stderr()) as Box<dyn Write>))
    } else {
        Rc::new(RefCell::new(Box::new(std::io::sink()) as Box<dyn Write>))
    };
    let mut runtime: Option<TileRuntime> = None;
    let state = Rc::new(RefCell::new(StepState::default()));
    loop {
        let msg = world.borrow_mut().recv();
        let reply = match msg {
            Ok(ToTile::Boot { tick }) => {
                *state.borrow_mut() = StepState { tick, inbox: 0 };
                let booted = TileRuntime::boot(
                    forwarding_module(&world, &state),
                    id,
                    &program,
                    seed,
                    out.clone(),
                    color,
                    limits.clone(),
                );
                let outcome = match booted {
                    Ok(mut t) => {
                        t.run.set_guard_cache(guard_cache);
                        runtime = Some(t);
                        Outcome::Ok
                    }
                    Err(e) => {
                        runtime = None;
                        if e.exited {
                            Outcome::Exited
                        } else {
                            Outcome::Error {
                                message: e.diagnostic.message.clone(),
                                tile: e.is_tile_error(),
                                rendered: e.rendered,
                            }
                        }
                    }
                };
                ToWorld::Booted { outcome }
            }
            Ok(ToTile::Step { touch, tick, inbox }) => {
                *state.borrow_mut() = StepState { tick, inbox };
                let outcome = match runtime.as_mut() {
                    None => Outcome::Error {
                        rendered: "the tile program is not running".into(),
                        message: "the tile program is not running".into(),
                        tile: true,
                    },
                    Some(t) => match t.step(&touch, tick, color) {
                        Ok(()) if t.exited => Outcome::Exited,
                        Ok(()) => Outcome::Ok,
                        Err(rendered) => Outcome::Error {
                            message: rendered.lines().next().unwrap_or("").to_string(),
                            rendered,
                            tile: true,
                        },
                    },
                };
                ToWorld::Stepped { outcome }
            }
            // The world asks whether this process is still there (a new one claims the tile).
            Ok(ToTile::Ping) => ToWorld::Pong,
            Ok(ToTile::Bye) => return 0,
            Ok(other) => return fail(1, format!("protocol error: unexpected {other:?}")),
            Err(m) => return fail(1, m),
        };
        // A binding call of this step found the connection broken: the world cannot hear the
        // report either.
        if let Some(m) = world.borrow().broken.clone() {
            return fail(1, m);
        }
        if let Err(m) = world.borrow_mut().send(&reply) {
            return fail(1, m);
        }
    }
}

/// `ccl sim`'s options, to parse the hardware mode's into.
#[derive(clap::Parser)]
struct AsSim {
    #[command(flatten)]
    sim: crate::cli::SimArgs,
}

/// The `ccl sim` arguments of hardware mode: this tile mapped to its hardware with `--hil`.
fn sim_args_of(a: &TileArgs, rc: (i32, i32)) -> Vec<std::ffi::OsString> {
    let mut v: Vec<std::ffi::OsString> = vec!["ccl tile".into()];
    let mut opt = |name: &str, value: Option<std::ffi::OsString>| {
        if let Some(x) = value {
            v.push(name.into());
            v.push(x);
        }
    };
    opt("--structure", a.structure.clone().map(Into::into));
    opt("--testbed", a.testbed.clone().map(Into::into));
    opt("--map", a.map.clone().map(Into::into));
    opt("--program", a.program.clone().map(Into::into));
    opt("--seed", a.seed.map(|s| s.to_string().into()));
    opt("--max-ticks", a.max_ticks.map(|s| s.to_string().into()));
    opt("--events", a.events.clone().map(Into::into));
    let hw: Vec<String> =
        [a.arm.as_ref().map(|u| format!("arm={u}")), a.inputs.as_ref().map(|i| format!("inputs={i}"))]
            .into_iter()
            .flatten()
            .collect();
    if !hw.is_empty() {
        opt("--hil", Some(format!("{},{}:{}", rc.0, rc.1, hw.join(",")).into()));
    }
    if a.json {
        v.push("--json".into());
    }
    if a.quiet {
        v.push("--quiet".into());
    }
    if a.tile_output {
        v.push("--tile-output".into());
    }
    v
}

/// Hardware mode: this tile's program on real buses (see the module documentation).
fn run_hardware(a: &TileArgs, rc: (i32, i32)) -> i32 {
    use clap::Parser;
    let sim = match AsSim::try_parse_from(sim_args_of(a, rc)) {
        Ok(s) => s.sim,
        Err(e) => {
            eprintln!("ccl tile: {}", e.to_string().lines().next().unwrap_or("bad arguments"));
            return 64;
        }
    };
    let mut setup = match crate::cli::setup(&sim, false) {
        Ok(s) => s,
        Err(b) => {
            eprint!("{}", b.text);
            return b.code;
        }
    };
    if !setup.map.exists(rc.0, rc.1) {
        eprintln!("ccl tile: there is no tile ({},{}) on this testbed", rc.0, rc.1);
        return 64;
    }
    setup.real_time = true;
    setup.backbone_uri = a.backbone.clone();
    // The real backbone's segments are the wiring's business: the simulated side is one bus.
    setup.segment_nodes = usize::MAX;
    // The other tiles' progress is made on their own computers, out of this process's sight:
    // with more than one tile, only --max-ticks (or an interrupt) ends the run.
    if setup.map.tile_count() > 1 {
        setup.stall_ticks = u64::MAX;
    }
    crate::cli::run_setup(&sim, setup, false, Box::new(crate::engine::OneTile { rc }), "ccl tile")
}
