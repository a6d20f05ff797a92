//! What the REPL needs to know about a piece of input without parsing it, from the logos token
//! stream: whether it is a `:` command, whether it is complete (or continues on the next line),
//! and which word the cursor is on.

use ccl_lang::syntax::lexer::{Spanned, Token, tokenize};

/// True when `text` is a `:` command (its first non-blank character is `:`). Commands are one
/// line each; a `:` that starts a continuation line of a statement is not a command because the
/// statement's first line came first.
pub fn is_command(text: &str) -> bool {
    text.trim_start().starts_with(':')
}

/// The tokens of `text` that matter for structure (comments dropped).
fn significant(text: &str) -> Vec<Spanned> {
    tokenize(text).into_iter().filter(|t| !t.token.is_some_and(Token::is_comment)).collect()
}

/// Tokens after which a statement cannot end: binary and prefix operators, `:=`, `,`, `.`,
/// `->`, `\`, `'`, and keywords that must be followed by something.
fn expects_more(t: Token) -> bool {
    use Token::*;
    matches!(
        t,
        Operator
            | Assign
            | Colon
            | Comma
            | Dot
            | Arrow
            | Backslash
            | Prime
            | Lambda
            | Then
            | Else
            | In
            | Head
            | Tail
            | Fun
            | External
            | Program
            | Compose
            | Needs
            | Include
    )
}

/// Why an input is not complete yet (for the continuation decision and for hints).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pending {
    /// A `{`, `(` or `[` is still open.
    Bracket,
    /// A `let` or `if` has no `end` yet.
    Block,
    /// A string literal or a `/*` comment is still open.
    Literal,
    /// The input ends with an operator (or a keyword that needs more).
    Operator,
}

/// Why the input continues on the next line, or `None` when it is complete: unbalanced
/// `{ ( [`, a `let`/`if` without its `end`, an unterminated string or comment, or a trailing
/// operator. Input with more closing brackets or `end`s than openers is "complete" (the parser
/// reports the error). Commands are always complete.
pub fn pending(text: &str) -> Option<Pending> {
    if is_command(text) {
        return None;
    }
    let mut depth: i64 = 0;
    let mut blocks: i64 = 0;
    let mut last = None;
    for t in significant(text) {
        match t.token {
            Some(Token::LParen | Token::LBrace | Token::LBracket) => depth += 1,
            Some(Token::RParen | Token::RBrace | Token::RBracket) => {
                depth -= 1;
                if depth < 0 {
                    return None;
                }
            }
            Some(Token::Let | Token::If) => blocks += 1,
            Some(Token::End) => {
                blocks -= 1;
                if blocks < 0 {
                    return None;
                }
            }
            Some(Token::UnterminatedStr | Token::UnterminatedComment) => {
                return Some(Pending::Literal);
            }
            _ => {}
        }
        last = t.token;
    }
    if depth > 0 {
        Some(Pending::Bracket)
    } else if blocks > 0 {
        Some(Pending::Block)
    } else if last.is_some_and(expects_more) {
        Some(Pending::Operator)
    } else {
        None
    }
}

/// True when `text` can be evaluated as it is (see [`pending`]).
pub fn is_complete(text: &str) -> bool {
    pending(text).is_none()
}

/// Groups lines into inputs, the same way on a terminal and from a pipe: a `:` command is one
/// line; a statement goes on until it is complete ([`is_complete`]); blank lines between inputs
/// are skipped. So complete statements on lines of their own (a pasted block) are separate
/// inputs, as in Python, while a line that leaves a bracket, a `let` or an operator open
/// continues on the next one.
#[derive(Debug, Default)]
pub struct Grouper {
    pending: String,
}

impl Grouper {
    /// Adds one line (without its line break); returns the input it completes, if any.
    pub fn push(&mut self, line: &str) -> Option<String> {
        let line = line.strip_suffix('\r').unwrap_or(line);
        if self.pending.is_empty() {
            if is_command(line) {
                return Some(line.trim().to_string());
            }
            if is_blank(line) {
                return None;
            }
        }
        self.pending.push_str(line);
        self.pending.push('\n');
        if is_complete(&self.pending) {
            let text = std::mem::take(&mut self.pending);
            return Some(text.trim_end().to_string());
        }
        None
    }

    /// Adds text that may hold several lines (a paste, a recalled multi-line input); returns
    /// the inputs it completes, in order.
    pub fn push_text(&mut self, text: &str) -> Vec<String> {
        text.split('\n').filter_map(|l| self.push(l)).collect()
    }

    /// True when no input is under way (the next line starts a new one).
    pub fn is_empty(&self) -> bool {
        self.pending.is_empty()
    }

    /// The lines of the input under way, each ending in a newline.
    pub fn pending(&self) -> &str {
        &self.pending
    }

    /// Takes the input under way as it is (at the end of input, where an unfinished statement
    /// is evaluated so that the parser reports what is missing); `None` when there is none.
    pub fn take(&mut self) -> Option<String> {
        let text = std::mem::take(&mut self.pending);
        if is_blank(&text) { None } else { Some(text.trim_end().to_string()) }
    }

    /// Drops the input under way (Ctrl-C).
    pub fn clear(&mut self) {
        self.pending.clear();
    }
}

/// True when `text` holds nothing but white space and comments (and `;`).
pub fn is_blank(text: &str) -> bool {
    significant(text).iter().all(|t| t.token == Some(Token::Semi))
}

