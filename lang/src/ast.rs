//! The abstract syntax tree. Every node carries a [`Span`].
//!
//! The tree is what the parser returns and what the type checker, the compiler, the formatter
//! and the language server walk. Parentheses are not kept: the pretty printer puts back the
//! minimal set that preserves the parse.

use crate::source::Span;
use std::rc::Rc;

/// An identifier occurrence.
#[derive(Clone, Debug, PartialEq)]
pub struct Name {
    /// The identifier text.
    pub text: Rc<str>,
    /// Where it is written.
    pub span: Span,
}

impl Name {
    /// The identifier as a `&str`.
    pub fn as_str(&self) -> &str {
        &self.text
    }
}

/// Prefix operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnOp {
    /// `!e`, boolean negation.
    Not,
    /// `-e`, numeric negation.
    Neg,
    /// `'e`, the previous value of every free variable of `e`.
    Prev,
    /// `head e`, first element of a list.
    Head,
    /// `tail e`, all but the first element.
    Tail,
}

impl UnOp {
    /// The operator as written (keywords without the trailing space).
    pub fn symbol(self) -> &'static str {
        match self {
            UnOp::Not => "!",
            UnOp::Neg => "-",
            UnOp::Prev => "'",
            UnOp::Head => "head",
            UnOp::Tail => "tail",
        }
    }
}

/// Binary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    /// `&`
    And,
    /// `|`
    Or,
    /// `<>`, string concatenation.
    Concat,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `=`
    Eq,
    /// `!=`
    Ne,
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `<<`, record merge.
    Merge,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `%`
    Rem,
    /// `#`, list concatenation.
    Append,
    /// `@`, cons.
    Cons,
    /// `^`
    Pow,
}

impl BinOp {
    /// The operator as written.
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::And => "&",
            BinOp::Or => "|",
            BinOp::Concat => "<>",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Eq => "=",
            BinOp::Ne => "!=",
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Merge => "<<",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Rem => "%",
            BinOp::Append => "#",
            BinOp::Cons => "@",
            BinOp::Pow => "^",
        }
    }

    /// The precedence level of the language reference (1 = `& | <>` ... 5 = `^`).
    pub fn level(self) -> u8 {
        use BinOp::*;
        match self {
            And | Or | Concat => 1,
            Lt | Le | Gt | Ge | Eq | Ne => 2,
            Add | Sub | Merge => 3,
            Mul | Div | Rem | Append | Cons => 4,
            Pow => 5,
        }
    }
}

/// An expression.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What kind of expression.
    pub kind: ExprKind,
    /// The source text it was parsed from.
    pub span: Span,
}

/// The expression forms.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// Integer literal.
    Int(i64),
    /// Real literal.
    Real(f64),
    /// String literal (escapes already processed).
    Str(Rc<str>),
    /// `true` / `false`.
    Bool(bool),
    /// A name.
    Var(Name),
    /// `{ e1, e2, ... }`.
    List(Vec<Expr>),
    /// `[ f := e, ... ]`.
    Record(Vec<(Name, Expr)>),
    /// `lambda x . body`.
    Lambda(Name, Box<Expr>),
    /// `let x := e, y := e2 in body end`.
    Let(Vec<(Name, Expr)>, Box<Expr>),
    /// `if c then a else b end`.
    If(Box<Expr>, Box<Expr>, Box<Expr>),
    /// A prefix operator.
    Unary(UnOp, Box<Expr>),
    /// A binary operator.
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// Application by juxtaposition, `f x`.
    Apply(Box<Expr>, Box<Expr>),
    /// `name(a1, ..., an)`: a native call when `name` is an external, else an application.
    Call(Name, Vec<Expr>),
    /// `e.field`.
    Field(Box<Expr>, Name),
    /// `e[index]`.
    Index(Box<Expr>, Box<Expr>),
}

/// One step of an assignment target path.
#[derive(Clone, Debug, PartialEq)]
pub enum Accessor {
    /// `.field`
    Field(Name),
    /// `[index]`
    Index(Expr),
}

/// The left side of `:=`: a variable followed by field and index accessors.
#[derive(Clone, Debug, PartialEq)]
pub struct LValue {
    /// The variable assigned (or whose element is assigned).
    pub root: Name,
    /// Accessors, outermost last (`a[1].x` is `[Index 1, Field x]`).
    pub path: Vec<Accessor>,
    /// The whole target.
    pub span: Span,
}

/// A command: an assignment or an expression evaluated for its effect.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// `lvalue := e`.
    Assign(LValue, Expr),
    /// `e`.
    Expr(Expr),
}

impl Command {
    /// The span of the whole command.
    pub fn span(&self) -> Span {
        match self {
            Command::Assign(l, e) => l.span.to(e.span),
            Command::Expr(e) => e.span,
        }
    }
}

/// A statement inside an atomic program `{ ... }`.
#[derive(Clone, Debug, PartialEq)]
pub enum ProgStat {
    /// An initializer, run once before the first step.
    Init(Command),
    /// `needs x, y;`.
    Needs(Vec<Name>),
    /// `guard : { commands }`.
    Guarded(GuardedCommand),
}

/// `guard : { c1; c2 }`.
#[derive(Clone, Debug, PartialEq)]
pub struct GuardedCommand {
    /// The boolean guard.
    pub guard: Expr,
    /// The body, run in order when the guard holds.
    pub body: Vec<Command>,
    /// The whole guarded command.
    pub span: Span,
}

