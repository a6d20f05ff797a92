//! The world's side of tile processes: waiting for every tile of the testbed to connect, and
//! [`RemoteTile`], a tile whose program runs in another process; the world runs every binding
//! it calls with the world's own `tile` module.
//!
//! A process that claims a tile which has one already is refused only if the old one is still
//! there: the world looks at the old connection (closed or reset: gone) and otherwise pings it
//! ([`PROBE_TIMEOUT`]). A gone one is replaced: before the tile is booted the new process simply
//! takes its place; after, the old connection fails the tile's next step at once (the engine
//! logs the lost process at that tick, as it would have) and the new process rejoins at the
//! tick after. So a tile process started again right after the old one died rejoins whether or
//! not the world had noticed the death yet.
//!
//! A process that is still connected but does not answer (stopped, stuck in a native call, on a
//! host that died without closing the connection) is bounded by the step timeout
//! ([`DEFAULT_STEP_TIMEOUT`], `--step-timeout`): in a step or boot exchange, a process that has
//! not sent its next message (a binding call, the end of the step) within it, or does not take
//! what the world writes, fails the exchange as if it had gone away, and its connection is
//! closed, so that the process, should it wake up, finds it closed and exits. Nothing else looks
//! at the clock: a run in which every process answers in time is the same run whatever the
//! timeout.

pub use super::connection::{Connection, DEFAULT_STEP_TIMEOUT, KEEPALIVE, PROBE_TIMEOUT, step_timeout};
use super::connection::{Look, io_why};
use super::wire::{self, Outcome, ToTile, ToWorld, WireValue};
use crate::engine::{Booted, SetupError, SimSetup, TileHost};
use crate::natives::TileCtx;
use crate::slot::Tile;
use ccl_runtime::natives::{NativeError, NativeModule};
use ccl_runtime::value::Value;
use std::cell::{Cell, RefCell};
use std::net::TcpListener;
use std::rc::Rc;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long a knocking process has to say hello.
const HELLO_TIMEOUT: Duration = Duration::from_secs(10);

/// What the world holds of one tile's process, shared by the tile ([`RemoteTile`]) and the
/// door where processes knock.
#[derive(Default)]
struct Link {
    /// The process the tile runs on; `None` while it has none (it went away).
    conn: RefCell<Option<Connection>>,
    /// A newer process for the tile, welcomed, waiting for the engine to see that the one on
    /// `conn` is gone (then it rejoins).
    next: RefCell<Option<Connection>>,
    /// The engine has booted the tile on `conn` (or tried to): a new process replaces a gone
    /// one only by rejoining.
    booted: Cell<bool>,
    /// The tile's program ended (it stopped on an error or exited): it takes no new process.
    ended: Cell<bool>,
}

/// A tile whose program runs in a tile process.
pub struct RemoteTile {
    link: Rc<Link>,
    /// The world's `tile` bindings of this tile: every call the process makes runs here.
    module: NativeModule,
    /// The tile's context in the world.
    ctx: Arc<TileCtx>,
    /// Which tile.
    rc: (i32, i32),
    /// The rendered error the tile stopped on (also: its process went away).
    pub stopped: Option<String>,
    /// Its program called `exit()`.
    pub exited: bool,
    /// Its process went away (the connection broke, or it did not answer within `timeout`).
    pub lost: bool,
    /// How long the process may take over each message of a step or boot exchange
    /// (`--step-timeout`); `None`: no bound.
    timeout: Option<Duration>,
    /// Say on stderr, with this name (the command), when the tile's process is lost.
    announce: Option<String>,
}

impl RemoteTile {
    /// One step: the process steps its program, calling bindings here, and reports.
    pub fn step(&mut self, touch: &[u8]) -> Result<(), String> {
        let tick = self.ctx.world.lock().tick;
        let inbox = self.ctx.backbone.lock().queued();
        let outcome = self.exchange(&ToTile::Step { touch: touch.to_vec(), tick, inbox });
        match outcome {
            Ok(Outcome::Ok) => Ok(()),
            Ok(Outcome::Exited) => {
                self.exited = true;
                self.link.ended.set(true);
                Ok(())
            }
            Ok(Outcome::Error { rendered, .. }) => {
                self.stopped = Some(rendered.clone());
                self.link.ended.set(true);
                Err(rendered)
            }
            Err(why) => {
                let (r, c) = self.rc;
                let msg = format!("the process of tile ({r},{c}) went away: {why}");
                if let Some(name) = &self.announce {
                    eprintln!("{name}: at tick {tick}, {msg}; a new `ccl tile --id {r},{c}` rejoins it");
                }
                self.stopped = Some(msg.clone());
                self.lost = true;
                // Closed: a process that was only stopped finds it so when it wakes up.
                self.drop_connection();
                Err(msg)
            }
        }
    }

