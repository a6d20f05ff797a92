//! The formatter's self-check: the output must parse to the same statements (spans aside) and
//! keep every comment, in order.

use super::comments::comment_text;
use crate::ast::Stmt;
use crate::syntax::lexer::tokenize;

/// The statements with every span erased, as comparable text.
pub(crate) fn shape(stmts: &[Stmt]) -> String {
    strip_spans(&format!("{stmts:?}"))
}

/// Removes every `FILE@START..END` (the `Debug` form of a span) from `s`.
pub(crate) fn strip_spans(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = String::with_capacity(s.len());
    let mut i = 0;
    let digits = |mut j: usize| {
        let from = j;
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
        }
        (j > from).then_some(j)
    };
    while i < b.len() {
        let at_start = i == 0 || !b[i - 1].is_ascii_alphanumeric();
        if at_start && b[i].is_ascii_digit() {
            let span_end = digits(i)
                .filter(|&j| b.get(j) == Some(&b'@'))
                .and_then(|j| digits(j + 1))
                .filter(|&j| b.get(j..j + 2) == Some(b".."))
                .and_then(|j| digits(j + 2));
            if let Some(j) = span_end {
                i = j;
                continue;
            }
        }
        let ch = s[i..].chars().next().unwrap_or(' ');
        out.push(ch);
        i += ch.len_utf8();
    }
    out
}

/// The comments of a text, as the formatter writes them, in order.
pub(crate) fn comment_texts(src: &str) -> Vec<String> {
    tokenize(src)
        .into_iter()
        .filter(|t| t.token.is_some_and(|k| k.is_comment()))
        .map(|t| comment_text(&src[t.range]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_are_erased_and_nothing_else() {
        assert_eq!(strip_spans("Name { text: \"x1\", span: 0@12..15 }"), "Name { text: \"x1\", span:  }");
        assert_eq!(strip_spans("a1@2..3 4@5"), "a1@2..3 4@5");
    }
}
