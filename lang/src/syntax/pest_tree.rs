//! The reference parser: pest's grammar (`grammar.pest`), and the builder that turns its tree
//! into the [`ast`](crate::ast) (applying the operator table with the Pratt parser over the flat
//! operand/operator sequences the grammar yields). Every syntax diagnostic comes from here.

use crate::ast::*;
use crate::diagnostic::Diagnostic;
use crate::source::{FileId, Span};
use crate::syntax::parser::{lvalue, string_literal};
use crate::syntax::pest_errors::pest_error;
use crate::syntax::pratt::{Piece, Pratt, Prefix};
use pest::Parser as _;
use pest::iterators::Pair;
use std::rc::Rc;

#[derive(pest_derive::Parser)]
#[grammar = "syntax/grammar.pest"]
struct Grammar;

type P<'i> = Pair<'i, Rule>;

/// The work a pest parse may do, in rule and combinator entries per byte of input (plus
/// [`MIN_CALLS`]). pest backtracks without memoising, so some broken inputs cost exponential
/// time: a dozen unclosed calls like `print(tostring([ a := 1, b :=` on successive lines took
/// 100 s for 400 bytes, since every level is tried as a call and again as an application.
/// Valid files need far less: every file of `lang/tests/descent.rs` (the repository's and the
/// benchmark's generated 3.6 MB one) parses with 30 per byte, not with 10.
pub(crate) const CALLS_PER_BYTE: usize = 500;
/// The budget of a short input.
const MIN_CALLS: usize = 200_000;

/// `Grammar::parse` within the call budget. pest's limit is one setting for the whole
/// process, so parses that set it take turns (pest only parses what the fast parser gave up
/// on: erroneous input, mostly).
fn parse_bounded(rule: Rule, text: &str) -> Result<pest::iterators::Pairs<'_, Rule>, pest::error::Error<Rule>> {
    static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _turn = TURN.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    pest::set_call_limit(std::num::NonZeroUsize::new(
        text.len().saturating_mul(CALLS_PER_BYTE).saturating_add(MIN_CALLS),
    ));
    let r = Grammar::parse(rule, text);
    pest::set_call_limit(None);
    r
}

/// Parses a whole file with the pest grammar (see [`crate::syntax::parse_file`]).
pub(super) fn pest_file(file: FileId, text: &str) -> Result<Vec<Stmt>, Diagnostic> {
    let pairs = parse_bounded(Rule::file, text).map_err(|e| pest_error(file, text, e))?;
    let b = Builder { file };
    let mut out = Vec::new();
    for p in pairs.flat_map(|p| p.into_inner()) {
        match p.as_rule() {
            Rule::EOI | Rule::semi => {}
            _ => out.push(b.stmt(p)?),
        }
    }
    Ok(out)
}

/// Parses one expression with the pest grammar (see [`crate::syntax::parse_expr`]).
pub(super) fn pest_expr(file: FileId, text: &str) -> Result<Expr, Diagnostic> {
    let mut pairs = parse_bounded(Rule::expr_only, text).map_err(|e| pest_error(file, text, e))?;
    let top = pairs.next().and_then(|p| p.into_inner().next());
    match top {
        Some(p) => Builder { file }.expr(p),
        None => Err(Diagnostic::error(Span::new(file, 0, 0), "expected an expression")),
    }
}

struct Builder {
    file: FileId,
}

fn is_delimiter(r: Rule) -> bool {
    use Rule::*;
    matches!(
        r,
        kw_lambda
            | kw_let
            | kw_in
            | kw_if
            | kw_then
            | kw_else
            | kw_end
            | kw_fun
            | kw_external
            | kw_program
            | kw_sharing
            | kw_compose
            | kw_needs
            | colon
    )
}

