//! Simulation constants in one place (testbed.md section 4 assumptions).

/// Simulated time per tick, microseconds (10 ms).
pub const TICK_US: u64 = 10_000;

/// Durations of physical actions, in ticks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Durations {
    /// Taking a resource from a feeder.
    pub take: u64,
    /// An arm-to-arm pass.
    pub pass: u64,
    /// Placing into a cradle.
    pub place: u64,
    /// Lifting a floor.
    pub lift: u64,
}

impl Default for Durations {
    fn default() -> Self {
        Durations { take: 100, pass: 150, place: 120, lift: 500 }
    }
}

/// Bitrate of every bus (the arm buses and the backbone).
pub const BITRATE: u32 = 1_000_000;

/// How often the virtual CKBot modules of a tile are serviced, in ticks.
pub const MODULE_SERVICE_TICKS: u64 = 5;

/// Default tick limit of a run.
pub const DEFAULT_MAX_TICKS: u64 = 3_000_000;
