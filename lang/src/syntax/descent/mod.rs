//! The fast parser: recursive descent over the logos tokens, the first thing
//! [`parse_file`](crate::syntax::parse_file) and [`parse_expr`](crate::syntax::parse_expr) try.
//!
//! The pest grammar stays the reference and the error path. This parser builds exactly the
//! tree the pest tree builder builds, every span included, or gives up (`None`): on a syntax
//! error, a literal out of range, a field given twice, a bad assignment target, nesting deeper
//! than it recurses, or a spelling it does not handle (`\x.5`, where logos reads `.5` as one
//! token). The caller then parses again with pest, so every diagnostic is pest's, unchanged.
//!
//! Giving up is always safe; accepting is not. So every decision mirrors the PEG: a loop stops
//! only on a token that cannot start another round of pest's loop, and an alternative is taken
//! only where pest's earlier alternatives are sure to fail. The comments at each decision say
//! why. `lang/tests/descent.rs` compares both parsers on every `.ccl` file of the repository,
//! on generated programs and on mutants.

mod decl;
mod expr;
mod tokens;

use crate::ast::{Expr, Name, Stmt};
use crate::source::{FileId, Span};
use crate::syntax::pratt::Piece;
use rustc_hash::FxHashMap;
use std::rc::Rc;
pub(crate) use tokens::Tokens;
use tokens::{Kind, Tok};

/// How deep expressions, types and programs may nest before the parser gives up (and pest
/// takes over). The pre-scan refuses trees deeper than `MAX_TREE_DEPTH`, so in practice this
/// parser takes every nesting the pre-scan lets through (deep `let` and `if` included, which
/// pest parses slowly).
const MAX_DEPTH: usize = crate::syntax::parser::MAX_TREE_DEPTH + 8;

/// Parses a whole file from its tokens (as the pre-scan collected them); `None` when pest must
/// decide.
pub(crate) fn parse_file(file: FileId, text: &str, toks: Tokens) -> Option<Vec<Stmt>> {
    let mut p = Parser::new(file, text, toks);
    p.file()
}

/// Parses a single expression (the whole text) from its tokens; `None` when pest must decide.
pub(crate) fn parse_expr(file: FileId, text: &str, toks: Tokens) -> Option<Expr> {
    let mut p = Parser::new(file, text, toks);
    let e = p.expr()?;
    (p.peek() == Kind::Eof).then_some(e)
}

/// The cursor over the token array and the scratch space of the expression parser.
struct Parser<'a> {
    text: &'a str,
    file: FileId,
    /// Never empty: the last token is `Eof`, and `pos` never moves past it.
    toks: Vec<Tok>,
    pos: usize,
    /// The flat prefix/operand/infix sequences of the expressions being parsed, innermost on
    /// top; each expression hands its own stretch to the shared Pratt table.
    pieces: Vec<Piece>,
    depth: usize,
    /// One shared text per distinct name: a large file names the same few variables over and
    /// over, and one allocation per occurrence was a tenth of the parse (and of dropping it).
    names: FxHashMap<&'a str, Rc<str>>,
    /// Whether the last `app` parsed had a field, index or argument after its head.
    app_postfix: bool,
    /// Whether the last `expr` parsed ends tight (see [`Parser::pair_end`]).
    expr_tight: bool,
}

impl<'a> Parser<'a> {
    fn new(file: FileId, text: &'a str, toks: Tokens) -> Parser<'a> {
        Parser {
            text,
            file,
            toks: toks.toks,
            pos: 0,
            pieces: Vec::new(),
            names: FxHashMap::default(),
            depth: 0,
            app_postfix: false,
            expr_tight: false,
        }
    }

    /// The current token.
    fn cur(&self) -> Tok {
        self.toks.get(self.pos).copied().unwrap_or(Tok { kind: Kind::Eof, start: 0, end: 0 })
    }

    /// The kind of the current token.
    fn peek(&self) -> Kind {
        self.cur().kind
    }

    /// The kind of the token `n` places ahead.
    fn peek_at(&self, n: usize) -> Kind {
        self.toks.get(self.pos + n).map_or(Kind::Eof, |t| t.kind)
    }

    /// Takes the current token (the end of the text stays current).
    fn bump(&mut self) -> Tok {
        let t = self.cur();
        if t.kind != Kind::Eof {
            self.pos += 1;
        }
        t
    }

    /// Takes the current token if it is a `kind`.
    fn eat(&mut self, kind: Kind) -> Option<Tok> {
        if self.peek() == kind { Some(self.bump()) } else { None }
    }

    /// The end of the last token taken: where a pest pair that ends here ends (pest never
    /// counts trailing white space or comments into a pair).
    fn prev_end(&self) -> u32 {
        match self.pos.checked_sub(1).and_then(|i| self.toks.get(i)) {
            Some(t) => t.end,
            None => 0,
        }
    }

    /// Where a pest pair that has just been parsed ends. Pest skips white space and comments
    /// between the parts of a rule, before trying each part; when the last part is optional
    /// or repeated and matched nothing, the skip stays, and the pair runs to the start of the
    /// next token ("loose"). Otherwise it ends with the last token taken ("tight").
    fn pair_end(&self, tight: bool) -> u32 {
        if tight { self.prev_end() } else { self.cur().start }
    }

    fn span(&self, start: u32, end: u32) -> Span {
        Span { file: self.file, start, end }
    }

    /// The span from `start` to the end of the last token taken.
    fn span_from(&self, start: u32) -> Span {
        self.span(start, self.prev_end())
    }

    fn tok_span(&self, t: Tok) -> Span {
        self.span(t.start, t.end)
    }

    fn slice(&self, t: Tok) -> &'a str {
        self.text.get(t.start as usize..t.end as usize).unwrap_or("")
    }

    fn name(&mut self, t: Tok) -> Name {
        let s = self.slice(t);
        let text = self.names.entry(s).or_insert_with(|| Rc::from(s)).clone();
        Name { text, span: self.tok_span(t) }
    }

    /// Takes a name token.
    fn ident(&mut self) -> Option<Name> {
        let t = self.eat(Kind::Ident)?;
        Some(self.name(t))
    }

    /// Names separated by commas (at least one).
    fn ident_list(&mut self) -> Option<Vec<Name>> {
        let mut names = vec![self.ident()?];
        while self.eat(Kind::Comma).is_some() {
            names.push(self.ident()?);
        }
        Some(names)
    }

    /// Runs `f` one level deeper, giving up past [`MAX_DEPTH`].
    fn nested<T>(&mut self, f: impl FnOnce(&mut Self) -> Option<T>) -> Option<T> {
        if self.depth >= MAX_DEPTH {
            return None;
        }
        self.depth += 1;
        let r = f(self);
        self.depth -= 1;
        r
    }
}
