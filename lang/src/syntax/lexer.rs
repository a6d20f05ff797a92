//! The fast token stream (logos).
//!
//! This lexer serves everything that needs tokens quickly: the fast parser
//! (`syntax::descent`), the REPL's highlighting, completion and "is this input complete?"
//! check, the formatter's comment handling, and the pre-scan that reports lexical errors
//! (unknown characters, unterminated comments and strings) with precise positions before either
//! parser sees the text. The pest grammar remains the reference parser and the error path.

use logos::Logos;

/// A CCL token.
#[derive(Logos, Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[logos(skip r"[ \t\r\n]+")]
pub enum Token {
    /// `// ...`
    #[regex(r"//[^\n]*", allow_greedy = true)]
    LineComment,
    /// `/* ... */`
    #[regex(r"/\*([^*]|\*+[^*/])*\*+/")]
    BlockComment,
    /// `/*` with no closing `*/`.
    #[token("/*", priority = 1)]
    UnterminatedComment,
    /// A string literal.
    #[regex(r#""([^"\\]|\\(.|\n))*""#)]
    Str,
    /// A `"` with no closing quote.
    #[token("\"", priority = 1)]
    UnterminatedStr,
    /// A real literal.
    #[regex(r"[0-9]*\.[0-9]+([eE][+-]?[0-9]+)?")]
    Real,
    /// An integer literal.
    #[regex(r"[0-9]+")]
    Int,
    /// An identifier.
    #[regex(r"[A-Za-z_][A-Za-z0-9_]*")]
    Ident,
    /// A type variable `'a` (only meaningful in types).
    #[regex(r"'[A-Za-z_][A-Za-z0-9_]*", priority = 1)]
    TypeVar,

    // Keywords.
    /// `include`
    #[token("include")]
    Include,
    /// `lambda`
    #[token("lambda")]
    Lambda,
    /// `true`
    #[token("true")]
    True,
    /// `false`
    #[token("false")]
    False,
    /// `let`
    #[token("let")]
    Let,
    /// `in`
    #[token("in")]
    In,
    /// `if`
    #[token("if")]
    If,
    /// `then`
    #[token("then")]
    Then,
    /// `else`
    #[token("else")]
    Else,
    /// `end`
    #[token("end")]
    End,
    /// `fun`
    #[token("fun")]
    Fun,
    /// `head`
    #[token("head")]
    Head,
    /// `tail`
    #[token("tail")]
    Tail,
    /// `external`
    #[token("external")]
    External,
    /// `program`
    #[token("program")]
    Program,
    /// `sharing`
    #[token("sharing")]
    Sharing,
    /// `compose`
    #[token("compose")]
    Compose,
    /// `needs`
    #[token("needs")]
    Needs,
    /// A type name: `unit bool int real string list`.
    #[token("unit")]
    #[token("bool")]
    #[token("int")]
    #[token("real")]
    #[token("string")]
    #[token("list")]
    TypeName,

    // Punctuation and operators.
    /// `:=`
    #[token(":=")]
    Assign,
    /// `:`
    #[token(":")]
    Colon,
    /// `;`
    #[token(";")]
    Semi,
    /// `,`
    #[token(",")]
    Comma,
    /// `(`
    #[token("(")]
    LParen,
    /// `)`
    #[token(")")]
    RParen,
    /// `{`
    #[token("{")]
    LBrace,
    /// `}`
    #[token("}")]
    RBrace,
    /// `[`
    #[token("[")]
    LBracket,
    /// `]`
    #[token("]")]
    RBracket,
    /// `...`
    #[token("...")]
    Ellipsis,
    /// `.`
    #[token(".")]
    Dot,
    /// `->`
    #[token("->")]
    Arrow,
    /// `\`, a synonym for `lambda`.
    #[token("\\")]
    Backslash,
    /// `'`, the previous-value operator.
    #[token("'")]
    Prime,
    /// A binary or prefix operator: `+ - * / % ^ & | ! < <= > >= = != << <> @ #`.
    #[token("+")]
    #[token("-")]
    #[token("*")]
    #[token("/")]
    #[token("%")]
    #[token("^")]
    #[token("&")]
    #[token("|")]
    #[token("!")]
    #[token("<")]
    #[token("<=")]
    #[token(">")]
    #[token(">=")]
    #[token("=")]
    #[token("!=")]
    #[token("<<")]
    #[token("<>")]
    #[token("@")]
    #[token("#")]
    Operator,
}

impl Token {
    /// True for keywords (including type names).
    pub fn is_keyword(self) -> bool {
        use Token::*;
        matches!(
            self,
            Include
                | Lambda
                | True
                | False
                | Let
                | In
                | If
                | Then
                | Else
                | End
                | Fun
                | Head
                | Tail
                | External
                | Program
                | Sharing
                | Compose
                | Needs
                | TypeName
        )
    }

    /// True for comments.
    pub fn is_comment(self) -> bool {
        matches!(self, Token::LineComment | Token::BlockComment)
    }
}

/// A token with its byte range; `None` marks a character the language does not know.
#[derive(Debug, Clone, PartialEq)]
pub struct Spanned {
    /// The token, or `None` for an unknown character.
    pub token: Option<Token>,
    /// Byte range in the text.
    pub range: std::ops::Range<usize>,
}

