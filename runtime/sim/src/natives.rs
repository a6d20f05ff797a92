//! The tile bindings (testbed.md section 5): the `tile` native module a tile program calls,
//! declared for CCL in the bundled `tile.ccl`.
//!
//! Every action starts work and returns at once (`true` when accepted, `false` when a physical
//! rule refuses it; `last_error()` says why); the program polls `arm_state` for completion.

use crate::armbus::{ArmBus, PlannedMotion};
use crate::config::TICK_US;
use crate::geometry::{ArmName, Resource, arm_for_position};
use crate::shared::Shared;
use crate::world::World;
use ccl_arm::{Payload, Target};
use ccl_bus::SimEndpoint;
use ccl_bus::backbone::{BROADCAST, BackboneNode};
use ccl_bus::phidget::DigitalInputs;
use ccl_runtime::natives::{NativeError, NativeModule, args};
use ccl_runtime::value::{Record, Value};
use std::cell::RefCell;
use std::sync::Arc;

/// Message priority of every backbone frame a tile program sends.
pub const MESSAGE_PRIORITY: u8 = 3;

/// What the natives of one tile reach.
pub struct TileCtx {
    /// The tile's slot in the world.
    pub slot: usize,
    /// Tile id.
    pub id: u16,
    /// Row and column.
    pub rc: (i32, i32),
    /// The shared world.
    pub world: Arc<Shared<World>>,
    /// The world's tick, which `now()` reads without the world's lock: every clock guard of
    /// every stepped tile reads it, and with lanes (`--threads`) the lock would move between
    /// the cores for each read. The engine sets it with the world's tick, before the steps.
    pub clock: Arc<std::sync::atomic::AtomicU64>,
    /// The tile's backbone endpoint.
    pub backbone: Arc<Shared<BackboneNode<SimEndpoint>>>,
    /// Every tile's arm bus, by slot (a pass moves the arm of the tile behind too).
    pub arm_buses: Arc<Vec<Shared<ArmBus>>>,
    /// Real inputs of a hardware tile (the simulated board otherwise).
    pub inputs: Option<Arc<Shared<Box<dyn DigitalInputs>>>>,
    /// The structure (`grs()`).
    pub grs: Arc<crate::grs::Grs>,
    /// Whether the preconditions held (they are checked before the run).
    pub preconditions_ok: bool,
    /// The coordination rules the program should follow (`rules()`).
    pub rules: crate::config::Rules,
}

/// Signal of the natives reading this tile's arms (`arm_state`, `arm_holding`); the actions
/// (`take`, `pass`, `place`, `lift`) change it, the world between steps too.
pub const SIGNAL_ARMS: u8 = 0;
/// Signal of `has_msg`; `recv` changes it, arriving frames too.
pub const SIGNAL_INBOX: u8 = 1;
/// Signal of `sense`, `floor` and `lifted`: the world changes it when it changes the tile's
/// inputs (placements, removals, lifts); a hardware tile's inputs may change at any time.
pub const SIGNAL_INPUTS: u8 = 2;
/// Signal of `now`, the clock: it moves before every step ([`crate::tile::TileRuntime::step`]
/// raises it). Marked as the clock, so that the guards comparing it with the tile's variables
/// say when they can next be true, and a tile waiting for such a tick need not be stepped
/// before it (`Simulation::step`).
pub const SIGNAL_CLOCK: u8 = 3;

fn arm_arg(a: &[Value], i: usize) -> Result<ArmName, NativeError> {
    let s = args::string(a, i)?;
    ArmName::parse(s).ok_or_else(|| NativeError::msg(format!("unknown arm {s:?} (use \"A\", \"B\" or \"C\")")))
}

fn result(r: Result<(), String>) -> Result<Value, NativeError> {
    Ok(Value::Bool(r.is_ok()))
}