/// A program expression (the right side of `program p(...) :=`).
#[derive(Clone, Debug, PartialEq)]
pub enum Prog {
    /// `{ stat ... }`.
    Atomic(Rc<[ProgStat]>, Span),
    /// `p(e1, ..., en)`.
    Instance(Name, Vec<Expr>, Span),
    /// `left + right sharing x, y`.
    Plus(Box<Prog>, Box<Prog>, Vec<Name>, Span),
    /// `compose i in list : p(args) sharing v`.
    Compose(Box<ComposeProg>),
}

impl Prog {
    /// The span of the whole program expression.
    pub fn span(&self) -> Span {
        match self {
            Prog::Atomic(_, s) | Prog::Instance(_, _, s) | Prog::Plus(_, _, _, s) => *s,
            Prog::Compose(c) => c.span,
        }
    }
}

/// `compose var in list : program(args) sharing shared`.
#[derive(Clone, Debug, PartialEq)]
pub struct ComposeProg {
    /// The index variable bound in `args`.
    pub var: Name,
    /// The constant list iterated over.
    pub list: Expr,
    /// The program instantiated once per element.
    pub program: Name,
    /// Its arguments, which may mention `var`.
    pub args: Vec<Expr>,
    /// Variables shared at every `+`.
    pub sharing: Vec<Name>,
    /// The whole form.
    pub span: Span,
}

/// `program name(params) := body`.
#[derive(Clone, Debug, PartialEq)]
pub struct ProgramDecl {
    /// The program's name.
    pub name: Name,
    /// Parameter names.
    pub params: Vec<Name>,
    /// The program expression.
    pub body: Prog,
    /// The whole declaration.
    pub span: Span,
}

/// `sharing NAME := a, b, c` (an extension of ours, docs/language.md): a name for a group of
/// shared variables, written in a `sharing` list in place of its members.
#[derive(Clone, Debug, PartialEq)]
pub struct SharingGroup {
    /// The group's name.
    pub name: Name,
    /// Its members as written: variable names, or earlier groups (expanded in place).
    pub members: Vec<Name>,
    /// The whole declaration.
    pub span: Span,
}

/// A type expression, as written in `external` declarations.
#[derive(Clone, Debug, PartialEq)]
pub struct TypeExpr {
    /// What type.
    pub kind: TypeExprKind,
    /// Where it is written.
    pub span: Span,
}

/// The forms of type expressions.
#[derive(Clone, Debug, PartialEq)]
pub enum TypeExprKind {
    /// `'a`
    Var(Rc<str>),
    /// `unit`
    Unit,
    /// `bool`
    Bool,
    /// `int`
    Int,
    /// `real`
    Real,
    /// `string`
    Str,
    /// `T list`
    List(Box<TypeExpr>),
    /// `T -> U`
    Fun(Box<TypeExpr>, Box<TypeExpr>),
    /// `[ f := T, ... ]`; `open` when written with a trailing `...`.
    Record(Vec<(Name, TypeExpr)>, bool),
}

/// `external T name ( T1, ..., Tn ) "module" "symbol"`.
#[derive(Clone, Debug, PartialEq)]
pub struct ExternalDecl {
    /// Result type.
    pub ret: TypeExpr,
    /// The CCL name.
    pub name: Name,
    /// Parameter types.
    pub params: Vec<TypeExpr>,
    /// True when the parameter list ends with `...`.
    pub varargs: bool,
    /// The native module ("library") string.
    pub module: String,
    /// The symbol inside the module.
    pub symbol: String,
    /// Span of the module string (for "unknown module" errors).
    pub module_span: Span,
    /// Span of the symbol string.
    pub symbol_span: Span,
    /// The whole declaration.
    pub span: Span,
}

/// `fun f x y . body`.
#[derive(Clone, Debug, PartialEq)]
pub struct FunDecl {
    /// The function name.
    pub name: Name,
    /// Parameters (at least one).
    pub params: Vec<Name>,
    /// The body.
    pub body: Expr,
    /// The whole declaration.
    pub span: Span,
}

/// A top-level statement.
#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    /// `include NAME`; after loading, `file` is the included file, `None` if it was already
    /// included (include-once).
    Include {
        /// The name as written.
        name: String,
        /// Where the statement is.
        span: Span,
        /// The file that was spliced in, if any.
        file: Option<crate::source::FileId>,
    },
    /// An expression, evaluated and echoed.
    Expr(Expr),
    /// `x := e`, `L[i] := e`, `r.f := e`.
    Assign(LValue, Expr),
    /// `fun f x . e`.
    Fun(FunDecl),
    /// `external ...`.
    External(ExternalDecl),
    /// `program p(...) := ...`.
    Program(ProgramDecl),
    /// `sharing g := a, b, c`.
    SharingGroup(SharingGroup),
}

impl Stmt {
    /// The span of the whole statement.
    pub fn span(&self) -> Span {
        match self {
            Stmt::Include { span, .. } => *span,
            Stmt::Expr(e) => e.span,
            Stmt::Assign(l, e) => l.span.to(e.span),
            Stmt::Fun(f) => f.span,
            Stmt::External(x) => x.span,
            Stmt::Program(p) => p.span,
            Stmt::SharingGroup(g) => g.span,
        }
    }
}

/// Helpers to build nodes.
impl Expr {
    /// A new node.
    pub fn new(kind: ExprKind, span: Span) -> Expr {
        Expr { kind, span }
    }
}