/// Every keyword of the language, for completion.
pub const KEYWORDS: &[&str] = &[
    "include", "lambda", "true", "false", "let", "in", "if", "then", "else", "end", "fun", "head", "tail", "external",
    "program", "sharing", "compose", "needs", "unit", "bool", "int", "real", "string", "list",
];

/// Tokenizes `text`. Never fails: unknown characters come out as `token: None`.
///
/// The operand of `include` (a file name: the maximal run of non-white characters) is returned
/// as one `Str`-like token of kind `Ident` so that names like `../lib/x-y.ccl` do not produce
/// spurious unknown characters.
pub fn tokenize(text: &str) -> Vec<Spanned> {
    tokens(text).collect()
}

/// The tokens of [`tokenize`], one at a time (the parser's pre-scan keeps them in its own
/// form and never needs this list).
pub fn tokens(text: &str) -> Tokens<'_> {
    Tokens { text, lex: Token::lexer(text), file_name: None }
}

/// The iterator of [`tokens`].
pub struct Tokens<'a> {
    text: &'a str,
    lex: logos::Lexer<'a, Token>,
    /// The file name found after an `include`, returned next.
    file_name: Option<Spanned>,
}

impl Iterator for Tokens<'_> {
    type Item = Spanned;

    fn next(&mut self) -> Option<Spanned> {
        if let Some(t) = self.file_name.take() {
            return Some(t);
        }
        let res = self.lex.next()?;
        let range = self.lex.span();
        Some(match res {
            Ok(Token::Include) => {
                let text = self.text;
                let rest = &text[range.end..];
                let ws = rest.len() - rest.trim_start().len();
                if ws > 0 {
                    let start = range.end + ws;
                    let len = text[start..].find(char::is_whitespace).unwrap_or(text.len() - start);
                    if len > 0 {
                        self.file_name = Some(Spanned { token: Some(Token::Ident), range: start..start + len });
                        self.lex.bump(ws + len);
                    }
                }
                Spanned { token: Some(Token::Include), range }
            }
            Ok(t) => Spanned { token: Some(t), range },
            Err(()) => Spanned { token: None, range },
        })
    }
}

/// A lexical error found by [`check`].
#[derive(Debug, Clone, PartialEq)]
pub struct LexError {
    /// What is wrong.
    pub message: String,
    /// Where (byte range).
    pub range: std::ops::Range<usize>,
    /// What to do about it.
    pub hint: Option<String>,
}

/// Finds the first lexical error: an unknown character, an unterminated `/*` comment or an
/// unterminated string literal.
pub fn check(text: &str) -> Option<LexError> {
    tokens(text).find_map(|t| token_error(text, &t))
}

/// The lexical error one token of [`tokens`]`(text)` is, if any (for callers that go through
/// the tokens themselves; [`check`] reports the first).
pub fn token_error(text: &str, t: &Spanned) -> Option<LexError> {
    match t.token {
        None => {
            let ch = text.get(t.range.clone()).and_then(|s| s.chars().next()).unwrap_or('?');
            Some(LexError {
                message: format!("unknown character {ch:?}"),
                range: t.range.clone(),
                hint: Some("remove it; CCL has no such character outside strings and comments".into()),
            })
        }
        Some(Token::UnterminatedComment) => Some(LexError {
            message: "unterminated comment".into(),
            range: t.range.clone(),
            hint: Some("close it with */ (comments do not nest)".into()),
        }),
        Some(Token::UnterminatedStr) => Some(LexError {
            message: "unterminated string literal".into(),
            range: t.range.clone(),
            hint: Some("close it with \"".into()),
        }),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(text: &str) -> Vec<Option<Token>> {
        tokenize(text).into_iter().map(|t| t.token).collect()
    }

    #[test]
    fn keywords_beat_identifiers_but_not_longer_identifiers() {
        assert_eq!(kinds("let letter"), vec![Some(Token::Let), Some(Token::Ident)]);
    }

    #[test]
    fn reals_need_digits_after_the_point() {
        assert_eq!(
            kinds("1.5 .5 1e3"),
            vec![Some(Token::Real), Some(Token::Real), Some(Token::Int), Some(Token::Ident)]
        );
        assert_eq!(kinds("3.1415927E-2"), vec![Some(Token::Real)]);
    }

    #[test]
    fn comments_and_strings() {
        assert_eq!(
            kinds("/* a */ x // b"),
            vec![Some(Token::BlockComment), Some(Token::Ident), Some(Token::LineComment)]
        );
        assert_eq!(kinds(r#""a\"b" "x//y""#), vec![Some(Token::Str), Some(Token::Str)]);
    }

    #[test]
    fn lexical_errors_are_found_with_their_position() {
        let e = check("x := 1;\n/* never closed").unwrap();
        assert_eq!(e.message, "unterminated comment");
        assert_eq!(e.range.start, 8);
        let e = check("x := 1 $ 2").unwrap();
        assert_eq!(e.message, "unknown character '$'");
        assert_eq!(e.range, 7..8);
        assert_eq!(check("s := \"open").unwrap().message, "unterminated string literal");
        assert_eq!(check("include ../lib/a$b.ccl\nx := 1"), None);
    }
}
