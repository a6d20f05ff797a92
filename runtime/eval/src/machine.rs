//! The machine state a compiled program runs against: cells, globals, the value budget, and
//! calls of closures. (Traps are in [`crate::trap`], limits in [`crate::limits`]; both are
//! re-exported here.)

use crate::budget::live_bytes;
use crate::value::{Value, identical};
use ccl_lang::Span;
use std::sync::atomic::Ordering;
use std::time::Instant;

pub use crate::limits::{DEFAULT_MEMORY, Limits, MAX_DEPTH, parse_size};
pub use crate::trap::{R, Trap, TrapKind};

mod calls;

/// A variable's storage: its value and its previous value (for `'x`). (`repr(C)`: the JIT's
/// code finds `prev` right after `val`.)
#[derive(Clone, Default)]
#[repr(C)]
pub struct Cell {
    /// The current value.
    pub val: Value,
    /// The value before the last whole-variable assignment.
    pub prev: Value,
}

impl Cell {
    /// A cell whose first assignment sets both the value and the memory.
    pub fn new(v: Value) -> Cell {
        Cell { prev: v.clone(), val: v }
    }

    /// A whole-variable assignment: the old value becomes the memory.
    #[inline]
    pub fn assign(&mut self, v: Value) {
        let old = std::mem::replace(&mut self.val, v);
        let forgotten = std::mem::replace(&mut self.prev, old);
        // (Numbers and booleans own nothing: no call to the general drop for them.)
        if forgotten.is_scalar() {
            std::mem::forget(forgotten);
        }
    }
}

/// [`Dependents::state`]: the memo must run again.
pub const DIRTY: u8 = 1;
/// [`Dependents::state`]: the memo reads some cell.
pub const COUNTED: u8 = 2;
/// [`Dependents::state`]: the guard's last value.
pub const VALUE: u8 = 4;
/// [`Dependents::state`]: a guard that reads the clock is known false, and to evaluate without
/// error, at every tick before [`Dependents::quiet`] while nothing it reads but the clock
/// changes (set by [`crate::sched::Run::idle_until`]'s analysis, cleared when it runs):
/// moving the clock to such a tick leaves it clean.
pub const QUIET: u8 = 8;

/// Marks a memo's read of host signal `k` (`SIGNAL_TAG | k`) among its cell reads.
pub const SIGNAL_TAG: u32 = 1 << 31;

/// Which cached guards and assignments ("memos", numbered by the run that caches them) read
/// each program variable, and which of them must run again. A changing write marks the
/// memos of its cell; the scheduler then tests one flag per memo instead of looking at
/// every cell it reads.
#[derive(Default)]
pub struct Dependents {
    /// Per cell, where its memos start in `memos` (one more entry than cells).
    start: Vec<u32>,
    /// The memos of each cell, cell after cell.
    memos: Vec<u32>,
    /// The memos reading each host signal (see [`crate::natives::NativeDef::reads`]).
    signals: Vec<Vec<u32>>,
    /// Per memo, one byte: [`DIRTY`] (it must run again: an input changed, or its last run
    /// read something the cache cannot see), [`COUNTED`] (it reads some cell, so its hits
    /// count towards the hit rate), [`VALUE`] (a guard's last value). One byte, so checking a
    /// memo is one load.
    pub state: Vec<u8>,
    /// The run these belong to (a machine runs one program at a time; the REPL may start
    /// another on the same machine).
    pub owner: u64,
    /// Per memo marked [`QUIET`]: the first tick at which it may be true or fail (as long
    /// as the last guard ever marked: only guards are).
    pub quiet: Vec<i64>,
}

