//! Laying out statements and programs, with the input's comments and blank lines put back.
//!
//! Expressions are printed on one line by [`crate::pretty`] (minimal parentheses, literals as
//! written). Comments inside a construct printed on one line move to the end of that line.

use super::comments::{Comments, blank_between};
use super::writer::Writer;
use crate::ast::*;
use crate::pretty::{expr_to_string_in, string_literal, type_expr_to_string};
use crate::source::Span;
use crate::syntax::lexer::{Spanned, Token, tokenize};

/// The default widest line: longer guarded commands get one command a line, longer operator
/// chains continue on the next line.
pub const WIDTH: usize = 100;

/// The formatter's state while printing one file.
pub(crate) struct Printer<'a> {
    pub(super) src: &'a str,
    pub(super) tokens: Vec<Spanned>,
    pub(super) comments: Comments,
    pub(super) w: Writer,
    /// End of the last input text accounted for (for blank-line detection).
    pub(super) last_end: usize,
    /// The widest line wanted.
    pub(super) width: usize,
}

impl<'a> Printer<'a> {
    /// A printer for statements parsed from `src` (empty when there is no source text),
    /// aiming at lines of at most `width` columns.
    pub(crate) fn new(src: &'a str, width: usize) -> Printer<'a> {
        let tokens = tokenize(src);
        let comments = Comments::new(src, &tokens);
        Printer { src, tokens, comments, w: Writer::default(), last_end: 0, width }
    }

    /// Prints a whole file and returns the text.
    pub(crate) fn file(mut self, stmts: &[Stmt]) -> String {
        for (i, s) in stmts.iter().enumerate() {
            self.item(s.span().start as usize, i == 0);
            self.stmt(s);
        }
        self.comments_before(self.src.len(), stmts.is_empty());
        self.w.finish()
    }

    /// Emits the comments before `pos` and returns whether the next item is still the first of
    /// its block (no line was emitted).
    pub(super) fn comments_before(&mut self, pos: usize, mut first: bool) -> bool {
        while let Some(c) = self.comments.take_before(pos) {
            if c.own_line {
                let blank = !first && blank_between(self.src, self.last_end, c.start);
                self.w.comment_line(blank, &c.text);
                first = false;
            } else {
                self.w.trail(&c.text);
            }
            self.last_end = self.last_end.max(c.end);
        }
        first
    }

    /// Starts the line of an item that begins at `pos` in the input: its leading comments, a
    /// blank line if the input had one, then the (empty) line itself.
    pub(super) fn item(&mut self, pos: usize, first: bool) {
        let first = self.comments_before(pos, first);
        let blank = !first && blank_between(self.src, self.last_end, pos);
        self.w.line(blank);
    }

    /// Moves the comments before `end` (inside a construct printed on one line) to the end of
    /// the current line, and marks the construct as done.
    pub(super) fn hoist(&mut self, end: usize) {
        while let Some(c) = self.comments.take_before(end) {
            self.w.trail(&c.text);
            self.last_end = self.last_end.max(c.end);
        }
        self.last_end = self.last_end.max(end);
    }

    /// Closes a block whose `}` is at `close`: the comments before it, then `}` on its own line.
    fn close_block(&mut self, close: usize, empty: bool) {
        self.comments_before(close, empty);
        self.w.indent = self.w.indent.saturating_sub(1);
        self.w.line(false);
        self.w.push("}");
        self.last_end = self.last_end.max(close + 1);
    }

    pub(super) fn expr(&self, e: &Expr) -> String {
        expr_to_string_in(e, self.src)
    }

    /// The end of the last code token at or before `end`. Some spans reach over the white space
    /// and comments after them (pest includes them before an optional trailing part).
    pub(super) fn code_end(&self, end: usize) -> usize {
        let n = self.tokens.partition_point(|t| t.range.end <= end);
        self.tokens[..n].iter().rev().find(|t| !t.token.is_some_and(Token::is_comment)).map_or(end, |t| t.range.end)
    }

    fn stmt(&mut self, s: &Stmt) {
        let end = self.code_end(s.span().end as usize);
        match s {
            Stmt::Include { name, .. } => {
                self.w.push("include ");
                self.w.push(name);
            }
            Stmt::Expr(e) => self.wrapped("", e, ";"),
            Stmt::Assign(lv, e) => {
                let prefix = format!("{} := ", self.lvalue(lv));
                self.wrapped(&prefix, e, ";");
            }
            Stmt::Fun(f) => {
                let params: Vec<&str> = f.params.iter().map(Name::as_str).collect();
                let prefix = format!("fun {} {} . ", f.name.text, params.join(" "));
                self.wrapped(&prefix, &f.body, ";");
            }
            Stmt::External(x) => {
                let t = self.external(x);
                if self.w.column() + t.chars().count() <= self.width {
                    self.w.push(&t);
                } else {
                    self.external_wrapped(x);
                }
            }
            Stmt::Program(p) => {
                let params: Vec<&str> = p.params.iter().map(Name::as_str).collect();
                self.w.push(&format!("program {}({}) := ", p.name.text, params.join(", ")));
                self.prog(&p.body);
                self.w.push(";");
            }
            Stmt::SharingGroup(g) => self.filled(&format!("sharing {} := ", g.name.text), &g.members, ";"),
        }
        self.hoist(end);
    }

    fn external(&self, x: &ExternalDecl) -> String {
        let mut params: Vec<String> = x.params.iter().map(type_expr_to_string).collect();
        if x.varargs {
            params.push("...".into());
        }
        let params = if params.is_empty() { "( )".to_string() } else { format!("( {} )", params.join(", ")) };
        format!(
            "external {} {} {} {} {};",
            type_expr_to_string(&x.ret),
            x.name.text,
            params,
            self.string(&x.module, x.module_span),
            self.string(&x.symbol, x.symbol_span)
        )
    }

    /// An external declaration too long for one line: a record return type one field a line,
    /// then the parameter types one a line if they still do not fit.
    fn external_wrapped(&mut self, x: &ExternalDecl) {
        let base = self.w.indent;
        match &x.ret.kind {
            TypeExprKind::Record(fields, open) if !fields.is_empty() => {
                self.w.push("external [");
                self.w.indent = base + 1;
                let n = fields.len();
                for (i, (name, t)) in fields.iter().enumerate() {
                    self.w.line(false);
                    let comma = if i + 1 < n || *open { "," } else { "" };
                    self.w.push(&format!("{} := {}{comma}", name.text, type_expr_to_string(t)));
                }
                if *open {
                    self.w.line(false);
                    self.w.push("...");
                }
                self.w.indent = base;
                self.w.line(false);
                self.w.push("]");
            }
            _ => self.w.push(&format!("external {}", type_expr_to_string(&x.ret))),
        }
        let mut params: Vec<String> = x.params.iter().map(type_expr_to_string).collect();
        if x.varargs {
            params.push("...".into());
        }
        let tail = format!(" {} {};", self.string(&x.module, x.module_span), self.string(&x.symbol, x.symbol_span));
        let one = if params.is_empty() { "( )".to_string() } else { format!("( {} )", params.join(", ")) };
        let head = format!(" {} ", x.name.text);
        if params.is_empty() || self.w.column() + head.len() + one.chars().count() + tail.chars().count() <= self.width
        {
            self.w.push(&format!("{head}{one}{tail}"));
            return;
        }
        self.w.push(&format!("{head}("));
        self.w.indent = base + 1;
        let n = params.len();
        for (i, p) in params.iter().enumerate() {
            self.w.line(false);
            self.w.push(&format!("{p}{}", if i + 1 < n { "," } else { "" }));
        }
        self.w.indent = base;
        self.w.line(false);
        self.w.push(&format!("){tail}"));
    }

    /// A string literal as written at `span`, or from its value.
    fn string(&self, value: &str, span: Span) -> String {
        if let Some(text) = self.src.get(span.range())
            && let [t] = tokenize(text).as_slice()
            && t.token == Some(Token::Str)
            && t.range == (0..text.len())
        {
            return text.to_string();
        }
        string_literal(value)
    }

    fn lvalue(&self, lv: &LValue) -> String {
        let mut s = lv.root.text.to_string();
        for a in &lv.path {
            match a {
                Accessor::Field(f) => {
                    s.push('.');
                    s.push_str(&f.text);
                }
                Accessor::Index(i) => {
                    s.push('[');
                    s.push_str(&self.expr(i));
                    s.push(']');
                }
            }
        }
        s
    }

    fn command(&self, c: &Command) -> String {
        match c {
            Command::Assign(lv, e) => format!("{} := {}", self.lvalue(lv), self.expr(e)),
            Command::Expr(e) => self.expr(e),
        }
    }

    /// Prints a command with `suffix`, continued on the next lines if it is too long.
    fn wrapped_command(&mut self, c: &Command, suffix: &str) {
        match c {
            Command::Assign(lv, e) => {
                let prefix = format!("{} := ", self.lvalue(lv));
                self.wrapped(&prefix, e, suffix);
            }
            Command::Expr(e) => self.wrapped("", e, suffix),
        }
    }

    /// Pushes `prefix`, the expression and `suffix`, the expression laid out over several lines
    /// when it does not fit in the width or holds comments (see [`super::layout`]).
    fn wrapped(&mut self, prefix: &str, e: &Expr, suffix: &str) {
        self.w.push(prefix);
        self.layout(e, suffix.chars().count());
        self.w.push(suffix);
    }

    /// Pushes `head` and the names separated by `, `, then `tail`, continuing on the next lines
    /// (one level deeper) when they do not fit.
    pub(super) fn filled(&mut self, head: &str, names: &[Name], tail: &str) {
        self.w.push(head);
        let base = self.w.indent;
        self.w.indent = base + 1;
        for (i, n) in names.iter().enumerate() {
            let sep = if i + 1 < names.len() { "," } else { tail };
            let word = format!("{}{sep}", n.text);
            if i == 0 {
                self.w.push(&word);
            } else if self.w.column() + 1 + word.chars().count() <= self.width {
                self.w.push(&format!(" {word}"));
            } else {
                self.w.line(false);
                self.w.push(&word);
            }
        }
        self.w.indent = base;
    }

    fn args(&self, args: &[Expr]) -> String {
        args.iter().map(|a| self.expr(a)).collect::<Vec<_>>().join(", ")
    }

    fn prog(&mut self, p: &Prog) {
        match p {
            Prog::Atomic(stats, span) => self.atomic(stats, *span),
            Prog::Instance(n, args, _) => {
                let t = format!("{}({})", n.text, self.args(args));
                self.w.push(&t);
            }
            Prog::Plus(..) => self.plus(p, false),
            Prog::Compose(c) => {
                let t = format!(
                    "compose {} in {} : {}({})",
                    c.var.text,
                    self.expr(&c.list),
                    c.program.text,
                    self.args(&c.args)
                );
                self.w.push(&t);
                self.sharing(&c.sharing);
            }
        }
    }

    /// `p + q sharing ...`. Too long for the line (or `force`d, by the `+` it is the left part
    /// of): each `+ q() sharing ...` on a line of its own, one level deeper (its sharing list
    /// continued one more level deeper), every `+` of the chain alike.
    fn plus(&mut self, p: &Prog, force: bool) {
        let Prog::Plus(l, r, sharing, _) = p else { return self.prog(p) };
        let base = self.w.indent;
        let broken = force || self.prog_text(p).is_some_and(|t| self.w.column() + t.chars().count() + 1 > self.width);
        // `(compose ...) + q()`: the parentheses are not needed, but show where the
        // compose ends.
        let left_compose = matches!(**l, Prog::Compose(_));
        if left_compose {
            self.w.push("(");
        }
        if matches!(**l, Prog::Plus(..)) {
            self.plus(l, broken);
        } else {
            self.prog(l);
        }
        if left_compose {
            self.w.push(")");
        }
        if broken {
            self.w.indent = base + 1;
            self.w.line(false);
            self.w.push("+ ");
        } else {
            self.w.push(" + ");
        }
        let paren = matches!(**r, Prog::Plus(..) | Prog::Compose(_));
        if paren {
            self.w.push("(");
        }
        self.prog(r);
        if paren {
            self.w.push(")");
        }
        self.sharing(sharing);
        self.w.indent = base;
    }

    /// ` sharing a, b, ...`, continued on the next lines (one level deeper) when too long.
    fn sharing(&mut self, names: &[Name]) {
        if !names.is_empty() {
            self.filled(" sharing ", names, "");
        }
    }

    /// A composition on one line, or `None` when it holds a `{ ... }` block.
    fn prog_text(&self, p: &Prog) -> Option<String> {
        let sharing = |names: &[Name]| {
            if names.is_empty() {
                String::new()
            } else {
                let names: Vec<&str> = names.iter().map(Name::as_str).collect();
                format!(" sharing {}", names.join(", "))
            }
        };
        Some(match p {
            Prog::Atomic(..) => return None,
            Prog::Instance(n, args, _) => format!("{}({})", n.text, self.args(args)),
            Prog::Plus(l, r, names, _) => {
                let l = self.prog_text(l)?;
                let r = self.prog_text(r)?;
                format!("{l} + {r}{}", sharing(names))
            }
            Prog::Compose(c) => format!(
                "compose {} in {} : {}({}){}",
                c.var.text,
                self.expr(&c.list),
                c.program.text,
                self.args(&c.args),
                sharing(&c.sharing)
            ),
        })
    }

    fn atomic(&mut self, stats: &[ProgStat], span: Span) {
        let (start, end) = (span.start as usize, span.end as usize);
        if stats.is_empty() && !self.comments.any_in(start, end) {
            self.w.push("{ }");
            self.last_end = self.last_end.max(end);
            return;
        }
        self.w.push("{");
        self.last_end = self.last_end.max(start + 1);
        self.w.indent += 1;
        for (i, s) in stats.iter().enumerate() {
            self.item(self.pstat_start(s), i == 0);
            self.pstat(s);
        }
        self.close_block(end.saturating_sub(1), stats.is_empty());
    }

    /// Where a program statement starts in the input.
    fn pstat_start(&self, s: &ProgStat) -> usize {
        match s {
            ProgStat::Init(c) => c.span().start as usize,
            ProgStat::Guarded(g) => g.span.start as usize,
            ProgStat::Needs(names) => {
                let first = names.first().map_or(0, |n| n.span.start as usize);
                self.last_token_before(first, Token::Needs).unwrap_or(first)
            }
        }
    }

    fn pstat(&mut self, s: &ProgStat) {
        match s {
            ProgStat::Init(c) => {
                self.wrapped_command(c, ";");
                self.hoist(c.span().end as usize);
            }
            ProgStat::Needs(names) => {
                self.filled("needs ", names, ";");
                self.hoist(names.last().map_or(0, |n| n.span.end as usize));
            }
            ProgStat::Guarded(g) => self.guarded(g),
        }
    }

    /// Start of the last token of kind `kind` that ends at or before `pos`.
    pub(super) fn last_token_before(&self, pos: usize, kind: Token) -> Option<usize> {
        let n = self.tokens.partition_point(|t| t.range.end <= pos);
        self.tokens[..n].iter().rev().find(|t| t.token == Some(kind)).map(|t| t.range.start)
    }

    fn guarded(&mut self, g: &GuardedCommand) {
        let (start, end) = (g.span.start as usize, self.code_end(g.span.end as usize));
        let guard = self.expr(&g.guard);
        let cmds: Vec<String> = g.body.iter().map(|c| self.command(c)).collect();
        let one = format!("{guard} : {{ {} }};", cmds.join(", "));
        // Comments between `}` and `;` do not count: they end up after the `;` either way.
        let close = self.last_token_before(end, Token::RBrace).unwrap_or(end);
        if !self.comments.any_in(start, close) && self.w.column() + one.chars().count() <= self.width {
            self.w.push(&one);
            self.hoist(end);
            return;
        }
        self.wrapped("", &g.guard, " : {");
        self.w.indent += 1;
        self.hoist(g.guard.span.end as usize);
        for (i, c) in g.body.iter().enumerate() {
            self.item(c.span().start as usize, i == 0);
            self.wrapped_command(c, if i + 1 < g.body.len() { "," } else { "" });
            self.hoist(c.span().end as usize);
        }
        self.close_block(close, false);
        self.w.push(";");
    }
}