/// Builds the `tile` module for one tile.
pub fn module(ctx: Arc<TileCtx>) -> NativeModule {
    let mut m = NativeModule::new();
    let c = ctx.clone();
    m.add("tile_row", 0, move |_| Ok(Value::Int(c.rc.0 as i64)));
    let c = ctx.clone();
    m.add("tile_col", 0, move |_| Ok(Value::Int(c.rc.1 as i64)));
    let c = ctx.clone();
    m.add("tile_id", 0, move |_| Ok(Value::Int(c.id as i64)));
    let c = ctx.clone();
    m.add("testbed_rows", 0, move |_| Ok(Value::Int(c.world.lock().map.rows as i64)));
    let c = ctx.clone();
    m.add("testbed_cols", 0, move |_| Ok(Value::Int(c.world.lock().map.cols as i64)));
    let c = ctx.clone();
    m.add("tile_exists", 2, move |a| {
        let (r, col) = (args::int(a, 0)?, args::int(a, 1)?);
        let ok = i32::try_from(r)
            .ok()
            .zip(i32::try_from(col).ok())
            .is_some_and(|(r, col)| c.world.lock().map.exists(r, col));
        Ok(Value::Bool(ok))
    });
    let c = ctx.clone();
    let grs = shared_grs_value(&c.grs);
    m.add("grs", 0, move |_| Ok(grs.clone()));
    let c = ctx.clone();
    m.add("floor", 0, move |_| Ok(Value::Int(c.world.lock().floor as i64)));
    let c = ctx.clone();
    m.add("floors", 0, move |_| Ok(Value::Int(c.world.lock().grs.floors.len() as i64)));
    let c = ctx.clone();
    m.add("preconditions_ok", 0, move |_| Ok(Value::Bool(c.preconditions_ok)));
    let c = ctx.clone();
    m.add("now", 0, move |_| Ok(Value::Int(c.clock.load(std::sync::atomic::Ordering::Relaxed) as i64)));
    let c = ctx.clone();
    m.add("rules", 0, move |_| Ok(Value::static_str(c.rules.name())));
    let c = ctx.clone();
    m.add("take", 2, move |a| {
        let arm = arm_arg(a, 0)?;
        let kind_s = args::string(a, 1)?;
        let kind = Resource::parse(kind_s)
            .ok_or_else(|| NativeError::msg(format!("unknown resource {kind_s:?} (use \"node\" or \"truss\")")))?;
        let motion = c.arm_buses[c.slot].lock().plan(arm, Target::Feeder, Payload::None);
        act(&c, arm, motion, None, |w, ticks| w.take(c.slot, arm, kind, ticks))
    });
    let c = ctx.clone();
    m.add("pass", 1, move |a| {
        let arm = arm_arg(a, 0)?;
        let (payload, behind) = {
            let w = c.world.lock();
            (payload_of(&w, c.slot, arm), w.slot_at(c.rc.0 - 1, c.rc.1))
        };
        let motion = c.arm_buses[c.slot].lock().plan(arm, Target::HandOverBack, payload);
        let partner = behind.map(|b| (b, c.arm_buses[b].lock().plan(arm, Target::HandOverFront, Payload::None)));
        act(&c, arm, motion, partner, |w, ticks| w.pass(c.slot, arm, ticks))
    });
    let c = ctx.clone();
    m.add("pass_front", 1, move |a| {
        let arm = arm_arg(a, 0)?;
        let (payload, front) = {
            let w = c.world.lock();
            (payload_of(&w, c.slot, arm), w.slot_at(c.rc.0 + 1, c.rc.1))
        };
        let motion = c.arm_buses[c.slot].lock().plan(arm, Target::HandOverFront, payload);
        let partner = front.map(|f| (f, c.arm_buses[f].lock().plan(arm, Target::HandOverBack, Payload::None)));
        act(&c, arm, motion, partner, |w, ticks| w.pass_front(c.slot, arm, ticks))
    });
    let c = ctx.clone();
    m.add("put_back", 1, move |a| {
        let arm = arm_arg(a, 0)?;
        let payload = payload_of(&c.world.lock(), c.slot, arm);
        let motion = c.arm_buses[c.slot].lock().plan(arm, Target::Feeder, payload);
        act(&c, arm, motion, None, |w, ticks| w.put_back(c.slot, arm, ticks))
    });
    let c = ctx.clone();
    m.add("place", 2, move |a| {
        let arm = arm_arg(a, 0)?;
        let pos = args::int(a, 1)?;
        let pos = u8::try_from(pos)
            .ok()
            .filter(|p| (1..=13).contains(p))
            .ok_or_else(|| NativeError::msg(format!("cradle position {pos} is not 1..13")))?;
        if arm_for_position(pos) != Some(arm) {
            let r = c.world.lock().place(c.slot, arm, pos, None);
            return result(r);
        }
        let payload = payload_of(&c.world.lock(), c.slot, arm);
        let motion = c.arm_buses[c.slot].lock().plan(arm, Target::Cradle(pos), payload);
        act(&c, arm, motion, None, |w, ticks| w.place(c.slot, arm, pos, ticks))
    });
    let c = ctx.clone();
    m.add("arm_state", 1, move |a| {
        let arm = arm_arg(a, 0)?;
        Ok(Value::static_str(c.world.lock().tiles[c.slot].arms[arm.index()].state_name()))
    });
    let c = ctx.clone();
    m.add("arm_holding", 1, move |a| {
        let arm = arm_arg(a, 0)?;
        let w = c.world.lock();
        Ok(Value::static_str(w.tiles[c.slot].arms[arm.index()].held.map_or("", Resource::name)))
    });
    let c = ctx.clone();
    m.add("sense", 1, move |a| {
        let pos = args::int(a, 0)?;
        let pos = u8::try_from(pos)
            .ok()
            .filter(|p| (1..=13).contains(p))
            .ok_or_else(|| NativeError::msg(format!("cradle position {pos} is not 1..13")))?;
        if let Some(inp) = &c.inputs {
            return inp.lock().read(pos as usize - 1).map(Value::Bool).map_err(|e| NativeError::msg(e.to_string()));
        }
        Ok(Value::Bool(c.world.lock().sense(c.slot, pos)))
    });
    let c = ctx.clone();
    m.add("lift", 0, move |_| {
        c.world.lock().request_lift(c.slot);
        Ok(Value::Bool(true))
    });
    let c = ctx.clone();
    m.add("cancel_lift", 0, move |_| Ok(Value::Bool(c.world.lock().cancel_lift(c.slot))));
    let c = ctx.clone();
    m.add("lifted", 0, move |_| Ok(Value::Bool(c.world.lock().lifted(c.slot))));
    let c = ctx.clone();
    m.add("last_error", 0, move |_| Ok(Value::str(c.world.lock().tiles[c.slot].last_error.as_str())));
    let c = ctx.clone();
    m.add("send", 3, move |a| {
        let dst = args::int(a, 0)?;
        let ty = args::int(a, 1)?;
        let dst = if dst < 0 {
            BROADCAST
        } else {
            u16::try_from(dst)
                .ok()
                .filter(|d| *d <= BROADCAST)
                .ok_or_else(|| NativeError::msg(format!("destination {dst} is not a tile id")))?
        };
        let ty = u8::try_from(ty).map_err(|_| NativeError::msg(format!("message type {ty} is not 0..255")))?;
        let Some(list) = a[2].as_list() else {
            return Err(NativeError::msg("message data must be a list of integers"));
        };
        if list.len() > 4 {
            return Err(NativeError::msg(format!("message data has {} values; at most 4 fit a frame", list.len())));
        }
        let mut vals = Vec::with_capacity(4);
        for v in list.iter() {
            let i = v.as_int().ok_or_else(|| NativeError::msg("message data must be integers"))?;
            vals.push(
                i16::try_from(i).map_err(|_| NativeError::msg(format!("message value {i} does not fit 16 bits")))?,
            );
        }
        let r = c.backbone.lock().send(dst, ty, MESSAGE_PRIORITY, &vals);
        Ok(Value::Bool(r.is_ok()))
    });
    let c = ctx.clone();
    m.add("has_msg", 0, move |_| Ok(Value::Bool(c.backbone.lock().has_msg().unwrap_or(false))));
    let c = ctx.clone();
    let fields = Record::fields_of(&["src", "type", "data"]);
    m.add("recv", 0, move |_| {
        let mut bb = c.backbone.lock();
        let _ = bb.has_msg();
        match bb.recv() {
            Ok(Some(msg)) => Ok(Value::record_with(
                &fields,
                vec![
                    Value::Int(msg.id.source as i64),
                    Value::Int(msg.id.msg_type as i64),
                    Value::list(msg.values.iter().map(|v| Value::Int(*v as i64)).collect()),
                ],
            )),
            _ => Err(NativeError::msg("no message is waiting (check has_msg() first)")),
        }
    });
    let c = ctx.clone();
    m.add("skip_repeats", 1, move |a| {
        let ty = args::int(a, 0)?;
        let ty = u8::try_from(ty).map_err(|_| NativeError::msg(format!("message type {ty} is not in 0..255")))?;
        c.backbone.lock().skip_repeats(ty);
        Ok(Value::Unit)
    });
    let c = ctx;
    m.add("event", 2, move |a| {
        let kind = args::string(a, 0)?;
        let detail = args::string(a, 1)?;
        let mut w = c.world.lock();
        let tick = w.tick;
        w.events.push(tick, Some(c.id), kind, detail);
        Ok(Value::Unit)
    });
    mark(&mut m);
    m
}

