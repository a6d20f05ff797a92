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

/// Ticks without progress (no placement, lift, pass, C*, confirmation or lift request) after
/// which a run ends as `stalled` or `deadlock` (`--stall-ticks`).
pub const DEFAULT_STALL_TICKS: u64 = 20_000;

/// A run whose arms keep passing but place nothing and lift nothing for this many stall
/// windows is spinning (resources going round) and ends as `stalled` too.
pub const LIVELOCK_WINDOWS: u64 = 5;

/// Which coordination rules the tile program follows (`--rules`; the program reads them with
/// the `rules()` binding).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Rules {
    /// Ours (the default): a tile is Floor Complete and C* once the tiles behind it in its
    /// column are; Emergency Passers are the tiles in front of the Repairer in its column.
    #[default]
    Column,
    /// The seed's: Floor Complete and C* only after every tile of higher priority (every
    /// column), and every tile of lower priority is an Emergency Passer during a repair.
    Seed,
}

impl Rules {
    /// The name the tile program sees.
    pub fn name(self) -> &'static str {
        match self {
            Rules::Column => "column",
            Rules::Seed => "seed",
        }
    }
}
