//! Laying out an expression over several lines, rustfmt's way: an expression that fits in the
//! width (and holds no comment) stays on one line; otherwise its outermost construct is broken
//! and its parts are laid out the same way, one level deeper.
//!
//! - Lists, records and argument lists: the opening bracket ends the line, one element per line
//!   (each followed by its `,`), the closing bracket on a line of its own.
//! - Binary operator chains: continued on the next lines, each continuation line starting with
//!   an operator, filled as far as the width allows.
//! - `let ... in BODY end`, `if C then A else B end`: the body (the branches) on lines of their
//!   own, one level deeper, `in`/`else`/`end` where a reader looks for them.
//! - Applications `f x {...}` and lambdas `lambda x . BODY`: the last part is laid out.
//!
//! Comments inside a broken construct stay where they were: one that stood on its own line
//! keeps a line of its own before the element it preceded, one that followed an element stays
//! at the end of that element's line. Where nothing can be broken, comments move to the end of
//! the line as before.

use super::print::Printer;
use crate::ast::*;
use crate::syntax::lexer::Token;

/// The indentation level from which nothing more is broken over lines (24 levels, 96 columns).
const MAX_BREAK_DEPTH: usize = 24;

impl Printer<'_> {
    /// Pushes `e` at the current position; `after` columns follow it on its last line.
    pub(super) fn layout(&mut self, e: &Expr, after: usize) {
        let flat = self.expr(e);
        let end = self.code_end(e.span.end as usize);
        // Nesting so deep that its indentation alone fills the width stays on one line: a
        // pathological input (a 100,000-deep `if`) must not become gigabytes of spaces.
        if self.w.indent >= MAX_BREAK_DEPTH {
            self.w.push(&flat);
            self.last_end = self.last_end.max(end);
            return;
        }
        let commented = self.keeps_comment(e);
        if commented || self.w.column() + flat.chars().count() + after > self.width {
            let done = self.broken(e, &flat, after);
            if !done {
                self.w.push(&flat);
            }
        } else {
            self.w.push(&flat);
        }
        self.last_end = self.last_end.max(end);
    }

    /// Lays `e` (printed flat as `flat`) out over several lines; false when its form cannot be
    /// broken (the caller prints it flat).
    fn broken(&mut self, e: &Expr, flat: &str, after: usize) -> bool {
        let end = self.code_end(e.span.end as usize);
        match &e.kind {
            ExprKind::List(items) if !items.is_empty() => {
                let close = self.last_token_before(end, Token::RBrace).unwrap_or(end);
                let parts: Vec<(String, &Expr)> = items.iter().map(|x| (String::new(), x)).collect();
                self.sequence("{", &parts, close, "}");
                true
            }
            ExprKind::Record(fields) if !fields.is_empty() => {
                let close = self.last_token_before(end, Token::RBracket).unwrap_or(end);
                let parts: Vec<(String, &Expr)> = fields.iter().map(|(n, x)| (format!("{} := ", n.text), x)).collect();
                self.sequence("[", &parts, close, "]");
                true
            }
            ExprKind::Call(n, args) if !args.is_empty() => {
                let Some(open) = flat.find('(') else { return false };
                let close = self.last_token_before(end, Token::RParen).unwrap_or(end);
                let close = self.closing(args.last(), Token::RParen, close);
                let head = flat[..=open].to_string();
                if head.trim_end_matches(['(', ' ']) != &*n.text {
                    return false;
                }
                let parts: Vec<(String, &Expr)> = args.iter().map(|x| (String::new(), x)).collect();
                self.sequence(&head, &parts, close, ")");
                true
            }
            ExprKind::Binary(op, ..) => {
                self.chain(e, flat, op.level(), after);
                true
            }
            ExprKind::Apply(..) => {
                let Some((head, args)) = self.spine(e) else { return false };
                self.application(head, &args, after);
                true
            }
            ExprKind::Lambda(x, body) => {
                let head = format!("lambda {} . ", x.text);
                if flat != format!("{head}{}", self.expr(body)) {
                    return false;
                }
                self.w.push(&head);
                self.layout(body, after);
                true
            }
            ExprKind::Let(binds, body) => {
                let close = self.last_token_before(end, Token::End).unwrap_or(end);
                self.let_block(e.span.start as usize, binds, body, close);
                true
            }
            ExprKind::If(c, a, b) => {
                let close = self.last_token_before(end, Token::End).unwrap_or(end);
                self.if_block(c, a, b, close);
                true
            }
            _ => false,
        }
    }

    /// `open`, then each part (`prefix` and expression) on a line of its own one level deeper,
    /// followed by `,` except the last, then the comments before `close` and `close_text` on a
    /// line of its own.
    fn sequence(&mut self, open: &str, parts: &[(String, &Expr)], close: usize, close_text: &str) {
        self.w.push(open);
        let base = self.w.indent;
        self.w.indent = base + 1;
        let n = parts.len();
        for (i, (prefix, x)) in parts.iter().enumerate() {
            let start = if prefix.is_empty() { x.span.start as usize } else { self.field_start(x) };
            self.item(start, i == 0);
            self.w.push(prefix);
            let last = i + 1 == n;
            self.layout(x, usize::from(!last));
            if !last {
                self.w.push(",");
            }
        }
        self.comments_before(close, false);
        self.w.indent = base;
        self.w.line(false);
        self.w.push(close_text);
        self.last_end = self.last_end.max(close + 1);
    }

    /// Where the field whose value is `x` starts: its name (the last identifier before `x`).
    fn field_start(&self, x: &Expr) -> usize {
        let pos = x.span.start as usize;
        self.last_token_before(pos, Token::Ident).unwrap_or(pos)
    }

    /// A binary chain `a op b op c` that does not fit: continued on the next lines, one level
    /// deeper, each continuation line starting with an operator; an operand that is itself too
    /// long is laid out in turn.
    fn chain(&mut self, e: &Expr, flat: &str, level: u8, after: usize) {
        let (first, rest) = super::breaking::chain(flat, level);
        // The operands as trees, when they print exactly as the chain's pieces (no parentheses).
        let mut operands = Vec::new();
        flatten(e, level, &mut operands);
        let by_piece = operands.len() == rest.len() + 1;
        if by_piece {
            self.piece(&first, operands[0], 0);
        } else {
            self.w.push(&first);
        }
        let base = self.w.indent;
        self.w.indent = base + 1;
        let n = rest.len();
        for (i, (op, x)) in rest.iter().enumerate() {
            let tail = if i + 1 == n { after } else { 0 };
            let tree = if by_piece { Some(operands[i + 1]) } else { None };
            // Comments before the operand stay at the end of the line they followed (or on a
            // line of their own): the operand then starts a new line, so they stay between the
            // two operands.
            let mut commented = false;
            if let Some(t) = tree {
                let prev = self.code_end(operands[i].span.end as usize);
                commented = self.comments.any_in(prev, t.span.start as usize);
                self.comments_before(t.span.start as usize, false);
            }
            let commented = commented || tree.is_some_and(|t| self.keeps_comment(t));
            let more = format!(" {op} {x}");
            if !commented && !self.w.line_closed() && self.w.column() + more.chars().count() + tail <= self.width {
                self.w.push(&more);
                if let Some(t) = tree {
                    self.last_end = self.last_end.max(self.code_end(t.span.end as usize));
                }
            } else {
                self.w.line(false);
                self.w.push(&format!("{op} "));
                match tree {
                    Some(t) => self.piece(x, t, tail),
                    None => self.w.push(x),
                }
            }
        }
        self.w.indent = base;
    }

    /// Pushes `text`, the printed form of `tree` as a part of something (an operand, an
    /// argument): laid out like `tree` when it is printed as it is or in parentheses, else as
    /// it is.
    fn piece(&mut self, text: &str, tree: &Expr, after: usize) {
        let t = self.expr(tree);
        if text == t {
            self.layout(tree, after);
        } else if text.strip_prefix('(').and_then(|r| r.strip_suffix(')')) == Some(t.as_str()) {
            self.w.push("(");
            self.layout(tree, after + 1);
            self.w.push(")");
        } else {
            self.w.push(text);
        }
    }

    /// An application `f a b c` as its head and arguments, each with its printed form
    /// (parenthesised where needed); `None` when the printed form is not simply their
    /// juxtaposition.
    fn spine<'e>(&self, e: &'e Expr) -> Option<Spine<'e>> {
        let mut args = Vec::new();
        let mut at = e;
        let mut text = self.expr(e);
        while let ExprKind::Apply(f, x) = &at.kind {
            let (ft, xt) = (self.expr(f), self.expr(x));
            let mut found = None;
            for head in [ft.clone(), format!("({ft})")] {
                for arg in [xt.clone(), format!("({xt})")] {
                    if found.is_none() && text == format!("{head} {arg}") {
                        found = Some((head.clone(), arg));
                    }
                }
            }
            let (head, arg) = found?;
            args.push((arg, &**x));
            at = f;
            // A parenthesised head is the end of the spine.
            let parenthesised = head != ft;
            text = head;
            if parenthesised {
                break;
            }
        }
        // `f (x) y`: the head is a one-argument call written with a space, which reads as (and
        // is the same tree as) an application.
        if let ExprKind::Call(n, call_args) = &at.kind
            && let [a] = call_args.as_slice()
            && text == format!("{} ({})", n.text, self.expr(a))
        {
            args.push((format!("({})", self.expr(a)), a));
            args.reverse();
            return Some(((n.text.to_string(), None), args));
        }
        args.reverse();
        Some(((text, Some(at)), args))
    }

    /// An application that does not fit. When everything but the last argument fits on the
    /// line and the last one opens a bracket or is a lambda, the last one is laid out in turn
    /// (`foldl f 0 {` ... `}`); otherwise the head stays on the line and each argument gets a
    /// line of its own, one level deeper.
    fn application(&mut self, head: (String, Option<&Expr>), args: &[(String, &Expr)], after: usize) {
        let Some(((last_text, last), init)) = args.split_last() else {
            return self.head(&head, after);
        };
        let mut prefix = head.0.clone();
        for (t, _) in init {
            prefix.push(' ');
            prefix.push_str(t);
        }
        prefix.push(' ');
        let opens = matches!(last.kind, ExprKind::List(_) | ExprKind::Record(_) | ExprKind::Lambda(..));
        let quiet = !head.1.is_some_and(|h| self.keeps_comment(h)) && init.iter().all(|(_, x)| !self.keeps_comment(x));
        if opens && quiet && self.w.column() + prefix.chars().count() + 3 <= self.width {
            self.w.push(&prefix);
            self.last_end = self.last_end.max(last.span.start as usize);
            return self.piece(last_text, last, after);
        }
        self.head(&head, 0);
        let base = self.w.indent;
        self.w.indent = base + 1;
        for (i, (t, x)) in args.iter().enumerate() {
            if i == 0 && head.1.is_none() {
                // `g (x)`, a call that reads as an application: a comment at the end of `g`'s
                // line would come between `g` and `(`, and the next run would read the call
                // `g(x)`. The comments not yet placed go after the argument instead.
                self.w.line(false);
            } else {
                self.item(x.span.start as usize, true);
            }
            self.piece(t, x, if i + 1 == args.len() { after } else { 0 });
        }
        self.w.indent = base;
    }

    /// The head of an application: laid out when it is an expression of its own.
    fn head(&mut self, head: &(String, Option<&Expr>), after: usize) {
        match head.1 {
            Some(h) => self.piece(&head.0, h, after),
            None => self.w.push(&head.0),
        }
    }

    /// `let a := x, b := y in` (the bindings one per line when they do not fit on one), the
    /// body one level deeper, `end` on a line of its own.
    fn let_block(&mut self, start: usize, binds: &[(Name, Expr)], body: &Expr, close: usize) {
        let head: Vec<String> = binds.iter().map(|(n, x)| format!("{} := {}", n.text, self.expr(x))).collect();
        let head = format!("let {} in", head.join(", "));
        let in_at = self.last_token_before(body.span.start as usize, Token::In).unwrap_or(body.span.start as usize);
        let spans = binds.iter().flat_map(|(n, x)| [(n.span.start as usize, n.span.end as usize), self.code_span(x)]);
        let bounds = std::iter::once((start, start)).chain(spans).chain([(in_at, in_at)]);
        let commented = self.gaps_commented(bounds) || binds.iter().any(|(_, x)| self.keeps_comment(x));
        let base = self.w.indent;
        if !commented && self.w.column() + head.chars().count() <= self.width {
            self.w.push(&head);
            if let Some((_, x)) = binds.last() {
                self.last_end = self.last_end.max(self.code_end(x.span.end as usize));
            }
        } else {
            self.w.push("let");
            self.w.indent = base + 1;
            for (i, (n, x)) in binds.iter().enumerate() {
                self.item(n.span.start as usize, i == 0);
                self.w.push(&format!("{} := ", n.text));
                let last = i + 1 == binds.len();
                self.layout(x, usize::from(!last));
                if !last {
                    self.w.push(",");
                }
            }
            self.comments_before(in_at, false);
            self.w.indent = base;
            self.w.line(false);
            self.w.push("in");
        }
        self.w.indent = base + 1;
        self.item(body.span.start as usize, true);
        self.layout(body, 0);
        self.comments_before(close, false);
        self.w.indent = base;
        self.w.line(false);
        self.w.push("end");
        self.last_end = self.last_end.max(close + 3);
    }

    /// `if C then`, A one level deeper, `else`, B one level deeper, `end`.
    fn if_block(&mut self, c: &Expr, a: &Expr, b: &Expr, close: usize) {
        let base = self.w.indent;
        self.w.push("if ");
        self.layout(c, 5);
        self.w.push(" then");
        self.w.indent = base + 1;
        self.item(a.span.start as usize, true);
        self.layout(a, 0);
        let else_at = self.last_token_before(b.span.start as usize, Token::Else).unwrap_or(b.span.start as usize);
        self.comments_before(else_at, false);
        self.w.indent = base;
        self.w.line(false);
        self.w.push("else");
        self.w.indent = base + 1;
        self.item(b.span.start as usize, true);
        self.layout(b, 0);
        self.comments_before(close, false);
        self.w.indent = base;
        self.w.line(false);
        self.w.push("end");
        self.last_end = self.last_end.max(close + 3);
    }
}

