//! Expressions: the grammar's `expr`, `app` and `atom`, with precedence left to the shared
//! Pratt table exactly as the pest tree builder leaves it.

use super::Parser;
use super::tokens::{Kind, Tok};
use crate::ast::{BinOp, Expr, ExprKind, Name, UnOp};
use crate::syntax::parser::string_literal;
use crate::syntax::pratt::{Piece, Pratt, Prefix};

/// Tokens that start an `atom`. Pest's `app_arg` looks ahead for a letter, digit, `_`, `.`,
/// `"`, `(`, `{` or `[` and then needs an atom; of the tokens starting with those characters,
/// exactly these begin one (a keyword other than `true false let if` does not, nor does `.`
/// unless logos made it part of a real literal).
fn starts_atom(k: Kind) -> bool {
    use Kind::*;
    matches!(k, Ident | Int | Real | Str | True | False | Let | If | LParen | LBrace | LBracket)
}

impl Parser<'_> {
    /// `expr = prefix* app (infix prefix* app)*`, then the Pratt table.
    pub(super) fn expr(&mut self) -> Option<Expr> {
        self.nested(Self::expr_body)
    }

    fn expr_body(&mut self) -> Option<Expr> {
        let base = self.pieces.len();
        // Most expressions are a lone operand: no pieces, no Pratt pass (which would return
        // the operand unchanged).
        let mut lone = true;
        let mut rounds = 0;
        loop {
            while let Some(p) = self.prefix()? {
                self.pieces.push(p);
                lone = false;
            }
            let a = self.app()?;
            // The `expr` pair ends loose unless an infix round ended it with a tight `app`:
            // `(infix prefix* app)*` drops the skip of a round that fails, a lone `app` does
            // not.
            self.expr_tight = rounds > 0 && self.app_postfix;
            // An infix operator always starts another round in pest: `infix` matches every
            // `Kind::Op` (and nothing else: `!` alone and `->` are not infix), and if the rest
            // of the round fails, no rule can go on after an expression with an operator.
            let Kind::Op(op) = self.peek() else {
                if lone {
                    return Some(a);
                }
                self.pieces.push(Piece::Operand(a));
                break;
            };
            lone = false;
            rounds += 1;
            self.pieces.push(Piece::Operand(a));
            let t = self.bump();
            self.pieces.push(Piece::Infix(op, self.tok_span(t)));
        }
        let mut pratt = Pratt { pieces: self.pieces.drain(base..).peekable(), file: self.file };
        let e = pratt.parse(0).ok()?;
        // The Pratt table consumes every piece at power 0; the builder reports leftovers.
        if pratt.pieces.next().is_some() {
            return None;
        }
        Some(e)
    }

    /// One prefix operator, `Some(None)` if the current token is none.
    fn prefix(&mut self) -> Option<Option<Piece>> {
        let t = self.cur();
        let op = match t.kind {
            Kind::Lambda | Kind::Backslash => {
                // `lambda_head = (kw_lambda | "\\") ident "."`; when it fails, pest's `prefix*`
                // stops and `app` cannot start with either token.
                self.bump();
                let x = self.ident()?;
                let dot = self.eat(Kind::Dot)?;
                return Some(Some(Piece::Prefix(Prefix::Lambda(x), self.span(t.start, dot.end))));
            }
            Kind::Bang => UnOp::Not,
            Kind::Op(BinOp::Sub) => UnOp::Neg,
            Kind::Prime | Kind::TightPrime => UnOp::Prev,
            Kind::Head => UnOp::Head,
            Kind::Tail => UnOp::Tail,
            _ => return Some(None),
        };
        self.bump();
        Some(Some(Piece::Prefix(Prefix::Op(op), self.tok_span(t))))
    }

    /// `app = (call | atom) (field | index | app_arg)*`.
    fn app(&mut self) -> Option<Expr> {
        // Pest tries `call` first; if it fails after `name (`, the atom `name` would be followed
        // by a parenthesis that neither a paren atom nor any follower of an expression takes.
        let mut acc =
            if self.peek() == Kind::Ident && self.peek_at(1) == Kind::LParen { self.call()? } else { self.atom()? };
        // Like `expr`, the `app` pair ends tight after a field, index or argument and loose
        // after a lone head.
        self.app_postfix = false;
        loop {
            let t = self.cur();
            acc = match t.kind {
                Kind::Dot => {
                    // `field = "." ident`; a `.` that is not followed by a name starts nothing
                    // pest accepts here (a real literal `.5` is its own token).
                    self.bump();
                    let f = self.eat(Kind::Ident)?;
                    let span = acc.span.to(self.span(t.start, f.end));
                    Expr::new(ExprKind::Field(Box::new(acc), self.name(f)), span)
                }
                Kind::LBracket if !self.record_follows() => {
                    // Pest tries `index` before the record argument. It fails exactly when the
                    // bracket holds nothing or starts with `name :=` (`record_follows`), since
                    // an expression stops before `]` and `:=`; otherwise the record would fail.
                    self.bump();
                    let i = self.expr()?;
                    let rb = self.eat(Kind::RBracket)?;
                    let span = acc.span.to(self.span(t.start, rb.end));
                    Expr::new(ExprKind::Index(Box::new(acc), Box::new(i)), span)
                }
                k if starts_atom(k) => {
                    let arg = self.atom()?;
                    let span = acc.span.to(arg.span);
                    Expr::new(ExprKind::Apply(Box::new(acc), Box::new(arg)), span)
                }
                _ => return Some(acc),
            };
            self.app_postfix = true;
        }
    }

    /// At `[`: is this a record (`[]` or `[name := ...`) rather than an index?
    fn record_follows(&self) -> bool {
        match self.peek_at(1) {
            Kind::RBracket => true,
            Kind::Ident => self.peek_at(2) == Kind::Assign,
            _ => false,
        }
    }

    /// `call = ident "(" args? ")"`.
    fn call(&mut self) -> Option<Expr> {
        let n = self.bump();
        self.bump();
        let args = self.args_until(Kind::RParen)?;
        let rp = self.eat(Kind::RParen)?;
        Some(Expr::new(ExprKind::Call(self.name(n), args), self.span(n.start, rp.end)))
    }

    /// `(expr ("," expr)*)?` before the token `close` (not taken). An expression cannot start
    /// with a closing bracket, so `close` means the list is empty.
    pub(super) fn args_until(&mut self, close: Kind) -> Option<Vec<Expr>> {
        let mut args = Vec::new();
        if self.peek() == close {
            return Some(args);
        }
        args.push(self.expr()?);
        while self.eat(Kind::Comma).is_some() {
            args.push(self.expr()?);
        }
        Some(args)
    }

    /// One atom, taking its first token.
    fn atom(&mut self) -> Option<Expr> {
        let t = self.bump();
        let span = self.tok_span(t);
        let kind = match t.kind {
            Kind::Ident => ExprKind::Var(self.name(t)),
            // The same conversions as the pest builder; out of range means its diagnostic.
            Kind::Int => ExprKind::Int(self.slice(t).parse::<i64>().ok()?),
            Kind::Real => ExprKind::Real(self.slice(t).parse::<f64>().ok()?),
            Kind::Str => ExprKind::Str(string_literal(self.slice(t))),
            Kind::True => ExprKind::Bool(true),
            Kind::False => ExprKind::Bool(false),
            Kind::Let => return self.let_expr(t),
            Kind::If => return self.if_expr(t),
            Kind::LParen => {
                // Parentheses are not kept, but the tree builder widens the span to them.
                let e = self.expr()?;
                let rp = self.eat(Kind::RParen)?;
                return Some(Expr { span: self.span(t.start, rp.end), ..e });
            }
            Kind::LBrace => {
                let xs = self.args_until(Kind::RBrace)?;
                self.eat(Kind::RBrace)?;
                ExprKind::List(xs)
            }
            Kind::LBracket => ExprKind::Record(self.record_fields()?),
            _ => return None,
        };
        Some(Expr::new(kind, self.span(span.start, self.prev_end())))
    }

    /// After `[`: `(field_init ("," field_init)*)? "]"`, refusing a field given twice (the
    /// builder's error).
    fn record_fields(&mut self) -> Option<Vec<(Name, Expr)>> {
        let mut fields: Vec<(Name, Expr)> = Vec::new();
        if self.eat(Kind::RBracket).is_some() {
            return Some(fields);
        }
        loop {
            let n = self.binding()?;
            if fields.iter().any(|(m, _)| m.text == n.0.text) {
                return None;
            }
            fields.push(n);
            if self.eat(Kind::Comma).is_none() {
                break;
            }
        }
        self.eat(Kind::RBracket)?;
        Some(fields)
    }

    /// `ident ":=" expr` (a record field or a `let` binding).
    fn binding(&mut self) -> Option<(Name, Expr)> {
        let n = self.ident()?;
        self.eat(Kind::Assign)?;
        Some((n, self.expr()?))
    }

    /// After `let`: `binding ("," binding)* in expr end`.
    fn let_expr(&mut self, kw: Tok) -> Option<Expr> {
        let mut binds = vec![self.binding()?];
        while self.eat(Kind::Comma).is_some() {
            binds.push(self.binding()?);
        }
        self.eat(Kind::In)?;
        let body = self.expr()?;
        let end = self.eat(Kind::End)?;
        Some(Expr::new(ExprKind::Let(binds, Box::new(body)), self.span(kw.start, end.end)))
    }

    /// After `if`: `expr then expr else expr end`.
    fn if_expr(&mut self, kw: Tok) -> Option<Expr> {
        let c = self.expr()?;
        self.eat(Kind::Then)?;
        let a = self.expr()?;
        self.eat(Kind::Else)?;
        let b = self.expr()?;
        let end = self.eat(Kind::End)?;
        Some(Expr::new(ExprKind::If(Box::new(c), Box::new(a), Box::new(b)), self.span(kw.start, end.end)))
    }
}
