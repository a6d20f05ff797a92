//! The physical world: arms, feeders, cradles with contact switches, elevators and floors.
//!
//! Tile programs act on it through the natives (each action starts work and returns at once);
//! the world enforces the physical rules (an action that breaks one is refused and the program
//! sees `false`), advances actions in progress every tick, and keeps the counters the
//! invariants are checked against.

use crate::config::Durations;
use crate::events::EventLog;
use crate::geometry::{ArmName, Elem, Resource, arm_for_position, covering_tiles, elem_position, owner, position_elem};
use crate::grs::{Floor, Grs};
use crate::map::TestbedMap;
use ccl_bus::phidget::{DigitalInputs, SimulatedBoard};
use std::collections::{BTreeSet, HashMap};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

mod checks;
mod disturbances;

/// What an arm is doing.
#[derive(Clone, Debug, PartialEq)]
pub enum ArmStatus {
    /// Ready.
    Idle,
    /// An action in progress until `until` (tick).
    Busy {
        /// Completion tick.
        until: u64,
        /// The action.
        action: Action,
    },
    /// Faulted until `until` (tick).
    Fault {
        /// Recovery tick.
        until: u64,
    },
}

/// An action in progress.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Taking a resource from the feeder.
    Take(Resource),
    /// Handing the held resource to tile `to` (slot).
    PassOut {
        /// Receiving tile slot.
        to: usize,
    },
    /// Receiving from tile `from` (slot).
    PassIn {
        /// Sending tile slot.
        from: usize,
    },
    /// Putting the held resource back into the feeder.
    PutBack,
    /// Placing into cradle `pos` (element `elem`).
    Place {
        /// The position.
        pos: u8,
        /// Its element.
        elem: Elem,
    },
}

/// One arm.
#[derive(Clone, Debug)]
pub struct Arm {
    /// What it is doing.
    pub status: ArmStatus,
    /// The resource in its gripper.
    pub held: Option<Resource>,
}

impl Arm {
    fn new() -> Arm {
        Arm { status: ArmStatus::Idle, held: None }
    }

    /// `"idle"`, `"busy"`, `"holding"` or `"fault"`.
    pub fn state_name(&self) -> &'static str {
        match self.status {
            ArmStatus::Fault { .. } => "fault",
            ArmStatus::Busy { .. } => "busy",
            ArmStatus::Idle if self.held.is_some() => "holding",
            ArmStatus::Idle => "idle",
        }
    }
}

/// The hardware of one tile.
pub struct TileHw {
    /// Row.
    pub r: i32,
    /// Column.
    pub c: i32,
    /// Tile id `r * C + c`.
    pub id: u16,
    /// Arms A, B, C.
    pub arms: [Arm; 3],
    /// The tile's digital inputs (cradle switches and elevator limits).
    pub board: SimulatedBoard,
    /// Changes the world made to `board` so far: a tile runtime compares it between steps
    /// to tell whether `sense` may read differently (one comparison instead of reading every
    /// input).
    pub inputs_changed: u64,
    /// The floor index when this tile asked for a lift.
    pub lift_request: Option<usize>,
    /// Why the last refused action was refused.
    pub last_error: String,
}

/// Counters behind the invariants and the final table.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counters {
    /// Resources taken from feeders.
    pub resources_taken: u64,
    /// Successful placements (including repairs).
    pub placements: u64,
    /// Placements that filled a cradle emptied by a disturbance.
    pub repairs: u64,
    /// Completed arm-to-arm passes.
    pub passes: u64,
    /// Resources dropped by injected faults.
    pub dropped: u64,
    /// Resources removed from cradles by injected faults.
    pub removed: u64,
    /// Actions refused by a physical rule.
    pub refused: u64,
    /// Floors lifted.
    pub lifts: u64,
    /// Completed passes toward the front (`pass_front`), also counted in `passes`.
    pub passes_front: u64,
    /// Resources put back into a feeder.
    pub returned: u64,
    /// Resources put back into a feeder, per kind (node, truss).
    pub returned_by_kind: [u64; 2],
    /// Resources taken from feeders, per kind (node, truss).
    pub taken_by_kind: [u64; 2],
    /// Resources dropped or removed by injected faults, per kind (node, truss): each needs
    /// a replacement.
    pub lost_by_kind: [u64; 2],
}

