//! Running an instantiated program: initializers, then steps under a scheduler.
//!
//! The standard scheduler (section 5.1): one step visits every guarded command in order; each
//! guard is evaluated in the current state and, when true, its body runs at once, so later guards
//! see the updates. The random-epoch scheduler runs exactly one guarded command per step, chosen
//! uniformly (seeded) among those not yet run in the current epoch.

use crate::compile::run_unit;
use crate::machine::{Machine, R, Trap, TrapKind};
use crate::program::{GuardedCode, Instantiated};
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

/// What a step remembers of the last run of one guard or one assignment.
///
/// A guard is a function of the program cells it reads, the globals, and whatever impure
/// natives return. When its last evaluation called no impure native (and applied no lambda
/// made elsewhere that reads cells), no global was written since, and none of its cells was
/// changed since (each cell carries the clock of its last changing write), evaluating it
/// again would give the same value: the step reuses it instead. An assignment `x := e` under
/// the same conditions, its target included among the cells, would write what `x` holds and
/// has held (a write that changed anything moved the target's stamp): it is skipped. This is
/// what makes a tile program cheap when most of it waits for something that has not happened.
struct Memo {
    /// The cells the code may read, those of its scope's shadowed globals included.
    reads: Box<[u32]>,
    /// The last run may be reused (or skipped) if nothing changed.
    valid: bool,
    /// The machine's clock when it ran.
    at: u64,
    /// The globals' epoch then.
    epoch: u64,
}

impl Memo {
    fn new(reads: &[u32], shadows: Option<&Vec<(u32, u32)>>) -> Memo {
        let mut reads = reads.to_vec();
        // Lambdas applied in the code's scope read these cells for the globals.
        reads.extend(shadows.into_iter().flatten().map(|(_, c)| *c));
        reads.sort_unstable();
        reads.dedup();
        Memo { reads: reads.into(), valid: false, at: 0, epoch: 0 }
    }

    /// True when running the code again would give what it gave last time.
    #[inline]
    fn unchanged(&self, m: &Machine) -> bool {
        self.valid
            && self.epoch == m.globals_epoch
            && self.reads.iter().all(|&r| m.cells.get(r as usize).is_some_and(|c| c.stamp < self.at))
    }

    /// Runs the code, noting whether the run can be reused.
    #[inline]
    fn run<T>(&mut self, m: &mut Machine, enabled: bool, code: impl FnOnce(&mut Machine) -> R<T>) -> R<T> {
        m.clock += 1;
        let at = m.clock;
        m.volatile = false;
        let v = code(m)?;
        self.valid = enabled && !m.volatile;
        self.at = at;
        self.epoch = m.globals_epoch;
        Ok(v)
    }
}

/// The cached state of one guarded command: its guard's last value and its body's commands.
struct CommandCache {
    guard: Memo,
    value: bool,
    /// Per body command; `None` for the commands that always run.
    body: Box<[Option<Memo>]>,
}

impl CommandCache {
    /// The guard's value: reused when nothing it reads can have changed, evaluated otherwise.
    #[inline]
    fn guard(&mut self, gc: &GuardedCode, m: &mut Machine, enabled: bool) -> R<bool> {
        if self.guard.unchanged(m) {
            return Ok(self.value);
        }
        let v = self.guard.run(m, enabled, |m| (gc.guard.code)(m))?;
        self.value = v;
        Ok(v)
    }

    /// Runs the body, skipping the assignments that would change nothing.
    #[inline]
    fn body(&mut self, gc: &GuardedCode, m: &mut Machine, enabled: bool) -> R<()> {
        for (c, memo) in gc.body.iter().zip(self.body.iter_mut()) {
            match memo {
                Some(memo) if memo.unchanged(m) => {}
                Some(memo) => memo.run(m, enabled, |m| (c.code)(m))?,
                None => (c.code)(m)?,
            }
        }
        Ok(())
    }
}

