//! The interactive REPL (`ccl repl [FILE...]`, and plain `ccl` on a terminal).
//!
//! Each input is a top-level statement (or several, separated by `;`) or a `:` command. Results
//! print one line each: `VALUE : TYPE` for an expression (nothing for a unit value),
//! `x : TYPE = VALUE` for `x := e`, `f : TYPE` for `fun` and `external`, `program p` for a
//! program declaration. Diagnostics go to stderr and change nothing. The standard library
//! (`standard` and `math`) is included before the first input.
//!
//! On a terminal the input is edited with rustyline (history, highlighting, completion and
//! multi-line input, see [`helper`]); otherwise lines are read from stdin and grouped into
//! inputs by the same rule ([`input::is_complete`]), with no prompt and no colour.
//!
//! Modules: [`engine`] (the state and evaluation), [`commands`] (the `:` commands), [`format`]
//! (output lines), [`input`] (token-level facts about input), [`helper`] (the line editor's
//! helper), [`lines`] (input from a pipe).

pub mod commands;
pub mod engine;
pub mod format;
pub mod helper;
pub mod input;
pub mod lines;

use crate::cli::ReplArgs;
use engine::{Config, Flow, Repl};
use rustyline::error::ReadlineError;
use rustyline::history::{DefaultHistory, History};
use rustyline::{CompletionType, Config as EditorConfig, Editor};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// The prompt.
pub const PROMPT: &str = "ccl> ";

/// The prompt of a line that continues an unfinished input (as wide as [`PROMPT`]).
pub const CONTINUATION: &str = "...> ";

/// Runs the REPL; returns the exit status (0 at the end of input, `:quit` or `exit()`).
pub fn run(a: &ReplArgs) -> i32 {
    let interactive = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
    // The Ctrl-C handler (which turns SIGINT into an interrupt of the running evaluation) is
    // only installed on a terminal: at the end of a pipe, Ctrl-C simply stops the process.
    let interrupt = if interactive { crate::run_cmd::interrupt_flag() } else { Arc::new(AtomicBool::new(false)) };
    let config = Config {
        include_dirs: a.load.include.clone(),
        // `ReplArgs::default()` (plain `ccl`) has no clap defaults.
        max_depth: if a.load.max_depth == 0 { 20_000 } else { a.load.max_depth },
        out: Box::new(std::io::stdout()),
        err: Box::new(std::io::stderr()),
        color: interactive && crate::term::stderr_color(),
        interrupt,
    };
    let mut repl = Repl::new(config);
    for f in &a.files {
        if repl.load_file(f) == Flow::Quit {
            return 0;
        }
    }
    if interactive {
        println!(
            "ccl {}: CCL, the guarded-command language. :help for help, Ctrl-D leaves.",
            env!("CARGO_PKG_VERSION")
        );
        match interactive_loop(&mut repl) {
            Ok(()) => return 0,
            // The terminal could not be used after all: read lines instead.
            Err(e) => {
                use std::io::Write;
                let msg = format!("ccl repl: line editing unavailable ({e}); reading plain lines\n");
                let _ = std::io::stderr().write_all(msg.as_bytes());
            }
        }
    }
    let stdin = std::io::stdin();
    lines::run(&mut repl, &mut stdin.lock());
    0
}

/// The history file: `$XDG_DATA_HOME/ccl/history`, else `~/.local/share/ccl/history`.
/// `None` when neither is known.
pub fn history_path() -> Option<PathBuf> {
    let base = match std::env::var_os("XDG_DATA_HOME").filter(|v| !v.is_empty()) {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(std::env::var_os("HOME").filter(|v| !v.is_empty())?).join(".local/share"),
    };
    Some(base.join("ccl").join("history"))
}

fn natives_of(repl: &Repl) -> Vec<(String, Vec<String>)> {
    let reg = repl.session.registry();
    reg.module_names()
        .into_iter()
        .map(|m| {
            let mut syms: Vec<String> =
                reg.module(&m).map(|md| md.functions.keys().cloned().collect()).unwrap_or_default();
            syms.sort();
            (m, syms)
        })
        .collect()
}

/// The line-editing loop on a terminal (history, completion, multi-line input) until Ctrl-D,
/// `:quit` or `exit()`.
///
/// The editor reads one line at a time; lines are grouped into inputs by [`input::Grouper`]
/// (the rule of a pipe), and a line that continues an unfinished input gets the
/// [`CONTINUATION`] prompt. Text holding several lines (a bracketed paste, a recalled
/// multi-line input) goes through the same grouping, so a pasted block of complete statements
/// is one input per statement. Keys typed while an input runs stay in the editor's buffer
/// (rustyline's `buffer-redux` feature) and are read at the next prompt.
pub fn interactive_loop(repl: &mut Repl) -> rustyline::Result<()> {
    let config = EditorConfig::builder()
        .completion_type(CompletionType::List)
        .auto_add_history(false)
        .max_history_size(5000)?
        .history_ignore_dups(true)?
        .build();
    let mut rl: Editor<helper::ReplHelper, DefaultHistory> = Editor::with_config(config)?;
    let mut h = helper::ReplHelper::new(natives_of(repl));
    h.extra_commands = repl.ext.as_ref().map(|e| e.commands()).unwrap_or_default();
    rl.set_helper(Some(h));
    let history = history_path();
    if let Some(p) = &history {
        if let Some(dir) = p.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        let _ = rl.load_history(p);
    }
    let styled = "\x1b[1;32mccl>\x1b[0m ";
    let styled_continuation = "\x1b[1;32m...>\x1b[0m ";
    let mut group = input::Grouper::default();
    loop {
        if let Some(h) = rl.helper_mut() {
            let (globals, programs) = repl.completion_names();
            h.globals = globals;
            h.programs = programs;
            h.fields = repl.record_fields();
            h.pending = group.pending().to_string();
        }
        repl.out.finish();
        let prompt = if group.is_empty() { (PROMPT, styled) } else { (CONTINUATION, styled_continuation) };
        let inputs = match rl.readline(&prompt) {
            Ok(text) => group.push_text(&text),
            // Ctrl-C at the prompt drops the input being typed, all its lines.
            Err(ReadlineError::Interrupted) => {
                group.clear();
                continue;
            }
            // Ctrl-D on an empty line leaves; on a continuation line it ends the input there
            // (evaluated as it is, so that what is missing is reported).
            Err(ReadlineError::Eof) if group.is_empty() => break,
            Err(ReadlineError::Eof) => group.take().into_iter().collect(),
            Err(e) => return Err(e),
        };
        for text in inputs {
            let _ = rl.history_mut().add(&text);
            if let Some(p) = &history {
                let _ = rl.append_history(p);
            }
            if repl.eval(&text) == Flow::Quit {
                repl.out.finish();
                return Ok(());
            }
        }
    }
    repl.out.finish();
    Ok(())
}
