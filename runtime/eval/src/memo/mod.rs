//! The scheduler's cache of guards and assignments ("memos").
//!
//! A guard is a function of the program cells it reads, the globals, and whatever impure
//! natives return. When its last evaluation called no impure native (and applied no lambda
//! made elsewhere that reads cells), no global was written since, and none of its cells
//! changed since, evaluating it again would give the same value: the step reuses it. An
//! assignment `x := e` under the same conditions, its target among its cells, would write
//! what `x` holds and held (a write that changed anything marked it): it is skipped. Every
//! other command always runs. This is what makes a tile program cheap when most of it waits
//! for something that has not happened.
//!
//! The cells each memo may read are listed at compile time ([`Compiler::guard_unit`],
//! [`compile_cached_command`]); the machine keeps, per cell, the memos reading it
//! ([`Dependents`]), and a write that changes a cell marks them dirty; so does a host signal
//! (a native's declared dependency on host state) and any write of a global (all of them).
//! A memo runs when it is dirty; its run clears the mark first, so a write of its own to a
//! cell it reads (`n := n + 1`) marks it again, and a run that read something the cache
//! cannot see (an impure native) leaves it dirty.
//!
//! [`Compiler::guard_unit`]: crate::compile::Compiler::guard_unit
//! [`compile_cached_command`]: crate::compile::compile_cached_command
//! [`Dependents`]: crate::machine::Dependents

use crate::machine::{COUNTED, DIRTY, Machine, QUIET, R, VALUE};
use crate::program::{GuardedCode, Instantiated};
use std::sync::atomic::{AtomicU64, Ordering};

mod idle;

/// Memo id of a body command that always runs.
const ALWAYS: u32 = u32::MAX;

/// Runs get distinct owner ids, so a run notices when another one took its machine.
static NEXT_OWNER: AtomicU64 = AtomicU64::new(1);

/// The cache of one run. Memo `i` is the guard of guarded command `i`; the body commands'
/// memos follow.
pub(crate) struct Memos {
    owner: u64,
    /// Per memo, the cells it may read (installed in the machine).
    reads: Vec<Box<[u32]>>,
    /// Per guarded command, where its body's memo ids start in `body` (one more entry).
    body_start: Vec<u32>,
    /// Memo ids of the body commands, [`ALWAYS`] for those that always run.
    body: Vec<u32>,
    /// The guarded commands whose guards read the clock (they have a `due`), ascending.
    clock_guards: Vec<u32>,
    /// Off: every guard and command runs every time (to measure what the cache saves).
    pub enabled: bool,
    /// The cache pays for itself only when guards wait: a program whose every guard reads
    /// what every step changes (a counting loop) would only pay the bookkeeping. So the run
    /// watches its hit rate and switches the cache off for a while when it is low; results
    /// are the same either way. Whether it is on now:
    active: bool,
    /// Steps of the current window (on: measuring; off: waiting to measure again).
    window: u32,
    /// Checks and hits in the current measuring window.
    checks: u32,
    hits: u32,
    /// Steps to stay off after the last window with few hits: doubles after each such window
    /// in a row (a program that never hits stops paying for measuring), back to
    /// [`OFF_STEPS`] after a good one.
    off_steps: u32,
}

/// Steps over which the hit rate is measured.
const MEASURE_STEPS: u32 = 256;
/// Steps the cache stays off after a window with few hits, before it is measured again.
const OFF_STEPS: u32 = 4096;
/// The longest it stays off.
const MAX_OFF_STEPS: u32 = 1 << 20;

