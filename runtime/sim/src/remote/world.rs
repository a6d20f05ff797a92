//! The world's side of tile processes: waiting for every tile of the testbed to connect, and
//! [`RemoteTile`], a tile whose program runs in another process; the world runs every binding
//! it calls with the world's own `tile` module.

use super::wire::{self, Outcome, ToTile, ToWorld, WireValue};
use crate::engine::{Booted, SetupError, SimSetup, TileHost};
use crate::natives::TileCtx;
use crate::slot::Tile;
use ccl_runtime::natives::{NativeError, NativeModule};
use ccl_runtime::value::Value;
use std::cell::RefCell;
use std::io::BufReader;
use std::net::{TcpListener, TcpStream};
use std::rc::Rc;
use std::time::{Duration, Instant};

/// A connection to a tile process.
pub struct Connection {
    reader: BufReader<TcpStream>,
    writer: TcpStream,
}

impl Connection {
    fn new(stream: TcpStream) -> std::io::Result<Connection> {
        stream.set_nodelay(true)?;
        Ok(Connection { reader: BufReader::new(stream.try_clone()?), writer: stream })
    }

    fn send(&mut self, m: &ToTile) -> std::io::Result<()> {
        wire::send(&mut self.writer, m)
    }

    fn recv(&mut self) -> std::io::Result<ToWorld> {
        wire::recv(&mut self.reader)?.ok_or_else(|| std::io::Error::other("the tile process closed the connection"))
    }
}

/// A tile whose program runs in a tile process.
pub struct RemoteTile {
    conn: Rc<RefCell<Option<Connection>>>,
    /// The world's `tile` bindings of this tile: every call the process makes runs here.
    module: NativeModule,
    /// The tile's context in the world.
    ctx: Rc<TileCtx>,
    /// Which tile.
    rc: (i32, i32),
    /// The rendered error the tile stopped on (also: its process went away).
    pub stopped: Option<String>,
    /// Its program called `exit()`.
    pub exited: bool,
    /// Its process went away (the connection broke).
    pub lost: bool,
}

impl RemoteTile {
    /// One step: the process steps its program, calling bindings here, and reports.
    pub fn step(&mut self, touch: &[u8]) -> Result<(), String> {
        let tick = self.ctx.world.borrow().tick;
        let inbox = self.ctx.backbone.borrow().queued();
        let outcome = self.exchange(&ToTile::Step { touch: touch.to_vec(), tick, inbox });
        match outcome {
            Ok(Outcome::Ok) => Ok(()),
            Ok(Outcome::Exited) => {
                self.exited = true;
                Ok(())
            }
            Ok(Outcome::Error { rendered, .. }) => {
                self.stopped = Some(rendered.clone());
                Err(rendered)
            }
            Err(why) => {
                let msg = format!("the process of tile ({},{}) went away: {why}", self.rc.0, self.rc.1);
                self.stopped = Some(msg.clone());
                self.lost = true;
                *self.conn.borrow_mut() = None;
                Err(msg)
            }
        }
    }

    /// Sends `m` and serves the process's binding calls until it reports how it ended.
    fn exchange(&mut self, m: &ToTile) -> Result<Outcome, String> {
        let mut conn = self.conn.borrow_mut();
        let conn = conn.as_mut().ok_or("it is not connected")?;
        conn.send(m).map_err(|e| e.to_string())?;
        loop {
            match conn.recv().map_err(|e| e.to_string())? {
                ToWorld::Call { name, args } => {
                    let result = call(&self.module, &name, &args);
                    conn.send(&ToTile::Reply { result }).map_err(|e| e.to_string())?;
                }
                ToWorld::Booted { outcome } | ToWorld::Stepped { outcome } => return Ok(outcome),
                ToWorld::Hello { .. } => return Err("protocol error: a second Hello".into()),
            }
        }
    }
}