impl Dependents {
    /// Replaces the table: memo `k` reads the cells `reads[k]`; every memo starts dirty.
    pub fn install(&mut self, owner: u64, cells: usize, reads: &[Box<[u32]>]) {
        let mut count = vec![0u32; cells + 1];
        let mut signals: Vec<Vec<u32>> = Vec::new();
        for (k, r) in reads.iter().enumerate() {
            for &c in r.iter().filter(|c| *c & SIGNAL_TAG != 0) {
                let s = (c & !SIGNAL_TAG) as usize;
                if signals.len() <= s {
                    signals.resize(s + 1, Vec::new());
                }
                signals[s].push(k as u32);
            }
        }
        for r in reads {
            for &c in r.iter().filter(|c| *c & SIGNAL_TAG == 0) {
                if let Some(n) = count.get_mut(c as usize + 1) {
                    *n += 1;
                }
            }
        }
        for i in 1..count.len() {
            count[i] += count[i - 1];
        }
        let mut next = count.clone();
        let mut memos = vec![0u32; count.last().copied().unwrap_or(0) as usize];
        for (k, r) in reads.iter().enumerate() {
            for &c in r.iter().filter(|c| *c & SIGNAL_TAG == 0) {
                if let Some(at) = next.get_mut(c as usize) {
                    memos[*at as usize] = k as u32;
                    *at += 1;
                }
            }
        }
        let state = reads.iter().map(|r| if r.is_empty() { DIRTY } else { DIRTY | COUNTED }).collect();
        *self = Dependents { start: count, memos, signals, state, owner, quiet: Vec::new() };
    }

    /// No run caches anything on this machine now (writes need not tell changes apart).
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }

    /// The host state behind signal `s` may have changed: the memos reading it run again.
    #[inline]
    pub fn touch_signal(&mut self, s: u8) {
        if let Some(list) = self.signals.get(s as usize) {
            for &k in list {
                self.state[k as usize] |= DIRTY;
            }
        }
    }

    /// The clock (host signal `s`) reads `now`: the memos reading it run again, except the
    /// guards known false at `now` ([`QUIET`], clean since they were found so).
    #[inline]
    pub fn touch_clock(&mut self, s: u8, now: i64) {
        if let Some(list) = self.signals.get(s as usize) {
            for &k in list {
                let k = k as usize;
                let st = &mut self.state[k];
                if *st & (DIRTY | QUIET) != QUIET || self.quiet.get(k).is_none_or(|&q| q <= now) {
                    *st |= DIRTY;
                }
            }
        }
    }

    /// Cell `c` changed: the memos reading it must run again.
    #[inline]
    pub fn touch(&mut self, c: u32) {
        let c = c as usize;
        if c + 1 < self.start.len() {
            let (from, to) = (self.start[c] as usize, self.start[c + 1] as usize);
            for &k in &self.memos[from..to] {
                self.state[k as usize] |= DIRTY;
            }
        }
    }
}

/// Calls between two looks at the clock and the memory count.
const FUEL_CHUNK: u64 = 1 << 16;
/// The state compiled code reads and writes.
pub struct Machine {
    /// Global variables, by `GlobalId`.
    pub globals: Vec<Cell>,
    /// The function bound to each external global, by `GlobalId` (compiled code looks its
    /// natives up here, so one compiled program can run on machines bound to different hosts).
    pub natives: Vec<Option<crate::natives::NativeFn>>,
    /// Program variables of the running program instances.
    pub cells: Vec<Cell>,
    /// Frames of lambdas and lets.
    pub stack: Vec<Value>,
    /// Base of the current frame in `stack`.
    pub fp: usize,
    /// Current lambda nesting.
    pub depth: u32,
    /// Limits.
    pub limits: Limits,
    /// The program instance whose code is running (0: none, top level).
    pub scope: u32,
    /// For each scope, the globals its variables shadow: (global, cell). Lambdas applied in
    /// that scope read those cells instead of the globals.
    pub shadows: Vec<Vec<(u32, u32)>>,
    /// Advances before every cached guard or assignment runs (lambdas record it at birth).
    pub clock: u64,
    /// Which cached guards and assignments read each program variable (see `memo`).
    pub deps: Dependents,
    /// Set when the code running reads something the guard cache cannot see: an impure
    /// native (the clock, the inbox, a sensor) or a lambda made elsewhere that reads program
    /// variables when applied.
    pub volatile: bool,
    /// Calls left before the next look at the step budget, the clock and the memory count.
    fuel: u64,
    /// Calls of this step's budget beyond `fuel`.
    budget_left: u64,
    /// When this step must end (with [`Limits::step_time`]).
    deadline: Option<Instant>,
    /// [`live_bytes`] minus what this machine's values held when the step began.
    mem_base: isize,
    /// What this machine's values held when its last step ended.
    mem_used: isize,
    /// The guarded command the running step is at (for naming it in a budget error).
    pub command: u32,
    /// Values from outside (a datagram's data) dropped because they did not have the type the
    /// program expects at the call that asked for them.
    pub outside_dropped: u64,
    /// Functions of numbers run as machine code once compiled ([`crate::jit::FunJit`]);
    /// unless `CCL_JIT=0`.
    pub jit_functions: bool,
    /// How many functions were compiled to machine code (the tests check it).
    pub functions_compiled: u32,
}

