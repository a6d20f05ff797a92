//! From text to [`ast`](crate::ast): the entry points, the pre-scan of the logos tokens (lexical
//! errors and nesting depth), and what both parsers share (assignment targets, string literals).
//!
//! The public entry points try the hand-written parser (`syntax::descent`) first; pest
//! (`syntax::pest_tree`) is the reference it is tested against and the path that produces every
//! syntax diagnostic.

use crate::ast::*;
use crate::diagnostic::Diagnostic;
use crate::source::{FileId, Span};
use crate::syntax::descent;
use crate::syntax::lexer;
use crate::syntax::pest_tree::{pest_expr, pest_file};
use std::rc::Rc;

/// Deepest nesting of brackets accepted; deeper input is refused with a diagnostic instead of
/// risking the stack.
pub const MAX_NESTING: usize = 200;

/// The deepest syntax tree accepted, as the pre-scan bounds it: every open bracket, `let` and
/// `if` counts one, and at each open level so does every operator, `.`, `->`, `list`, prefix
/// operator, lambda and application (an operand right after an operand) since the last
/// separator (`,` `;` `:=` `:` `then` `else` `in`), since a chain of those nests one tree
/// level each. Every pass over the tree (checker, compiler, evaluator, printers) recurses along
/// it; this many levels fit in the interpreter thread's stack (1 GiB) with room to spare.
pub const MAX_TREE_DEPTH: usize = 100_000;

/// Parses a whole file (or one REPL input) into top-level statements. `include` statements are
/// returned unresolved (`file: None`); see [`crate::include`].
///
/// The hand-written parser (`syntax::descent`) runs first; when it gives up (on any error, or
/// on a form it does not handle) the pest grammar parses the text again and is the answer, so
/// every diagnostic comes from pest.
pub fn parse_file(file: FileId, text: &str) -> Result<Vec<Stmt>, Diagnostic> {
    let tokens = precheck(file, text)?;
    match descent::parse_file(file, text, tokens) {
        Some(stmts) => Ok(stmts),
        None => pest_file(file, text),
    }
}

/// Parses a single expression (for the REPL's `:type` and for tests); fast path first, as
/// [`parse_file`].
pub fn parse_expr(file: FileId, text: &str) -> Result<Expr, Diagnostic> {
    let tokens = precheck(file, text)?;
    match descent::parse_expr(file, text, tokens) {
        Some(e) => Ok(e),
        None => pest_expr(file, text),
    }
}

/// [`parse_file`] by the pest grammar alone (the reference; for the equivalence tests).
#[doc(hidden)]
pub fn parse_file_pest(file: FileId, text: &str) -> Result<Vec<Stmt>, Diagnostic> {
    precheck(file, text)?;
    pest_file(file, text)
}

/// [`parse_expr`] by the pest grammar alone (the reference; for the equivalence tests).
#[doc(hidden)]
pub fn parse_expr_pest(file: FileId, text: &str) -> Result<Expr, Diagnostic> {
    precheck(file, text)?;
    pest_expr(file, text)
}

/// [`parse_file`] by the fast parser alone: `None` where the public function would fall back to
/// pest (including lexical errors and deep nesting, which the pre-scan reports).
#[doc(hidden)]
pub fn parse_file_fast(file: FileId, text: &str) -> Option<Vec<Stmt>> {
    let tokens = precheck(file, text).ok()?;
    descent::parse_file(file, text, tokens)
}

/// [`parse_expr`] by the fast parser alone, as [`parse_file_fast`].
#[doc(hidden)]
pub fn parse_expr_fast(file: FileId, text: &str) -> Option<Expr> {
    let tokens = precheck(file, text).ok()?;
    descent::parse_expr(file, text, tokens)
}

/// Lexical errors and absurd nesting are reported before either parser runs, with precise
/// positions. The same pass over the logos tokens collects them for the fast parser.
fn precheck(file: FileId, text: &str) -> Result<descent::Tokens, Diagnostic> {
    let mut toks = descent::Tokens::for_text_len(text.len());
    let mut depth = 0usize;
    // The first lexical error wins over nesting anywhere, so nesting is reported at the end.
    let mut too_deep = None;
    let mut tree = TreeDepth::default();
    for t in lexer::tokens(text) {
        if let Some(e) = lexer::token_error(text, &t) {
            let mut d = Diagnostic::error(Span::new(file, e.range.start, e.range.end), e.message);
            if let Some(h) = e.hint {
                d = d.with_hint(h);
            }
            return Err(d);
        }
        match t.token {
            Some(lexer::Token::LParen | lexer::Token::LBrace | lexer::Token::LBracket) => {
                depth += 1;
                if depth > MAX_NESTING && too_deep.is_none() {
                    too_deep = Some(
                        Diagnostic::error(
                            Span::new(file, t.range.start, t.range.end),
                            format!("brackets nested more than {MAX_NESTING} deep"),
                        )
                        .with_hint("split the expression with let or helper functions"),
                    );
                }
            }
            Some(lexer::Token::RParen | lexer::Token::RBrace | lexer::Token::RBracket) => {
                depth = depth.saturating_sub(1)
            }
            _ => {}
        }
        if let Some(k) = t.token
            && tree.token(k) > MAX_TREE_DEPTH
            && too_deep.is_none()
        {
            too_deep = Some(
                Diagnostic::error(
                    Span::new(file, t.range.start, t.range.end),
                    format!("expression nested or chained more than {MAX_TREE_DEPTH} deep"),
                )
                .with_hint("split the expression with let, helper functions or several statements"),
            );
        }
        toks.push(text, &t);
    }
    match too_deep {
        Some(d) => Err(d),
        None => Ok(toks.finish(text)),
    }
}

