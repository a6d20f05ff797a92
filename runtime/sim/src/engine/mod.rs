//! The simulation loop (testbed.md section 4): in each tick every tile runtime performs one
//! step, then the world advances (actions, buses, elevator, injected faults). Runs are
//! reproducible from their inputs and seed.

use crate::armbus::{ArmBus, RestMarks, shared_planner};
use crate::config::{BITRATE, LIVELOCK_WINDOWS, TICK_US};
use crate::faults::Fault;
use crate::natives::TileCtx;
use crate::segments::Backbone;
use crate::shared::Shared;
use crate::slot::Tile;
use crate::tile::Signals;
use crate::world::World;
use ccl_bus::SimEndpoint;
use ccl_bus::backbone::BackboneNode;
use ccl_bus::sim::{FaultConfig, SimBusConfig};
use std::sync::Arc;

mod faults;
mod lanes;
mod setup;
mod stats;
mod trace;
mod wake;

pub use setup::{Booted, LocalTiles, OneTile, SetupError, SimSetup, TileHost};
pub use trace::TRACE_EPOCH_US;

/// A callback that sees the world in every tick where injected faults are applied.
pub type Probe = Box<dyn FnMut(&World, u64)>;

/// A tile that stopped on a run-time error.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TileError {
    /// Tile id.
    pub tile: u16,
    /// Row.
    pub row: i32,
    /// Column.
    pub col: i32,
    /// Tick of the error.
    pub tick: u64,
    /// The rendered diagnostic (file:line:col and source excerpt).
    pub message: String,
}

/// A tile process that went away during a run (`ccl world`): the tile stopped until a new
/// process for it joined.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LostProcess {
    /// Tile id.
    pub tile: u16,
    /// Row.
    pub row: i32,
    /// Column.
    pub col: i32,
    /// The tick its process went away.
    pub tick: u64,
    /// Why (the connection error).
    pub why: String,
    /// The tick a new process for the tile joined, if one did.
    pub rejoined: Option<u64>,
}

/// Why the loop ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Ending {
    /// Every tile is C* and every floor is lifted.
    Complete,
    /// The tick limit was reached.
    TickLimit,
    /// No progress (placement, lift, pass, C*) for the stall window, with no action refused
    /// meanwhile: the tiles wait for something that does not come.
    Stalled,
    /// No progress for the stall window while tiles kept trying actions the world refuses:
    /// they wait on each other through the physical world.
    Deadlock,
    /// Every tile stopped.
    AllStopped,
    /// Real hardware failed (a module stopped answering, a set-point was refused, an arm did
    /// not settle): see `hardware_errors` and docs/deployment.md.
    HardwareFault,
}