impl Memos {
    /// The memos of a program's guards and assignments.
    pub(crate) fn new(program: &Instantiated) -> Memos {
        let mut reads: Vec<Box<[u32]>> = Vec::new();
        let with_shadows = |cells: &[u32], gc: &GuardedCode| -> Box<[u32]> {
            let mut r = cells.to_vec();
            // Lambdas applied in the code's scope read these cells for the globals.
            r.extend(program.shadows.get(gc.instance).into_iter().flatten().map(|(_, c)| *c));
            r.sort_unstable();
            r.dedup();
            r.into()
        };
        for gc in program.commands.iter() {
            reads.push(with_shadows(&gc.guard_reads, gc));
        }
        let mut body_start = vec![0u32];
        let mut body = Vec::new();
        for gc in program.commands.iter() {
            for r in &gc.body_reads {
                body.push(match r {
                    Some(cells) => {
                        reads.push(with_shadows(cells, gc));
                        (reads.len() - 1) as u32
                    }
                    None => ALWAYS,
                });
            }
            body_start.push(body.len() as u32);
        }
        let clock_guards =
            program.commands.iter().enumerate().filter(|(_, gc)| gc.due.is_some()).map(|(i, _)| i as u32).collect();
        Memos {
            owner: NEXT_OWNER.fetch_add(1, Ordering::Relaxed),
            reads,
            body_start,
            body,
            clock_guards,
            enabled: true,
            active: true,
            window: 0,
            checks: 0,
            hits: 0,
            off_steps: OFF_STEPS,
        }
    }

    /// True while the cache is on (it switches itself off when it saves little).
    #[inline]
    pub(crate) fn active(&self) -> bool {
        self.active
    }

    /// Accounts for a finished step: switches the cache off after a window where fewer than
    /// one check in four was a hit, and on again (every memo dirty) after [`OFF_STEPS`],
    /// twice as long after each further such window.
    #[inline]
    pub(crate) fn end_step(&mut self, m: &mut Machine) {
        self.window += 1;
        if self.active && self.window >= MEASURE_STEPS {
            if self.hits.saturating_mul(4) < self.checks {
                self.active = false;
                // No table: writes skip the comparisons that only the cache needs.
                m.deps = Default::default();
            } else {
                self.off_steps = OFF_STEPS;
            }
            (self.window, self.checks, self.hits) = (0, 0, 0);
        } else if !self.active && self.window >= self.off_steps {
            self.off_steps = (self.off_steps * 2).min(MAX_OFF_STEPS);
            // `claim` installs the table again at the next step, every memo dirty.
            (self.active, self.window) = (true, 0);
        }
    }

    /// Makes the machine's dependents table this run's (every memo dirty) if another run,
    /// or none, installed its own.
    #[inline]
    pub(crate) fn claim(&self, m: &mut Machine) {
        if self.active && m.deps.owner != self.owner {
            m.deps.install(self.owner, m.cells.len(), &self.reads);
        }
    }

    /// True when memo `id` would give what it gave last time (its state byte: see
    /// [`Dependents::state`](crate::machine::Dependents::state)).
    #[inline]
    fn fresh(&mut self, id: usize, m: &Machine) -> (bool, u8) {
        let s = m.deps.state.get(id).copied().unwrap_or(DIRTY);
        let fresh = self.enabled && s & DIRTY == 0;
        // (A memo that reads no cell, `true`, is always fresh and saves nothing: it does not
        // count.)
        let counted = u32::from(s & COUNTED != 0);
        self.checks += counted;
        self.hits += counted & u32::from(fresh);
        (fresh, s)
    }

    /// One step of the standard scheduler with the cache on: every guarded command in
    /// order, passing over those the cache says would do nothing ([`quiet_run`], and with
    /// `!observed` also [`Memos::settled`]), `fired` called for each that fires.
    pub(crate) fn ordered_step(
        &mut self,
        program: &Instantiated,
        m: &mut Machine,
        fired: &mut dyn FnMut(usize),
        observed: bool,
    ) -> R<()> {
        let commands = &program.commands;
        let n = commands.len();
        // (Read once: neither changes during a step. The quiet commands passed over count
        // as checks and hits at the end of the step, or of the step cut short.)
        let caching = self.enabled && self.active;
        let mut passed = 0u32;
        let mut i = 0;
        let r = loop {
            let Some(gc) = commands.get(i) else { break Ok(()) };
            // Pass over the commands whose guards are clean and false (a body that dirties a
            // later guard does so before the step gets there: the states are read as the
            // step reaches them).
            if caching {
                let quiet = quiet_run(&m.deps.state, i, n);
                if quiet > 0 {
                    i += quiet;
                    passed += quiet as u32;
                    continue;
                }
                if !observed && self.settled(i, m) {
                    i += 1;
                    continue;
                }
            }
            m.scope = gc.instance as u32 + 1;
            m.command = i as u32;
            match self.guard(i, gc, m) {
                Ok(true) => {
                    fired(i);
                    if let Err(e) = self.body(i, gc, m) {
                        break Err(e);
                    }
                }
                Ok(false) => {}
                Err(e) => break Err(e),
            }
            i += 1;
        };
        self.checks += passed;
        self.hits += passed;
        r
    }