/// The lift state.
#[derive(Clone, Debug, Default)]
struct Lift {
    until: Option<u64>,
}

/// The world.
pub struct World {
    /// Which tiles exist.
    pub map: TestbedMap,
    /// The structure to build.
    pub grs: Arc<Grs>,
    /// Index of the floor being built.
    pub floor: usize,
    /// Elements in the cradles of the current floor.
    pub placed: BTreeSet<Elem>,
    /// Floors already lifted, as built.
    pub built: Vec<Floor>,
    /// Tile hardware by slot (id order).
    pub tiles: Vec<TileHw>,
    slots: HashMap<u16, usize>,
    lift: Lift,
    /// Counters.
    pub counters: Counters,
    /// Invariant violations found so far.
    pub violations: Vec<String>,
    ever_placed: BTreeSet<(usize, Elem)>,
    /// When each element of the current floor that a fault removed was removed.
    removed_at: HashMap<Elem, u64>,
    /// For every removed element placed again: the ticks from its removal to its repair.
    pub repair_latencies: Vec<u64>,
    /// The current tick.
    pub tick: u64,
    /// Action durations.
    pub durations: Durations,
    /// The event log.
    pub events: EventLog,
    /// Faults real hardware reported (hardware in the loop), in order.
    pub hardware_errors: Vec<HardwareError>,
    /// Per tile, set whenever the world changes the tile's arms or inputs (see [`Wakes`]).
    pub wakes: Wakes,
    /// No arm's action or fault ends before this tick unless an arm changes (which sets it
    /// to 0): [`World::advance`] looks at the arms only from then on (400 tiles' arms in
    /// every tick were a serial part of a multi-core run).
    arms_quiet_until: u64,
}

/// Per tile (by slot), whether what the tile's program can see of its arms, inputs or inbox
/// may have changed since the engine last looked (the world sets it for the arms and inputs,
/// the engine for frames that arrived): a tile that waits is looked at only when its flag is
/// set or its clock is due, not in every tick. Shared by the world and the engine; a set flag
/// only costs a look, a missed one would leave a tile asleep, which the debug builds check.
pub type Wakes = Arc<[AtomicBool]>;

/// A fault of a hardware tile's arm bus: a module that stopped answering, a refused set-point,
/// an arm that did not settle (docs/deployment.md).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct HardwareError {
    /// Tile id.
    pub tile: u16,
    /// Row.
    pub row: i32,
    /// Column.
    pub col: i32,
    /// Tick it was found.
    pub tick: u64,
    /// One line naming the tile, the bus and the module.
    pub message: String,
}

impl World {
    /// A world with empty cradles and idle arms.
    pub fn new(map: TestbedMap, grs: Arc<Grs>, durations: Durations) -> World {
        let mut tiles = Vec::new();
        let mut slots = HashMap::new();
        let n = map.tiles().len();
        for (r, c) in map.tiles() {
            let id = map.id(r, c);
            slots.insert(id, tiles.len());
            let board = SimulatedBoard::new(15);
            let _ = board.set_elevator_limits(false, true);
            tiles.push(TileHw {
                r,
                c,
                id,
                arms: [Arm::new(), Arm::new(), Arm::new()],
                board,
                inputs_changed: 0,
                lift_request: None,
                last_error: String::new(),
            });
        }
        World {
            map,
            grs,
            floor: 0,
            placed: BTreeSet::new(),
            built: Vec::new(),
            tiles,
            slots,
            lift: Lift::default(),
            counters: Counters::default(),
            violations: Vec::new(),
            ever_placed: BTreeSet::new(),
            removed_at: HashMap::new(),
            repair_latencies: Vec::new(),
            tick: 0,
            durations,
            events: EventLog::default(),
            hardware_errors: Vec::new(),
            wakes: (0..n).map(|_| AtomicBool::new(false)).collect(),
            arms_quiet_until: 0,
        }
    }

    /// Arm `ai` of tile `slot`, to change: the tile is woken (every change of an arm goes
    /// through here, so that [`World::wakes`] misses none).
    fn arm_mut(&mut self, slot: usize, ai: usize) -> &mut Arm {
        self.wakes[slot].store(true, Ordering::Relaxed);
        self.arms_quiet_until = 0;
        &mut self.tiles[slot].arms[ai]
    }

