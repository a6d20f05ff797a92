//! `ccl fmt`: the one canonical layout of CCL source.
//!
//! - Top-level statements one per line, each ended by `;` (except `include NAME`).
//! - Programs: `program p(a, b) := {` with one program statement per line, indented by four
//!   spaces, and `}` alone.
//! - A guarded command stays on one line, `guard : { c1, c2 }`, when that fits in
//!   [`WIDTH`] columns and it holds no comment; otherwise its body is split one command per line.
//! - Expressions on one line with single spaces around binary operators and minimal parentheses
//!   ([`crate::pretty`]); number and string literals are kept as written. One that does not fit
//!   (or holds comments between its parts) is laid out over several lines, rustfmt's way
//!   (`layout.rs`: one element of a list or argument list per line, operator chains continued).
//! - Compositions `p() + q() sharing x` on one line when they fit; otherwise each `+ q() ...` on
//!   a line of its own and the sharing lists filled.
//! - `external T name ( T1, T2 ) "module" "symbol";` as in the language reference.
//! - Every comment is kept, in order. A comment that stood on its own line keeps its own line
//!   (re-indented); one that followed code stays at the end of that line. Comments between the
//!   parts of a list, record, argument list, operator chain, `let` or `if` keep their place
//!   (the construct is broken over lines); one where nothing can be broken (`r /* c */ .f`)
//!   moves to the end of the line. Runs of blank lines become one; blank
//!   lines at the start and end of a block go.
//!
//! - A file with a line `// fmt: off` (on its own) is left exactly as written: for test fixtures
//!   whose point is their surface syntax (alternative spellings, comment placement, syntax
//!   errors).
//!
//! Formatting is idempotent and never changes meaning: [`format_source`] checks that its output
//! parses to the same statements and keeps the same comments, and refuses otherwise.

mod breaking;
mod comments;
mod layout;
mod print;
mod verify;
mod writer;

pub use print::WIDTH;

use crate::ast::Stmt;
use crate::diagnostic::Diagnostic;
use crate::source::FileId;
use crate::syntax::parse_file;

/// Layout options.
#[derive(Clone, Copy, Debug)]
pub struct FormatOptions {
    /// The widest line wanted (a line can still be wider when nothing can be split).
    pub width: usize,
}

impl Default for FormatOptions {
    fn default() -> Self {
        FormatOptions { width: WIDTH }
    }
}

/// Formats a CCL file. Spans of the returned diagnostic (a syntax error) refer to `FileId(0)`.
pub fn format_source(text: &str) -> Result<String, Diagnostic> {
    format_source_with(text, FormatOptions::default())
}

/// Formats a CCL file with the given options (see [`format_source`]).
pub fn format_source_with(text: &str, opts: FormatOptions) -> Result<String, Diagnostic> {
    if formatting_off(text) {
        return Ok(text.to_string());
    }
    let stmts = parse_file(FileId(0), text)?;
    let out = print::Printer::new(text, opts.width).file(&stmts);
    let again =
        parse_file(FileId(0), &out).map_err(|d| internal(&format!("its output does not parse ({})", d.message)))?;
    if verify::shape(&again) != verify::shape(&stmts) {
        return Err(internal("its output would mean something else"));
    }
    if verify::comment_texts(&out) != verify::comment_texts(text) {
        return Err(internal("its output would lose or reorder comments"));
    }
    Ok(out)
}

/// The directive that keeps a file as written.
pub const OFF_DIRECTIVE: &str = "// fmt: off";

/// True when a line of `text` is the directive [`OFF_DIRECTIVE`].
pub fn formatting_off(text: &str) -> bool {
    text.lines().any(|l| l.trim() == OFF_DIRECTIVE)
}

/// Prints statements (for instance generated ones) in the canonical layout, without comments.
pub fn format_stmts(stmts: &[Stmt]) -> String {
    print::Printer::new("", WIDTH).file(stmts)
}

/// True when `text` is already formatted (a syntax error is an error).
pub fn is_formatted(text: &str) -> Result<bool, Diagnostic> {
    format_source(text).map(|f| f == text)
}

fn internal(why: &str) -> Diagnostic {
    Diagnostic::bare(format!("internal formatter error: {why}; the text was left as it is"))
        .with_hint("this is a bug in ccl fmt; please report it with the file")
}

#[cfg(test)]
mod tests;