    /// Guarded command `i` would do nothing: its guard is clean and was true, and every
    /// command of its body is a clean cached assignment (what [`Memos::guard`] and
    /// [`Memos::body`] would find, one by one, counted as they count it). Only with the
    /// cache on.
    #[inline]
    fn settled(&mut self, i: usize, m: &Machine) -> bool {
        let state = &m.deps.state;
        let Some(&g) = state.get(i) else { return false };
        if g & (DIRTY | VALUE) != VALUE {
            return false;
        }
        let (from, to) = (self.body_start[i] as usize, self.body_start[i + 1] as usize);
        let mut counted = u32::from(g & COUNTED != 0);
        for &id in &self.body[from..to] {
            match state.get(id as usize) {
                Some(s) if id != ALWAYS && s & DIRTY == 0 => counted += u32::from(s & COUNTED != 0),
                _ => return false,
            }
        }
        self.checks += counted;
        self.hits += counted;
        true
    }

    /// Runs memo `id`'s code, noting whether the result can be reused.
    #[inline]
    fn run<T>(&mut self, id: usize, m: &mut Machine, code: impl FnOnce(&mut Machine) -> R<T>) -> R<T> {
        m.clock += 1;
        m.volatile = false;
        if let Some(s) = m.deps.state.get_mut(id) {
            *s &= !(DIRTY | QUIET);
        }
        let r = code(m);
        // A run cut short (an error, an interrupt) did not finish: it must run again, or the
        // REPL's next `:step` would take the half-done assignment for done.
        if (r.is_err() || m.volatile)
            && let Some(s) = m.deps.state.get_mut(id)
        {
            *s |= DIRTY;
        }
        r
    }

    /// The value of guarded command `i`'s guard: reused when nothing it reads changed.
    #[inline]
    pub(crate) fn guard(&mut self, i: usize, gc: &GuardedCode, m: &mut Machine) -> R<bool> {
        if !self.active {
            return (gc.guard.code)(m);
        }
        let (fresh, s) = self.fresh(i, m);
        if fresh {
            return Ok(s & VALUE != 0);
        }
        let v = self.run(i, m, |m| (gc.guard.code)(m))?;
        if let Some(s) = m.deps.state.get_mut(i) {
            *s = if v { *s | VALUE } else { *s & !VALUE };
        }
        Ok(v)
    }

    /// Runs guarded command `i`'s body, skipping the assignments that would change nothing.
    #[inline]
    pub(crate) fn body(&mut self, i: usize, gc: &GuardedCode, m: &mut Machine) -> R<()> {
        if !self.active {
            for c in gc.body.iter() {
                (c.code)(m)?;
            }
            return Ok(());
        }
        let (from, to) = (self.body_start[i] as usize, self.body_start[i + 1] as usize);
        for (k, c) in (from..to).zip(gc.body.iter()) {
            let id = self.body[k];
            if id == ALWAYS {
                (c.code)(m)?;
            } else if !self.fresh(id as usize, m).0 {
                self.run(id as usize, m, |m| (c.code)(m))?;
            }
        }
        Ok(())
    }
}

/// How many of the guarded commands from `i` on (up to `n`) a step can pass over without
/// looking at them one by one: their guards are clean and were false, so they would neither
/// evaluate nor fire. A tile program is mostly such commands waiting for something, so the
/// scheduler reads their state bytes eight at a time instead of visiting each. (They count as
/// hits: a guard that reads no cell and is false, the one kind of skipped memo
/// [`Memos::fresh`] would not count, is too rare to matter.)
#[inline(always)]
fn quiet_run(state: &[u8], i: usize, n: usize) -> usize {
    // One byte per memo, the first in the lowest bits: a command is quiet when its byte has
    // neither DIRTY nor VALUE.
    const BUSY: u64 = u64::from_le_bytes([DIRTY | VALUE; 8]);
    let mut at = i;
    loop {
        let Some(bytes) = state.get(at..at + 8) else {
            // The last few memos: one by one.
            while at < n && state.get(at).is_some_and(|s| s & (DIRTY | VALUE) == 0) {
                at += 1;
            }
            break;
        };
        let mut word = [0u8; 8];
        word.copy_from_slice(bytes);
        let busy = u64::from_le_bytes(word) & BUSY;
        if busy == 0 && at + 8 <= n {
            at += 8;
            continue;
        }
        // (The bytes past `n` are body memos: they end the run.)
        at += ((busy.trailing_zeros() / 8) as usize).min(n.saturating_sub(at));
        break;
    }
    at - i
}