    /// Counts a change of tile `slot`'s inputs and wakes it.
    fn inputs_changed(&mut self, slot: usize) {
        self.tiles[slot].inputs_changed += 1;
        self.wakes[slot].store(true, Ordering::Relaxed);
    }

    /// The slot of tile `id`.
    pub fn slot(&self, id: u16) -> Option<usize> {
        self.slots.get(&id).copied()
    }

    /// The slot of tile `(r, c)`.
    pub fn slot_at(&self, r: i32, c: i32) -> Option<usize> {
        if self.map.exists(r, c) { self.slot(self.map.id(r, c)) } else { None }
    }

    /// True once every floor has been lifted.
    pub fn all_floors_built(&self) -> bool {
        self.built.len() >= self.grs.floors.len()
    }

    /// The earliest tick at which a faulted arm recovers, if one is faulted.
    pub fn next_recovery(&self) -> Option<u64> {
        self.tiles
            .iter()
            .flat_map(|t| t.arms.iter())
            .filter_map(|a| if let ArmStatus::Fault { until } = a.status { Some(until) } else { None })
            .min()
    }

    /// Resources currently held by arms.
    pub fn held(&self) -> u64 {
        self.tiles.iter().flat_map(|t| t.arms.iter()).filter(|a| a.held.is_some()).count() as u64
    }

    /// Resources in cradles now (current floor) and in lifted floors.
    pub fn in_structure(&self) -> u64 {
        (self.placed.len() + self.built.iter().map(BTreeSet::len).sum::<usize>()) as u64
    }

    /// Refuses an action of tile `slot` for `why` (counted, logged, kept for `last_error`).
    pub fn refuse(&mut self, slot: usize, why: String) -> Result<(), String> {
        self.counters.refused += 1;
        let id = self.tiles[slot].id;
        self.events.push(self.tick, Some(id), "refused", &why);
        self.tiles[slot].last_error = why.clone();
        Err(why)
    }

    /// `take(arm, kind)`: front tiles only.
    /// `ticks` overrides the configured duration (planned arm motions).
    pub fn take(&mut self, slot: usize, arm: ArmName, kind: Resource, ticks: Option<u64>) -> Result<(), String> {
        let (r, c) = (self.tiles[slot].r, self.tiles[slot].c);
        if self.map.front_of_column(c) != Some(r) {
            return self.refuse(slot, format!("take: tile ({r},{c}) is not a front tile (no feeder)"));
        }
        let a = &self.tiles[slot].arms[arm.index()];
        if a.status != ArmStatus::Idle || a.held.is_some() {
            let st = a.state_name();
            return self.refuse(slot, format!("take: arm {} is {st}", arm.name()));
        }
        let until = self.tick.saturating_add(ticks.unwrap_or(self.durations.take));
        self.arm_mut(slot, arm.index()).status = ArmStatus::Busy { until, action: Action::Take(kind) };
        Ok(())
    }

    /// `pass(arm)`: hand the held resource to the same arm of the tile behind.
    /// `ticks` overrides the configured duration (planned arm motions).
    pub fn pass(&mut self, slot: usize, arm: ArmName, ticks: Option<u64>) -> Result<(), String> {
        self.pass_to(slot, arm, -1, ticks)
    }

    /// `pass_front(arm)`: hand the held resource to the same arm of the tile in front (toward
    /// the entry face), e.g. to send a resource back to the feeder.
    pub fn pass_front(&mut self, slot: usize, arm: ArmName, ticks: Option<u64>) -> Result<(), String> {
        self.pass_to(slot, arm, 1, ticks)
    }

    /// A pass to the same arm of the tile `dr` rows away (-1 behind, +1 in front).
    fn pass_to(&mut self, slot: usize, arm: ArmName, dr: i32, ticks: Option<u64>) -> Result<(), String> {
        let (r, c) = (self.tiles[slot].r, self.tiles[slot].c);
        let (name, side) = if dr < 0 { ("pass", "behind") } else { ("pass_front", "in front of") };
        let Some(to) = self.slot_at(r + dr, c) else {
            return self.refuse(slot, format!("{name}: no tile {side} ({r},{c})"));
        };
        let a = &self.tiles[slot].arms[arm.index()];
        if a.status != ArmStatus::Idle || a.held.is_none() {
            let st = a.state_name();
            return self.refuse(slot, format!("{name}: arm {} is {st}, not holding", arm.name()));
        }
        let b = &self.tiles[to].arms[arm.index()];
        if b.status != ArmStatus::Idle || b.held.is_some() {
            let st = b.state_name();
            return self.refuse(slot, format!("{name}: arm {} of tile ({},{c}) is {st}", arm.name(), r + dr));
        }
        let until = self.tick.saturating_add(ticks.unwrap_or(self.durations.pass));
        self.arm_mut(slot, arm.index()).status = ArmStatus::Busy { until, action: Action::PassOut { to } };
        self.arm_mut(to, arm.index()).status = ArmStatus::Busy { until, action: Action::PassIn { from: slot } };
        Ok(())
    }

