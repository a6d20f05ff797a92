//! The operator-precedence (Pratt) parser: pest yields each `expr` as a flat sequence of
//! prefix operators, operands and infix operators, and this applies the reference's precedence
//! table to it, including which prefix operators may appear where.

use crate::ast::*;
use crate::diagnostic::Diagnostic;
use crate::source::{FileId, Span};

/// Binding power of an infix operator (higher binds tighter). Left associative: the right
/// operand is parsed with the same power.
fn infix_power(op: BinOp) -> u8 {
    op.level() * 10
}

/// A prefix operator's (result level, operand power). The result level decides where the
/// operator may appear (`2 ^ -1` is an error because `-e` is a level-4 form and the right operand
/// of `^` must be level 6); the operand power decides how much of what follows it takes.
fn prefix_powers(p: &Prefix) -> (u8, u8) {
    match p {
        Prefix::Lambda(_) => (1, 0),
        Prefix::Op(UnOp::Not) => (20, 29),
        Prefix::Op(UnOp::Neg | UnOp::Prev) => (40, 39),
        Prefix::Op(UnOp::Head | UnOp::Tail) => (50, 49),
    }
}

pub(crate) enum Prefix {
    Lambda(Name),
    Op(UnOp),
}

pub(crate) enum Piece {
    Prefix(Prefix, Span),
    Operand(Expr),
    Infix(BinOp, Span),
}

/// The operator-precedence parser over the flat piece sequence of one `expr`.
pub(crate) struct Pratt<I: Iterator<Item = Piece>> {
    pub(crate) pieces: std::iter::Peekable<I>,
    pub(crate) file: FileId,
}

impl<I: Iterator<Item = Piece>> Pratt<I> {
    /// Parses an operand whose infix operators bind tighter than `rbp`.
    pub(crate) fn parse(&mut self, rbp: u8) -> Result<Expr, Diagnostic> {
        let mut lhs = match self.pieces.next() {
            Some(Piece::Operand(e)) => e,
            Some(Piece::Prefix(p, span)) => {
                let (level, operand_power) = prefix_powers(&p);
                if level <= rbp {
                    let what = match &p {
                        Prefix::Lambda(_) => "lambda".to_string(),
                        Prefix::Op(op) => format!("prefix {}", op.symbol()),
                    };
                    return Err(Diagnostic::error(span, format!("syntax error: {what} cannot appear here"))
                        .with_primary_message("this operator binds more loosely than the one before it")
                        .with_hint("put the operand in parentheses, e.g. 2 ^ (-1)"));
                }
                let operand = self.parse(operand_power)?;
                let s = span.to(operand.span);
                let kind = match p {
                    Prefix::Lambda(x) => ExprKind::Lambda(x, Box::new(operand)),
                    Prefix::Op(op) => ExprKind::Unary(op, Box::new(operand)),
                };
                Expr::new(kind, s)
            }
            Some(Piece::Infix(_, span)) => {
                return Err(Diagnostic::error(span, "syntax error: expected an operand before this operator"));
            }
            None => return Err(Diagnostic::error(Span::new(self.file, 0, 0), "syntax error: expected an expression")),
        };
        while let Some(Piece::Infix(op, _)) = self.pieces.peek() {
            let op = *op;
            let power = infix_power(op);
            if power <= rbp {
                break;
            }
            self.pieces.next();
            let rhs = self.parse(power)?;
            let s = lhs.span.to(rhs.span);
            lhs = Expr::new(ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)), s);
        }
        Ok(lhs)
    }
}
