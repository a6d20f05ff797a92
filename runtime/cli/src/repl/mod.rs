//! The interactive REPL (`ccl repl`).

use crate::cli::ReplArgs;

/// Runs the REPL; returns the exit status.
pub fn run(_a: &ReplArgs) -> i32 {
    eprintln!("ccl repl: not built yet");
    1
}