    /// `put_back(arm)`: front tiles only: put the held resource back into the feeder.
    /// `ticks` overrides the configured duration (planned arm motions).
    pub fn put_back(&mut self, slot: usize, arm: ArmName, ticks: Option<u64>) -> Result<(), String> {
        let (r, c) = (self.tiles[slot].r, self.tiles[slot].c);
        if self.map.front_of_column(c) != Some(r) {
            return self.refuse(slot, format!("put_back: tile ({r},{c}) is not a front tile (no feeder)"));
        }
        let a = &self.tiles[slot].arms[arm.index()];
        if a.status != ArmStatus::Idle || a.held.is_none() {
            let st = a.state_name();
            return self.refuse(slot, format!("put_back: arm {} is {st}, not holding", arm.name()));
        }
        let until = self.tick + ticks.unwrap_or(self.durations.take);
        self.arm_mut(slot, arm.index()).status = ArmStatus::Busy { until, action: Action::PutBack };
        Ok(())
    }

    /// `place(arm, pos)`: put the held resource into cradle `pos`.
    /// `ticks` overrides the configured duration (planned arm motions).
    pub fn place(&mut self, slot: usize, arm: ArmName, pos: u8, ticks: Option<u64>) -> Result<(), String> {
        let (r, c) = (self.tiles[slot].r, self.tiles[slot].c);
        let Some(elem) = position_elem(r, c, pos) else {
            return self.refuse(slot, format!("place: there is no cradle position {pos} (1..13)"));
        };
        if arm_for_position(pos) != Some(arm) {
            return self.refuse(slot, format!("place: arm {} cannot reach position {pos}", arm.name()));
        }
        let a = &self.tiles[slot].arms[arm.index()];
        let Some(held) = a.held.filter(|_| a.status == ArmStatus::Idle) else {
            let st = a.state_name();
            return self.refuse(slot, format!("place: arm {} is {st}, not holding", arm.name()));
        };
        if held != elem.kind.resource() {
            return self.refuse(
                slot,
                format!(
                    "place: position {pos} takes a {}, arm {} holds a {}",
                    elem.kind.resource().name(),
                    arm.name(),
                    held.name()
                ),
            );
        }
        if let Err(why) = self.placement_allowed(elem) {
            return self.refuse(slot, format!("place: position {pos}: {why}"));
        }
        let until = self.tick.saturating_add(ticks.unwrap_or(self.durations.place));
        self.arm_mut(slot, arm.index()).status = ArmStatus::Busy { until, action: Action::Place { pos, elem } };
        Ok(())
    }

    fn placement_allowed(&self, e: Elem) -> Result<(), String> {
        if self.lift.until.is_some() {
            return Err("the floor is being lifted".into());
        }
        if self.placed.contains(&e) {
            return Err(format!("{e} is already placed"));
        }
        if let Some(ends) = e.ends()
            && !ends.iter().any(|n| self.placed.contains(n))
        {
            return Err(format!("truss {e} has no adjacent node placed"));
        }
        Ok(())
    }

    /// `lift()`: ask for the lift; all elevators move together once every tile has asked.
    pub fn request_lift(&mut self, slot: usize) {
        if self.tiles[slot].lift_request != Some(self.floor) {
            self.tiles[slot].lift_request = Some(self.floor);
            let id = self.tiles[slot].id;
            self.events.push(self.tick, Some(id), "lift_request", &format!("floor {}", self.floor));
        }
    }

    /// `cancel_lift()`: withdraw this tile's request for the lift of the current floor (a tile
    /// that finds a resource missing after it asked, or a tile whose runtime restarted and no
    /// longer knows whether it asked). False once the elevators are moving: then the floor goes
    /// up whatever the tile finds.
    pub fn cancel_lift(&mut self, slot: usize) -> bool {
        if self.lift.until.is_some() {
            return false;
        }
        if self.tiles[slot].lift_request == Some(self.floor) {
            self.tiles[slot].lift_request = None;
            let id = self.tiles[slot].id;
            self.events.push(self.tick, Some(id), "lift_cancel", &format!("floor {}", self.floor));
        }
        true
    }

