//! A tile of a simulation: its runtime in this process (`ccl sim`), or in a tile process of its
//! own that the world drives over the network (`ccl world`, `ccl tile`). The engine steps both
//! alike, in tile-id order.

use crate::remote::world::RemoteTile;
use crate::tile::TileRuntime;

/// Where a tile's program runs.
pub enum Tile {
    /// In this process.
    Local(Box<TileRuntime>),
    /// In a tile process (the world runs the bindings it calls).
    Remote(Box<RemoteTile>),
    /// On another computer, out of sight: a hardware tile process (`ccl tile --backbone URI`)
    /// models the whole testbed but runs only its own tile; the others reach it only as frames
    /// on the real backbone. Never steps, never stops.
    Elsewhere,
    /// Stepped by another thread of this process (`--threads`, see `engine::lanes`): what the
    /// engine's thread knows of it.
    Threaded {
        /// The rendered error it stopped on.
        stopped: Option<String>,
        /// Its program called `exit()`.
        exited: bool,
    },
}

/// The tile a tile restarted in `slot` runs the compiled code of: the first other one that
/// runs here and has not stopped.
pub fn code_lender(tiles: &[Tile], slot: usize) -> Option<&Tile> {
    tiles.iter().enumerate().find(|(i, t)| *i != slot && t.stopped().is_none() && t.local().is_some()).map(|(_, t)| t)
}

impl Tile {
    /// The rendered error the tile stopped on, if it did.
    pub fn stopped(&self) -> Option<&str> {
        match self {
            Tile::Local(t) => t.stopped.as_deref(),
            Tile::Remote(t) => t.stopped.as_deref(),
            Tile::Threaded { stopped, .. } => stopped.as_deref(),
            Tile::Elsewhere => None,
        }
    }

    /// The tile's program called `exit()`.
    pub fn exited(&self) -> bool {
        match self {
            Tile::Local(t) => t.exited,
            Tile::Remote(t) => t.exited,
            Tile::Threaded { exited, .. } => *exited,
            Tile::Elsewhere => false,
        }
    }

    /// Stops the tile with `message` (its program cannot go on).
    pub fn stop(&mut self, message: String) {
        match self {
            Tile::Local(t) => t.stopped = Some(message),
            Tile::Remote(t) => t.stopped = Some(message),
            Tile::Threaded { stopped, .. } => *stopped = Some(message),
            Tile::Elsewhere => {}
        }
    }

    /// One step of the tile's program at `tick` after raising the signals in `touch`; `Err`
    /// with the rendered diagnostic when it stopped on an error in this step.
    pub fn step(&mut self, touch: &[u8], tick: u64, color: bool) -> Result<(), String> {
        match self {
            Tile::Local(t) => t.step(touch, tick, color),
            Tile::Remote(t) => t.step(touch),
            Tile::Elsewhere | Tile::Threaded { .. } => Ok(()),
        }
    }

    /// After a step at tick `next - 1`: the first tick at which the next step can do
    /// anything while its signals stay (see [`TileRuntime::idle_until`]); `next` for a tile
    /// in a process of its own, which is stepped in every tick.
    pub fn idle_until(&mut self, next: u64) -> u64 {
        match self {
            Tile::Local(t) => t.idle_until(next),
            Tile::Remote(_) | Tile::Elsewhere | Tile::Threaded { .. } => next,
        }
    }

    /// The tile's process went away (the tile waits for a new one to join).
    pub fn process_lost(&self) -> bool {
        match self {
            Tile::Local(_) | Tile::Elsewhere | Tile::Threaded { .. } => false,
            Tile::Remote(t) => t.lost,
        }
    }

    /// The tile runs on another computer ([`Tile::Elsewhere`]).
    pub fn elsewhere(&self) -> bool {
        matches!(self, Tile::Elsewhere)
    }

    /// Runs `lender`'s compiled program and functions instead of this tile's own copies (see
    /// [`TileRuntime::share_code_with`]) when both run here; without such a lender, says
    /// whether this tile can be one for the tiles booted after it (it runs here and did not
    /// stop while loading).
    pub fn share_code_of(&mut self, lender: Option<&Tile>) -> bool {
        match (self.local_mut(), lender.and_then(Tile::local)) {
            (Some(t), Some(first)) => {
                t.share_code_with(first);
                false
            }
            (Some(t), None) => t.stopped.is_none(),
            (None, _) => false,
        }
    }

    /// The runtime, when it runs in this process.
    pub fn local(&self) -> Option<&TileRuntime> {
        match self {
            Tile::Local(t) => Some(t),
            Tile::Remote(_) | Tile::Elsewhere | Tile::Threaded { .. } => None,
        }
    }

    /// The runtime, when it runs in this process.
    pub fn local_mut(&mut self) -> Option<&mut TileRuntime> {
        match self {
            Tile::Local(t) => Some(t),
            Tile::Remote(_) | Tile::Elsewhere | Tile::Threaded { .. } => None,
        }
    }
}
