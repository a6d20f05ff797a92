//! The output side of the formatter: indented lines, each with the comments that trail it.
//!
//! Code is pushed onto the current line; comments that followed code in the input are attached
//! to the end of the current line; comments that stood on their own line get a line of their
//! own. Nothing is ever written after a line comment on the same line.

/// Spaces per indentation level.
pub(crate) const INDENT: usize = 4;

#[derive(Debug, Default)]
struct Line {
    indent: usize,
    text: String,
    trailing: Vec<String>,
    blank_before: bool,
    /// An own-line comment: code never continues it.
    closed: bool,
}

/// Collects lines; see the module documentation.
#[derive(Debug, Default)]
pub(crate) struct Writer {
    lines: Vec<Line>,
    /// The indentation level of lines started from now on.
    pub(crate) indent: usize,
}

impl Writer {
    /// Starts a new line at the current indentation, preceded by an empty line when `blank`.
    pub(crate) fn line(&mut self, blank: bool) {
        self.lines.push(Line { indent: self.indent, blank_before: blank, ..Line::default() });
    }

    /// Appends code to the current line (starting one if there is none or it is a comment).
    pub(crate) fn push(&mut self, s: &str) {
        if self.lines.last().is_none_or(|l| l.closed) {
            self.line(false);
        }
        if let Some(l) = self.lines.last_mut() {
            l.text.push_str(s);
        }
    }

    /// True when the current line is an own-line comment (code goes on the next line).
    pub(crate) fn line_closed(&self) -> bool {
        self.lines.last().is_some_and(|l| l.closed)
    }

    /// Width of the current line so far (indentation included).
    pub(crate) fn column(&self) -> usize {
        self.lines.last().map_or(0, |l| l.indent * INDENT + l.text.chars().count())
    }

    /// A comment on a line of its own.
    pub(crate) fn comment_line(&mut self, blank: bool, text: &str) {
        self.line(blank);
        if let Some(l) = self.lines.last_mut() {
            l.text.push_str(text);
            l.closed = true;
        }
    }

    /// A comment at the end of the current line (on a new line if that one already ends with a
    /// line comment, which would swallow it).
    pub(crate) fn trail(&mut self, text: &str) {
        let swallowed = |l: &Line| match l.trailing.last() {
            Some(t) => t.starts_with("//"),
            None => l.text.starts_with("//"),
        };
        match self.lines.last_mut() {
            Some(l) if !swallowed(l) => l.trailing.push(text.to_string()),
            _ => self.comment_line(false, text),
        }
    }

    /// The finished text: lines joined with `\n`, a final newline, no trailing spaces.
    pub(crate) fn finish(self) -> String {
        let mut out = String::new();
        for (i, l) in self.lines.iter().enumerate() {
            if l.text.is_empty() && l.trailing.is_empty() {
                continue;
            }
            if l.blank_before && i > 0 && !out.is_empty() {
                out.push('\n');
            }
            let mut s = " ".repeat(l.indent * INDENT);
            s.push_str(&l.text);
            for t in &l.trailing {
                if !s.trim().is_empty() {
                    s.push(' ');
                }
                s.push_str(t);
            }
            out.push_str(s.trim_end());
            out.push('\n');
        }
        out
    }
}