    /// True when every tile has asked for the lift of the current floor.
    fn lift_engaging(&self) -> bool {
        !self.tiles.is_empty() && self.tiles.iter().all(|t| t.lift_request == Some(self.floor))
    }

    /// `lifted()`: the lift this tile asked for has finished.
    pub fn lifted(&self, slot: usize) -> bool {
        matches!(self.tiles[slot].lift_request, Some(f) if self.floor > f)
    }

    /// `sense(pos)`: the contact switch of cradle `pos` (Phidget input `pos - 1`).
    pub fn sense(&self, slot: usize, pos: u8) -> bool {
        let i = pos as usize - 1;
        self.tiles[slot].board.read(i).unwrap_or(false)
    }

    fn set_switches(&mut self, e: Elem, on: bool) {
        for (r, c) in covering_tiles(e, &self.map) {
            if let (Some(s), Some(p)) = (self.slot_at(r, c), elem_position(r, c, e)) {
                let _ = self.tiles[s].board.set_cradle(p, on);
                self.inputs_changed(s);
            }
        }
    }

    /// Advances one tick: completes the actions whose time is up and whose arms' modules
    /// report their goal (`reached(slot, arm index)`), recovers faulted arms, finishes lifts.
    pub fn advance(&mut self, tick: u64, reached: &dyn Fn(usize, usize) -> bool) {
        self.tick = tick;
        if tick >= self.arms_quiet_until {
            self.advance_arms(tick, reached);
        }
        self.advance_lift(tick);
    }

    /// The arms' part of [`World::advance`]; afterwards, the first tick in which an arm's
    /// action or fault can end if no arm changes meanwhile ([`World::arms_quiet_until`]).
    fn advance_arms(&mut self, tick: u64, reached: &dyn Fn(usize, usize) -> bool) {
        for slot in 0..self.tiles.len() {
            for ai in 0..3 {
                // (Most arms are idle or busy for ticks to come: nothing is cloned for them.)
                let due = match &self.tiles[slot].arms[ai].status {
                    ArmStatus::Busy { until, .. } | ArmStatus::Fault { until } => *until <= tick,
                    ArmStatus::Idle => false,
                };
                if !due {
                    continue;
                }
                match self.tiles[slot].arms[ai].status.clone() {
                    ArmStatus::Busy { action, .. } => {
                        let partner = match &action {
                            Action::PassOut { to } => Some(*to),
                            _ => None,
                        };
                        if reached(slot, ai) && partner.is_none_or(|p| reached(p, ai)) {
                            self.complete(slot, ai, action);
                        }
                    }
                    ArmStatus::Fault { .. } => {
                        self.arm_mut(slot, ai).status = ArmStatus::Idle;
                        let id = self.tiles[slot].id;
                        self.events.push(tick, Some(id), "arm_recovered", ArmName::ALL[ai].name());
                    }
                    _ => {}
                }
            }
        }
        let next = self.tiles.iter().flat_map(|t| t.arms.iter()).filter_map(|a| match a.status {
            ArmStatus::Busy { until, .. } | ArmStatus::Fault { until } => Some(until),
            ArmStatus::Idle => None,
        });
        // (An action due but not complete yet, its modules not at their goal, is looked at
        // again in the next tick.)
        self.arms_quiet_until = next.min().map_or(u64::MAX, |t| t.max(tick + 1));
    }