/// A program that has been started.
pub struct Run {
    /// The compiled program.
    pub program: Instantiated,
    /// Steps completed.
    pub steps: u64,
    sched: Sched,
    max_frame: usize,
    /// Per guarded command: evaluations, firings and CPU cycles spent (when profiling).
    pub profile: Option<Vec<(u64, u64, u64)>>,
    /// Guards and assignments whose inputs did not change are not run again (on by default;
    /// off only to measure what the cache saves).
    pub guard_cache: bool,
    cache: Vec<CommandCache>,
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
            let r = run_unit(m, init.code.frame, |m| (init.code.code)(m));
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
        let cache = program
            .commands
            .iter()
            .map(|gc| {
                let shadows = program.shadows.get(gc.instance);
                CommandCache {
                    guard: Memo::new(&gc.guard_reads, shadows),
                    value: false,
                    body: gc.body_reads.iter().map(|r| r.as_ref().map(|r| Memo::new(r, shadows))).collect(),
                }
            })
            .collect();
        Ok(Run { program, steps: 0, sched, max_frame, profile: None, guard_cache: true, cache })
    }

    /// Performs one step. `fired` is called with the index of each guarded command that fires.
    pub fn step(&mut self, m: &mut Machine, fired: &mut dyn FnMut(usize)) -> R<()> {
        if m.interrupted() {
            return Err(Trap(Box::new(TrapKind::Interrupt)));
        }
        let r = self.step_inner(m, fired);
        m.scope = 0;
        r
    }

    fn step_inner(&mut self, m: &mut Machine, fired: &mut dyn FnMut(usize)) -> R<()> {
        // Units run one at a time with their frame at the bottom of the stack, which is sized
        // for the largest of them when the run starts.
        if m.stack.len() < self.max_frame {
            m.stack.resize(self.max_frame, crate::value::Value::Unit);
        }
        m.fp = 0;
        match &mut self.sched {
            Sched::Ordered if self.profile.is_some() => {
                let prof = self.profile.as_mut().expect("checked");
                prof.resize(self.program.commands.len(), (0, 0, 0));
                for (i, gc) in self.program.commands.iter().enumerate() {
                    m.scope = gc.instance as u32 + 1;
                    let t0 = cycles();
                    let cache = &mut self.cache[i];
                    let fire = cache.guard(gc, m, self.guard_cache)?;
                    if fire {
                        fired(i);
                        cache.body(gc, m, self.guard_cache)?;
                    }
                    let p = &mut prof[i];
                    p.0 += 1;
                    p.1 += u64::from(fire);
                    p.2 += cycles().wrapping_sub(t0);
                }
            }
            Sched::Ordered => {
                for (i, gc) in self.program.commands.iter().enumerate() {
                    m.scope = gc.instance as u32 + 1;
                    let cache = &mut self.cache[i];
                    if cache.guard(gc, m, self.guard_cache)? {
                        fired(i);
                        cache.body(gc, m, self.guard_cache)?;
                    }
                }
            }
            Sched::Random { rng, remaining } => {
                if remaining.is_empty() {
                    remaining.extend((0..self.program.commands.len()).rev());
                }
                if !remaining.is_empty() {
                    let k = rng.random_range(0..remaining.len());
                    let i = remaining.swap_remove(k);
                    let gc = &self.program.commands[i];
                    m.scope = gc.instance as u32 + 1;
                    let cache = &mut self.cache[i];
                    if cache.guard(gc, m, self.guard_cache)? {
                        fired(i);
                        cache.body(gc, m, self.guard_cache)?;
                    }
                }
            }
        }
        self.steps += 1;
        Ok(())
    }

    /// Evaluates every guard in the current state (for the REPL's `:guards`).
    pub fn guard_values(&self, m: &mut Machine) -> Vec<Result<bool, Trap>> {
        let v = self
            .program
            .commands
            .iter()
            .map(|gc| {
                m.scope = gc.instance as u32 + 1;
                run_unit(m, gc.guard.frame, |m| (gc.guard.code)(m))
            })
            .collect();
        m.scope = 0;
        v
    }
}
