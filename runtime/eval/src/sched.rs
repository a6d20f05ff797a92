//! Running an instantiated program: initializers, then steps under a scheduler.
//!
//! The standard scheduler (section 5.1): one step visits every guarded command in order; each
//! guard is evaluated in the current state and, when true, its body runs at once, so later guards
//! see the updates. The random-epoch scheduler runs exactly one guarded command per step, chosen
//! uniformly (seeded) among those not yet run in the current epoch.

use crate::compile::run_unit;
use crate::jit::JitStep;
use crate::machine::{Machine, R, Trap, TrapKind};
use crate::memo::Memos;
use crate::program::Instantiated;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg32;

/// A cheap time stamp for profiling: the CPU's cycle counter where there is one.
#[inline]
fn cycles() -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: `rdtsc` has no preconditions; it only reads the time-stamp counter.
        unsafe { std::arch::x86_64::_rdtsc() }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        use std::time::{SystemTime, UNIX_EPOCH};
        SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
    }
}

/// Which scheduler runs the steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SchedulerKind {
    /// Every guarded command once per step, in textual order.
    #[default]
    Ordered,
    /// One guarded command per step, uniformly among those not yet run this epoch.
    RandomEpoch {
        /// Seed of the choice.
        seed: u64,
    },
}

enum Sched {
    Ordered,
    Random { rng: Pcg32, remaining: Vec<usize> },
}

/// What one guarded command cost over a run (`ccl sim --profile`).
#[derive(Clone, Copy, Debug, Default)]
pub struct GuardProfile {
    /// Steps that reached it.
    pub visits: u64,
    /// Of those, the steps that evaluated the guard (the others reused its cached value).
    pub evals: u64,
    /// Steps in which it fired.
    pub fired: u64,
    /// CPU cycles spent on it, body included.
    pub cycles: u64,
    /// Steps after which it kept its tile awake: it may do something in the next step (see
    /// [`Run::idle_until`]).
    pub kept_awake: u64,
}

/// A program that has been started.
pub struct Run {
    /// The compiled program.
    pub program: Instantiated,
    /// Steps completed.
    pub steps: u64,
    sched: Sched,
    max_frame: usize,
    /// Per guarded command, what it cost (when profiling).
    pub profile: Option<Vec<GuardProfile>>,
    pub(crate) memos: Memos,
    jit: Jit,
}

/// The machine code of the plain loop ([`crate::jit`]).
enum Jit {
    Off,
    /// Not compiled yet: plain steps to run before it is.
    Untried(u64),
    Unavailable,
    Ready(Box<JitStep>),
}

impl Jit {
    /// Waiting for the first plain steps of `program`: a few, more for a bigger program
    /// (compiling costs about as much as a quarter of a plain step per guard and command: a
    /// short run is not worth it).
    fn untried(program: &Instantiated) -> Jit {
        let size = program.commands.iter().map(|gc| 1 + gc.body.len() as u64).sum::<u64>();
        Jit::Untried(16 + size / 4)
    }

    /// The code for a plain step on `m`, compiled once the plain loop has run its first steps.
    fn ready(&mut self, program: &Instantiated, m: &mut Machine) -> Option<&JitStep> {
        if let Jit::Untried(left) = self {
            if *left > 1 {
                *left -= 1;
                return None;
            }
            // (What the code generator keeps is not the program's: it does not count against
            // the memory budget, so a run under `--max-memory` does what it does without.)
            *self = match m.unmetered(|m| JitStep::compile(program, m)) {
                Some(code) => Jit::Ready(Box::new(code)),
                None => Jit::Unavailable,
            };
        }
        match self {
            Jit::Ready(code) if code.fits(m) => Some(code),
            _ => None,
        }
    }
}