/// Runs binding `name` of `module` on the arguments a tile process sent.
fn call(module: &NativeModule, name: &str, args: &[WireValue]) -> Result<WireValue, String> {
    let def = module.functions.get(name).ok_or_else(|| format!("there is no tile binding '{name}'"))?;
    if args.len() < def.min_args || def.max_args.is_some_and(|m| args.len() > m) {
        return Err(format!("{name}: wrong number of arguments ({})", args.len()));
    }
    let values: Vec<Value> = args.iter().map(WireValue::to_value).collect();
    match (def.func)(&values) {
        Ok(v) => WireValue::from_value(&v),
        Err(NativeError::Failed(m)) => Err(m),
        Err(NativeError::Exit) => Err("exit".into()),
    }
}

/// Tile processes, one per tile of the testbed, connected to the world.
pub struct RemoteTiles {
    /// By slot; `None` while a tile has no process (it went away).
    conns: Vec<Rc<RefCell<Option<Connection>>>>,
    /// Where processes knock, also during the run (a tile process that died and is started
    /// again rejoins).
    door: Door,
    /// Slots whose process rejoined since the engine last asked.
    rejoined: Vec<usize>,
}

/// The listener and what a hello must match.
struct Door {
    listener: TcpListener,
    tiles: Vec<(i32, i32)>,
    digest: String,
    welcome: Vec<ToTile>,
}

impl Door {
    fn new(listener: &TcpListener, setup: &SimSetup) -> Result<Door, String> {
        let listener = listener.try_clone().map_err(|e| e.to_string())?;
        listener.set_nonblocking(true).map_err(|e| e.to_string())?;
        let tiles = setup.map.tiles();
        let limits = setup.tile_limits.for_tiles(setup.map.tile_count());
        let welcome = tiles
            .iter()
            .map(|&(r, c)| ToTile::Welcome {
                id: setup.map.id(r, c),
                seed: setup.seed,
                color: setup.color,
                step_calls: limits.step_calls.unwrap_or(u64::MAX),
                memory: limits.memory,
                no_guard_cache: !setup.guard_cache,
            })
            .collect();
        Ok(Door { listener, tiles, digest: super::program_digest(&setup.program)?, welcome })
    }

    /// One knock, if any: a connection that said hello for a slot `free` accepts, welcomed;
    /// strangers are refused with a reason and dropped.
    fn admit(&self, free: &dyn Fn(usize) -> bool) -> Result<Option<(usize, Connection)>, String> {
        let stream = match self.listener.accept() {
            Ok((s, _)) => s,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(None),
            Err(e) => return Err(format!("cannot accept a tile process: {e}")),
        };
        // A peer that says nothing sensible within the bound is dropped.
        let _ = stream.set_nonblocking(false);
        let _ = stream.set_read_timeout(Some(Duration::from_secs(10)));
        let Ok(mut conn) = Connection::new(stream) else { return Ok(None) };
        let Ok(ToWorld::Hello { version, row, col, program }) = conn.recv() else { return Ok(None) };
        let slot = self.tiles.iter().position(|&rc| rc == (row, col));
        let verdict = if version != wire::VERSION {
            Err(format!("protocol version {version}, the world speaks {}", wire::VERSION))
        } else if program != self.digest {
            Err("the tile process runs another tile program than the world".into())
        } else {
            match slot {
                None => Err(format!("there is no tile ({row},{col}) on this testbed")),
                Some(s) if !free(s) => Err(format!("tile ({row},{col}) has a process already")),
                Some(s) => Ok(s),
            }
        };
        match verdict {
            Ok(slot) => {
                if conn.send(&self.welcome[slot]).is_err() {
                    return Ok(None);
                }
                let _ = conn.writer.set_read_timeout(None);
                Ok(Some((slot, conn)))
            }
            Err(why) => {
                let _ = conn.send(&ToTile::Refused { why });
                Ok(None)
            }
        }
    }
}