#[cfg(test)]
mod tests {
    use crate::machine::Limits;
    use crate::natives::NativeModule;
    use crate::sched::SchedulerKind;
    use crate::session::{Session, SessionOptions};
    use crate::value::Value;
    use std::cell::{Cell, RefCell};
    use std::rc::Rc;

    const PROGRAM: &str = r#"
external int level() "host" "level";
external unit bump() "host" "bump";
program main() := {
    seen := 0;
    level() > seen : { seen := level() };
    seen = 5 : { bump(), seen := 6 };
};
"#;

    /// A session whose `host` module reads and changes a level behind signal 0.
    fn session(level: Rc<Cell<i64>>) -> Session {
        session_with(level, PROGRAM)
    }

    /// [`session`] running `program`.
    fn session_with(level: Rc<Cell<i64>>, program: &str) -> Session {
        let out: crate::natives::std_lib::Output = Rc::new(RefCell::new(Box::new(std::io::sink())));
        let mut s = Session::new(&SessionOptions::default(), out, Limits::default());
        let mut m = NativeModule::new();
        let l = level.clone();
        m.add("level", 0, move |_| Ok(Value::Int(l.get())));
        m.add("bump", 0, move |_| {
            level.set(level.get() + 10);
            Ok(Value::Unit)
        });
        m.mark_reads(&["level"], 0);
        m.mark_touches(&["bump"], 0);
        s.registry_mut().insert("host", m);
        s.load_source("signals.ccl", program).unwrap_or_else(|_| panic!("the program loads"));
        s
    }