/// A simulation in progress.
pub struct Simulation {
    /// The world.
    pub world: Arc<Shared<World>>,
    /// Tile runtimes, by slot.
    pub tiles: Vec<Tile>,
    /// What each tile's signals were when its last step ended (see [`Signals`]).
    seen: Vec<Option<Signals>>,
    /// Per tile, the first tick at which it must be stepped while its signals stay as they
    /// were seen ([`Tile::idle_until`]): the steps before would do nothing.
    asleep: Vec<u64>,
    /// Tile steps left out so far because they would have done nothing (see
    /// [`SimSetup::sleep`]).
    pub steps_left_out: u64,
    /// The world's wake flags ([`crate::world::Wakes`]), which the engine also sets for the
    /// tiles that frames arrived for: a tile asleep whose flag is clear is not looked at.
    wakes: crate::world::Wakes,
    /// Per backbone segment, the tile slot of each port (`usize::MAX` for a gateway's).
    slot_of_port: Vec<Vec<usize>>,
    /// Scratch for the ports frames arrived at in a tick.
    arrivals: Vec<usize>,
    /// Boots tiles, at the start and after restart faults.
    host: Box<dyn TileHost>,
    /// Tile contexts (kept for restarts).
    ctxs: Vec<Arc<TileCtx>>,
    backbone: Backbone,
    /// Trace monitors on every backbone bus: (interface name, endpoint).
    backbone_monitors: Vec<(String, SimEndpoint)>,
    arm_buses: Arc<Vec<Shared<ArmBus>>>,
    /// When each arm bus rests (passed over without its lock).
    arm_rests: RestMarks,
    /// The world's tick for the tiles' `now()` ([`TileCtx::clock`]).
    clock: Arc<std::sync::atomic::AtomicU64>,
    /// Frames recorded for `--trace` and not written yet: (simulated time in microseconds,
    /// candump line). Without a sink they all stay until [`Simulation::trace_text`]; with one,
    /// only the last tick's, so that the file is in time order across the buses (each bus
    /// delivers in time order; a tick's frames of different buses are merged).
    trace: Vec<(u64, String)>,
    /// Where `--trace` lines go as the run makes them (a file): nothing accumulates.
    trace_sink: Option<Box<dyn std::io::Write>>,
    /// The first error writing to the trace sink.
    trace_error: Option<std::io::Error>,
    setup: SimSetup,
    /// Faults waiting for their moment.
    pending: Vec<Fault>,
    /// Tiles that stopped.
    pub errors: Vec<TileError>,
    /// Tile processes that went away (only with tile processes).
    pub lost: Vec<LostProcess>,
    /// Ticks run.
    pub tick: u64,
    /// Tiles that reported C*.
    pub cstar: Vec<bool>,
    /// The floor each tile last confirmed (a first `CF` per tile and floor is progress).
    confirmed_on: Vec<Option<usize>>,
    /// The last tick with progress (a placement, lift, pass or C*, a tile's first confirmation
    /// of a floor or its lift request) or with a world change that can enable progress (a
    /// fault applied, an arm recovered).
    pub last_progress: u64,
    /// The last tick with a placement or a lift.
    pub last_placement: u64,
    /// Actions refused since the last progress.
    pub refused_since_progress: u64,
    events_seen: usize,
    /// The threads stepping tiles besides this one (`--threads`; see [`lanes`]).
    lanes: Option<lanes::Lanes>,
    /// Called in every tick after the tiles stepped, where injected faults are applied, with
    /// the world as the faults see it (campaign generators record when a fault would apply).
    pub probe: Option<Probe>,
    /// Holds ticks to the wall clock while real hardware is attached (set by [`Simulation::run`]).
    pub pacer: Option<crate::clock::Pacer>,
    /// The real backbone joined to the simulated one ([`SimSetup::backbone_uri`]).
    pub bridge: Option<crate::hil::BackboneBridge>,
    /// The viewer's samples of the run (with [`SimSetup::record`]).
    pub recorder: Option<crate::viewer::Recorder>,
}

impl Simulation {
    /// Builds the world, the buses and one runtime per tile (hardware is opened here).
    pub fn new(setup: SimSetup) -> Result<Simulation, SetupError> {
        Simulation::with_host(setup, Box::new(LocalTiles))
    }

    /// How many threads step the tiles: [`SimSetup::threads`] when every tile runs here on
    /// its own (`local`: [`TileHost::in_process`]) and nothing outside the world reaches into a
    /// tile's runtime (hardware, `--inspect`, `--profile`, tile output, a real backbone or
    /// clock); at most one per column (see [`lanes`]).
    fn lane_count(setup: &SimSetup, local: bool) -> usize {
        let alone = local
            && setup.hil.is_empty()
            && !setup.profile
            && !setup.keep_checkers
            && setup.tile_output.is_none()
            && setup.backbone_uri.is_none()
            && !setup.real_time;
        if !alone {
            return 1;
        }
        let columns: std::collections::BTreeSet<i32> = setup.map.tiles().iter().map(|&(_, c)| c).collect();
        setup.threads.min(columns.len()).max(1)
    }

