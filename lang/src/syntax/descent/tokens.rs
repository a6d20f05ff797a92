//! The token array the descent parser reads: the logos stream of [`lexer::tokenize`] with
//! comments dropped, operators and type names told apart, and the two places where logos cuts
//! the text differently from the pest grammar made explicit.
//!
//! Those two places:
//! - logos reads `'x` as one `TypeVar` token, pest reads it as the prefix `'` and then `x` in an
//!   expression (and as a type variable only in a type). The token is split into
//!   [`Kind::TightPrime`] and the word after it, classified as logos would classify it alone.
//! - after `include`, logos takes the next run of non-white characters as one `Ident` token
//!   (the file name). It becomes [`Kind::FileName`] only when what separates it from `include`
//!   is the white space pest's `include` rule accepts; otherwise the parser gives up.

use crate::ast::BinOp;
use crate::syntax::lexer::{Spanned, Token};

/// What a token is, as finely as the parser needs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Kind {
    /// A name (never a keyword).
    Ident,
    /// An integer literal.
    Int,
    /// A real literal.
    Real,
    /// A string literal, quotes included.
    Str,
    /// `true`
    True,
    /// `false`
    False,
    /// `let`
    Let,
    /// `in`
    In,
    /// `if`
    If,
    /// `then`
    Then,
    /// `else`
    Else,
    /// `end`
    End,
    /// `fun`
    Fun,
    /// `lambda`
    Lambda,
    /// `head`
    Head,
    /// `tail`
    Tail,
    /// `external`
    External,
    /// `program`
    Program,
    /// `sharing`
    Sharing,
    /// `compose`
    Compose,
    /// `needs`
    Needs,
    /// `include`
    Include,
    /// The operand of `include`, separated from it by spaces, tabs and newlines only.
    FileName,
    /// `unit`
    TUnit,
    /// `bool`
    TBool,
    /// `int`
    TInt,
    /// `real`
    TReal,
    /// `string`
    TString,
    /// `list`
    TList,
    /// `:=`
    Assign,
    /// `:`
    Colon,
    /// `;`
    Semi,
    /// `,`
    Comma,
    /// `(`
    LParen,
    /// `)`
    RParen,
    /// `{`
    LBrace,
    /// `}`
    RBrace,
    /// `[`
    LBracket,
    /// `]`
    RBracket,
    /// `...`
    Ellipsis,
    /// `.`
    Dot,
    /// `->`
    Arrow,
    /// `\`
    Backslash,
    /// `'` followed by white space or a non-word character.
    Prime,
    /// `'` immediately followed by a word (the first half of a logos `TypeVar`): a type
    /// variable in a type, the prefix `'` in an expression.
    TightPrime,
    /// `!` (a prefix operator only; `!=` is an infix operator).
    Bang,
    /// An infix operator (`-` is also the prefix negation).
    Op(BinOp),
    /// Something the parser never accepts: an unknown character or an unterminated comment or
    /// string (the pre-scan reports those before the parser runs).
    Bad,
    /// The end of the text (always the last token).
    Eof,
}

/// A token: its kind and byte range.
#[derive(Clone, Copy, Debug)]
pub(super) struct Tok {
    /// What it is.
    pub(super) kind: Kind,
    /// Byte offset of its first character.
    pub(super) start: u32,
    /// Byte offset one past its last character.
    pub(super) end: u32,
}

/// The token array of a text, built from its logos tokens one at a time (by the pre-scan, in
/// the same pass as its checks); [`Tokens::finish`] appends the [`Kind::Eof`] token.
pub(crate) struct Tokens {
    pub(super) toks: Vec<Tok>,
    /// Set just after an `include`: its end, to recognise the file name that follows.
    include_end: Option<usize>,
}