    fn complete(&mut self, slot: usize, ai: usize, action: Action) {
        let id = self.tiles[slot].id;
        let arm = ArmName::ALL[ai];
        match action {
            Action::Take(kind) => {
                *self.arm_mut(slot, ai) = Arm { status: ArmStatus::Idle, held: Some(kind) };
                self.counters.resources_taken += 1;
                self.counters.taken_by_kind[kind.index()] += 1;
                self.events.push(self.tick, Some(id), "take", &format!("{} {}", arm.name(), kind.name()));
            }
            Action::PassOut { to } => {
                let held = self.arm_mut(slot, ai).held.take();
                self.arm_mut(slot, ai).status = ArmStatus::Idle;
                *self.arm_mut(to, ai) = Arm { status: ArmStatus::Idle, held };
                self.counters.passes += 1;
                let to_id = self.tiles[to].id;
                let front = self.tiles[to].r > self.tiles[slot].r;
                if front {
                    self.counters.passes_front += 1;
                }
                let kind = if front { "pass_front" } else { "pass" };
                self.events.push(self.tick, Some(id), kind, &format!("{} to {to_id}", arm.name()));
            }
            Action::PutBack => {
                if let Some(kind) = self.arm_mut(slot, ai).held.take() {
                    self.counters.returned += 1;
                    self.counters.returned_by_kind[kind.index()] += 1;
                    self.events.push(self.tick, Some(id), "put_back", &format!("{} {}", arm.name(), kind.name()));
                }
                self.arm_mut(slot, ai).status = ArmStatus::Idle;
            }
            Action::PassIn { from } => {
                // Completed by the sender's PassOut; the receiver is freed here only when the
                // sender is no longer passing to it (its pass was abandoned).
                let sender_passing = matches!(&self.tiles[from].arms[ai].status,
                    ArmStatus::Busy { action: Action::PassOut { to }, .. } if *to == slot);
                if !sender_passing {
                    self.arm_mut(slot, ai).status = ArmStatus::Idle;
                }
            }
            Action::Place { pos, elem } => {
                if let Err(why) = self.placement_allowed(elem) {
                    // The situation changed during the motion: the arm keeps its resource.
                    self.arm_mut(slot, ai).status = ArmStatus::Idle;
                    self.counters.refused += 1;
                    self.tiles[slot].last_error = format!("place: position {pos}: {why}");
                    self.events.push(self.tick, Some(id), "place_failed", &format!("{} {pos}: {why}", arm.name()));
                    return;
                }
                *self.arm_mut(slot, ai) = Arm { status: ArmStatus::Idle, held: None };
                self.placed.insert(elem);
                self.set_switches(elem, true);
                self.counters.placements += 1;
                let repair = !self.ever_placed.insert((self.floor, elem));
                if repair {
                    self.counters.repairs += 1;
                    if let Some(t0) = self.removed_at.remove(&elem) {
                        self.repair_latencies.push(self.tick - t0);
                    }
                }
                if owner(elem, &self.map) != Some((self.tiles[slot].r, self.tiles[slot].c)) {
                    self.violations
                        .push(format!("tick {}: tile {id} placed {elem}, which another tile owns", self.tick));
                }
                if !self.grs.floors.get(self.floor).is_some_and(|f| f.contains(&elem)) {
                    self.violations.push(format!(
                        "tick {}: tile {id} placed {elem}, which is not in floor {} of the structure",
                        self.tick,
                        self.floor + 1
                    ));
                }
                let what = if repair { "repair" } else { "place" };
                self.events.push(self.tick, Some(id), what, &format!("{} {pos} {elem}", arm.name()));
            }
        }
    }

    fn advance_lift(&mut self, tick: u64) {
        match self.lift.until {
            Some(until) if until <= tick => {
                self.lift.until = None;
                let floor = std::mem::take(&mut self.placed);
                let want = self.grs.floors.get(self.floor).cloned().unwrap_or_default();
                if floor != want {
                    let missing = want.difference(&floor).count();
                    let extra = floor.difference(&want).count();
                    self.violations.push(format!(
                        "tick {tick}: floor {} lifted with {missing} missing and {extra} extra elements",
                        self.floor + 1
                    ));
                }
                for e in &floor {
                    self.set_switches(*e, false);
                }
                self.removed_at.clear();
                self.built.push(floor);
                self.floor += 1;
                self.counters.lifts += 1;
                for s in 0..self.tiles.len() {
                    let _ = self.tiles[s].board.set_elevator_limits(false, true);
                    self.inputs_changed(s);
                }
                self.events.push(tick, None, "lifted", &format!("floor {}", self.floor));
            }
            None if self.lift_engaging() => {
                self.lift.until = Some(tick.saturating_add(self.durations.lift));
                for s in 0..self.tiles.len() {
                    let _ = self.tiles[s].board.set_elevator_limits(true, false);
                    self.inputs_changed(s);
                }
                self.events.push(tick, None, "lift", &format!("floor {}", self.floor + 1));
            }
            _ => {}
        }
    }
}