/// What the guard cache may assume of the `tile` bindings, for the world's own module and for
/// a tile process's that forwards them: the tile's place never changes; the rest of what it
/// may ask is behind three signals, which the host raises between steps when the world
/// changed them.
pub fn mark(m: &mut NativeModule) {
    m.mark_pure(&[
        "tile_row",
        "tile_col",
        "tile_id",
        "testbed_rows",
        "testbed_cols",
        "tile_exists",
        "grs",
        "floors",
        "rules",
    ]);
    m.mark_reads(&["arm_state", "arm_holding"], SIGNAL_ARMS);
    m.mark_touches(&["take", "pass", "pass_front", "put_back", "place", "lift", "cancel_lift"], SIGNAL_ARMS);
    m.mark_reads(&["has_msg"], SIGNAL_INBOX);
    m.mark_touches(&["recv"], SIGNAL_INBOX);
    m.mark_reads(&["sense", "floor", "lifted"], SIGNAL_INPUTS);
    m.mark_clock("now", SIGNAL_CLOCK);
}

/// What an arm carries, as the planner's payload.
fn payload_of(w: &World, slot: usize, arm: ArmName) -> Payload {
    match w.tiles[slot].arms[arm.index()].held {
        Some(Resource::Node) => Payload::Node,
        Some(Resource::Truss) => Payload::Truss,
        None => Payload::None,
    }
}

