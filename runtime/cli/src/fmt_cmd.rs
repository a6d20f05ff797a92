//! `ccl fmt`.

use crate::cli::FmtArgs;

/// Formats files (or stdin); returns the exit status.
pub fn run(_a: &FmtArgs) -> i32 {
    eprintln!("ccl fmt: not built yet");
    1
}