    /// The same with the tiles `host` boots.
    pub fn with_host(setup: SimSetup, mut host: Box<dyn TileHost>) -> Result<Simulation, SetupError> {
        let local = host.in_process();
        let world = Arc::new(Shared::new(World::new(setup.map.clone(), setup.grs.clone(), setup.durations)));
        let loss =
            setup.faults.iter().find_map(|f| if let Fault::FrameLoss(r) = f { Some(*r) } else { None }).unwrap_or(0.0);
        let bb_cfg = SimBusConfig {
            bitrate: BITRATE,
            seed: setup.seed,
            faults: FaultConfig { loss_probability: loss, max_extra_delay_us: 0 },
            ..SimBusConfig::default()
        };
        let tiles_rc: Vec<(i32, i32)> = setup.map.tiles();
        let tile_ids: Vec<(i32, i32, u16)> = tiles_rc.iter().map(|&(r, c)| (r, c, setup.map.id(r, c))).collect();
        if setup.segment_nodes < 2 {
            return Err(SetupError::bad_input(format!(
                "--segment-nodes {}: a segment needs at least 2 nodes (a tile and its gateway)",
                setup.segment_nodes
            )));
        }
        let seg = crate::segments::split(&tile_ids, setup.segment_nodes);
        let backbone = Backbone::new(&tile_ids, &seg, bb_cfg)?;
        let backbone_monitors = if setup.trace {
            backbone.buses().into_iter().map(|(name, bus)| (name, bus.endpoint())).collect()
        } else {
            Vec::new()
        };
        // A real backbone is joined to the simulated one bus; which segments the real one has
        // is the wiring's business (hardware mode runs with one segment).
        let bridge = match (&setup.backbone_uri, backbone.buses().as_slice()) {
            (Some(uri), [(_, bus)]) => Some(crate::hil::BackboneBridge::open(uri, bus.endpoint())?),
            (Some(_), _) => {
                return Err(SetupError::bad_input(
                    "--backbone: the simulated backbone is split into segments; a real backbone joins one bus"
                        .to_string(),
                ));
            }
            (None, _) => None,
        };
        for f in &setup.faults {
            if let Some((r, c)) = f.tile()
                && !setup.map.exists(r, c)
            {
                return Err(SetupError::bad_input(format!("--fault: fault '{f}': there is no tile ({r},{c})")));
            }
        }
        for h in &setup.hil {
            if !setup.map.exists(h.rc.0, h.rc.1) {
                return Err(SetupError::bad_input(format!("--hil: there is no tile ({},{})", h.rc.0, h.rc.1)));
            }
        }
        let planner = shared_planner();
        let mut buses = Vec::new();
        let mut inputs_of = Vec::new();
        for (r, c) in tiles_rc.iter().copied() {
            let id = setup.map.id(r, c);
            let hil = setup.hil.iter().find(|h| h.rc == (r, c));
            let sim_bus = || ArmBus::simulated(id, setup.trace, setup.seed, planner.clone(), setup.arm_motion);
            let (arm_bus, inputs) = match hil {
                Some(h) => {
                    let bus = crate::hil::open_arm_bus(h)?;
                    let inputs = crate::hil::open_inputs(h)?;
                    let ab = match bus {
                        Some(b) => crate::hil::attach_arm_bus(h, b, planner.clone(), setup.arm_motion)?,
                        None => sim_bus()?,
                    };
                    (ab, inputs.map(|i| Arc::new(Shared::new(i))))
                }
                None => (sim_bus()?, None),
            };
            buses.push(Shared::new(arm_bus));
            inputs_of.push(inputs);
        }
        let arm_rests = RestMarks::new(buses.len());
        for (slot, b) in buses.iter().enumerate() {
            b.lock().publish_rest(&arm_rests, slot);
        }
        let arm_buses = Arc::new(buses);
        let clock = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let mut ctxs = Vec::new();
        for (slot, ((r, c), inputs)) in tiles_rc.iter().copied().zip(inputs_of).enumerate() {
            let id = setup.map.id(r, c);
            let node = BackboneNode::new(backbone.segment_of(id).endpoint(), id).map_err(|e| e.to_string())?;
            ctxs.push(Arc::new(TileCtx {
                slot,
                id,
                rc: (r, c),
                world: world.clone(),
                clock: clock.clone(),
                backbone: Arc::new(Shared::new(node)),
                arm_buses: arm_buses.clone(),
                inputs,
                grs: setup.grs.clone(),
                preconditions_ok: setup.preconditions_ok,
                rules: setup.rules,
            }));
        }
        let mut tiles = Vec::new();
        // A tile whose program fails while loading stops alone (a tile error at tick 0); a tile
        // whose process went away before it booted (and no new one came) is a lost process at
        // tick 0, as it would be later in the run: a new process rejoins it.
        let mut boot_errors = Vec::new();
        let mut boot_lost = Vec::new();
        // Their events, in tile order, once every tile is booted.
        let mut boot_events: Vec<(u16, &str, String)> = Vec::new();
        // One compiled copy of the tile program for every tile (each keeps its own state):
        // the first tile that runs here lends its code to every later one as soon as it is
        // booted, so that a tile's own compiled copy is freed before the next tile compiles
        // (with every copy alive until all tiles booted, the copies were most of the peak
        // memory of a large testbed).
        let mut lender: Option<usize> = None;
        // The other lanes boot their tiles on their threads meanwhile.
        let lane_count = Simulation::lane_count(&setup, local);
        let mut lanes = if lane_count > 1 {
            // What the tiles' top levels log while they boot on several threads is held per
            // tile too, and logged in tile order once all are up.
            let ids = setup.map.rows * setup.map.cols;
            world.lock().events.stage(ids);
            let parts = lanes::LaneSetup {
                ctxs: ctxs.clone().into(),
                wakes: world.lock().wakes.clone(),
                spec: setup::BootSpec::of(&setup),
                sleep: setup.sleep,
                color: setup.color,
                share_code: setup.share_code,
                arm_rests: arm_rests.clone(),
            };
            Some(
                lanes::Lanes::start(lane_count, &parts, backbone.segments())
                    .map_err(|e| format!("cannot start a thread: {e}"))?,
            )
        } else {
            None
        };
        let mut fatal: Option<(usize, SetupError)> = None;
        for ctx in &ctxs {
            if lanes.as_ref().is_some_and(|l| l.elsewhere(ctx.slot)) {
                tiles.push(Tile::Threaded { stopped: None, exited: false });
                continue;
            }
            let booted = match host.boot(ctx, &setup) {
                Ok(b) => b,
                Err(e) => {
                    fatal = Some((ctx.slot, e));
                    break;
                }
            };
            let mut t = match booted {
                Ok(t) => t,
                Err((t, why)) if t.process_lost() => {
                    boot_events.push((ctx.id, "tile_process_lost", first_line(&why).to_string()));
                    let (row, col) = ctx.rc;
                    boot_lost.push(LostProcess { tile: ctx.id, row, col, tick: 0, why, rejoined: None });
                    t
                }
                Err((t, message)) => {
                    boot_events.push((ctx.id, "tile_error", first_line(&message).to_string()));
                    boot_errors.push(TileError { tile: ctx.id, row: ctx.rc.0, col: ctx.rc.1, tick: 0, message });
                    t
                }
            };
            if setup.profile
                && let Some(t) = t.local_mut()
            {
                t.run.profile = Some(Vec::new());
            }
            if setup.share_code && t.share_code_of(lender.and_then(|i| tiles.get(i))) {
                lender = Some(tiles.len());
            }
            tiles.push(t);
        }
        if let Some(l) = lanes.as_mut() {
            match l.booted() {
                Ok(booted) => {
                    for (slot, error) in booted {
                        let Some(message) = error else { continue };
                        let ctx = &ctxs[slot];
                        boot_events.push((ctx.id, "tile_error", first_line(&message).to_string()));
                        tiles[slot].stop(message.clone());
                        boot_errors.push(TileError { tile: ctx.id, row: ctx.rc.0, col: ctx.rc.1, tick: 0, message });
                    }
                }
                Err((slot, e)) if fatal.as_ref().is_none_or(|(s, _)| slot < *s) => fatal = Some((slot, e)),
                Err(_) => {}
            }
            // In tile order, as one thread boots them.
            boot_events.sort_by_key(|e| e.0);
            boot_errors.sort_by_key(|e| e.tile);
            world.lock().events.unstage();
        }
        if let Some((_, e)) = fatal {
            return Err(e);
        }
        for (tile, kind, detail) in &boot_events {
            world.lock().events.push(0, Some(*tile), kind, detail);
        }
        let n = tiles.len();
        let wakes = world.lock().wakes.clone();
        let slot_of_port = wake::slots_of_ports(&backbone, &ctxs);
        let pending = setup.faults.iter().filter(|f| !matches!(f, Fault::FrameLoss(_))).cloned().collect();
        let record = setup.record;
        let mut sim = Simulation {
            world,
            tiles,
            seen: vec![None; n],
            asleep: vec![0; n],
            steps_left_out: 0,
            wakes,
            slot_of_port,
            arrivals: Vec::new(),
            host,
            ctxs,
            backbone,
            backbone_monitors,
            arm_buses,
            arm_rests,
            clock,
            trace: Vec::new(),
            trace_sink: None,
            trace_error: None,
            setup,
            pending,
            errors: boot_errors,
            lost: boot_lost,
            tick: 0,
            cstar: vec![false; n],
            confirmed_on: vec![None; n],
            last_progress: 0,
            last_placement: 0,
            refused_since_progress: 0,
            events_seen: 0,
            probe: None,
            pacer: None,
            bridge,
            recorder: None,
            lanes,
        };
        if record {
            let mut r = crate::viewer::Recorder::default();
            r.sample(&sim);
            sim.recorder = Some(r);
        }
        Ok(sim)
    }

