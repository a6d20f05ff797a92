//! The limits and flags of a run: call depth, calls and time per step, the memory budget of
//! values, and the interrupt flag Ctrl-C sets.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Limits and flags of a run.
#[derive(Clone)]
pub struct Limits {
    /// Deepest lambda nesting before "depth limit" (protects the native stack; see
    /// [`MAX_DEPTH`]).
    pub max_depth: u32,
    /// Set from another thread (Ctrl-C) to stop the run.
    pub interrupt: Arc<AtomicBool>,
    /// Lambda calls one step may make (a scheduler step, an initializer, a top-level
    /// statement); `None`: no limit. Counted, so a run stops at the same call every time.
    pub step_calls: Option<u64>,
    /// Wall-clock time one step may take; `None`: no limit (never used where runs must be
    /// reproducible).
    pub step_time: Option<Duration>,
    /// Heap bytes the machine's values may hold (see [`crate::budget`]).
    pub memory: usize,
}

/// The deepest `max_depth` accepted: a CCL call takes well under 1 KiB of native stack, so
/// this many fit in the interpreter thread's 1 GiB stack with room to spare.
pub const MAX_DEPTH: u32 = 400_000;

/// The default memory budget of values (1 GiB).
pub const DEFAULT_MEMORY: usize = 1 << 30;

/// Reads a byte count as given on a command line: `1073741824`, `512K`, `64M`, `1G` (powers of
/// 1024; `KiB`, `MiB`, `GiB` and a trailing `B` are accepted too).
pub fn parse_size(s: &str) -> Result<usize, String> {
    let t = s.trim();
    let digits = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
    let (num, unit) = t.split_at(digits);
    let shown = ccl_lang::diagnostic::clip(t, 20);
    let n: usize = num.parse().map_err(|_| format!("'{shown}' is not a size such as 512M or 1G"))?;
    let shift = match unit.trim().to_ascii_uppercase().trim_end_matches('B').trim_end_matches('I') {
        "" => 0,
        "K" => 10,
        "M" => 20,
        "G" => 30,
        _ => return Err(format!("'{shown}' is not a size such as 512M or 1G")),
    };
    n.checked_mul(1 << shift).ok_or_else(|| format!("'{shown}' is too large a size"))
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_depth: 20_000,
            interrupt: Arc::new(AtomicBool::new(false)),
            step_calls: None,
            step_time: None,
            memory: DEFAULT_MEMORY,
        }
    }
}