impl Run {
    /// Runs the initializers (textual order, left part of `+` first) and returns the run.
    pub fn start(program: Instantiated, kind: SchedulerKind, m: &mut Machine) -> R<Run> {
        m.shadows = std::iter::once(Vec::new()).chain(program.shadows.iter().cloned()).collect();
        let mut inited = vec![false; m.cells.len()];
        for v in &program.vars {
            if v.is_param {
                inited[v.cell as usize] = true;
            }
        }
        for init in &program.inits {
            for (cell, name, span) in &init.reads {
                if !inited.get(*cell as usize).copied().unwrap_or(true) {
                    return Err(Trap::error_hint(
                        *span,
                        format!("'{name}' is read before it is initialised"),
                        "initializers run in textual order, the left part of + first",
                    ));
                }
            }
            m.scope = init.instance as u32 + 1;
            let r = m.metered(|m| run_unit(m, init.code.frame, |m| (init.code.code)(m)));
            m.scope = 0;
            r?;
            if let Some(c) = init.defines {
                if let Some(slot) = inited.get_mut(c as usize) {
                    *slot = true;
                }
                // The first assignment to a cell sets its memory too: 'x = x.
                let cell = &mut m.cells[c as usize];
                cell.prev = cell.val.clone();
            }
        }
        let sched = match kind {
            SchedulerKind::Ordered => Sched::Ordered,
            SchedulerKind::RandomEpoch { seed } => {
                Sched::Random { rng: Pcg32::seed_from_u64(seed), remaining: Vec::new() }
            }
        };
        let max_frame = program
            .commands
            .iter()
            .flat_map(|g| std::iter::once(g.guard.frame).chain(g.body.iter().map(|c| c.frame)))
            .max()
            .unwrap_or(0);
        let memos = Memos::new(&program);
        let jit = if crate::jit::enabled_by_default() { Jit::untried(&program) } else { Jit::Off };
        Ok(Run { program, steps: 0, sched, max_frame, profile: None, memos, jit })
    }

    /// Performs one step. `fired` is called with the index of each guarded command that fires.
    pub fn step(&mut self, m: &mut Machine, fired: &mut dyn FnMut(usize)) -> R<()> {
        self.step_observed(m, fired, true)
    }

    /// Performs one step for a host that does not ask which commands fired (a simulated
    /// tile): a command whose guard is cached true and whose body would skip every assignment
    /// is passed over as a whole, as one cached false is, instead of "firing" to do nothing.
    /// The step does what [`Run::step`] does.
    pub fn step_unobserved(&mut self, m: &mut Machine) -> R<()> {
        self.step_observed(m, &mut |_| {}, false)
    }

    fn step_observed(&mut self, m: &mut Machine, fired: &mut dyn FnMut(usize), observed: bool) -> R<()> {
        if m.interrupted() {
            return Err(Trap(Box::new(TrapKind::Interrupt)));
        }
        m.begin_step();
        let r = self.step_inner(m, fired, observed);
        m.end_step();
        m.scope = 0;
        r.map_err(|t| match self.program.commands.get(m.command as usize) {
            Some(gc) if t.is_budget() => t.in_guard(gc.guard_span),
            _ => t,
        })
    }

    fn step_inner(&mut self, m: &mut Machine, fired: &mut dyn FnMut(usize), observed: bool) -> R<()> {
        // Units run one at a time with their frame at the bottom of the stack, which is sized
        // for the largest of them when the run starts.
        if m.stack.len() < self.max_frame {
            m.stack.resize(self.max_frame, crate::value::Value::Unit);
        }
        m.fp = 0;
        self.memos.claim(m);
        match &mut self.sched {
            Sched::Ordered if self.profile.is_some() => {
                let prof = self.profile.as_mut().expect("checked");
                prof.resize(self.program.commands.len(), GuardProfile::default());
                for (i, gc) in self.program.commands.iter().enumerate() {
                    m.scope = gc.instance as u32 + 1;
                    m.command = i as u32;
                    let t0 = cycles();
                    let clock = m.clock;
                    let fire = self.memos.guard(i, gc, m)?;
                    let evaluated = m.clock != clock;
                    if fire {
                        fired(i);
                        self.memos.body(i, gc, m)?;
                    }
                    let p = &mut prof[i];
                    p.visits += 1;
                    p.evals += u64::from(evaluated);
                    p.fired += u64::from(fire);
                    p.cycles += cycles().wrapping_sub(t0);
                }
            }
            // (The cache switched itself off: the plain loop, with nothing to account for; as
            // machine code where it compiles.)
            Sched::Ordered if !self.memos.active() => {
                if let Some(code) = self.jit.ready(&self.program, m) {
                    code.step(&self.program, m, fired, observed)?;
                } else {
                    for (i, gc) in self.program.commands.iter().enumerate() {
                        m.scope = gc.instance as u32 + 1;
                        m.command = i as u32;
                        if (gc.guard.code)(m)? {
                            fired(i);
                            for c in &gc.body {
                                (c.code)(m)?;
                            }
                        }
                    }
                }
            }
            Sched::Ordered => self.memos.ordered_step(&self.program, m, fired, observed)?,
            Sched::Random { rng, remaining } => {
                if remaining.is_empty() {
                    remaining.extend((0..self.program.commands.len()).rev());
                }
                if !remaining.is_empty() {
                    let k = rng.random_range(0..remaining.len());
                    let i = remaining.swap_remove(k);
                    let gc = &self.program.commands[i];
                    m.scope = gc.instance as u32 + 1;
                    m.command = i as u32;
                    if self.memos.guard(i, gc, m)? {
                        fired(i);
                        self.memos.body(i, gc, m)?;
                    }
                }
            }
        }
        self.memos.end_step(m);
        self.steps += 1;
        Ok(())
    }

