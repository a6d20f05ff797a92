//! Real time for hardware in the loop: with real hardware attached, simulated time must pass
//! as fast as the wall clock, or the hardware sees 167 s of motion in 2 s.
//!
//! A [`Pacer`] holds the end of tick `k` to `start + (k + 1) * 10 ms` on a monotonic clock: after
//! a tick's work it sleeps until then. A tick whose work ends after its deadline (by more than
//! [`LATE_SLACK`]) is late: it is counted, with the worst lateness, and reported in the run's
//! summary. Late ticks are never skipped: every tick runs, the following ones start at once
//! until the schedule is caught up, and simulated time stays equal to the wall clock on average.
//!
//! Tiles are held to the same deadline: a tile whose step of tick `k` ends after tick `k`'s
//! deadline (a tile process whose `Stepped` reply comes late, a hardware tile's program that
//! took too long) is late for its tick; [`Pacer::tile_stepped`] counts it per tile.

use std::collections::BTreeMap;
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
    /// Late steps by tile id: (row, column, steps late, the first tick late).
    late_tiles: BTreeMap<u16, (i32, i32, u64, u64)>,
}

/// A tile that was late for some of its ticks.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct LateTile {
    /// Tile id.
    pub tile: u16,
    /// Row.
    pub row: i32,
    /// Column.
    pub col: i32,
    /// Steps that ended after their tick's deadline.
    pub late_steps: u64,
    /// The first tick it was late for.
    pub first_tick: u64,
}

/// What pacing measured, for the summary.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct PacingReport {
    /// Ticks run against the wall clock.
    pub ticks: u64,
    /// Ticks whose work ended after their deadline.
    pub late_ticks: u64,
    /// The worst lateness, microseconds.
    pub max_late_us: u64,
    /// Tiles whose step ended after its tick's deadline, in id order (absent when none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub late_tiles: Vec<LateTile>,
}

impl Pacer {
    /// A pacer whose first tick (tick 0) starts now, with the simulator's 10 ms ticks.
    pub fn real_time() -> Pacer {
        Pacer::with_tick(Duration::from_micros(TICK_US))
    }

    /// A pacer with another tick length (tests).
    pub fn with_tick(tick: Duration) -> Pacer {
        Pacer { start: Instant::now(), tick, late: 0, worst: Duration::ZERO, paced: 0, late_tiles: BTreeMap::new() }
    }

    /// When tick `tick` must be done.
    fn deadline(&self, tick: u64) -> Instant {
        let n = u32::try_from(tick.saturating_add(1)).unwrap_or(u32::MAX);
        self.start.checked_add(self.tick.saturating_mul(n)).unwrap_or_else(Instant::now)
    }

    /// Called when tile `id` at (`row`, `col`) finished its step of tick `tick`: counts it
    /// late if its tick's deadline has passed (by more than [`LATE_SLACK`]).
    pub fn tile_stepped(&mut self, id: u16, (row, col): (i32, i32), tick: u64) {
        if Instant::now() > self.deadline(tick) + LATE_SLACK {
            let e = self.late_tiles.entry(id).or_insert((row, col, 0, tick));
            e.2 += 1;
        }
    }

    /// Called when tick `tick` is done: sleeps until its deadline, or counts it late.
    pub fn end_of_tick(&mut self, tick: u64) {
        let deadline = self.deadline(tick);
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
            late_tiles: self
                .late_tiles
                .iter()
                .map(|(&tile, &(row, col, late_steps, first_tick))| LateTile { tile, row, col, late_steps, first_tick })
                .collect(),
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

    #[test]
    fn a_tile_that_ends_its_step_after_the_deadline_is_counted_late() {
        let mut p = Pacer::with_tick(Duration::from_millis(20));
        p.tile_stepped(3, (0, 3), 0);
        assert!(p.report().late_tiles.is_empty(), "on time");
        std::thread::sleep(Duration::from_millis(30));
        p.tile_stepped(4, (1, 0), 0);
        p.tile_stepped(4, (1, 0), 0);
        p.tile_stepped(3, (0, 3), 5);
        let late = p.report().late_tiles;
        assert_eq!(late, vec![LateTile { tile: 4, row: 1, col: 0, late_steps: 2, first_tick: 0 }]);
    }
}