fn inner(p: P<'_>) -> impl Iterator<Item = P<'_>> {
    p.into_inner().filter(|c| !is_delimiter(c.as_rule()))
}

impl Builder {
    fn span(&self, p: &P<'_>) -> Span {
        let s = p.as_span();
        Span::new(self.file, s.start(), s.end())
    }

    fn name(&self, p: P<'_>) -> Name {
        Name { text: Rc::from(p.as_str()), span: self.span(&p) }
    }

    fn err(&self, span: Span, msg: impl Into<String>) -> Diagnostic {
        Diagnostic::error(span, msg)
    }

    fn stmt(&self, p: P<'_>) -> Result<Stmt, Diagnostic> {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::include => {
                let name = inner(p).next().map(|n| n.as_str().to_string()).unwrap_or_default();
                Ok(Stmt::Include { name, span, file: None })
            }
            Rule::fun_decl => {
                let mut it = inner(p);
                let name = self.name(it.next().ok_or_else(|| self.err(span, "missing name"))?);
                let mut params = Vec::new();
                let mut body = None;
                for c in it {
                    match c.as_rule() {
                        Rule::ident => params.push(self.name(c)),
                        _ => body = Some(self.expr(c)?),
                    }
                }
                let body = body.ok_or_else(|| self.err(span, "missing function body"))?;
                Ok(Stmt::Fun(FunDecl { name, params, body, span }))
            }
            Rule::external_decl => self.external(p).map(Stmt::External),
            Rule::program_decl => self.program_decl(p).map(Stmt::Program),
            Rule::sharing_group => {
                let mut names = inner(p).map(|n| self.name(n));
                let name = names.next().ok_or_else(|| self.err(span, "missing group name"))?;
                Ok(Stmt::SharingGroup(SharingGroup { name, members: names.collect(), span }))
            }
            Rule::command => match self.command(p)? {
                Command::Assign(l, e) => Ok(Stmt::Assign(l, e)),
                Command::Expr(e) => Ok(Stmt::Expr(e)),
            },
            r => Err(self.err(span, format!("unexpected {r:?}"))),
        }
    }

    fn external(&self, p: P<'_>) -> Result<ExternalDecl, Diagnostic> {
        let span = self.span(&p);
        let mut it = inner(p);
        let ret = self.type_expr(it.next().ok_or_else(|| self.err(span, "missing type"))?)?;
        let name = self.name(it.next().ok_or_else(|| self.err(span, "missing name"))?);
        let mut params = Vec::new();
        let mut varargs = false;
        let mut strings = Vec::new();
        for c in it {
            match c.as_rule() {
                Rule::ext_params => {
                    let items: Vec<_> = c.into_inner().collect();
                    let n = items.len();
                    for (i, t) in items.into_iter().enumerate() {
                        if t.as_rule() == Rule::varargs {
                            if i + 1 != n {
                                return Err(self.err(self.span(&t), "'...' must be the last parameter type"));
                            }
                            varargs = true;
                        } else {
                            params.push(self.type_expr(t)?);
                        }
                    }
                }
                Rule::string => strings.push((self.string_value(&c), self.span(&c))),
                _ => {}
            }
        }
        let (module, module_span) = strings.first().cloned().unwrap_or_default();
        let (symbol, symbol_span) = strings.get(1).cloned().unwrap_or_default();
        Ok(ExternalDecl {
            ret,
            name,
            params,
            varargs,
            module: module.to_string(),
            symbol: symbol.to_string(),
            module_span,
            symbol_span,
            span,
        })
    }

    fn type_expr(&self, p: P<'_>) -> Result<TypeExpr, Diagnostic> {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::type_expr => {
                let mut it = p.into_inner();
                let first = it.next().ok_or_else(|| self.err(span, "missing type"))?;
                let arg = self.type_expr(first)?;
                match it.next() {
                    Some(res) => {
                        let res = self.type_expr(res)?;
                        Ok(TypeExpr { kind: TypeExprKind::Fun(Box::new(arg), Box::new(res)), span })
                    }
                    None => Ok(arg),
                }
            }
            Rule::type_app => {
                let mut it = p.into_inner();
                let first = it.next().ok_or_else(|| self.err(span, "missing type"))?;
                let mut t = self.type_expr(first)?;
                for l in it {
                    let s = t.span.to(self.span(&l));
                    t = TypeExpr { kind: TypeExprKind::List(Box::new(t)), span: s };
                }
                Ok(t)
            }
            Rule::type_var => Ok(TypeExpr { kind: TypeExprKind::Var(Rc::from(&p.as_str()[1..])), span }),
            Rule::t_unit => Ok(TypeExpr { kind: TypeExprKind::Unit, span }),
            Rule::t_bool => Ok(TypeExpr { kind: TypeExprKind::Bool, span }),
            Rule::t_int => Ok(TypeExpr { kind: TypeExprKind::Int, span }),
            Rule::t_real => Ok(TypeExpr { kind: TypeExprKind::Real, span }),
            Rule::t_string => Ok(TypeExpr { kind: TypeExprKind::Str, span }),
            Rule::record_type => {
                let mut fields = Vec::new();
                let mut open = false;
                for c in p.into_inner() {
                    match c.as_rule() {
                        Rule::open_row => open = true,
                        _ => {
                            let mut it = c.into_inner();
                            let n = self.name(it.next().ok_or_else(|| self.err(span, "missing field"))?);
                            let t = self.type_expr(it.next().ok_or_else(|| self.err(span, "missing type"))?)?;
                            fields.push((n, t));
                        }
                    }
                }
                Ok(TypeExpr { kind: TypeExprKind::Record(fields, open), span })
            }
            r => Err(self.err(span, format!("unexpected {r:?} in a type"))),
        }
    }

    fn program_decl(&self, p: P<'_>) -> Result<ProgramDecl, Diagnostic> {
        let span = self.span(&p);
        let mut it = inner(p);
        let name = self.name(it.next().ok_or_else(|| self.err(span, "missing name"))?);
        let mut params = Vec::new();
        let mut body = None;
        for c in it {
            match c.as_rule() {
                Rule::params => params = c.into_inner().map(|n| self.name(n)).collect(),
                Rule::prog => body = Some(self.prog(c)?),
                _ => {}
            }
        }
        let body = body.ok_or_else(|| self.err(span, "missing program body"))?;
        Ok(ProgramDecl { name, params, body, span })
    }

    fn prog(&self, p: P<'_>) -> Result<Prog, Diagnostic> {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::prog => {
                let mut it = p.into_inner();
                let head = it.next().ok_or_else(|| self.err(span, "missing program"))?;
                let mut acc = self.prog(head)?;
                for tail in it {
                    let mut parts = tail.into_inner();
                    let right = self.prog(parts.next().ok_or_else(|| self.err(span, "missing program"))?)?;
                    let sharing = match parts.next() {
                        Some(s) => self.sharing(s),
                        None => Vec::new(),
                    };
                    let s = acc.span().to(right.span());
                    let s = sharing.last().map_or(s, |n| s.to(n.span));
                    acc = Prog::Plus(Box::new(acc), Box::new(right), sharing, s);
                }
                Ok(acc)
            }
            Rule::atomic => {
                let mut stats = Vec::new();
                for c in p.into_inner() {
                    stats.push(self.pstat(c)?);
                }
                Ok(Prog::Atomic(stats.into(), span))
            }
            Rule::instance => {
                let mut it = p.into_inner();
                let name = self.name(it.next().ok_or_else(|| self.err(span, "missing name"))?);
                let args = match it.next() {
                    Some(a) => self.args(a)?,
                    None => Vec::new(),
                };
                Ok(Prog::Instance(name, args, span))
            }
            Rule::compose => {
                let mut it = inner(p);
                let var = self.name(it.next().ok_or_else(|| self.err(span, "missing name"))?);
                let list = self.expr(it.next().ok_or_else(|| self.err(span, "missing list"))?)?;
                let program = self.name(it.next().ok_or_else(|| self.err(span, "missing program"))?);
                let mut args = Vec::new();
                let mut sharing = Vec::new();
                for c in it {
                    match c.as_rule() {
                        Rule::args => args = self.args(c)?,
                        Rule::sharing => sharing = self.sharing(c),
                        _ => {}
                    }
                }
                Ok(Prog::Compose(Box::new(ComposeProg { var, list, program, args, sharing, span })))
            }
            r => Err(self.err(span, format!("unexpected {r:?} in a program"))),
        }
    }

    fn sharing(&self, p: P<'_>) -> Vec<Name> {
        inner(p).map(|n| self.name(n)).collect()
    }

    fn args(&self, p: P<'_>) -> Result<Vec<Expr>, Diagnostic> {
        p.into_inner().map(|e| self.expr(e)).collect()
    }

    fn pstat(&self, p: P<'_>) -> Result<ProgStat, Diagnostic> {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::needs => Ok(ProgStat::Needs(inner(p).map(|n| self.name(n)).collect())),
            Rule::stat => {
                let mut it = p.into_inner();
                let first = self.expr(it.next().ok_or_else(|| self.err(span, "missing expression"))?)?;
                match it.next() {
                    Some(g) if g.as_rule() == Rule::guard_body => {
                        let mut body = Vec::new();
                        for c in g.into_inner() {
                            if c.as_rule() == Rule::command {
                                body.push(self.command(c)?);
                            }
                        }
                        Ok(ProgStat::Guarded(GuardedCommand { guard: first, body, span }))
                    }
                    Some(_assign) => {
                        let rhs = self.expr(it.next().ok_or_else(|| self.err(span, "missing value"))?)?;
                        Ok(ProgStat::Init(Command::Assign(lvalue(first)?, rhs)))
                    }
                    None => Ok(ProgStat::Init(Command::Expr(first))),
                }
            }
            r => Err(self.err(span, format!("unexpected {r:?} in a program"))),
        }
    }

    fn command(&self, p: P<'_>) -> Result<Command, Diagnostic> {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let first = self.expr(it.next().ok_or_else(|| self.err(span, "missing expression"))?)?;
        match (it.next(), it.next()) {
            (Some(_assign), Some(rhs)) => {
                let rhs = self.expr(rhs)?;
                Ok(Command::Assign(lvalue(first)?, rhs))
            }
            _ => Ok(Command::Expr(first)),
        }
    }

    fn string_value(&self, p: &P<'_>) -> Rc<str> {
        string_literal(p.as_str())
    }

    fn expr(&self, p: P<'_>) -> Result<Expr, Diagnostic> {
        debug_assert!(matches!(p.as_rule(), Rule::expr));
        let mut pieces = Vec::new();
        for c in p.into_inner() {
            let span = self.span(&c);
            let piece = match c.as_rule() {
                Rule::lambda_head => {
                    let n = inner(c).next().ok_or_else(|| self.err(span, "missing parameter"))?;
                    Piece::Prefix(Prefix::Lambda(self.name(n)), span)
                }
                Rule::op_not => Piece::Prefix(Prefix::Op(UnOp::Not), span),
                Rule::op_neg => Piece::Prefix(Prefix::Op(UnOp::Neg), span),
                Rule::op_prev => Piece::Prefix(Prefix::Op(UnOp::Prev), span),
                Rule::op_head => Piece::Prefix(Prefix::Op(UnOp::Head), span),
                Rule::op_tail => Piece::Prefix(Prefix::Op(UnOp::Tail), span),
                Rule::app => Piece::Operand(self.app(c)?),
                r => Piece::Infix(binop(r).ok_or_else(|| self.err(span, "unknown operator"))?, span),
            };
            pieces.push(piece);
        }
        let mut pratt = Pratt { pieces: pieces.into_iter().peekable(), file: self.file };
        let e = pratt.parse(0)?;
        if let Some(piece) = pratt.pieces.next() {
            let span = match piece {
                Piece::Prefix(_, s) | Piece::Infix(_, s) => s,
                Piece::Operand(e) => e.span,
            };
            return Err(self.err(span, "syntax error: unexpected operator"));
        }
        Ok(e)
    }

    fn app(&self, p: P<'_>) -> Result<Expr, Diagnostic> {
        let mut it = p.into_inner();
        let head = it.next().ok_or_else(|| self.err(Span::default(), "missing expression"))?;
        let mut acc = self.atom(head)?;
        for c in it {
            let span = acc.span.to(self.span(&c));
            acc = match c.as_rule() {
                Rule::field => {
                    let n = self.name(c.into_inner().next().ok_or_else(|| self.err(span, "missing field"))?);
                    Expr::new(ExprKind::Field(Box::new(acc), n), span)
                }
                Rule::index => {
                    let i = self.expr(c.into_inner().next().ok_or_else(|| self.err(span, "missing index"))?)?;
                    Expr::new(ExprKind::Index(Box::new(acc), Box::new(i)), span)
                }
                _ => {
                    let arg = self.atom(c)?;
                    Expr::new(ExprKind::Apply(Box::new(acc), Box::new(arg)), span)
                }
            };
        }
        Ok(acc)
    }

    fn atom(&self, p: P<'_>) -> Result<Expr, Diagnostic> {
        let span = self.span(&p);
        let kind = match p.as_rule() {
            Rule::int => match p.as_str().parse::<i64>() {
                Ok(v) => ExprKind::Int(v),
                Err(_) => {
                    return Err(self
                        .err(span, "integer literal too large")
                        .with_hint("integers are 64-bit: at most 9223372036854775807"));
                }
            },
            Rule::real => match p.as_str().parse::<f64>() {
                Ok(v) => ExprKind::Real(v),
                Err(_) => return Err(self.err(span, "malformed real literal")),
            },
            Rule::string => ExprKind::Str(self.string_value(&p)),
            Rule::true_lit => ExprKind::Bool(true),
            Rule::false_lit => ExprKind::Bool(false),
            Rule::ident => ExprKind::Var(self.name(p)),
            Rule::paren => {
                let e = self.expr(p.into_inner().next().ok_or_else(|| self.err(span, "empty parentheses"))?)?;
                return Ok(Expr { span, ..e });
            }
            Rule::list => ExprKind::List(p.into_inner().map(|e| self.expr(e)).collect::<Result<_, _>>()?),
            Rule::record => {
                let mut fields: Vec<(Name, Expr)> = Vec::new();
                for f in p.into_inner() {
                    let mut it = f.into_inner();
                    let n = self.name(it.next().ok_or_else(|| self.err(span, "missing field"))?);
                    let e = self.expr(it.next().ok_or_else(|| self.err(span, "missing value"))?)?;
                    if let Some((prev, _)) = fields.iter().find(|(m, _)| m.text == n.text) {
                        return Err(self
                            .err(n.span, format!("field '{}' is given twice", n.text))
                            .with_label(prev.span, "first given here"));
                    }
                    fields.push((n, e));
                }
                ExprKind::Record(fields)
            }
            Rule::let_expr => {
                let mut binds = Vec::new();
                let mut body = None;
                for c in inner(p) {
                    match c.as_rule() {
                        Rule::binding => {
                            let mut it = c.into_inner();
                            let n = self.name(it.next().ok_or_else(|| self.err(span, "missing name"))?);
                            let e = self.expr(it.next().ok_or_else(|| self.err(span, "missing value"))?)?;
                            binds.push((n, e));
                        }
                        _ => body = Some(self.expr(c)?),
                    }
                }
                let body = body.ok_or_else(|| self.err(span, "missing let body"))?;
                ExprKind::Let(binds, Box::new(body))
            }
            Rule::if_expr => {
                let mut it = inner(p);
                let mut next = || it.next().ok_or_else(|| self.err(span, "incomplete if"));
                let c = self.expr(next()?)?;
                let a = self.expr(next()?)?;
                let b = self.expr(next()?)?;
                ExprKind::If(Box::new(c), Box::new(a), Box::new(b))
            }
            Rule::call => {
                let mut it = p.into_inner();
                let n = self.name(it.next().ok_or_else(|| self.err(span, "missing name"))?);
                let args = match it.next() {
                    Some(a) => self.args(a)?,
                    None => Vec::new(),
                };
                ExprKind::Call(n, args)
            }
            r => return Err(self.err(span, format!("unexpected {r:?}"))),
        };
        Ok(Expr::new(kind, span))
    }
}

fn binop(r: Rule) -> Option<BinOp> {
    use Rule::*;
    Some(match r {
        op_and => BinOp::And,
        op_or => BinOp::Or,
        op_concat => BinOp::Concat,
        op_merge => BinOp::Merge,
        op_le => BinOp::Le,
        op_lt => BinOp::Lt,
        op_ge => BinOp::Ge,
        op_gt => BinOp::Gt,
        op_eq => BinOp::Eq,
        op_ne => BinOp::Ne,
        op_add => BinOp::Add,
        op_sub => BinOp::Sub,
        op_mul => BinOp::Mul,
        op_div => BinOp::Div,
        op_rem => BinOp::Rem,
        op_append => BinOp::Append,
        op_cons => BinOp::Cons,
        op_pow => BinOp::Pow,
        _ => return None,
    })
}