    #[test]
    fn a_lambda_reading_a_signal_applied_by_another_command_is_not_cached_there() {
        // `h` reads nothing itself, but the lambda it makes calls `level`: `h` is made by the
        // first command and applied by the second, whose cached value must not outlive a
        // change of the level.
        let program = r#"
external int level() "host" "level";
program main() := {
    h := lambda y . y;
    seen := 0;
    true : { h := lambda y . (lambda x . level() + x) y };
    h 0 != seen : { seen := h 0 };
};
"#;
        let level = Rc::new(Cell::new(3));
        let mut s = session_with(level.clone(), program);
        let mut run = s.start("main", SchedulerKind::Ordered).unwrap_or_else(|_| panic!("main starts"));
        run.step(&mut s.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
        assert_eq!(seen(&s, &run), 3);
        level.set(7);
        s.machine.touch_signal(0);
        run.step(&mut s.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
        assert_eq!(seen(&s, &run), 7);
        // A quiet step: `h` and `'h` now hold the same closure, and `seen` settles.
        run.step(&mut s.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
        level.set(11);
        s.machine.touch_signal(0);
        run.step(&mut s.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
        assert_eq!(seen(&s, &run), 11, "the guard applying h saw the new level");
    }

    #[test]
    fn an_assignment_cut_short_by_an_interrupt_runs_again() {
        // `stop()` raises the interrupt once, as Ctrl-C would, so the next assignment traps
        // when it calls `f`; the step after that must run it in full.
        let limits = Limits::default();
        let flag = limits.interrupt.clone();
        let out: crate::natives::std_lib::Output = Rc::new(RefCell::new(Box::new(std::io::sink())));
        let mut s = Session::new(&SessionOptions::default(), out, limits);
        let mut host = NativeModule::new();
        let raised = Rc::new(Cell::new(false));
        host.add("stop", 0, move |_| {
            if !raised.replace(true) {
                flag.store(true, std::sync::atomic::Ordering::Relaxed);
            }
            Ok(Value::Unit)
        });
        s.registry_mut().insert("host", host);
        let program = r#"
external unit stop() "host" "stop";
fun f x . x + 41;
program main() := {
    seen := 0;
    true : { stop() };
    true : { seen := f 1 };
};
"#;
        s.load_source("interrupted.ccl", program).unwrap_or_else(|_| panic!("the program loads"));
        let mut run = s.start("main", SchedulerKind::Ordered).unwrap_or_else(|_| panic!("main starts"));
        assert!(run.step(&mut s.machine, &mut |_| {}).is_err(), "the first step is interrupted");
        s.machine.limits.interrupt.store(false, std::sync::atomic::Ordering::Relaxed);
        run.step(&mut s.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
        assert_eq!(seen(&s, &run), 42);
    }

    fn seen(s: &Session, run: &crate::sched::Run) -> i64 {
        let cell = run.program.vars.iter().find(|v| &*v.name == "seen").map(|v| v.cell).expect("seen");
        match s.machine.cells[cell as usize].val {
            Value::Int(i) => i,
            _ => panic!("seen is an int"),
        }
    }

    /// A session whose `host` module has a clock (`now`, behind signal 1) and a counter of
    /// the calls of `poke` (an impure native).
    fn clock_session(program: &str, clock: Rc<Cell<i64>>) -> Session {
        let out: crate::natives::std_lib::Output = Rc::new(RefCell::new(Box::new(std::io::sink())));
        let mut s = Session::new(&SessionOptions::default(), out, Limits::default());
        let mut m = NativeModule::new();
        m.add("now", 0, move |_| Ok(Value::Int(clock.get())));
        m.add("poke", 0, move |_| Ok(Value::Int(1)));
        m.mark_clock("now", 1);
        s.registry_mut().insert("host", m);
        s.load_source("clock.ccl", program).unwrap_or_else(|_| panic!("the program loads"));
        s
    }

    /// `main` of `program` started in a [`clock_session`], with the clock to set.
    fn clocked(program: &str) -> (Rc<Cell<i64>>, Session, crate::sched::Run) {
        let clock = Rc::new(Cell::new(0));
        let mut s = clock_session(program, clock.clone());
        let run = s.start("main", SchedulerKind::Ordered).unwrap_or_else(|_| panic!("main starts"));
        (clock, s, run)
    }

    /// One step of the reference run at tick `t`: the clock set, what reads it dirtied.
    fn reference_step(clock: &Cell<i64>, s: &mut Session, run: &mut crate::sched::Run, t: i64) {
        clock.set(t);
        s.machine.touch_signal(1);
        run.step(&mut s.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
    }

    /// Every cell's value, printed.
    fn cells(s: &Session) -> Vec<String> {
        s.machine.cells.iter().map(|c| format!("{:?} {:?}", c.val, c.prev)).collect()
    }

    /// Guards of every form the clock analysis knows ([`crate::compile::due`]), and some it
    /// does not, writing cells the others read.
    const CLOCK_GUARDS: &str = r#"
external int now() "host" "now";
external int poke() "host" "poke";
program main() := {
    last := 0;
    n := 0;
    m := 0;
    waiting := false;
    k := 3;
    pending := false;
    now() >= last + 17 : { last := now(), n := n + 1, waiting := n % 3 = 0 };
    now() % 7 = k : { m := m + 1 };
    waiting & now() > last + 5 : { waiting := false, pending := true };
    pending & now() % 11 = 0 : { pending := false };
    n = 4 & (now() - last) % 4 = 1 & poke() > 0 : { k := 5 };
    now() < 30 : { m := m };
    m > 100 | 30 - now() > 0 : { k := k };
    n > 1000 & now() * 2 > 5 : { n := 0 };
};
"#;

    #[test]
    fn a_run_left_out_while_idle_ends_as_the_run_stepped_in_every_tick() {
        // Guards of every form the analysis knows, and some it does not: the run stepped
        // only when `idle_until` says it may do something holds the same cells after every
        // tick as the run stepped in every tick.
        let program = CLOCK_GUARDS;
        let (ca, mut a, mut ra) = clocked(program);
        let (cb, mut b, mut rb) = clocked(program);
        let mut asleep = 0i64;
        let mut left_out = 0;
        for t in 0..400 {
            reference_step(&ca, &mut a, &mut ra, t);
            cb.set(t);
            if t >= asleep {
                b.machine.touch_signal(1);
                rb.step(&mut b.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
                asleep = rb.idle_until(&mut b.machine, t + 1, 1).unwrap_or(t + 1);
                assert!(asleep > t);
            } else {
                left_out += 1;
            }
            assert_eq!(cells(&a), cells(&b), "after tick {t}");
        }
        assert!(left_out > 200, "most ticks are left out ({left_out})");
    }

    #[test]
    fn guards_known_false_stay_clean_as_the_clock_moves_and_change_nothing() {
        // Stepped in every tick, as a tile that its messages wake is: with the analysis after
        // each step (which marks the guards it finds false until some tick QUIET, and the
        // clock then leaves them clean) the run holds the same cells after every tick as the
        // run without.
        let (ca, mut a, mut ra) = clocked(CLOCK_GUARDS);
        let (cb, mut b, mut rb) = clocked(CLOCK_GUARDS);
        let mut kept_clean = 0;
        for t in 0..400 {
            reference_step(&ca, &mut a, &mut ra, t);
            cb.set(t);
            let quiet = |m: &crate::machine::Machine| {
                m.deps.state.iter().filter(|s| **s & (super::QUIET | super::DIRTY) == super::QUIET).count()
            };
            let before = quiet(&b.machine);
            b.machine.touch_clock(1, t);
            kept_clean += quiet(&b.machine).min(before);
            rb.step(&mut b.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
            let _ = rb.idle_until(&mut b.machine, t + 1, 1);
            assert_eq!(cells(&a), cells(&b), "after tick {t}");
        }
        assert!(kept_clean > 100, "the clock left guards clean ({kept_clean})");
    }

    #[test]
    fn a_guard_reading_a_signal_waits_for_the_host_and_sees_natives_that_touch_it() {
        let level = Rc::new(Cell::new(0));
        let mut s = session(level.clone());
        let mut run = s.start("main", SchedulerKind::Ordered).unwrap_or_else(|_| panic!("main starts"));
        run.step(&mut s.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
        assert_eq!(seen(&s, &run), 0);
        // The level moves but the host does not say so: the cached guard keeps its value.
        level.set(5);
        run.step(&mut s.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
        assert_eq!(seen(&s, &run), 0, "a quiet signal keeps the guard cached");
        // The host raises the signal: the guard looks again and fires; then `bump` (which
        // touches the signal) runs in the same step, so the next step sees the new level.
        s.machine.touch_signal(0);
        run.step(&mut s.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
        assert_eq!(seen(&s, &run), 6);
        run.step(&mut s.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
        assert_eq!(seen(&s, &run), 15, "bump touched the signal itself");
        // With the cache off the quiet change is seen at once.
        level.set(40);
        run.set_guard_cache(false);
        run.step(&mut s.machine, &mut |_| {}).unwrap_or_else(|_| panic!("step"));
        assert_eq!(seen(&s, &run), 40);
    }

    #[test]
    fn an_unobserved_step_passes_over_settled_commands_and_ends_as_an_observed_one() {
        // Guards cached true whose bodies would skip every assignment (`true : { a := c }`),
        // beside ones that run, a body that always runs, and a signal that moves: the run
        // stepped without observers holds the same cells after every step, and at the end
        // has counted the same hits and checks, so the cache switches alike.
        let program = r#"
external int now() "host" "now";
external int poke() "host" "poke";
program main() := {
    c := 1;
    a := 0;
    b := 0;
    n := 0;
    true : { a := c, b := c * 2 };
    true : { a := c };
    now() % 5 = 0 : { c := c + 1 };
    n < 3 : { n := n + poke() };
    c > 3 : { b := b };
};
"#;
        let (ca, mut a, mut ra) = clocked(program);
        let (cb, mut b, mut rb) = clocked(program);
        for t in 0..2000 {
            reference_step(&ca, &mut a, &mut ra, t);
            cb.set(t);
            b.machine.touch_signal(1);
            rb.step_unobserved(&mut b.machine).unwrap_or_else(|_| panic!("step"));
            assert_eq!(cells(&a), cells(&b), "after step {t}");
        }
        let (ma, mb) = (&ra.memos, &rb.memos);
        assert_eq!((ma.active, ma.window, ma.checks, ma.hits), (mb.active, mb.window, mb.checks, mb.hits));
    }
}