type Planned = Result<Option<PlannedMotion>, String>;

/// Starts an arm action: the world checks its physical rules with the planned duration (the
/// longer of both arms' for a pass), and only then do the arms start moving.
fn act(
    c: &TileCtx,
    arm: ArmName,
    motion: Planned,
    partner: Option<(usize, Planned)>,
    start: impl FnOnce(&mut World, Option<u64>) -> Result<(), String>,
) -> Result<Value, NativeError> {
    let motion = match motion {
        Ok(m) => m,
        Err(why) => return result(c.world.lock().refuse(c.slot, why)),
    };
    let partner = match partner {
        Some((slot, Ok(m))) => Some((slot, m)),
        Some((_, Err(why))) => return result(c.world.lock().refuse(c.slot, why)),
        None => None,
    };
    let ticks = motion
        .as_ref()
        .map(|m| m.ticks)
        .into_iter()
        .chain(partner.as_ref().and_then(|(_, m)| m.as_ref().map(|m| m.ticks)))
        .max();
    let (r, now, until) = {
        let mut w = c.world.lock();
        let r = start(&mut w, ticks);
        let until = match &w.tiles[c.slot].arms[arm.index()].status {
            crate::world::ArmStatus::Busy { until, .. } => *until,
            _ => w.tick,
        };
        (r, w.tick.saturating_mul(TICK_US), until.saturating_mul(TICK_US))
    };
    if r.is_ok() {
        for (slot, m) in std::iter::once((c.slot, motion)).chain(partner) {
            let mut ab = c.arm_buses[slot].lock();
            match m {
                Some(m) => ab.start(m, now),
                None => ab.command_goal(arm, now, until),
            }
        }
    }
    result(r)
}

/// `grs()`'s value of `grs`, built once per thread: the tiles stepped on one thread share it
/// (values cannot cross threads).
fn shared_grs_value(grs: &Arc<crate::grs::Grs>) -> Value {
    thread_local! {
        // The structures of the simulations alive on this thread (a weak reference keeps its
        // structure's address from being reused, so the address names it), with their values.
        static BUILT: RefCell<Vec<(std::sync::Weak<crate::grs::Grs>, Value)>> = const { RefCell::new(Vec::new()) };
    }
    BUILT.with_borrow_mut(|built| {
        // Those of simulations that ended go.
        built.retain(|(g, _)| g.strong_count() > 0);
        if let Some((_, v)) = built.iter().find(|(g, _)| std::ptr::eq(g.as_ptr(), Arc::as_ptr(grs))) {
            return v.clone();
        }
        let v = grs_value(grs);
        built.push((Arc::downgrade(grs), v.clone()));
        v
    })
}

/// The structure as `grs()` returns it: floors of `[ kind, x, y ]` records.
pub fn grs_value(grs: &crate::grs::Grs) -> Value {
    Value::list(
        grs.floors
            .iter()
            .map(|f| {
                Value::list(
                    f.iter()
                        .map(|e| {
                            Value::record(&[
                                ("kind", Value::str(e.kind.name())),
                                ("x", Value::Int(e.x as i64)),
                                ("y", Value::Int(e.y as i64)),
                            ])
                        })
                        .collect(),
                )
            })
            .collect(),
    )
}

/// The symbols and arities of the `tile` module (for tools that check tile programs). The table
/// lives in the runtime, which registers it as stubs in every session; `tests/tile_bindings.rs`
/// checks that [`module`] has exactly these symbols and arities.
pub use ccl_runtime::natives::testbed_stub::TILE_SIGNATURES as SIGNATURES;

/// The `tile` module for checking (every call fails: the bindings exist only in `ccl sim`).
pub fn stub_module() -> NativeModule {
    ccl_runtime::natives::testbed_stub::tile_stub()
}