impl Machine {
    /// A machine with no variables.
    pub fn new(limits: Limits) -> Machine {
        Machine {
            globals: Vec::new(),
            natives: Vec::new(),
            cells: Vec::new(),
            stack: Vec::with_capacity(1024),
            fp: 0,
            depth: 0,
            limits,
            scope: 0,
            shadows: vec![Vec::new()],
            clock: 1,
            deps: Dependents::default(),
            volatile: false,
            fuel: u64::MAX,
            budget_left: 0,
            deadline: None,
            mem_base: live_bytes(),
            mem_used: 0,
            command: 0,
            outside_dropped: 0,
            jit_functions: crate::jit::enabled_by_default(),
            functions_compiled: 0,
        }
    }

    /// Starts a step: a fresh call budget and deadline; allocations from now on count
    /// towards this machine's memory.
    pub fn begin_step(&mut self) {
        let total = self.limits.step_calls.unwrap_or(u64::MAX);
        self.fuel = total.min(FUEL_CHUNK);
        self.budget_left = total - self.fuel;
        self.deadline = self.limits.step_time.map(|d| Instant::now() + d);
        self.mem_base = live_bytes().wrapping_sub(self.mem_used);
    }

    /// Ends a step: what it allocated and did not free stays this machine's.
    pub fn end_step(&mut self) {
        self.mem_used = live_bytes().wrapping_sub(self.mem_base).max(0);
    }

    /// Runs `f` as one step ([`Machine::begin_step`], [`Machine::end_step`]).
    pub fn metered<T>(&mut self, f: impl FnOnce(&mut Machine) -> R<T>) -> R<T> {
        self.begin_step();
        let r = f(self);
        self.end_step();
        r
    }

    /// Runs `f`, whose allocations are not this machine's values (the JIT's code and tables):
    /// what it keeps does not count against the memory budget.
    pub fn unmetered<T>(&mut self, f: impl FnOnce(&Machine) -> T) -> T {
        let before = live_bytes();
        let r = f(self);
        self.mem_base = self.mem_base.wrapping_add(live_bytes().wrapping_sub(before).max(0));
        r
    }

    /// The heap bytes this machine's values hold now (0 without [`crate::budget::CountingAlloc`]).
    pub fn memory_used(&self) -> usize {
        live_bytes().wrapping_sub(self.mem_base).max(0) as usize
    }

    /// Asks for `bytes` more for a value about to be built at `span`: a "memory limit" error
    /// when that would take the machine's values past [`Limits::memory`].
    #[inline]
    pub fn reserve(&self, bytes: usize, span: Span) -> R<()> {
        let used = self.memory_used();
        if used.saturating_add(bytes) > self.limits.memory {
            return Err(self.memory_trap(used.saturating_add(bytes), span));
        }
        Ok(())
    }

    /// [`Machine::reserve`] for `n` items of `size` bytes each.
    #[inline]
    pub fn reserve_items(&self, n: usize, size: usize, span: Span) -> R<()> {
        self.reserve(n.saturating_mul(size), span)
    }

