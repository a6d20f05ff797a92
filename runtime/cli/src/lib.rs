//! The `ccl` command-line tool: `run`, `check`, `test` (golden-output program tests), and the
//! other subcommands. Everything runs on a thread with a large stack so that deep (but bounded)
//! CCL recursion never overflows the native stack.

pub mod bus_natives;
pub mod check_cmd;
pub mod cli;
pub mod fmt_cmd;
pub mod golden;
pub mod inspect;
pub mod repl;
pub mod run_cmd;
pub mod term;

use clap::Parser;
use std::ffi::OsString;

/// Stack size of the interpreter thread: deep CCL recursion is bounded by `--max-depth`, and
/// this leaves ample room for it in debug builds too.
pub const STACK_SIZE: usize = 1 << 30;

/// Parses arguments and runs the command on a big-stack thread; returns the exit status.
pub fn main_with_args(args: Vec<OsString>) -> i32 {
    let cli = match cli::Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 64 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    let handle =
        std::thread::Builder::new().name("ccl".into()).stack_size(STACK_SIZE).spawn(move || cli::dispatch(cli));
    match handle {
        Ok(h) => h.join().unwrap_or_else(|_| {
            eprintln!("ccl: internal error (a bug): the interpreter panicked; please report it");
            101
        }),
        Err(e) => {
            eprintln!("ccl: cannot start the interpreter thread: {e}");
            71
        }
    }
}
