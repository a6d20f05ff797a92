//! The comments of the input (which the AST drops), recovered from the token stream, and the
//! blank lines between things.

use crate::syntax::lexer::{Spanned, Token};

/// One comment of the input.
#[derive(Clone, Debug)]
pub(crate) struct Comment {
    /// Byte offset of the first character.
    pub start: usize,
    /// Byte offset one past the last character.
    pub end: usize,
    /// The text as written (line comments without trailing white space).
    pub text: String,
    /// Nothing but white space precedes it on its line.
    pub own_line: bool,
}

/// The comments of a text in order, consumed front to back by the formatter.
#[derive(Debug)]
pub(crate) struct Comments {
    list: Vec<Comment>,
    next: usize,
}

impl Comments {
    /// The comments among `tokens` (the tokens of `src`).
    pub(crate) fn new(src: &str, tokens: &[Spanned]) -> Comments {
        let list = tokens
            .iter()
            .filter(|t| t.token.is_some_and(Token::is_comment))
            .map(|t| {
                let line_start = src[..t.range.start].rfind('\n').map_or(0, |i| i + 1);
                Comment {
                    start: t.range.start,
                    end: t.range.end,
                    text: comment_text(&src[t.range.clone()]),
                    own_line: src[line_start..t.range.start].trim().is_empty(),
                }
            })
            .collect();
        Comments { list, next: 0 }
    }

    /// Takes the next comment if it starts before `pos`.
    pub(crate) fn take_before(&mut self, pos: usize) -> Option<Comment> {
        let c = self.list.get(self.next).filter(|c| c.start < pos)?.clone();
        self.next += 1;
        Some(c)
    }

    /// True when a comment not yet taken starts inside `start..end`.
    pub(crate) fn any_in(&self, start: usize, end: usize) -> bool {
        self.list[self.next..].iter().any(|c| c.start >= start && c.start < end)
    }
}

/// A comment's text as the formatter writes it: line comments lose trailing white space.
pub(crate) fn comment_text(raw: &str) -> String {
    if raw.starts_with("//") { raw.trim_end().to_string() } else { raw.to_string() }
}

/// True when the text between `from` and `to` contains an empty (or white-space-only) line.
pub(crate) fn blank_between(src: &str, from: usize, to: usize) -> bool {
    let Some(gap) = src.get(from.min(to)..to) else {
        return false;
    };
    let parts: Vec<&str> = gap.split('\n').collect();
    parts.len() > 2 && parts[1..parts.len() - 1].iter().any(|p| p.trim().is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blank_lines_are_lines_with_nothing_on_them() {
        assert!(blank_between("a\n\nb", 1, 3));
        assert!(blank_between("a\n  \t\nb", 1, 6));
        assert!(!blank_between("a\n;\nb", 1, 4));
        assert!(!blank_between("a\nb", 1, 2));
    }
}
