//! Input that is not a terminal (a pipe or a file): no prompt, no colour, no line editing.
//! Lines are grouped into inputs by the rule the line editor uses: a `:` command is one line;
//! a statement goes on until it is complete ([`super::input::is_complete`]). Whatever is left
//! at the end of input is evaluated as it is (so an unfinished statement is reported).

use super::engine::{Flow, Repl};
use super::input;
use std::io::BufRead;

/// Reads and evaluates inputs until the end of `r`, `:quit` or `exit()`.
pub fn run(repl: &mut Repl, r: &mut dyn BufRead) {
    let mut group = input::Grouper::default();
    let mut raw = Vec::new();
    loop {
        raw.clear();
        match r.read_until(b'\n', &mut raw) {
            Ok(0) => break,
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => {
                repl.note(&format!("cannot read input: {e}"));
                break;
            }
        }
        let line = String::from_utf8_lossy(&raw);
        let line = line.strip_suffix('\n').unwrap_or(&line);
        if let Some(text) = group.push(line)
            && repl.eval(&text) == Flow::Quit
        {
            return;
        }
    }
    if let Some(text) = group.take() {
        let _ = repl.eval(&text);
    }
    repl.out.finish();
}