    /// Runs one tick; returns the ending if the run is over.
    pub fn step(&mut self) -> Option<Ending> {
        let tick = self.tick;
        self.world.lock().tick = tick;
        self.clock.store(tick, std::sync::atomic::Ordering::Relaxed);
        // A tile process that died and was started again is a restarted tile.
        for slot in self.host.rejoined() {
            let id = self.ctxs[slot].id;
            if let Some(l) = self.lost.iter_mut().rev().find(|l| l.tile == id && l.rejoined.is_none()) {
                l.rejoined = Some(tick);
            }
            self.reboot(slot, "tile_rejoined", "its process joined again");
        }
        // The other lanes step their tiles meanwhile; their events wait for this thread's
        // (see `lanes`).
        let mut lanes = self.lanes.take();
        if let Some(l) = lanes.as_mut() {
            let mut w = self.world.lock();
            let ids = w.map.rows * w.map.cols;
            w.events.stage(ids);
            drop(w);
            l.start_step(tick);
        }
        let errors_before = self.errors.len();
        for (slot, t) in self.tiles.iter_mut().enumerate() {
            if lanes.as_ref().is_some_and(|l| l.elsewhere(slot)) {
                continue;
            }
            let ctx = &self.ctxs[slot];
            let st = lanes::TurnState {
                seen: &mut self.seen[slot],
                asleep: &mut self.asleep[slot],
                wake: &self.wakes[slot],
            };
            let r = match lanes::take_turn(t, ctx, st, tick, self.setup.sleep, self.setup.color) {
                lanes::Turn::LeftOut => {
                    self.steps_left_out += 1;
                    continue;
                }
                lanes::Turn::Passed => continue,
                lanes::Turn::Stepped(r) => r,
            };
            if let Some(p) = self.pacer.as_mut() {
                p.tile_stepped(ctx.id, ctx.rc, tick);
            }
            if let Err(msg) = r {
                let (r, c) = ctx.rc;
                if t.process_lost() {
                    // Not the program's error: the tile waits for a new process.
                    self.lost.push(LostProcess {
                        tile: ctx.id,
                        row: r,
                        col: c,
                        tick,
                        why: msg.clone(),
                        rejoined: None,
                    });
                    self.world.lock().events.push(tick, Some(ctx.id), "tile_process_lost", first_line(&msg));
                } else {
                    self.errors.push(TileError { tile: ctx.id, row: r, col: c, tick, message: msg.clone() });
                    self.world.lock().events.push(tick, Some(ctx.id), "tile_error", first_line(&msg));
                }
            }
        }
        if let Some(l) = lanes.as_mut() {
            for report in l.finish_step() {
                self.steps_left_out += report.steps_left_out;
                for (slot, message) in report.errors {
                    let ctx = &self.ctxs[slot];
                    self.tiles[slot].stop(message.clone());
                    self.errors.push(TileError { tile: ctx.id, row: ctx.rc.0, col: ctx.rc.1, tick, message });
                }
                for slot in report.exited {
                    self.tiles[slot] = Tile::Threaded { stopped: None, exited: true };
                }
            }
            // In tile order, as one thread finds them.
            self.errors[errors_before..].sort_by_key(|e| e.tile);
            self.world.lock().events.unstage();
        }
        self.lanes = lanes;
        if let Some(p) = self.probe.as_mut() {
            p(&self.world.lock(), tick);
        }
        // The world advances: injected faults first (so that a tile saw the state a fault
        // changes), then the actions in progress, the elevator and the buses.
        self.apply_faults(tick);
        let buses = self.arm_buses.clone();
        let reached = move |slot: usize, arm: usize| buses[slot].lock().reached(crate::geometry::ArmName::ALL[arm]);
        self.world.lock().advance(tick, &reached);
        let end_us = (tick + 1) * TICK_US;
        match self.lanes.as_mut() {
            // Every lane advances its backbone segments and its tiles' arm buses.
            Some(l) => {
                l.start_buses(tick, end_us);
                for (s, bus) in self.backbone.segments().iter().enumerate() {
                    if l.owns_segment(s) {
                        bus.advance_to(end_us);
                    }
                }
                for (slot, ab) in self.arm_buses.iter().enumerate() {
                    if !l.elsewhere(slot) && !self.arm_rests.rests(slot, tick) {
                        ab.lock().advance(tick);
                    }
                }
                l.finish_buses();
                self.backbone.advance_trunk(end_us);
                self.wake_receivers();
            }
            None => {
                self.backbone.advance_to(end_us);
                if let Some(b) = self.bridge.as_mut() {
                    b.pump();
                }
                self.wake_receivers();
                for (slot, ab) in self.arm_buses.iter().enumerate() {
                    if !self.arm_rests.rests(slot, tick) {
                        ab.lock().advance(tick);
                    }
                }
            }
        }
        // Hardware in the loop: what the arm buses found wrong faults the arms (docs/deployment.md).
        if !self.setup.hil.is_empty() {
            crate::hil::apply_bus_faults(&self.arm_buses, &self.world);
        }
        if self.setup.trace {
            self.drain_trace(end_us);
        }
        self.scan_events(tick);
        self.tick += 1;
        if let Some(mut r) = self.recorder.take() {
            if r.due(self.tick) {
                r.sample(self);
            }
            self.recorder = Some(r);
        }
        self.ending()
    }