impl TileHost for RemoteTiles {
    fn boot(&mut self, ctx: &Rc<TileCtx>, _setup: &SimSetup) -> Result<Booted, SetupError> {
        let mut t = RemoteTile {
            conn: self.conns[ctx.slot].clone(),
            module: crate::natives::module(ctx.clone()),
            ctx: ctx.clone(),
            rc: ctx.rc,
            stopped: None,
            exited: false,
            lost: false,
        };
        let tick = ctx.world.borrow().tick;
        match t.exchange(&ToTile::Boot { tick }) {
            Ok(Outcome::Ok) => Ok(Ok(Tile::Remote(Box::new(t)))),
            Ok(Outcome::Exited) => {
                let msg = "the tile program called exit() while loading".to_string();
                t.exited = true;
                Ok(Err((Tile::Remote(Box::new(t)), msg)))
            }
            Ok(Outcome::Error { rendered, tile: true, .. }) => {
                t.stopped = Some(rendered.clone());
                Ok(Err((Tile::Remote(Box::new(t)), rendered)))
            }
            Ok(Outcome::Error { rendered, message, tile: false }) => Err(SetupError {
                diagnostic: Box::new(ccl_lang::diagnostic::Diagnostic::bare(message)),
                rendered: Some(rendered),
                bad_input: true,
            }),
            Err(why) => {
                let msg = format!("the process of tile ({},{}) went away: {why}", ctx.rc.0, ctx.rc.1);
                t.stopped = Some(msg.clone());
                t.lost = true;
                *self.conns[ctx.slot].borrow_mut() = None;
                Ok(Err((Tile::Remote(Box::new(t)), msg)))
            }
        }
    }

    fn rejoined(&mut self) -> Vec<usize> {
        let conns = self.conns.clone();
        let free = move |s: usize| conns[s].borrow().is_none();
        while let Ok(Some((slot, conn))) = self.door.admit(&free) {
            *self.conns[slot].borrow_mut() = Some(conn);
            self.rejoined.push(slot);
        }
        std::mem::take(&mut self.rejoined)
    }
}

impl RemoteTiles {
    /// Waits on `listener` until a process for every tile of `setup`'s testbed has connected
    /// and said hello, refusing strangers (another program, a tile that does not exist or is
    /// taken); after `wait` the missing tiles are an error naming them.
    pub fn accept(listener: &TcpListener, setup: &SimSetup, wait: Duration) -> Result<RemoteTiles, String> {
        let door = Door::new(listener, setup)?;
        let conns: Vec<Rc<RefCell<Option<Connection>>>> =
            door.tiles.iter().map(|_| Rc::new(RefCell::new(None))).collect();
        let deadline = Instant::now() + wait;
        while conns.iter().any(|c| c.borrow().is_none()) {
            if Instant::now() >= deadline {
                let missing: Vec<String> = door
                    .tiles
                    .iter()
                    .zip(&conns)
                    .filter(|(_, c)| c.borrow().is_none())
                    .map(|((r, c), _)| format!("({r},{c})"))
                    .collect();
                return Err(format!(
                    "no tile process came for {} of {} tiles within {} s: {}",
                    missing.len(),
                    door.tiles.len(),
                    wait.as_secs(),
                    missing.join(" ")
                ));
            }
            let free = |s: usize| conns[s].borrow().is_none();
            match door.admit(&free)? {
                Some((slot, conn)) => *conns[slot].borrow_mut() = Some(conn),
                None => std::thread::sleep(Duration::from_millis(5)),
            }
        }
        Ok(RemoteTiles { conns, door, rejoined: Vec::new() })
    }

    /// A handle for telling the tile processes goodbye once the simulation owns this host.
    pub fn farewell(&self) -> Farewell {
        Farewell { conns: self.conns.clone() }
    }
}

/// Says goodbye to the tile processes (see [`RemoteTiles::farewell`]).
pub struct Farewell {
    conns: Vec<Rc<RefCell<Option<Connection>>>>,
}

impl Farewell {
    /// Tells every tile process the run is over.
    pub fn bye(&self) {
        for c in &self.conns {
            if let Some(c) = c.borrow_mut().as_mut() {
                let _ = c.send(&ToTile::Bye);
            }
        }
    }
}

/// The clock of a world with tile processes.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Clock {
    /// The world advances a tick once every tile has stepped, one tile after the other in id
    /// order: the run `ccl sim` makes with the same arguments, byte for byte.
    #[default]
    Lockstep,
    /// 10 ms ticks on the wall clock, for hardware: a tile late for its tick is counted.
    Real,
}

