//! Terminal facts: whether to use colour.

use std::io::IsTerminal;

/// Colour is allowed at all: not with `NO_COLOR` set, nor on a terminal that says it has
/// none (`TERM=dumb`).
fn color_allowed() -> bool {
    std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty()) && std::env::var_os("TERM").is_none_or(|t| t != "dumb")
}

/// Colour on stderr: only on a terminal, never with `NO_COLOR` or `TERM=dumb`.
pub fn stderr_color() -> bool {
    color_allowed() && std::io::stderr().is_terminal()
}

/// Colour on stdout: only on a terminal, never with `NO_COLOR` or `TERM=dumb`.
pub fn stdout_color() -> bool {
    color_allowed() && std::io::stdout().is_terminal()
}
