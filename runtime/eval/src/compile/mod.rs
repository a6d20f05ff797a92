//! Compiling the typed AST to closures.
//!
//! Every expression becomes a Rust closure over the [`Machine`]; names are resolved to slots
//! before anything runs (lambda/let frame slots, program cells, globals), so the step loop never
//! looks a name up. Operands that are plain variable reads or constants are kept as [`Access`]
//! descriptors, so the common `x + 1`, `n < 2`, `i = j` forms compile to one closure that reads
//! its operands in place and only falls back to the general path for non-integers.

mod call;
mod command;
mod due;
mod expr;
pub mod freevars;
pub mod intrinsics;
mod num;
pub mod ops;
pub mod outside;
mod path;
mod print;

pub use command::{compile_cached_command, compile_command};
pub use due::{Due, Next};
pub(crate) use expr::Place;

use crate::machine::{Machine, R};
use crate::natives::NativeDef;
use crate::value::Value;
use ccl_lang::Span;
use ccl_lang::ast::Expr;
use ccl_lang::types::{Checker, GlobalId};
use rustc_hash::FxHashMap as HashMap;
use std::rc::Rc;

/// A compiled expression.
pub type Eval = Box<dyn Fn(&mut Machine) -> R<Value>>;
/// A compiled boolean expression (guards, conditions).
pub type EvalBool = Box<dyn Fn(&mut Machine) -> R<bool>>;
/// A compiled command.
pub type Exec = Box<dyn Fn(&mut Machine) -> R<()>>;

/// How a lambda reaches a free name it does not capture.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ref {
    /// A global.
    Global(u32),
    /// A program variable.
    Cell(u32),
}

/// The compiled form of a lambda (or a chain `lambda x . lambda y . e` of arity 2).
pub struct LambdaCode {
    /// Number of parameters of the chain.
    pub arity: usize,
    /// Parameter names.
    pub params: Vec<Rc<str>>,
    /// Names captured by value when the lambda is created; the frame starts with them.
    pub captures: Vec<Rc<str>>,
    /// Free names read when applied (globals, program variables).
    pub free_refs: Vec<(Rc<str>, Ref)>,
    /// Slots of a frame: captures, parameters, then let bindings.
    pub frame_size: usize,
    /// The body.
    pub body: Eval,
    /// The body's source form, for printing the value.
    pub body_ast: Expr,
    /// The lambda's span.
    pub span: Span,
    /// Applying it reads program variables, or host state behind a signal (see
    /// [`crate::value::Closure::born`]).
    pub reads_cells: bool,
    /// Its machine code, for a body of numbers (see [`crate::jit::FunJit`]).
    pub jit: Option<Rc<crate::jit::FunJit>>,
}

/// A compiled unit (a statement, a guard, a command, an initializer) and the frame it needs.
pub struct Unit<T> {
    /// The code, run with the frame at the bottom of the stack.
    pub code: T,
    /// Slots of let bindings it uses.
    pub frame: usize,
}

/// What the compiler needs to know about globals.
pub struct GlobalEnv<'a> {
    /// Names, kinds and ids.
    pub checker: &'a Checker,
    /// The native bound to each external global (by `GlobalId`).
    pub natives: &'a [Option<(Rc<str>, NativeDef)>],
}

/// The variables of one program instance: parameters and locals, each a machine cell.
#[derive(Clone, Debug, Default)]
pub struct ProgEnv {
    /// Name to cell.
    pub vars: Vec<(Rc<str>, u32)>,
}

impl ProgEnv {
    fn lookup(&self, name: &str) -> Option<u32> {
        self.vars.iter().rev().find(|(n, _)| &**n == name).map(|(_, c)| *c)
    }
}

/// An operand that can be read without running code.
#[derive(Clone)]
pub(crate) enum Access {
    Const(Value),
    Slot(usize),
    /// A frame variable read for the last time: its value is moved out of the slot (so a
    /// list built by `x @ acc` stays unshared and grows in place).
    SlotMove(usize),
    Cell(u32),
    CellPrev(u32),
    Global(u32),
    GlobalPrev(u32),
    /// A global read from a lambda body: a variable of the program the lambda is applied in
    /// shadows it (free names are looked up in the scope where the lambda is applied).
    DynGlobal(u32),
    DynGlobalPrev(u32),
}

impl Access {
    #[inline(always)]
    pub(crate) fn get<'a>(&'a self, m: &'a Machine) -> &'a Value {
        match self {
            Access::Const(v) => v,
            Access::Slot(s) | Access::SlotMove(s) => &m.stack[m.fp + *s],
            Access::Cell(c) => &m.cells[*c as usize].val,
            Access::CellPrev(c) => &m.cells[*c as usize].prev,
            Access::Global(g) => &m.globals[*g as usize].val,
            Access::GlobalPrev(g) => &m.globals[*g as usize].prev,
            Access::DynGlobal(g) => match m.shadow(*g) {
                Some(c) => &m.cells[c as usize].val,
                None => &m.globals[*g as usize].val,
            },
            Access::DynGlobalPrev(g) => match m.shadow(*g) {
                Some(c) => &m.cells[c as usize].prev,
                None => &m.globals[*g as usize].prev,
            },
        }
    }
}

/// A compiled operand: a direct access or general code.
pub(crate) enum Operand {
    Access(Access),
    /// A part of a variable, read by reference ([`path::Path`]).
    Path(path::Path),
    Code(Eval),
}