/// `ccl world` options: those of `ccl sim`, and where to wait for the tile processes.
#[derive(clap::Args, Debug, Clone)]
pub struct WorldArgs {
    /// Where tile processes connect (`ccl tile --world HOST:PORT`); port 0 picks a free one,
    /// printed on stderr.
    #[arg(long, value_name = "HOST:PORT")]
    pub listen: String,
    /// How the world's time advances.
    #[arg(long, value_enum, default_value_t = Clock::Lockstep)]
    pub clock: Clock,
    /// How long to wait for every tile process to connect, in seconds.
    #[arg(long, value_name = "SECS", default_value_t = 60)]
    pub wait: u64,
    /// The simulation (as `ccl sim`).
    #[command(flatten)]
    pub sim: crate::cli::SimArgs,
}

/// Runs `ccl world`; returns the exit status (`ccl sim`'s, 1 when tiles do not come, 64 for an
/// address that cannot be listened on).
pub fn run_world(w: &WorldArgs, color: bool, progress_bars: bool) -> i32 {
    let mut setup = match crate::cli::setup(&w.sim, color) {
        Ok(s) => s,
        Err(b) => {
            eprint!("{}", b.text);
            return b.code;
        }
    };
    // Real time: 10 ms ticks on the wall clock, every tile stepped in each; a tile whose
    // Stepped reply comes after its tick's deadline is counted late (the summary's pacing).
    setup.real_time = w.clock == Clock::Real;
    let listener = match TcpListener::bind(&w.listen) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("ccl world: cannot listen on {}: {e}", w.listen);
            return 64;
        }
    };
    let addr = listener.local_addr().map(|a| a.to_string()).unwrap_or_else(|_| w.listen.clone());
    eprintln!("ccl world: listening on {addr}, waiting for {} tile processes", setup.map.tile_count());
    serve(&w.sim, setup, &listener, Duration::from_secs(w.wait), progress_bars, "ccl world")
}

/// Accepts the tile processes and runs the simulation with them.
fn serve(
    a: &crate::cli::SimArgs,
    setup: SimSetup,
    listener: &TcpListener,
    wait: Duration,
    progress_bars: bool,
    name: &str,
) -> i32 {
    let host = match RemoteTiles::accept(listener, &setup, wait) {
        Ok(h) => h,
        Err(m) => {
            eprintln!("{name}: {m}");
            return 1;
        }
    };
    let farewell = host.farewell();
    let code = crate::cli::run_setup(a, setup, progress_bars, Box::new(host), name);
    farewell.bye();
    code
}

/// `ccl sim --processes`: the world in this process, one `ccl tile` process per tile over
/// loopback.
pub fn run_processes(a: &crate::cli::SimArgs, setup: SimSetup, progress_bars: bool) -> i32 {
    let listener = match TcpListener::bind("127.0.0.1:0") {
        Ok(l) => l,
        Err(e) => {
            eprintln!("ccl sim: cannot listen on loopback: {e}");
            return 1;
        }
    };
    let Ok(addr) = listener.local_addr() else { return 1 };
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("ccl sim: cannot find the ccl executable: {e}");
            return 1;
        }
    };
    let mut children = Vec::new();
    for (r, c) in setup.map.tiles() {
        let mut cmd = std::process::Command::new(&exe);
        cmd.arg("tile").arg("--id").arg(format!("{r},{c}")).arg("--world").arg(addr.to_string());
        if let Some(p) = &a.program {
            cmd.arg("--program").arg(p);
        }
        if a.tile_output {
            cmd.arg("--tile-output");
        }
        match cmd.stdin(std::process::Stdio::null()).spawn() {
            Ok(child) => children.push(child),
            Err(e) => {
                eprintln!("ccl sim: cannot start the process of tile ({r},{c}): {e}");
                for mut ch in children {
                    let _ = ch.kill();
                    let _ = ch.wait();
                }
                return 1;
            }
        }
    }
    let code = serve(a, setup, &listener, Duration::from_secs(60), progress_bars, "ccl sim");
    for mut ch in children {
        // Each got its goodbye; one that hangs is not waited for long.
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = ch.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = ch.kill();
        let _ = ch.wait();
    }
    code
}