    fn scan_events(&mut self, tick: u64) {
        let w = self.world.lock();
        for e in &w.events.events[self.events_seen..] {
            match e.kind.as_str() {
                "place" | "repair" | "lift" | "lifted" => {
                    self.last_progress = tick;
                    self.last_placement = tick;
                    self.refused_since_progress = 0;
                }
                // (A lift request: the world records one per tile and floor, see below.)
                "pass" | "pass_front" | "put_back" | "fault_remove" | "fault_drop" | "fault_arm" | "fault_restart"
                | "arm_recovered" | "tile_rejoined" | "lift_request" => {
                    self.last_progress = tick;
                    self.refused_since_progress = 0;
                }
                "refused" | "place_failed" => self.refused_since_progress += 1,
                // The end of a floor is progress of the protocol too, once per tile and floor
                // (so a tile that confirms again and again does not keep a stalled run alive):
                // a tile confirming, and its lift request (above). Under heavy frame loss on a
                // large testbed, the confirmations take a while to reach every tile (20x20, 30%
                // loss: 20,000 ticks from the last placement to the lift), all of it without a
                // placement.
                "job" if e.detail == "CF" => {
                    if let Some(slot) = e.tile.and_then(|id| w.slot(id))
                        && self.confirmed_on[slot] != Some(w.floor)
                    {
                        self.confirmed_on[slot] = Some(w.floor);
                        self.last_progress = tick;
                        self.refused_since_progress = 0;
                    }
                }
                "job" if e.detail == "C*" => {
                    self.last_progress = tick;
                    self.refused_since_progress = 0;
                    if let Some(slot) = e.tile.and_then(|id| w.slot(id)) {
                        self.cstar[slot] = true;
                    }
                }
                _ => {}
            }
        }
        self.events_seen = w.events.events.len();
    }