impl Operand {
    pub(crate) fn into_eval(self) -> Eval {
        match self {
            Operand::Code(c) => c,
            Operand::Path(p) => Box::new(move |m| Ok(p.get(m)?.clone())),
            Operand::Access(Access::Const(v)) => Box::new(move |_| Ok(v.clone())),
            Operand::Access(Access::Slot(s)) => Box::new(move |m| Ok(m.stack[m.fp + s].clone())),
            Operand::Access(Access::SlotMove(s)) => Box::new(move |m| {
                let i = m.fp + s;
                Ok(std::mem::take(&mut m.stack[i]))
            }),
            Operand::Access(Access::Cell(c)) => Box::new(move |m| Ok(m.cells[c as usize].val.clone())),
            Operand::Access(Access::Global(g)) => Box::new(move |m| Ok(m.globals[g as usize].val.clone())),
            Operand::Access(a) => Box::new(move |m| Ok(a.get(m).clone())),
        }
    }
}

/// One lambda's (or one unit's) frame layout during compilation.
#[derive(Default)]
struct FnScope {
    /// Visible frame variables: name, slot, and whether reads may move the value out.
    visible: Vec<(Rc<str>, usize, bool)>,
    next: usize,
    max: usize,
    /// The body calls a native that reads a host signal (a lambda's, or one of a lambda
    /// written inside it).
    reads_host: bool,
}

impl FnScope {
    fn lookup(&self, name: &str) -> Option<(usize, bool)> {
        self.visible.iter().rev().find(|(n, _, _)| &**n == name).map(|(_, s, m)| (*s, *m))
    }

    fn bind(&mut self, name: Rc<str>) -> usize {
        self.bind_moving(name, false)
    }

    fn bind_moving(&mut self, name: Rc<str>, movable: bool) -> usize {
        let s = self.next;
        self.next += 1;
        self.max = self.max.max(self.next);
        self.visible.push((name, s, movable));
        s
    }
}

/// Compiles expressions of one unit.
pub struct Compiler<'a> {
    env: GlobalEnv<'a>,
    prog: Option<&'a ProgEnv>,
    consts: Option<&'a HashMap<Rc<str>, Value>>,
    fns: Vec<FnScope>,
    prev: bool,
    /// When compiling a guard or a command for the cache: every program cell its code may read.
    reads: Option<std::cell::RefCell<Vec<u32>>>,
}

impl<'a> Compiler<'a> {
    /// A compiler for code in the global scope (`prog: None`) or inside a program instance.
    pub fn new(env: GlobalEnv<'a>, prog: Option<&'a ProgEnv>) -> Compiler<'a> {
        Compiler { env, prog, consts: None, fns: vec![FnScope::default()], prev: false, reads: None }
    }

    /// Names in `consts` compile to these values (frozen program arguments).
    pub fn with_consts(mut self, consts: &'a HashMap<Rc<str>, Value>) -> Compiler<'a> {
        self.consts = Some(consts);
        self
    }

    /// Binds a name to a fresh slot of the unit's frame (the `compose` index variable).
    pub fn bind_slot(&mut self, name: Rc<str>) -> usize {
        self.fns.last_mut().map(|f| f.bind(name)).unwrap_or(0)
    }

    /// Slots the unit's frame needs.
    pub fn frame_size(&self) -> usize {
        self.fns.first().map_or(0, |f| f.max)
    }

    /// Compiles an expression as a unit.
    pub fn unit(mut self, e: &Expr) -> Unit<Eval> {
        let code = self.expr(e);
        Unit { code, frame: self.frame_size() }
    }

    /// Compiles a guard and lists the program cells it may read (sorted, without repeats),
    /// lambda bodies written inside it included: with the machine's cell stamps this tells
    /// when its value cannot have changed.
    /// A guard that reads the host's clock also gets its [`Due`].
    pub fn guard_unit(self, e: &Expr) -> (Unit<EvalBool>, Vec<u32>, Option<Due>) {
        let (unit, reads) = self.collect_reads(Vec::new(), |c| {
            let code = c.bool_expr(e);
            let due = c.has_clock(e).then(|| c.due(e));
            (code, due)
        });
        let Unit { code: (code, due), frame } = unit;
        (Unit { code, frame }, reads, due)
    }

    /// Compiles with `f`, collecting the cells the code may read (and `first`), sorted and
    /// without repeats.
    pub(crate) fn collect_reads<T>(mut self, first: Vec<u32>, f: impl FnOnce(&mut Self) -> T) -> (Unit<T>, Vec<u32>) {
        self.reads = Some(std::cell::RefCell::new(first));
        let code = f(&mut self);
        let frame = self.frame_size();
        let mut reads = self.reads.take().map(|r| r.into_inner()).unwrap_or_default();
        reads.sort_unstable();
        reads.dedup();
        (Unit { code, frame }, reads)
    }

    /// True when the cells the code reads are being collected.
    pub(crate) fn collecting(&self) -> bool {
        self.reads.is_some()
    }

    /// Notes that the code being compiled reads cell `c`.
    fn note_read(&self, c: u32) {
        if let Some(r) = &self.reads {
            r.borrow_mut().push(c);
        }
    }

    /// True while compiling a lambda body (not the unit's own frame).
    pub(crate) fn in_lambda(&self) -> bool {
        self.fns.len() > 1
    }

    fn global_native(&self, id: GlobalId) -> Option<&(Rc<str>, NativeDef)> {
        self.env.natives.get(id.0 as usize).and_then(|n| n.as_ref())
    }
}

/// Runs a unit with its frame at the bottom of the stack.
#[inline]
pub fn run_unit<T, F: FnOnce(&mut Machine) -> R<T>>(m: &mut Machine, frame: usize, f: F) -> R<T> {
    if m.stack.len() < frame {
        m.stack.resize(frame, Value::Unit);
    }
    m.fp = 0;
    f(m)
}