    #[cold]
    fn memory_trap(&self, wanted: usize, span: Span) -> Trap {
        let mib = |b: usize| b.div_ceil(1 << 20);
        Trap::budget(
            span,
            format!(
                "memory limit reached: this would bring the program's values to {} MiB, over the limit of {} MiB",
                mib(wanted),
                mib(self.limits.memory)
            ),
            "is a list or string growing without end? (--max-memory raises the limit)",
        )
    }

    /// The fuel of the current chunk ran out: takes the next chunk of the step's budget,
    /// looks at the clock and the memory count.
    #[cold]
    #[inline(never)]
    fn refuel(&mut self, span: Span) -> R<()> {
        if self.budget_left == 0 {
            let n = self.limits.step_calls.unwrap_or(u64::MAX);
            return Err(Trap::budget(
                span,
                format!("step budget exhausted: more than {n} calls in one step"),
                "is a recursion exponential or endless? (--max-step-calls raises the budget)",
            ));
        }
        let chunk = self.budget_left.min(FUEL_CHUNK);
        self.budget_left -= chunk;
        self.fuel = chunk;
        if let (Some(d), Some(limit)) = (self.deadline, self.limits.step_time)
            && Instant::now() >= d
        {
            return Err(Trap::budget(
                span,
                format!("step time limit reached: one step ran longer than {:.3} s", limit.as_secs_f64()),
                "is a recursion exponential or endless? (--max-step-time raises the limit)",
            ));
        }
        self.reserve(0, span)
    }

    /// The fuel of this chunk and the step's budget beyond it (the machine code of a
    /// function works on a copy and puts back what it found when it gives up).
    pub(crate) fn fuel_state(&self) -> (u64, u64) {
        (self.fuel, self.budget_left)
    }

    /// Puts back what [`Machine::fuel_state`] said.
    pub(crate) fn set_fuel_state(&mut self, (fuel, budget_left): (u64, u64)) {
        self.fuel = fuel;
        self.budget_left = budget_left;
    }

    /// The fuel a function's machine code leaves when it completes.
    pub(crate) fn set_fuel(&mut self, fuel: u64) {
        self.fuel = fuel;
    }

    /// The machine code's fuel ran out: [`Machine::refuel`] (the new fuel), or `None` when
    /// the step must stop (the closures then meet the same limit, with its error).
    pub(crate) fn jit_refuel(&mut self) -> Option<u64> {
        self.fuel = 0;
        self.refuel(Span::default()).ok()?;
        Some(self.fuel)
    }

    /// Lets this machine's globals and program variables that hold what `other`'s hold share
    /// `other`'s storage: a simulation's tiles compute the same tables at boot (of the
    /// testbed, of the structure, of every tile), a copy each. Values are copied on write,
    /// so sharing is invisible to both programs; a table a tile changes later becomes its
    /// own again then. Only machines with the same layout (the same program) share.
    pub fn share_values_with(&mut self, other: &Machine) {
        fn share(mine: &mut [Cell], theirs: &[Cell]) {
            for (a, b) in mine.iter_mut().zip(theirs) {
                if !a.val.is_scalar() && identical(&a.val, &b.val) {
                    a.val = b.val.clone();
                }
                if !a.prev.is_scalar() && identical(&a.prev, &b.prev) {
                    a.prev = b.prev.clone();
                }
            }
        }
        if self.globals.len() == other.globals.len() {
            share(&mut self.globals, &other.globals);
        }
        if self.cells.len() == other.cells.len() {
            share(&mut self.cells, &other.cells);
        }
    }

    /// Assigns a whole program variable. The code reading it must run again only when the
    /// value or the memory (`'x`) actually changes, so rewriting a variable with what it
    /// holds keeps the guards that read it cached.
    #[inline]
    pub fn write_cell(&mut self, c: u32, v: Value) {
        if let Some(cell) = self.cells.get_mut(c as usize) {
            if self.deps.is_empty() {
                cell.assign(v);
                return;
            }
            let changed = !(identical(&v, &cell.val) && identical(&cell.val, &cell.prev));
            cell.assign(v);
            if changed {
                self.deps.touch(c);
            }
        }
    }

