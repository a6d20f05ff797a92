//! Files and statements: the grammar's `file`, `include`, `fun_decl`, `external_decl` (with
//! its types), `program_decl` (with program expressions and their statements) and `command`.

use super::Parser;
use super::tokens::Kind;
use crate::ast::*;
use crate::syntax::parser::{lvalue, string_literal};

impl Parser<'_> {
    /// `file = (";" | include | (program_decl | stmt) (";" | &EOI))* EOI`.
    pub(super) fn file(&mut self) -> Option<Vec<Stmt>> {
        let mut out = Vec::new();
        // Pest's loop ends only where no round can start; here that is the end of the text,
        // anything else is a round that must succeed.
        loop {
            match self.peek() {
                Kind::Eof => return Some(out),
                Kind::Semi => {
                    self.bump();
                }
                Kind::Include => {
                    let kw = self.bump();
                    let f = self.eat(Kind::FileName)?;
                    out.push(Stmt::Include {
                        name: self.slice(f).to_string(),
                        span: self.span(kw.start, f.end),
                        file: None,
                    });
                }
                _ => {
                    out.push(self.stmt()?);
                    if self.eat(Kind::Semi).is_none() && self.peek() != Kind::Eof {
                        return None;
                    }
                }
            }
        }
    }

    /// `program_decl | fun_decl | external_decl | command`, told apart by the first token (a
    /// command cannot start with a keyword of the others).
    fn stmt(&mut self) -> Option<Stmt> {
        match self.peek() {
            Kind::Program => self.program_decl().map(Stmt::Program),
            Kind::Fun => self.fun_decl().map(Stmt::Fun),
            Kind::External => self.external_decl().map(Stmt::External),
            Kind::Sharing => self.sharing_group().map(Stmt::SharingGroup),
            _ => Some(match self.command()? {
                Command::Assign(l, e) => Stmt::Assign(l, e),
                Command::Expr(e) => Stmt::Expr(e),
            }),
        }
    }

    /// `sharing_group = "sharing" ident ":=" ident ("," ident)*`; the pair ends tight with two
    /// members or more (as [`Self::sharing`]'s).
    fn sharing_group(&mut self) -> Option<SharingGroup> {
        let kw = self.bump();
        let name = self.ident()?;
        self.eat(Kind::Assign)?;
        let members = self.ident_list()?;
        let span = self.span(kw.start, self.pair_end(members.len() >= 2));
        Some(SharingGroup { name, members, span })
    }

    /// `command = expr (":=" expr)?`; the target must be a variable with accessors.
    fn command(&mut self) -> Option<Command> {
        let first = self.expr()?;
        if self.eat(Kind::Assign).is_none() {
            return Some(Command::Expr(first));
        }
        let rhs = self.expr()?;
        Some(Command::Assign(lvalue(first).ok()?, rhs))
    }

    /// `fun_decl = "fun" ident ident+ "." expr`.
    fn fun_decl(&mut self) -> Option<FunDecl> {
        let kw = self.bump();
        let name = self.ident()?;
        let mut params = vec![self.ident()?];
        while let Some(p) = self.ident() {
            params.push(p);
        }
        self.eat(Kind::Dot)?;
        let body = self.expr()?;
        let span = self.span(kw.start, self.pair_end(self.expr_tight));
        Some(FunDecl { name, params, body, span })
    }

    /// `external_decl = "external" type_expr ident "(" ext_params? ")" string string`.
    fn external_decl(&mut self) -> Option<ExternalDecl> {
        let kw = self.bump();
        let ret = self.type_expr()?;
        let name = self.ident()?;
        self.eat(Kind::LParen)?;
        let mut params = Vec::new();
        let mut varargs = false;
        if self.peek() != Kind::RParen {
            loop {
                if self.eat(Kind::Ellipsis).is_some() {
                    // The grammar allows `...` anywhere in the list, the builder only last.
                    varargs = true;
                    break;
                }
                params.push(self.type_expr()?);
                if self.eat(Kind::Comma).is_none() {
                    break;
                }
            }
        }
        self.eat(Kind::RParen)?;
        let module = self.eat(Kind::Str)?;
        let symbol = self.eat(Kind::Str)?;
        Some(ExternalDecl {
            ret,
            name,
            params,
            varargs,
            module: string_literal(self.slice(module)).to_string(),
            symbol: string_literal(self.slice(symbol)).to_string(),
            module_span: self.tok_span(module),
            symbol_span: self.tok_span(symbol),
            span: self.span(kw.start, symbol.end),
        })
    }

    /// `type_expr = type_app ("->" type_expr)?`. A function type spans the `type_expr` pair,
    /// which starts at the first token (a parenthesis included) and always ends loose (the
    /// innermost `type_expr` of an arrow chain has no arrow); other types keep the span of what
    /// is inside the parentheses, as the builder does.
    fn type_expr(&mut self) -> Option<TypeExpr> {
        self.nested(|p| {
            let start = p.cur().start;
            let arg = p.type_app()?;
            if p.eat(Kind::Arrow).is_none() {
                return Some(arg);
            }
            let res = p.type_expr()?;
            let span = p.span(start, p.pair_end(false));
            Some(TypeExpr { kind: TypeExprKind::Fun(Box::new(arg), Box::new(res)), span })
        })
    }

    /// `type_app = type_atom list*`.
    fn type_app(&mut self) -> Option<TypeExpr> {
        let mut t = self.type_atom()?;
        while let Some(l) = self.eat(Kind::TList) {
            let span = t.span.to(self.tok_span(l));
            t = TypeExpr { kind: TypeExprKind::List(Box::new(t)), span };
        }
        Some(t)
    }

    /// A type variable, a base type, `( type_expr )` or a record type.
    fn type_atom(&mut self) -> Option<TypeExpr> {
        let t = self.bump();
        let kind = match t.kind {
            // `type_var = @{ "'" (letter | "_") ident_char* }`: the word right after the
            // prime, keywords included (`'int` is a variable).
            Kind::TightPrime => {
                let w = self.bump();
                return Some(TypeExpr {
                    kind: TypeExprKind::Var(self.slice(w).into()),
                    span: self.span(t.start, w.end),
                });
            }
            Kind::TUnit => TypeExprKind::Unit,
            Kind::TBool => TypeExprKind::Bool,
            Kind::TInt => TypeExprKind::Int,
            Kind::TReal => TypeExprKind::Real,
            Kind::TString => TypeExprKind::Str,
            Kind::LParen => {
                let inner = self.type_expr()?;
                self.eat(Kind::RParen)?;
                return Some(inner);
            }
            Kind::LBracket => {
                let (fields, open) = self.record_type()?;
                TypeExprKind::Record(fields, open)
            }
            _ => return None,
        };
        Some(TypeExpr { kind, span: self.span_from(t.start) })
    }

    /// After `[`: `(open_row | field_type ("," field_type)* ("," open_row)?)? "]"`.
    fn record_type(&mut self) -> Option<(Vec<(Name, TypeExpr)>, bool)> {
        let mut fields = Vec::new();
        let mut open = self.eat(Kind::Ellipsis).is_some();
        if !open && self.peek() != Kind::RBracket {
            loop {
                let n = self.ident()?;
                self.eat(Kind::Assign)?;
                fields.push((n, self.type_expr()?));
                if self.eat(Kind::Comma).is_none() {
                    break;
                }
                // After a comma, pest's field loop fails on `...` and the open row takes it.
                if self.eat(Kind::Ellipsis).is_some() {
                    open = true;
                    break;
                }
            }
        }
        self.eat(Kind::RBracket)?;
        Some((fields, open))
    }

    /// `program_decl = "program" ident "(" params? ")" ":=" prog`.
    fn program_decl(&mut self) -> Option<ProgramDecl> {
        let kw = self.bump();
        let name = self.ident()?;
        self.eat(Kind::LParen)?;
        let params = if self.peek() == Kind::Ident { self.ident_list()? } else { Vec::new() };
        self.eat(Kind::RParen)?;
        self.eat(Kind::Assign)?;
        let (body, tight) = self.prog()?;
        Some(ProgramDecl { name, params, body, span: self.span(kw.start, self.pair_end(tight)) })
    }

    /// `prog = (compose | aprog) ("+" aprog sharing?)*`, and whether the pair ends tight: only
    /// after a last `+` round whose sharing list has two names or more (see [`Self::sharing`]).
    fn prog(&mut self) -> Option<(Prog, bool)> {
        self.nested(|p| {
            let mut acc = if p.peek() == Kind::Compose { p.compose()? } else { p.aprog()? };
            let mut tight = false;
            // A `+` after a program always starts another round: nothing after a program
            // expression takes one.
            while p.eat(Kind::Op(BinOp::Add)).is_some() {
                let right = p.aprog()?;
                let sharing = p.sharing()?;
                let s = acc.span().to(right.span());
                let s = sharing.last().map_or(s, |n| s.to(n.span));
                tight = sharing.len() >= 2;
                acc = Prog::Plus(Box::new(acc), Box::new(right), sharing, s);
            }
            Some((acc, tight))
        })
    }

    /// `sharing = ("sharing" (ident ("," ident)*)?)?`: the shared names, none without it. The
    /// pair ends tight only with two names or more: with one, `("," ident)*` matched nothing and
    /// the skip before it stays; with none, the same holds for the optional name list.
    fn sharing(&mut self) -> Option<Vec<Name>> {
        if self.eat(Kind::Sharing).is_none() || self.peek() != Kind::Ident {
            return Some(Vec::new());
        }
        self.ident_list()
    }

    /// `aprog = atomic | instance | "(" prog ")"`; parentheses leave the span as it is.
    fn aprog(&mut self) -> Option<Prog> {
        let t = self.bump();
        match t.kind {
            Kind::LBrace => {
                let mut stats = Vec::new();
                // `pstat*` stops only at `}`: a statement cannot start with it.
                while self.eat(Kind::RBrace).is_none() {
                    stats.push(self.pstat()?);
                }
                Some(Prog::Atomic(stats.into(), self.span_from(t.start)))
            }
            Kind::Ident => {
                self.eat(Kind::LParen)?;
                let args = self.args_until(Kind::RParen)?;
                self.eat(Kind::RParen)?;
                Some(Prog::Instance(self.name(t), args, self.span_from(t.start)))
            }
            Kind::LParen => {
                let (inner, _) = self.prog()?;
                self.eat(Kind::RParen)?;
                Some(inner)
            }
            _ => None,
        }
    }

    /// `compose = "compose" ident "in" expr ":" ident "(" args? ")" sharing?`.
    fn compose(&mut self) -> Option<Prog> {
        let kw = self.bump();
        let var = self.ident()?;
        self.eat(Kind::In)?;
        let list = self.expr()?;
        self.eat(Kind::Colon)?;
        let program = self.ident()?;
        self.eat(Kind::LParen)?;
        let args = self.args_until(Kind::RParen)?;
        self.eat(Kind::RParen)?;
        let sharing = self.sharing()?;
        // The span is the pair's, which ends with `sharing?`.
        let span = self.span(kw.start, self.pair_end(sharing.len() >= 2));
        Some(Prog::Compose(Box::new(ComposeProg { var, list, program, args, sharing, span })))
    }

    /// A statement of an atomic program: `needs`, an initializer or a guarded command.
    fn pstat(&mut self) -> Option<ProgStat> {
        if self.eat(Kind::Needs).is_some() {
            let names = self.ident_list()?;
            self.eat(Kind::Semi)?;
            return Some(ProgStat::Needs(names));
        }
        // `stat = expr (guard_body | (":=" expr)? (";" | &"}"))`.
        let start = self.cur().start;
        let first = self.expr()?;
        match self.peek() {
            Kind::Colon => {
                self.bump();
                let (body, tight) = self.guard_body()?;
                let span = self.span(start, self.pair_end(tight));
                Some(ProgStat::Guarded(GuardedCommand { guard: first, body, span }))
            }
            Kind::Assign => {
                self.bump();
                let rhs = self.expr()?;
                self.end_of_stat()?;
                Some(ProgStat::Init(Command::Assign(lvalue(first).ok()?, rhs)))
            }
            _ => {
                self.end_of_stat()?;
                Some(ProgStat::Init(Command::Expr(first)))
            }
        }
    }

    /// `";" | &"}"`.
    fn end_of_stat(&mut self) -> Option<()> {
        if self.eat(Kind::Semi).is_some() || self.peek() == Kind::RBrace { Some(()) } else { None }
    }

    /// After the guard's `:`: `"{" command (("," | ";") command)* ("," | ";")? "}" ";"?`, and
    /// whether the pair ends tight (with the `;`).
    fn guard_body(&mut self) -> Option<(Vec<Command>, bool)> {
        self.eat(Kind::LBrace)?;
        let mut body = vec![self.command()?];
        loop {
            if self.eat(Kind::Comma).is_none() && self.eat(Kind::Semi).is_none() {
                break;
            }
            // After a separator pest's loop fails on `}` (a command cannot start with it) and
            // the optional trailing separator takes the separator instead.
            if self.peek() == Kind::RBrace {
                break;
            }
            body.push(self.command()?);
        }
        self.eat(Kind::RBrace)?;
        let tight = self.eat(Kind::Semi).is_some();
        Some((body, tight))
    }
}
