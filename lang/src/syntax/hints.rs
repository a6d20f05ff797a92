//! Better words for the commonest syntax errors, worked out from the tokens around pest's error
//! position: a statement that lacks its `;` (pest notices only at the next statement) and a
//! bracket that is never closed (pest notices only at the end of the input).

use crate::diagnostic::Diagnostic;
use crate::source::{FileId, Span};
use crate::syntax::lexer::{self, Token};

/// Rewrites pest's diagnostic `d` for an error at byte `at` of `text` when the tokens show
/// what went wrong; otherwise returns it unchanged.
pub(crate) fn refine(file: FileId, text: &str, at: usize, d: Diagnostic) -> Diagnostic {
    let toks = tokens(text);
    if at >= text.trim_end().len() {
        if let Some(open) = unclosed(&toks) {
            return unclosed_diagnostic(file, text, open);
        }
        return d;
    }
    if let Some(d) = let_with_equals(text, at, &toks, &d) {
        return d;
    }
    missing_semicolon(file, text, at, &toks).unwrap_or(d)
}

/// The tokens of `text` without its comments.
fn tokens(text: &str) -> Vec<lexer::Spanned> {
    lexer::tokenize(text).into_iter().filter(|t| !t.token.is_some_and(Token::is_comment)).collect()
}

/// "This bracket is never closed" for the innermost bracket left open at the end of `text`,
/// if any.
pub(crate) fn unclosed_anywhere(file: FileId, text: &str) -> Option<Diagnostic> {
    let toks = tokens(text);
    unclosed(&toks).map(|open| unclosed_diagnostic(file, text, open))
}

/// `let a = 1 in ...`: a binding written with `=`.
fn let_with_equals(text: &str, at: usize, toks: &[lexer::Spanned], d: &Diagnostic) -> Option<Diagnostic> {
    let i = toks.iter().position(|t| t.range.start >= at)?;
    let name = toks.get(i).filter(|t| t.token == Some(Token::Ident))?;
    toks.get(i + 1).filter(|t| &text[t.range.clone()] == "=")?;
    let before = i.checked_sub(1).and_then(|j| toks.get(j))?;
    if !matches!(before.token, Some(Token::Let | Token::Comma)) {
        return None;
    }
    let n = &text[name.range.clone()];
    Some(d.clone().with_hint(format!("a binding is written with ':=': let {n} := ...")))
}

/// The innermost bracket still open at the end of the tokens.
fn unclosed(toks: &[lexer::Spanned]) -> Option<&lexer::Spanned> {
    let mut stack: Vec<&lexer::Spanned> = Vec::new();
    for t in toks {
        match t.token {
            Some(Token::LParen | Token::LBrace | Token::LBracket) => stack.push(t),
            Some(Token::RParen | Token::RBrace | Token::RBracket) => {
                stack.pop();
            }
            _ => {}
        }
    }
    stack.pop()
}

fn unclosed_diagnostic(file: FileId, text: &str, open: &lexer::Spanned) -> Diagnostic {
    let b = &text[open.range.clone()];
    let close = match b {
        "(" => ")",
        "[" => "]",
        _ => "}",
    };
    let end = text.trim_end().len();
    Diagnostic::error(Span::new(file, open.range.start, open.range.end), format!("this '{b}' is never closed"))
        .with_primary_message(format!("this '{b}' has no matching '{close}'"))
        .with_label(Span::new(file, end, end), "the input ends here")
        .with_hint(format!("add '{close}' where it should end"))
}

/// Tokens that can end an expression (and so a statement).
fn ends_an_expression(t: Option<Token>) -> bool {
    matches!(
        t,
        Some(
            Token::Ident
                | Token::Int
                | Token::Real
                | Token::Str
                | Token::True
                | Token::False
                | Token::End
                | Token::RParen
                | Token::RBrace
                | Token::RBracket
        )
    )
}

fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())].iter().filter(|&&b| b == b'\n').count()
}

/// An error at the start of a line (or at the `:=` after its first name) right after a line
/// that ends like a statement: the `;` between them is missing.
fn missing_semicolon(file: FileId, text: &str, at: usize, toks: &[lexer::Spanned]) -> Option<Diagnostic> {
    let i = toks.iter().position(|t| t.range.start >= at)?;
    let line = line_of(text, toks[i].range.start);
    // The first token of the error's line.
    let mut first = i;
    while first > 0 && line_of(text, toks[first - 1].range.start) == line {
        first -= 1;
    }
    // The line is a statement of its own: the error is at its start, at the `:=` after its
    // first name, or at the `:` of a guarded command.
    let starts_statement = first == i
        || (first + 1 == i && toks[first].token == Some(Token::Ident) && toks[i].token == Some(Token::Assign))
        || toks[i].token == Some(Token::Colon);
    if !starts_statement || first == 0 {
        return None;
    }
    let prev = &toks[first - 1];
    if line_of(text, prev.range.start) == line || !ends_an_expression(prev.token) {
        return None;
    }
    let next = &toks[first];
    Some(
        Diagnostic::error(
            Span::new(file, prev.range.start, prev.range.end),
            "missing ';' at the end of this statement",
        )
        .with_primary_message("add ';' after this")
        .with_label(Span::new(file, next.range.start, next.range.end), "the next statement starts here")
        .with_hint("statements end with ';'"),
    )
}