    /// [`Machine::write_cell`] of an integer, built in place: the arithmetic fast path's
    /// result never goes through memory as a `Value` on its way to the cell.
    #[inline(always)]
    pub fn write_int(&mut self, c: u32, i: i64) {
        let track = !self.deps.is_empty();
        let Some(cell) = self.cells.get_mut(c as usize) else { return };
        // The common case, an integer variable that held integers: move the payloads only.
        // (Writing a whole `Value` built on the stack costs a store-forwarding stall when it
        // is copied into the cell: a byte store and an 8-byte store read back as 16 bytes.)
        if let (Value::Int(val), Value::Int(prev)) = (&mut cell.val, &mut cell.prev) {
            let unchanged = *val == i && *prev == i;
            *prev = std::mem::replace(val, i);
            if track && !unchanged {
                self.deps.touch(c);
            }
            return;
        }
        self.write_scalar(c, Value::Int(i), |v| matches!(v, Value::Int(x) if *x == i));
    }

    /// [`Machine::write_int`] for a real (equal by its bits, as [`identical`] compares).
    #[inline(always)]
    pub fn write_real(&mut self, c: u32, r: f64) {
        let bits = r.to_bits();
        let track = !self.deps.is_empty();
        let Some(cell) = self.cells.get_mut(c as usize) else { return };
        if let (Value::Real(val), Value::Real(prev)) = (&mut cell.val, &mut cell.prev) {
            let unchanged = val.to_bits() == bits && prev.to_bits() == bits;
            *prev = std::mem::replace(val, r);
            if track && !unchanged {
                self.deps.touch(c);
            }
            return;
        }
        self.write_scalar(c, Value::Real(r), |v| matches!(v, Value::Real(x) if x.to_bits() == bits));
    }

    /// Writes scalar `v`, `same` telling a value identical to it (so the change test makes
    /// no call).
    #[inline(always)]
    fn write_scalar(&mut self, c: u32, v: Value, same: impl Fn(&Value) -> bool) {
        let track = !self.deps.is_empty();
        if let Some(cell) = self.cells.get_mut(c as usize) {
            let unchanged = same(&cell.val) && same(&cell.prev);
            cell.assign(v);
            if track && !unchanged {
                self.deps.touch(c);
            }
        }
    }

    /// The host state behind signal `s` may have changed (see
    /// [`crate::natives::NativeDef::reads`]): hosts call this between steps.
    #[inline]
    pub fn touch_signal(&mut self, s: u8) {
        self.deps.touch_signal(s);
    }

    /// The host's clock (signal `s`) moved to `now` (see [`Dependents::touch_clock`]): hosts
    /// call this between steps instead of [`Machine::touch_signal`] for the clock.
    #[inline]
    pub fn touch_clock(&mut self, s: u8, now: i64) {
        self.deps.touch_clock(s, now);
    }

    /// A global was (or may have been) written: every cached guard and assignment runs again
    /// (globals are rarely written while a program runs, so they are not tracked one by one).
    #[inline]
    pub fn globals_changed(&mut self) {
        for s in &mut self.deps.state {
            *s |= DIRTY;
        }
    }

    /// Assigns a whole global.
    #[inline]
    pub fn write_global(&mut self, g: u32, v: Value) {
        self.globals_changed();
        if let Some(cell) = self.globals.get_mut(g as usize) {
            cell.assign(v);
        }
    }

    /// The cell that shadows global `g` in the running scope, if any.
    #[inline]
    pub fn shadow(&self, g: u32) -> Option<u32> {
        let list = self.shadows.get(self.scope as usize)?;
        if list.is_empty() {
            return None;
        }
        list.iter().find(|(x, _)| *x == g).map(|(_, c)| *c)
    }

    /// True when an interrupt was requested.
    #[inline]
    pub fn interrupted(&self) -> bool {
        self.limits.interrupt.load(Ordering::Relaxed)
    }
}
