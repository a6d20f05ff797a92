//! When a run's next step can first do anything while only the clock moves
//! ([`crate::sched::Run::idle_until`]): the cache's states and the clock analysis
//! ([`crate::compile::due`]) together, and the marks ([`QUIET`]) that keep the guards found
//! false clean while the clock is before their tick.

use super::{ALWAYS, Memos};
use crate::machine::{DIRTY, Machine, QUIET, VALUE};
use crate::program::Instantiated;

impl Memos {
    /// When the next step can first do anything, if nothing but the clock (host signal
    /// `clock`) changes until then: `Ok(u)` when the steps at ticks `next..u` would find
    /// every guard they evaluate false and every command they reach cached (`i64::MAX`:
    /// never), `Err(Some(i))` when guarded command `i` may do something in the step at
    /// `next`, `Err(None)` when the cache cannot tell. See [`crate::sched::Run::idle_until`].
    pub(crate) fn idle_until(
        &self,
        program: &Instantiated,
        m: &mut Machine,
        next: i64,
        clock: u8,
    ) -> Result<i64, Option<usize>> {
        if !self.enabled || !self.active || m.deps.owner != self.owner {
            return Err(None);
        }
        // The clock moves before the next step: what reads it runs again (but the guards
        // known false then).
        m.deps.touch_clock(clock, next);
        let r = self.quiet_until(program, m, next);
        m.scope = 0;
        r.map_err(Some)
    }

    fn quiet_until(&self, program: &Instantiated, m: &mut Machine, next: i64) -> Result<i64, usize> {
        let mut until = i64::MAX;
        let n = program.commands.len();
        let mut i = 0;
        // The first clock guard at `i` or after (`i` only grows).
        let mut k = 0;
        while i < n {
            // The commands up to the next clock guard whose guards are clean and false need
            // no look (a tile program is mostly those): passed over eight at a time.
            while self.clock_guards.get(k).is_some_and(|&c| (c as usize) < i) {
                k += 1;
            }
            let end = self.clock_guards.get(k).map_or(n, |&c| (c as usize).min(n));
            i += super::quiet_run(&m.deps.state, i, end);
            let Some(gc) = program.commands.get(i) else { break };
            let at = i;
            let s = m.deps.state.get(at).copied().unwrap_or(DIRTY);
            i += 1;
            let due = match &gc.due {
                Some(due) => due,
                // A guard the step evaluates (an input changed, or it read something the
                // cache cannot see) may do anything; a true one fires, and its body must do
                // nothing.
                None if s & DIRTY != 0 => return Err(at),
                None => {
                    if s & VALUE != 0 && !self.body_cached(at, m) {
                        return Err(at);
                    }
                    continue;
                }
            };
            // A guard that reads the clock: its value depends on the tick alone while nothing
            // else changes, and the analysis says until when it stays false. (Evaluated with
            // the cells as the next step finds them, whatever made it dirty.) Found so before
            // and clean since: known.
            if s & (DIRTY | QUIET | VALUE) == QUIET
                && let Some(&q) = m.deps.quiet.get(at)
                && q > next
            {
                until = until.min(q);
                continue;
            }
            m.scope = gc.instance as u32 + 1;
            m.fp = 0;
            let depth = m.stack.len();
            let n = due.next(m, next);
            m.stack.truncate(depth);
            if s & VALUE != 0 {
                // True last time: harmless only if its body does nothing and it cannot fail.
                if !n.exact || !self.body_cached(at, m) {
                    return Err(at);
                }
            } else {
                let first = n.first.unwrap_or(i64::MAX);
                until = until.min(first);
                if until <= next {
                    return Err(at);
                }
                // False at every tick before `first` with the cells as they are: clean, and
                // left so when the clock moves to such a tick (a write it reads dirties it, and
                // running it clears the mark).
                if m.deps.quiet.len() <= at {
                    m.deps.quiet.resize(at + 1, 0);
                }
                if let (Some(st), Some(q)) = (m.deps.state.get_mut(at), m.deps.quiet.get_mut(at)) {
                    *st = (*st & !DIRTY) | QUIET;
                    *q = first;
                }
            }
        }
        Ok(until)
    }

    /// Every command of guarded command `i`'s body is a cached assignment whose inputs did
    /// not change: running the body would do nothing.
    fn body_cached(&self, i: usize, m: &Machine) -> bool {
        let (from, to) = (self.body_start[i] as usize, self.body_start[i + 1] as usize);
        self.body[from..to]
            .iter()
            .all(|&id| id != ALWAYS && m.deps.state.get(id as usize).is_some_and(|s| s & DIRTY == 0))
    }
}
