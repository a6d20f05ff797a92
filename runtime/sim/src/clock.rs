//! Real time for hardware in the loop: with real hardware attached, simulated time must pass
//! as fast as the wall clock, or the hardware sees 167 s of motion in 2 s.
//!
//! A [`Pacer`] holds the end of tick `k` to `start + (k + 1) * 10 ms` on a monotonic clock: after
//! a tick's work it sleeps until then. A tick whose work ends after its deadline (by more than
//! [`LATE_SLACK`]) is late: it is counted, with the worst lateness, and reported in the run's
//! summary. Late ticks are never skipped: every tick runs, the following ones start at once
//! until the schedule is caught up, and simulated time stays equal to the wall clock on average.

use std::time::{Duration, Instant};

use crate::config::TICK_US;

/// Lateness below this is scheduling noise, not a late tick (a tenth of a tick).
pub const LATE_SLACK: Duration = Duration::from_micros(TICK_US / 10);

/// Holds simulated ticks to the wall clock.
#[derive(Debug)]
pub struct Pacer {
    start: Instant,
    tick: Duration,
    late: u64,
    worst: Duration,
    paced: u64,
}

/// What pacing measured, for the summary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct PacingReport {
    /// Ticks run against the wall clock.
    pub ticks: u64,
    /// Ticks whose work ended after their deadline.
    pub late_ticks: u64,
    /// The worst lateness, microseconds.
    pub max_late_us: u64,
}

impl Pacer {
    /// A pacer whose first tick (tick 0) starts now, with the simulator's 10 ms ticks.
    pub fn real_time() -> Pacer {
        Pacer::with_tick(Duration::from_micros(TICK_US))
    }

    /// A pacer with another tick length (tests).
    pub fn with_tick(tick: Duration) -> Pacer {
        Pacer { start: Instant::now(), tick, late: 0, worst: Duration::ZERO, paced: 0 }
    }

    /// Called when tick `tick` is done: sleeps until its deadline, or counts it late.
    pub fn end_of_tick(&mut self, tick: u64) {
        let n = u32::try_from(tick.saturating_add(1)).unwrap_or(u32::MAX);
        let deadline = self.start.checked_add(self.tick.saturating_mul(n)).unwrap_or_else(Instant::now);
        self.paced += 1;
        let now = Instant::now();
        if now < deadline {
            std::thread::sleep(deadline - now);
            return;
        }
        let late = now - deadline;
        if late > LATE_SLACK {
            self.late += 1;
            self.worst = self.worst.max(late);
        }
    }

    /// What was measured so far.
    pub fn report(&self) -> PacingReport {
        PacingReport {
            ticks: self.paced,
            late_ticks: self.late,
            max_late_us: u64::try_from(self.worst.as_micros()).unwrap_or(u64::MAX),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_take_wall_clock_time() {
        let mut p = Pacer::with_tick(Duration::from_millis(5));
        let t0 = Instant::now();
        for k in 0..20 {
            p.end_of_tick(k);
        }
        let took = t0.elapsed();
        assert!(took >= Duration::from_millis(95), "20 ticks of 5 ms took {took:?}");
        assert_eq!(p.report().ticks, 20);
    }

    #[test]
    fn a_late_tick_is_counted_and_the_next_ones_catch_up() {
        let mut p = Pacer::with_tick(Duration::from_millis(5));
        p.end_of_tick(0);
        // Tick 1's work takes 30 ms: late by about 25 ms.
        std::thread::sleep(Duration::from_millis(30));
        p.end_of_tick(1);
        let r = p.report();
        assert_eq!(r.late_ticks, 1);
        assert!(r.max_late_us >= 20_000, "{r:?}");
        // Ticks 2..5 were due by now too: they run without sleeping, and count as late only
        // if they end past their own deadlines; tick 8 waits again.
        let t = Instant::now();
        for k in 2..=8 {
            p.end_of_tick(k);
        }
        assert!(t.elapsed() < Duration::from_millis(30), "caught up without sleeping every tick");
        assert_eq!(p.report().ticks, 9);
    }
}