/// The pre-scan's bound on the depth of the syntax tree (see [`MAX_TREE_DEPTH`]).
#[derive(Default)]
struct TreeDepth {
    /// Per open level (bracket, `let`, `if`), the count of the enclosing level.
    saved: Vec<usize>,
    /// The sum of `saved`.
    saved_sum: usize,
    /// Levels counted since the last separator at the current level.
    run: usize,
    /// The last token ended an operand (the next operand is an application).
    after_operand: bool,
}

impl TreeDepth {
    /// Takes the next token; returns the bound on the depth the tree reaches there.
    fn token(&mut self, k: lexer::Token) -> usize {
        use lexer::Token as T;
        match k {
            T::LineComment | T::BlockComment => return self.depth(),
            T::LParen | T::LBrace | T::LBracket | T::Let | T::If => {
                self.run += usize::from(self.after_operand);
                self.saved.push(self.run);
                self.saved_sum += self.run;
                self.run = 0;
                self.after_operand = false;
            }
            T::RParen | T::RBrace | T::RBracket | T::End => {
                // What follows the closed level continues the chain it was part of.
                let outer = self.saved.pop().unwrap_or(0);
                self.saved_sum -= outer;
                self.run = outer;
                self.after_operand = true;
            }
            T::Comma | T::Semi | T::Assign | T::Colon | T::Then | T::Else | T::In => {
                self.run = 0;
                self.after_operand = false;
            }
            T::Ident | T::Int | T::Real | T::Str | T::True | T::False | T::TypeVar => {
                self.run += usize::from(self.after_operand);
                self.after_operand = true;
            }
            T::Operator | T::Dot | T::Arrow | T::Prime | T::Backslash | T::Lambda | T::Head | T::Tail | T::TypeName => {
                self.run += 1;
                self.after_operand = false;
            }
            _ => self.after_operand = false,
        }
        self.depth()
    }

    fn depth(&self) -> usize {
        self.saved.len() + self.saved_sum + self.run
    }
}

/// Turns the expression left of `:=` into an assignment target.
pub(crate) fn lvalue(e: Expr) -> Result<LValue, Diagnostic> {
    let span = e.span;
    let mut path = Vec::new();
    let mut cur = e;
    loop {
        match cur.kind {
            ExprKind::Var(root) => {
                path.reverse();
                return Ok(LValue { root, path, span });
            }
            ExprKind::Field(inner, f) => {
                path.push(Accessor::Field(f));
                cur = *inner;
            }
            ExprKind::Index(inner, i) => {
                path.push(Accessor::Index(*i));
                cur = *inner;
            }
            _ => {
                return Err(Diagnostic::error(cur.span, "cannot assign to this expression")
                    .with_hint("the left side of := must be a variable, optionally followed by .field or [index]"));
            }
        }
    }
}

/// The value of a string literal as written (quotes included): its body with escapes processed.
pub(crate) fn string_literal(raw: &str) -> Rc<str> {
    let body = raw.get(1..raw.len().saturating_sub(1)).unwrap_or("");
    // Most literals have no escape: skip the intermediate String.
    if body.contains('\\') { Rc::from(unescape(body)) } else { Rc::from(body) }
}

/// Processes the escapes of a string literal body: `\a \b \f \n \r \t \v \\ \"`, and
/// backslash-newline as a line continuation; any other backslash pair stays as written.
pub fn unescape(body: &str) -> String {
    let mut out = String::with_capacity(body.len());
    let mut chars = body.chars();
    while let Some(c) = chars.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match chars.next() {
            Some('a') => out.push('\u{7}'),
            Some('b') => out.push('\u{8}'),
            Some('f') => out.push('\u{c}'),
            Some('n') => out.push('\n'),
            Some('r') => out.push('\r'),
            Some('t') => out.push('\t'),
            Some('v') => out.push('\u{b}'),
            Some('\\') => out.push('\\'),
            Some('"') => out.push('"'),
            Some('\n') => {}
            Some(other) => {
                out.push('\\');
                out.push(other);
            }
            None => out.push('\\'),
        }
    }
    out
}