    fn ending(&self) -> Option<Ending> {
        let w = self.world.lock();
        // Tiles running elsewhere (a hardware tile process) report C* on their own computers.
        let cstar = self.cstar.iter().zip(&self.tiles).all(|(c, t)| *c || t.elsewhere());
        if w.all_floors_built() && cstar {
            return Some(Ending::Complete);
        }
        if self.tiles.iter().filter(|t| !t.elsewhere()).all(|t| t.stopped().is_some() || t.exited()) {
            return Some(Ending::AllStopped);
        }
        if self.tick >= self.setup.max_ticks {
            return Some(Ending::TickLimit);
        }
        // Hardware in the loop: a hardware fault ends the run shortly after (docs/deployment.md).
        if w.first_hardware_fault().is_some_and(|t| self.tick > t.saturating_add(crate::hil::FAULT_GRACE_TICKS)) {
            return Some(Ending::HardwareFault);
        }
        let stall = self.setup.stall_ticks;
        let spinning = self.tick.saturating_sub(self.last_placement) > stall.saturating_mul(LIVELOCK_WINDOWS);
        if self.tick.saturating_sub(self.last_progress) <= stall && !spinning {
            return None;
        }
        // A faulted arm that recovers before the tick limit will change the world: wait for it.
        // (Looked for only here: it looks at every arm.)
        if w.next_recovery().is_some_and(|t| t <= self.setup.max_ticks) {
            return None;
        }
        Some(if self.refused_since_progress > 0 { Ending::Deadlock } else { Ending::Stalled })
    }