/// The identifier characters immediately before byte `pos`: `(start, word)`.
pub fn ident_before(line: &str, pos: usize) -> (usize, &str) {
    let pos = floor_char_boundary(line, pos);
    let head = &line[..pos];
    let start = head
        .char_indices()
        .rev()
        .take_while(|(_, c)| c.is_ascii_alphanumeric() || *c == '_')
        .last()
        .map_or(pos, |(i, _)| i);
    (start, &line[start..pos])
}

/// The largest char boundary not after `pos` (and not after the end).
pub fn floor_char_boundary(s: &str, pos: usize) -> usize {
    let mut p = pos.min(s.len());
    while !s.is_char_boundary(p) {
        p -= 1;
    }
    p
}

/// Where the cursor is, for completion.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Place {
    /// In an identifier (or at an empty word) of code.
    Code,
    /// In the file name after `include`.
    IncludeName,
    /// Inside the module string of an `external` declaration (the first string).
    NativeModule,
    /// Inside the symbol string of an `external` declaration (after the module string).
    NativeSymbol(String),
    /// Inside some other string or a comment: nothing to complete.
    Nothing,
}

/// Classifies the position `pos` of `line` for completion.
pub fn place(line: &str, pos: usize) -> Place {
    let pos = floor_char_boundary(line, pos);
    let toks = tokenize(&line[..pos]);
    let Some(last) = toks.last() else {
        return Place::Code;
    };
    let at_end = last.range.end == pos;
    // `include NAME`: the name comes out as one Ident token right after the keyword.
    if last.token == Some(Token::Include) && !at_end {
        return Place::IncludeName;
    }
    if toks.len() >= 2
        && toks[toks.len() - 2].token == Some(Token::Include)
        && at_end
        && last.token == Some(Token::Ident)
    {
        return Place::IncludeName;
    }
    if at_end && last.token.is_some_and(Token::is_comment) {
        return Place::Nothing;
    }
    if last.token == Some(Token::LineComment) {
        return Place::Nothing;
    }
    // An open string: its `"` is an UnterminatedStr token followed by ordinary tokens.
    if let Some(q) = toks.iter().rposition(|t| t.token == Some(Token::UnterminatedStr)) {
        let in_external = toks[..q].iter().any(|t| t.token == Some(Token::External));
        if !in_external {
            return Place::Nothing;
        }
        return match q.checked_sub(1).map(|i| &toks[i]) {
            Some(prev) if prev.token == Some(Token::Str) => {
                let module = &line[prev.range.clone()];
                Place::NativeSymbol(module.trim_matches('"').to_string())
            }
            _ => Place::NativeModule,
        };
    }
    if at_end && last.token == Some(Token::Str) {
        return Place::Nothing;
    }
    Place::Code
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn complete_inputs() {
        for s in [
            "1 + 2",
            "x := 5;",
            "fun sq x . x * x",
            "",
            "// just a comment",
            "{ 1, 2 }",
            ":run main",
            "  :type (",
            "x := 1 ) (",
            "end end",
        ] {
            assert!(is_complete(s), "{s:?} should be complete");
        }
    }

    #[test]
    fn continued_inputs() {
        let cases = [
            ("{ 1, 2", Pending::Bracket),
            ("f (1", Pending::Bracket),
            ("[ a := 1", Pending::Bracket),
            ("let x := 1 in x", Pending::Block),
            ("if true then 1 else 2", Pending::Block),
            ("1 +", Pending::Operator),
            ("x :=", Pending::Operator),
            ("fun f x .", Pending::Operator),
            ("\"open", Pending::Literal),
            ("/* open", Pending::Literal),
            ("1 + // comment", Pending::Operator),
            ("program main() := {\n  x := 0;\n  true : { x := x + 1 }", Pending::Bracket),
        ];
        for (s, p) in cases {
            assert_eq!(pending(s), Some(p), "{s:?}");
        }
    }

    #[test]
    fn lines_group_into_inputs() {
        let mut g = Grouper::default();
        assert_eq!(g.push_text("a1 := 1\na2 := 2\r\na3 := 3"), vec!["a1 := 1", "a2 := 2", "a3 := 3"]);
        assert!(g.is_empty());
        assert_eq!(g.push_text("{ 1,\n  2 }\n:env\nlet a := 1 in"), vec!["{ 1,\n  2 }", ":env"]);
        assert!(!g.is_empty());
        // A line starting with `:` inside a statement is part of it.
        assert_eq!(g.push(":x end"), Some("let a := 1 in\n:x end".to_string()));
        assert_eq!(g.push_text("\n  \n// note\n"), Vec::<String>::new());
        assert!(g.is_empty());
        assert_eq!(g.push("x := (1 +"), None);
        assert_eq!(g.take().as_deref(), Some("x := (1 +"));
        assert_eq!(g.take(), None);
        assert_eq!(g.push("f (1"), None);
        g.clear();
        assert_eq!(g.push("2"), Some("2".to_string()));
    }

    #[test]
    fn words_and_places() {
        assert_eq!(ident_before("x := ran", 8), (5, "ran"));
        assert_eq!(ident_before("x := ", 5), (5, ""));
        assert_eq!(ident_before("é", 1), (0, ""));
        assert_eq!(place("include sta", 11), Place::IncludeName);
        assert_eq!(place("include ", 8), Place::IncludeName);
        assert_eq!(place("map", 3), Place::Code);
        assert_eq!(place("print(\"ab", 9), Place::Nothing);
        assert_eq!(place("external real s ( real ) \"ma", 28), Place::NativeModule);
        assert_eq!(place("external real s ( real ) \"math\" \"si", 36), Place::NativeSymbol("math".into()));
        assert_eq!(place("x // co", 7), Place::Nothing);
    }
}