    /// Runs `other`'s compiled guarded commands instead of this run's own, when the two
    /// programs were instantiated alike (same commands, cells, instances and shadows: the
    /// same source loaded the same way), and says whether it did. Compiled code reads
    /// everything tile-specific (cells, globals, natives) from the machine it runs on, so one
    /// copy serves every tile of a simulation: a hundred tiles then share one hot code tree
    /// instead of each keeping its own in the caches.
    pub fn share_code(&mut self, other: &Run) -> bool {
        let (a, b) = (&self.program, &other.program);
        let same_commands = a.commands.len() == b.commands.len()
            && a.commands.iter().zip(b.commands.iter()).all(|(x, y)| {
                x.span == y.span
                    && x.guard_span == y.guard_span
                    && x.instance == y.instance
                    && x.guard_reads == y.guard_reads
                    && x.body_reads == y.body_reads
                    && x.body.len() == y.body.len()
            });
        let same_layout = a.shadows == b.shadows
            && a.instances == b.instances
            && a.vars.len() == b.vars.len()
            && a.vars
                .iter()
                .zip(&b.vars)
                .all(|(x, y)| x.name == y.name && x.cell == y.cell && x.instance == y.instance);
        if same_commands && same_layout {
            self.program.commands = b.commands.clone();
        }
        same_commands && same_layout
    }

    /// After a step that ended normally: the first tick on which the next step can do
    /// anything, if nothing but the host's clock changes until then (no cell, global or other
    /// host signal: the host watches those), the clock being the native behind signal `clock`
    /// (see [`crate::natives::NativeDef::clock`]) and `next` the tick of the next step.
    /// `Some(u)`: the steps at ticks `next..u` would evaluate only guards that read the clock
    /// and are false there, and reach only commands the cache skips, so the host may leave
    /// them out, with the same results (`i64::MAX`: no such tick comes). `None`: the step at
    /// `next` may do something (always so without the guard cache or with the random
    /// scheduler). When profiling, the guarded command that may do something is counted
    /// ([`GuardProfile::kept_awake`]).
    pub fn idle_until(&mut self, m: &mut Machine, next: i64, clock: u8) -> Option<i64> {
        if !matches!(self.sched, Sched::Ordered) {
            return None;
        }
        match self.memos.idle_until(&self.program, m, next, clock) {
            Ok(u) => Some(u),
            Err(i) => {
                if let (Some(i), Some(p)) = (i, self.profile.as_mut())
                    && let Some(p) = p.get_mut(i)
                {
                    p.kept_awake += 1;
                }
                None
            }
        }
    }

    /// Gives back the spare capacity of the program's tables (see
    /// [`crate::session::Session::trim`]).
    pub fn trim(&mut self) {
        self.program.vars.shrink_to_fit();
    }

    /// Runs the plain loop as machine code where it compiles (the default, unless `CCL_JIT=0`)
    /// or always with the closures; both give the same results.
    pub fn set_jit(&mut self, on: bool) {
        self.jit = if on { Jit::untried(&self.program) } else { Jit::Off };
    }

    /// How many guards and assignments of the plain loop run as machine code (0 before the
    /// first plain step, or without the JIT).
    pub fn jit_units(&self) -> usize {
        match &self.jit {
            Jit::Ready(code) => code.units,
            _ => 0,
        }
    }

    /// Turns the cache of guards and assignments on (the default) or off: off, every guard
    /// and command runs every step, with the same results, only slower.
    pub fn set_guard_cache(&mut self, on: bool) {
        self.memos.enabled = on;
    }

    /// Evaluates every guard in the current state (for the REPL's `:guards`).
    pub fn guard_values(&self, m: &mut Machine) -> Vec<Result<bool, Trap>> {
        let v = self
            .program
            .commands
            .iter()
            .map(|gc| {
                m.scope = gc.instance as u32 + 1;
                m.metered(|m| run_unit(m, gc.guard.frame, |m| (gc.guard.code)(m)))
            })
            .collect();
        m.scope = 0;
        v
    }
}