    /// Runs to the end; `progress` is called every 100 ticks.
    pub fn run(&mut self, progress: &mut dyn FnMut(&Simulation)) -> Ending {
        // Real hardware attached, or the real clock asked for: simulated time is held to the
        // wall clock (docs/deployment.md).
        if self.setup.real_time || !self.setup.hil.is_empty() {
            self.pacer.get_or_insert_with(crate::clock::Pacer::real_time);
        }
        loop {
            let ended = self.step();
            if let Some(p) = self.pacer.as_mut() {
                p.end_of_tick(self.tick.saturating_sub(1));
            }
            if let Some(e) = ended {
                progress(self);
                return e;
            }
            if self.tick.is_multiple_of(100) {
                progress(self);
            }
        }
    }

    /// The injected faults not applied yet (their tick has not come or their condition never
    /// held).
    pub fn pending_faults(&self) -> &[Fault] {
        &self.pending
    }

    /// Steps tile `slot` in the next tick even if it was waiting: something outside the
    /// world changed its state (`--inspect` lent its session to the REPL).
    pub fn wake(&mut self, slot: usize) {
        if let Some(a) = self.asleep.get_mut(slot) {
            *a = 0;
        }
    }
}

fn first_line(s: &str) -> &str {
    s.lines().next().unwrap_or("")
}