impl Tokens {
    /// An empty array for a text of `len` bytes.
    pub(crate) fn for_text_len(len: usize) -> Tokens {
        // Generated and hand-written CCL run at about four bytes a token; the estimate saves
        // the copies of growing a large array step by step.
        Tokens { toks: Vec::with_capacity(len / 4 + 16), include_end: None }
    }

    /// Adds the next logos token of `text`.
    pub(crate) fn push(&mut self, text: &str, t: &Spanned) {
        let (start, end) = (t.range.start, t.range.end);
        if let Some(include_end) = self.include_end.take()
            && t.token == Some(Token::Ident)
            && text.get(include_end..start).is_some_and(is_include_gap)
            && follows_file_name(text, end)
        {
            self.toks.push(tok(Kind::FileName, start, end));
            return;
        }
        let kind = match t.token {
            None => Kind::Bad,
            Some(Token::LineComment | Token::BlockComment) => return,
            Some(Token::TypeVar) => {
                self.toks.push(tok(Kind::TightPrime, start, start + 1));
                self.toks.push(tok(word(text.get(start + 1..end).unwrap_or("")), start + 1, end));
                return;
            }
            Some(Token::Include) => {
                self.include_end = Some(end);
                Kind::Include
            }
            Some(tk) => simple(tk, text.get(start..end).unwrap_or("")),
        };
        self.toks.push(tok(kind, start, end));
    }

    /// The array, ended by the [`Kind::Eof`] token.
    pub(crate) fn finish(mut self, text: &str) -> Tokens {
        self.toks.push(tok(Kind::Eof, text.len(), text.len()));
        self
    }
}

/// The token array of `text` (for tests).
#[cfg(test)]
fn convert(text: &str) -> Vec<Tok> {
    let mut t = Tokens::for_text_len(text.len());
    for s in crate::syntax::lexer::tokens(text) {
        t.push(text, &s);
    }
    t.finish(text).toks
}

fn tok(kind: Kind, start: usize, end: usize) -> Tok {
    Tok { kind, start: start as u32, end: end as u32 }
}

/// The white space pest's `include` rule allows between the keyword and the file name (at
/// least one character; logos also skips other Unicode white space, pest does not).
fn is_include_gap(gap: &str) -> bool {
    !gap.is_empty() && gap.bytes().all(|b| matches!(b, b' ' | b'\t' | b'\r' | b'\n'))
}

/// Pest's file name runs to the next space, tab or newline; logos's to the next Unicode white
/// space. They agree when the name ends the text or is followed by one of the four.
fn follows_file_name(text: &str, end: usize) -> bool {
    text.as_bytes().get(end).is_none_or(|b| matches!(b, b' ' | b'\t' | b'\r' | b'\n'))
}

/// The kind of a logos token other than comments, type variables and `include`.
fn simple(t: Token, s: &str) -> Kind {
    match t {
        Token::Str => Kind::Str,
        Token::Real => Kind::Real,
        Token::Int => Kind::Int,
        Token::Ident => Kind::Ident,
        Token::Lambda => Kind::Lambda,
        Token::True => Kind::True,
        Token::False => Kind::False,
        Token::Let => Kind::Let,
        Token::In => Kind::In,
        Token::If => Kind::If,
        Token::Then => Kind::Then,
        Token::Else => Kind::Else,
        Token::End => Kind::End,
        Token::Fun => Kind::Fun,
        Token::Head => Kind::Head,
        Token::Tail => Kind::Tail,
        Token::External => Kind::External,
        Token::Program => Kind::Program,
        Token::Sharing => Kind::Sharing,
        Token::Compose => Kind::Compose,
        Token::Needs => Kind::Needs,
        // (logos lexes exactly the six type names as TypeName.)
        Token::TypeName => match word(s) {
            Kind::Ident => Kind::Bad,
            k => k,
        },
        Token::Assign => Kind::Assign,
        Token::Colon => Kind::Colon,
        Token::Semi => Kind::Semi,
        Token::Comma => Kind::Comma,
        Token::LParen => Kind::LParen,
        Token::RParen => Kind::RParen,
        Token::LBrace => Kind::LBrace,
        Token::RBrace => Kind::RBrace,
        Token::LBracket => Kind::LBracket,
        Token::RBracket => Kind::RBracket,
        Token::Ellipsis => Kind::Ellipsis,
        Token::Dot => Kind::Dot,
        Token::Arrow => Kind::Arrow,
        Token::Backslash => Kind::Backslash,
        Token::Prime => Kind::Prime,
        Token::Operator => operator(s),
        // Handled by `Tokens::push`, or lexical errors the pre-scan reports.
        Token::LineComment
        | Token::BlockComment
        | Token::TypeVar
        | Token::Include
        | Token::UnterminatedComment
        | Token::UnterminatedStr => Kind::Bad,
    }
}

