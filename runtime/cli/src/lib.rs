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
    quiet_broken_pipe();
    let handle =
        std::thread::Builder::new().name("ccl".into()).stack_size(STACK_SIZE).spawn(move || cli::dispatch(cli));
    match handle {
        Ok(h) => h.join().unwrap_or_else(|payload| {
            let msg = payload
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| payload.downcast_ref::<&str>().copied());
            if msg.is_some_and(is_broken_pipe) {
                return BROKEN_PIPE_STATUS;
            }
            eprintln!("ccl: internal error (a bug): the interpreter panicked; please report it");
            101
        }),
        Err(e) => {
            eprintln!("ccl: cannot start the interpreter thread: {e}");
            71
        }
    }
}

/// The exit status when the reader of stdout went away (`ccl ... | head`): a shell's status for
/// a process that SIGPIPE ended.
pub const BROKEN_PIPE_STATUS: i32 = 141;

/// `ccl ... | head` closes stdout early, and `print!` then panics inside std. That is the
/// reader's choice, not a bug: the command ends quietly ([`BROKEN_PIPE_STATUS`]), as Unix tools
/// do, while every other panic is still reported. (SIGPIPE itself stays ignored: the network
/// code needs EPIPE as an error.)
fn quiet_broken_pipe() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let report = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !info.payload_as_str().is_some_and(is_broken_pipe) {
                report(info);
            }
        }));
    });
}

/// Whether a panic message is std's for printing to a closed pipe.
fn is_broken_pipe(msg: &str) -> bool {
    msg.starts_with("failed printing to std") && msg.contains("Broken pipe")
}