/// An application as its head (its printed form, and its tree unless it is the name of a
/// call written `f (x)`) and its arguments (printed form and tree).
type Spine<'e> = ((String, Option<&'e Expr>), Vec<(String, &'e Expr)>);

/// The operands of the chain of binary operators of `level` at the top of `e`, left to right
/// (the left spine: the printer parenthesises a right operand of the same level).
fn flatten<'e>(e: &'e Expr, level: u8, out: &mut Vec<&'e Expr>) {
    match &e.kind {
        ExprKind::Binary(op, l, r) if op.level() == level => {
            flatten(l, level, out);
            out.push(r);
        }
        _ => out.push(e),
    }
}

impl Printer<'_> {
    /// The code of `e` in the input: its start and the end of its last code token.
    fn code_span(&self, e: &Expr) -> (usize, usize) {
        (e.span.start as usize, self.code_end(e.span.end as usize))
    }

    /// Where the token `kind` that closes a construct starts: the first code token after its
    /// last part `last`, when it is of that kind; else `or`. The span of a construct in
    /// parentheses, `({1, 2} /* c */)`, reaches over them, but a comment before their `)` is not
    /// between the construct's parts: it goes with the parentheses, which may not be printed.
    fn closing(&self, last: Option<&Expr>, kind: Token, or: usize) -> usize {
        let Some(last) = last else { return or };
        let from = self.code_end(last.span.end as usize);
        let n = self.tokens.partition_point(|t| t.range.start < from);
        match self.tokens[n..].iter().find(|t| !t.token.is_some_and(Token::is_comment)) {
            Some(t) if t.token == Some(kind) => t.range.start,
            _ => or,
        }
    }

    /// [`Self::closing`] after `last`, as the bounds of a part.
    fn closing_at(&self, last: &Expr, kind: Token, or: usize) -> (usize, usize) {
        let close = self.closing(Some(last), kind, or);
        (close, close)
    }

    /// True when a comment not yet taken lies between two consecutive parts (`start..end`).
    fn gaps_commented(&self, parts: impl IntoIterator<Item = (usize, usize)>) -> bool {
        let mut prev: Option<usize> = None;
        for (start, end) in parts {
            if let Some(p) = prev
                && p < start
                && self.comments.any_in(p, start)
            {
                return true;
            }
            prev = Some(end);
        }
        false
    }

    /// True when `e` holds a comment that its broken layout keeps where it is: one between the
    /// parts of a list, record, argument list, operator chain, `let` or `if` (at any depth).
    /// Comments elsewhere (inside `r.f`, `-x`, ...) move to the end of the line whatever the
    /// layout, so they must not decide it, or a second run would lay the text out differently.
    pub(super) fn keeps_comment(&self, e: &Expr) -> bool {
        let (start, end) = self.code_span(e);
        if !self.comments.any_in(start, end) {
            return false;
        }
        let parts = |xs: &mut dyn Iterator<Item = &Expr>, open: usize, close: usize| {
            let spans: Vec<(usize, usize)> = xs.map(|x| self.code_span(x)).collect();
            let bounds = std::iter::once((open, open)).chain(spans.iter().copied()).chain([(close, close)]);
            self.gaps_commented(bounds)
        };
        match &e.kind {
            ExprKind::List(items) if !items.is_empty() => {
                let close = self.closing(items.last(), Token::RBrace, end);
                parts(&mut items.iter(), start, close) || items.iter().any(|x| self.keeps_comment(x))
            }
            ExprKind::Record(fields) if !fields.is_empty() => {
                let spans =
                    fields.iter().flat_map(|(n, x)| [(n.span.start as usize, n.span.end as usize), self.code_span(x)]);
                let close = self.closing(fields.last().map(|(_, x)| x), Token::RBracket, end);
                let bounds = std::iter::once((start, start)).chain(spans).chain([(close, close)]);
                self.gaps_commented(bounds) || fields.iter().any(|(_, x)| self.keeps_comment(x))
            }
            ExprKind::Call(n, args) => {
                let flat = self.expr(e);
                let head_ok = flat.find('(').is_some_and(|i| flat[..i].trim_end() == &*n.text);
                head_ok
                    && !args.is_empty()
                    && (parts(&mut args.iter(), n.span.end as usize, self.closing(args.last(), Token::RParen, end))
                        || args.iter().any(|x| self.keeps_comment(x)))
            }
            ExprKind::Binary(op, ..) => {
                let mut operands = Vec::new();
                flatten(e, op.level(), &mut operands);
                let spans: Vec<(usize, usize)> = operands.iter().map(|x| self.code_span(x)).collect();
                self.gaps_commented(spans) || operands.iter().any(|x| self.keeps_comment(x))
            }
            ExprKind::Let(binds, body) => {
                let spans = binds
                    .iter()
                    .flat_map(|(n, x)| [(n.span.start as usize, n.span.end as usize), self.code_span(x)])
                    .chain([self.code_span(body), self.closing_at(body, Token::End, end)]);
                self.gaps_commented(std::iter::once((start, start)).chain(spans))
                    || binds.iter().any(|(_, x)| self.keeps_comment(x))
                    || self.keeps_comment(body)
            }
            ExprKind::If(c, a, b) => {
                let close = self.closing_at(b, Token::End, end);
                let spans = [(start, start), self.code_span(c), self.code_span(a), self.code_span(b), close];
                self.gaps_commented(spans) || [c, a, b].iter().any(|x| self.keeps_comment(x))
            }
            ExprKind::Apply(..) => self.spine(e).is_some_and(|((_, h), args)| {
                h.is_some_and(|h| self.keeps_comment(h)) || args.iter().any(|(_, x)| self.keeps_comment(x))
            }),
            ExprKind::Lambda(x, body) => {
                self.expr(e) == format!("lambda {} . {}", x.text, self.expr(body)) && self.keeps_comment(body)
            }
            _ => false,
        }
    }
}