    /// Closes the connection to the tile's process, if it has one.
    fn drop_connection(&self) {
        if let Some(c) = self.link.conn.borrow_mut().take() {
            c.shutdown();
        }
    }

    /// Sends `m` and serves the process's binding calls until it reports how it ended; a process
    /// silent for longer than the step timeout is taken for gone.
    fn exchange(&mut self, m: &ToTile) -> Result<Outcome, String> {
        let mut conn = self.link.conn.borrow_mut();
        let conn = conn.as_mut().ok_or("it is not connected")?;
        if let Some(why) = &conn.gone {
            return Err(why.clone());
        }
        // Every answer of the process (a binding call, the end of the step) and every write to
        // it within the bound: a process that is there answers at once (its step is bounded by
        // its call budget), however many bindings it calls.
        let bound = self.timeout;
        conn.arm(bound).map_err(|e| e.to_string())?;
        conn.send(m).map_err(|e| io_why(&e, bound))?;
        loop {
            match conn.recv().map_err(|e| io_why(&e, bound))? {
                ToWorld::Call { name, args } => {
                    let result = call(&self.module, &name, &args);
                    conn.send(&ToTile::Reply { result }).map_err(|e| io_why(&e, bound))?;
                }
                ToWorld::Booted { outcome } | ToWorld::Stepped { outcome } => return Ok(outcome),
                ToWorld::Hello { .. } => return Err("protocol error: a second Hello".into()),
                ToWorld::Pong => return Err("protocol error: a Pong unasked".into()),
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
    /// By slot.
    links: Vec<Rc<Link>>,
    /// Where processes knock, also during the run (a tile process that died and is started
    /// again rejoins).
    door: Door,
    /// Slots whose process rejoined since the engine last asked.
    rejoined: Vec<usize>,
    /// The engine asked for rejoined tiles: the run has begun (before, a tile whose process
    /// goes away waits for a new one, as the tiles that have not come do).
    running: bool,
    /// How long to wait for tile processes before the run (`--wait`).
    wait: Duration,
    /// The command, for messages.
    name: String,
    /// Say on stderr when the run starts (and when a tile's process is lost during it).
    announce: bool,
    /// How long a tile process may be silent in a step or boot (`--step-timeout`).
    step_timeout: Option<Duration>,
}

/// What a knock at the door came to.
enum Knock {
    /// Nobody knocked.
    Nobody,
    /// A process was refused, dropped, or welcomed to wait for its tile's old process to be
    /// seen gone.
    Handled,
    /// A process was welcomed on the tile of this slot, which had none (or, before the tile was
    /// booted, one that is gone).
    Joined(usize),
}

/// Where a new process for a tile goes.
enum Place {
    /// It runs the tile.
    Conn,
    /// It waits for the engine to see that the tile's old process is gone.
    Next,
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

    /// One knock, if any: a connection that said hello for a tile of the testbed is welcomed
    /// unless the tile's process is still there ([`Door::claim`]); strangers are refused with a
    /// reason and dropped.
    fn admit(&self, links: &[Rc<Link>]) -> Result<Knock, String> {
        let stream = match self.listener.accept() {
            Ok((s, _)) => s,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(Knock::Nobody),
            Err(e) => return Err(format!("cannot accept a tile process: {e}")),
        };
        // A peer that says nothing sensible within the bound is dropped.
        let _ = stream.set_nonblocking(false);
        let _ = stream.set_read_timeout(Some(HELLO_TIMEOUT));
        let Ok(mut conn) = Connection::new(stream) else { return Ok(Knock::Handled) };
        let Ok(ToWorld::Hello { version, row, col, program }) = conn.recv() else { return Ok(Knock::Handled) };
        // Its process gave up waiting for the answer (the hello waited while the world was
        // busy) and has knocked again, or will.
        if let Look::Gone(_) = conn.look() {
            return Ok(Knock::Handled);
        }
        let slot = self.tiles.iter().position(|&rc| rc == (row, col));
        let verdict = if version != wire::VERSION {
            Err((format!("protocol version {version}, the world speaks {}", wire::VERSION), false))
        } else if program != self.digest {
            Err(("the tile process runs another tile program than the world".into(), false))
        } else {
            match slot {
                None => Err((format!("there is no tile ({row},{col}) on this testbed"), false)),
                Some(s) => Self::claim(&links[s], (row, col)).map(|place| (s, place)),
            }
        };
        match verdict {
            Ok((slot, place)) => {
                if conn.send(&self.welcome[slot]).is_err() {
                    return Ok(Knock::Handled);
                }
                conn.unbound_reads();
                match place {
                    Place::Conn => {
                        *links[slot].conn.borrow_mut() = Some(conn);
                        Ok(Knock::Joined(slot))
                    }
                    Place::Next => {
                        *links[slot].next.borrow_mut() = Some(conn);
                        Ok(Knock::Handled)
                    }
                }
            }
            Err((why, taken)) => {
                let _ = conn.send(&ToTile::Refused { why, taken });
                Ok(Knock::Handled)
            }
        }
    }

    /// Where a new process for the tile of `link` goes, or why it is refused and whether it may
    /// try again. The tile's current process (the one waiting to rejoin, else the one it runs
    /// on) keeps it if it is still there ([`Connection::probe`]); a gone one is replaced: at
    /// once if the tile has not been booted on it, else once the engine has seen it gone
    /// (marked so, the tile's next step fails at once).
    fn claim(link: &Link, (row, col): (i32, i32)) -> Result<Place, (String, bool)> {
        if link.ended.get() {
            return Err((format!("tile ({row},{col}) has ended (its program stopped or exited)"), false));
        }
        let taken = || Err((format!("tile ({row},{col}) has a process already (it answers)"), true));
        if let Some(next) = link.next.borrow_mut().as_mut() {
            return if next.probe().is_ok() { taken() } else { Ok(Place::Next) };
        }
        let mut conn = link.conn.borrow_mut();
        match conn.as_mut() {
            None => Ok(Place::Conn),
            Some(c) if c.gone.is_some() => Ok(Place::Next),
            Some(c) => match c.probe() {
                Ok(()) => taken(),
                Err(why) if link.booted.get() => {
                    c.gone = Some(format!("{why} (seen when a new process claimed the tile)"));
                    Ok(Place::Next)
                }
                Err(_) => Ok(Place::Conn),
            },
        }
    }
}

impl TileHost for RemoteTiles {
    fn boot(&mut self, ctx: &Arc<TileCtx>, _setup: &SimSetup) -> Result<Booted, SetupError> {
        let link = self.links[ctx.slot].clone();
        link.booted.set(true);
        link.ended.set(false);
        let mut t = RemoteTile {
            link: link.clone(),
            module: crate::natives::module(ctx.clone()),
            ctx: ctx.clone(),
            rc: ctx.rc,
            stopped: None,
            exited: false,
            lost: false,
            timeout: self.step_timeout,
            announce: self.announce.then(|| self.name.clone()),
        };
        let tick = ctx.world.lock().tick;
        let mut booted = t.exchange(&ToTile::Boot { tick });
        // Before the run, a tile whose process went away has no process yet: it waits for a new
        // one within the bound, as the tiles that had not come did (the run is the same).
        if !self.running
            && let Err(why) = &booted
        {
            let (r, c) = ctx.rc;
            eprintln!(
                "{}: the process of tile ({r},{c}) went away before the run began ({why}); waiting up to {} s for a new one",
                self.name,
                self.wait.as_secs()
            );
            let deadline = Instant::now().checked_add(self.wait);
            t.drop_connection();
            while booted.is_err() && self.wait_for(ctx.slot, deadline) {
                booted = t.exchange(&ToTile::Boot { tick });
                if booted.is_err() {
                    t.drop_connection();
                }
            }
            if booted.is_err() {
                eprintln!(
                    "{}: no new process came for tile ({r},{c}) within {} s: it is lost (a `ccl tile --id {r},{c}` that comes later rejoins it)",
                    self.name,
                    self.wait.as_secs()
                );
            }
        }
        match booted {
            Ok(Outcome::Ok) => Ok(Ok(Tile::Remote(Box::new(t)))),
            Ok(Outcome::Exited) => {
                let msg = "the tile program called exit() while loading".to_string();
                t.exited = true;
                link.ended.set(true);
                Ok(Err((Tile::Remote(Box::new(t)), msg)))
            }
            Ok(Outcome::Error { rendered, tile: true, .. }) => {
                t.stopped = Some(rendered.clone());
                link.ended.set(true);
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
                t.drop_connection();
                Ok(Err((Tile::Remote(Box::new(t)), msg)))
            }
        }
    }

    fn rejoined(&mut self) -> Vec<usize> {
        if !self.running {
            self.running = true;
            if self.announce {
                eprintln!("{}: every tile process joined; the run starts", self.name);
            }
        }
        // Processes that claimed a tile before the engine saw its old one gone: it has now.
        for (slot, link) in self.links.iter().enumerate() {
            if link.conn.borrow().is_none()
                && let Some(c) = link.next.borrow_mut().take()
            {
                *link.conn.borrow_mut() = Some(c);
                self.rejoined.push(slot);
            }
        }
        loop {
            match self.door.admit(&self.links) {
                Ok(Knock::Joined(slot)) => self.rejoined.push(slot),
                Ok(Knock::Handled) => {}
                Ok(Knock::Nobody) | Err(_) => break,
            }
        }
        keep_alive(&self.links);
        std::mem::take(&mut self.rejoined)
    }
}

/// Pings every connected process the world has not written to for [`KEEPALIVE`] (the lockstep
/// clock leaves a sleeping tile alone for long; a real-clock world steps every tile every tick).
fn keep_alive(links: &[Rc<Link>]) {
    let now = Instant::now();
    for link in links {
        if let Some(c) = link.conn.borrow_mut().as_mut() {
            c.keep_alive(now);
        }
    }
}

impl RemoteTiles {
    /// Waits on `listener` until a process for every tile of `setup`'s testbed has connected
    /// and said hello, refusing strangers (another program, a tile that does not exist or whose
    /// process is there); after `wait` the missing tiles are an error naming them. `name` is
    /// the command, for messages; `announce`: say on stderr when the run starts; `step_timeout`:
    /// how long a process may be silent in a step or boot (`None`: no bound).
    pub fn accept(
        listener: &TcpListener,
        setup: &SimSetup,
        wait: Duration,
        name: &str,
        announce: bool,
        step_timeout: Option<Duration>,
    ) -> Result<RemoteTiles, String> {
        let door = Door::new(listener, setup)?;
        let links: Vec<Rc<Link>> = door.tiles.iter().map(|_| Rc::default()).collect();
        let deadline = Instant::now().checked_add(wait);
        while links.iter().any(|l| l.conn.borrow().is_none()) {
            if deadline.is_some_and(|d| Instant::now() >= d) {
                let missing: Vec<String> = door
                    .tiles
                    .iter()
                    .zip(&links)
                    .filter(|(_, l)| l.conn.borrow().is_none())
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
            if let Knock::Nobody = door.admit(&links)? {
                keep_alive(&links);
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        Ok(RemoteTiles {
            links,
            door,
            rejoined: Vec::new(),
            running: false,
            wait,
            name: name.to_string(),
            announce,
            step_timeout,
        })
    }

    /// Before the run: waits until tile `slot` has a process again, or `deadline`; whether it
    /// has. (Another booted tile that gets a process meanwhile rejoins when the run starts.)
    fn wait_for(&mut self, slot: usize, deadline: Option<Instant>) -> bool {
        while self.links[slot].conn.borrow().is_none() {
            if deadline.is_some_and(|d| Instant::now() >= d) {
                return false;
            }
            match self.door.admit(&self.links) {
                Ok(Knock::Nobody) => {
                    keep_alive(&self.links);
                    std::thread::sleep(Duration::from_millis(5));
                }
                Ok(Knock::Joined(s)) if s != slot && self.links[s].booted.get() => self.rejoined.push(s),
                Ok(_) => {}
                Err(_) => return false,
            }
        }
        true
    }

    /// A handle for telling the tile processes goodbye once the simulation owns this host.
    pub fn farewell(&self) -> Farewell {
        Farewell { links: self.links.clone() }
    }
}

/// Says goodbye to the tile processes (see [`RemoteTiles::farewell`]).
pub struct Farewell {
    links: Vec<Rc<Link>>,
}

impl Farewell {
    /// Tells every tile process the run is over (those waiting to rejoin too).
    pub fn bye(&self) {
        for l in &self.links {
            for c in [&l.conn, &l.next] {
                if let Some(c) = c.borrow_mut().as_mut() {
                    // A process that stopped reading does not hold the world's exit.
                    c.bound_writes(PROBE_TIMEOUT);
                    let _ = c.send(&ToTile::Bye);
                }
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
    /// How long to wait for every tile process to connect, in seconds (also, before the run,
    /// for a new process of a tile whose process went away).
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
    serve(&w.sim, setup, &listener, Duration::from_secs(w.wait), progress_bars, "ccl world", true)
}

/// Accepts the tile processes and runs the simulation with them; `announce`: say on stderr when
/// the run starts (and when a tile's process is lost).
fn serve(
    a: &crate::cli::SimArgs,
    setup: SimSetup,
    listener: &TcpListener,
    wait: Duration,
    progress_bars: bool,
    name: &str,
    announce: bool,
) -> i32 {
    let timeout = step_timeout(a.step_timeout);
    let host = match RemoteTiles::accept(listener, &setup, wait, name, announce, timeout) {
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
    let mut extra: Vec<std::ffi::OsString> = Vec::new();
    if let Some(p) = &a.program {
        extra.extend(["--program".into(), p.into()]);
    }
    if a.tile_output {
        extra.push("--tile-output".into());
    }
    let tiles = setup.map.tiles();
    let children = match super::children::TileProcesses::start(&exe, addr, &tiles, &extra) {
        Ok(c) => c,
        Err(m) => {
            eprintln!("ccl sim: {m}");
            return 1;
        }
    };
    let code = serve(a, setup, &listener, Duration::from_secs(60), progress_bars, "ccl sim", false);
    children.finish();
    code
}