/// The kind of an operator token's text.
fn operator(s: &str) -> Kind {
    use BinOp::*;
    Kind::Op(match s {
        "!" => return Kind::Bang,
        "&" => And,
        "|" => Or,
        "<>" => Concat,
        "<<" => Merge,
        "<=" => Le,
        "<" => Lt,
        ">=" => Ge,
        ">" => Gt,
        "=" => Eq,
        "!=" => Ne,
        "+" => Add,
        "-" => Sub,
        "*" => Mul,
        "/" => Div,
        "%" => Rem,
        "#" => Append,
        "@" => Cons,
        "^" => Pow,
        _ => return Kind::Bad,
    })
}

/// The kind of a whole word (letters, digits, `_`, not starting with a digit), as logos would
/// lex it on its own: a keyword or a name.
fn word(s: &str) -> Kind {
    match s {
        "include" => Kind::Include,
        "lambda" => Kind::Lambda,
        "true" => Kind::True,
        "false" => Kind::False,
        "let" => Kind::Let,
        "in" => Kind::In,
        "if" => Kind::If,
        "then" => Kind::Then,
        "else" => Kind::Else,
        "end" => Kind::End,
        "fun" => Kind::Fun,
        "head" => Kind::Head,
        "tail" => Kind::Tail,
        "external" => Kind::External,
        "program" => Kind::Program,
        "sharing" => Kind::Sharing,
        "compose" => Kind::Compose,
        "needs" => Kind::Needs,
        "unit" => Kind::TUnit,
        "bool" => Kind::TBool,
        "int" => Kind::TInt,
        "real" => Kind::TReal,
        "string" => Kind::TString,
        "list" => Kind::TList,
        _ => Kind::Ident,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(text: &str) -> Vec<Kind> {
        convert(text).into_iter().map(|t| t.kind).collect()
    }

    #[test]
    fn a_type_variable_token_is_split_into_the_prime_and_its_word() {
        assert_eq!(kinds("'x"), vec![Kind::TightPrime, Kind::Ident, Kind::Eof]);
        assert_eq!(kinds("'head"), vec![Kind::TightPrime, Kind::Head, Kind::Eof]);
        assert_eq!(kinds("' x"), vec![Kind::Prime, Kind::Ident, Kind::Eof]);
    }

    #[test]
    fn the_file_name_of_include_is_marked_only_after_plain_white_space() {
        assert_eq!(kinds("include a;b"), vec![Kind::Include, Kind::FileName, Kind::Eof]);
        assert_eq!(kinds("include/*c*/ x"), vec![Kind::Include, Kind::Ident, Kind::Eof]);
        assert_eq!(kinds("include\u{3000}x")[1], Kind::Ident);
    }

    #[test]
    fn operators_and_comments() {
        assert_eq!(
            kinds("a != !b // c\n- <>"),
            vec![
                Kind::Ident,
                Kind::Op(BinOp::Ne),
                Kind::Bang,
                Kind::Ident,
                Kind::Op(BinOp::Sub),
                Kind::Op(BinOp::Concat),
                Kind::Eof
            ]
        );
    }
}
