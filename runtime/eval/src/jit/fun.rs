//! Machine code for functions of numbers (issue 19; docs/performance.md, "Machine code for
//! functions").
//!
//! A lambda without captures whose body is a [`Tree`] (parameters, literals, arithmetic,
//! comparisons, `if`, and calls of global functions) gets a [`FunJit`] next to its closure.
//! After [`CALLS_BEFORE_COMPILING`] calls it is compiled with Cranelift, specialised for the
//! kinds its arguments have then, together with every function it calls (each for the kinds
//! of its arguments there), into one module; from then on a call with arguments of those
//! kinds runs the machine code, recursion included, and any other call runs the closure.
//!
//! **Why the results and errors are the closures'.** Such a body reads nothing but its
//! arguments and the globals it calls, and changes nothing but the machine's call
//! accounting (depth, fuel). So the machine code may give up anywhere (an overflow, a
//! division by zero, a NaN, the depth limit, an interrupt, a step budget that ran out):
//! it then restores the accounting as it found it and the closure runs the call from the
//! start, doing exactly what it always does, with its result or its error and span. The
//! code does what the closures' `enter` does around every call it makes (the depth check,
//! the interrupt, the fuel and its refuelling), so a run that completes leaves the
//! accounting where the closures would.
//!
//! **Why a call means what it means there.** A free name is looked up when the lambda is
//! applied: a global, unless a variable of the program the call runs in shadows it. At
//! every entry, before any code runs, each global the module calls must still hold the
//! function compiled for it and not be shadowed; nothing inside can change that.
//!
//! **Kinds.** Compiled for arguments of given kinds, the body's kind follows from the
//! operators' rules; a recursive call's result is assumed (an integer, a real, a boolean,
//! in turn) and kept when the body then has that kind ([`Infer`]). A body whose branches
//! have two kinds, or that uses `%` on reals, is not compiled.

use super::codegen::{self, Env, FunSpec, Kind, Kinds, calls_of, kind_of};
use super::tree::Tree;
use crate::machine::{Machine, R};
use crate::value::Value;
use smallvec::SmallVec;
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::rc::{Rc, Weak};

/// Calls of a function before it is compiled (its first calls run the closure).
const CALLS_BEFORE_COMPILING: u32 = 200;
/// At most this many functions (each for its argument kinds) in one module.
const MAX_FUNCTIONS: usize = 64;
/// A body bigger than this, or with more parameters, is not compiled: the host stack of a
/// recursion as deep as the depth limit allows must stay below the closures' (whose
/// arguments live on the value stack, not the host's).
const MAX_NODES: usize = 256;
const MAX_ARITY: usize = 8;
/// At most this many inference attempts per compilation (mutual recursion can branch).
const MAX_INFERENCE: usize = 4096;

/// What the machine code reads and updates: the machine's call accounting, copied in at
/// entry and out when it completes.
#[repr(C)]
pub(super) struct Ctx {
    pub(super) fuel: u64,
    pub(super) depth: u64,
    pub(super) max_depth: u64,
    /// The interrupt flag's byte.
    pub(super) interrupt: *const u8,
    pub(super) machine: *mut Machine,
    /// The value stack's length the closures would have here, and its capacity.
    pub(super) stack_len: u64,
    pub(super) stack_cap: u64,
    /// Set when the code gave up: the closure runs the call.
    pub(super) bailed: u8,
}

/// Called by the machine code when its fuel ran out: the machine's refuelling (the step
/// budget, the step time limit, the memory count). 0 when it may go on, 1 when the step
/// must stop (the code then gives up and the closure meets the same limit with its error).
pub(super) extern "C" fn refuel(ctx: *mut Ctx) -> u8 {
    // SAFETY: `ctx` is the context `FunJit::run` made for this call, which points at the
    // machine it holds borrowed (and does not touch) while the code runs.
    let ctx = unsafe { &mut *ctx };
    let m = unsafe { &mut *ctx.machine };
    match m.jit_refuel() {
        Some(fuel) => {
            ctx.fuel = fuel;
            0
        }
        None => 1,
    }
}

/// The compiled entry: `fn(ctx, args) -> result` (see [`codegen::CompiledFns`]).
type EntryFn = unsafe extern "C" fn(*mut Ctx, *const u64) -> u64;

/// A function's machine code, for arguments of the kinds `params`.
struct Compiled {
    module: Option<cranelift_jit::JITModule>,
    entry: EntryFn,
    params: Vec<Kind>,
    result: Kind,
    /// The globals the code calls, each with the function it must hold (a weak reference
    /// keeps the address from being reused while this lives).
    deps: Vec<(u32, Weak<FunJit>)>,
}

impl Drop for Compiled {
    fn drop(&mut self) {
        if let Some(module) = self.module.take() {
            // SAFETY: the only pointer into the module's memory is `entry`, dropped with
            // `self` and never called after this.
            unsafe { module.free_memory() };
        }
    }
}

enum State {
    /// Called this many times so far.
    Counting(u32),
    Compiled(Box<Compiled>),
    /// Not compiled (it could not be, or nothing would come of it).
    Off,
}

/// What became of a call [`FunJit::run`] was asked to run.
enum Ran {
    /// The machine code ran it.
    Done(R<Value>),
    /// Not by machine code (none, or not for these arguments): the closure runs it.
    Declined,
    /// The machine code gave up: the closure runs it from the start.
    GaveUp,
}

/// A lambda body the JIT may compile, and what became of it.
pub struct FunJit {
    tree: Tree,
    arity: usize,
    /// Whether calls of it enter machine code. Only a body that calls functions is worth
    /// it: entering costs about what a closure spends on a few operators, so a leaf (`max
    /// a b`) gains nothing on its own, while a recursion runs whole in machine code. (A leaf
    /// is still compiled into the functions that call it.)
    entered: bool,
    /// Set when it will never be compiled (its calls go straight to the closure).
    off: Cell<bool>,
    state: RefCell<State>,
}

impl std::fmt::Debug for FunJit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FunJit").field("arity", &self.arity).field("compiled", &self.is_compiled()).finish()
    }
}

fn nodes(t: &Tree) -> usize {
    1 + match t {
        Tree::Int(_) | Tree::Real(_) | Tree::Bool(_) | Tree::Cell { .. } | Tree::Param(_) => 0,
        Tree::Neg(x) | Tree::Not(x) | Tree::Elem { index: x, .. } => nodes(x),
        Tree::Arith(_, a, b) | Tree::Compare(_, a, b) | Tree::And(a, b) | Tree::Or(a, b) => nodes(a) + nodes(b),
        Tree::If(c, a, b) => nodes(c) + nodes(a) + nodes(b),
        Tree::Call { args, .. } => args.iter().map(nodes).sum(),
    }
}

/// True when the tree calls a function.
fn calls(t: &Tree) -> bool {
    match t {
        Tree::Int(_) | Tree::Real(_) | Tree::Bool(_) | Tree::Cell { .. } | Tree::Param(_) => false,
        Tree::Neg(x) | Tree::Not(x) | Tree::Elem { index: x, .. } => calls(x),
        Tree::Arith(_, a, b) | Tree::Compare(_, a, b) | Tree::And(a, b) | Tree::Or(a, b) => calls(a) || calls(b),
        Tree::If(c, a, b) => calls(c) || calls(a) || calls(b),
        Tree::Call { .. } => true,
    }
}

/// True when the tree reads nothing but parameters (no program variables).
fn pure(t: &Tree) -> bool {
    match t {
        Tree::Cell { .. } | Tree::Elem { .. } => false,
        Tree::Int(_) | Tree::Real(_) | Tree::Bool(_) | Tree::Param(_) => true,
        Tree::Neg(x) | Tree::Not(x) => pure(x),
        Tree::Arith(_, a, b) | Tree::Compare(_, a, b) | Tree::And(a, b) | Tree::Or(a, b) => pure(a) && pure(b),
        Tree::If(c, a, b) => pure(c) && pure(a) && pure(b),
        Tree::Call { args, .. } => args.iter().all(pure),
    }
}

impl FunJit {
    /// The JIT's part of a lambda of `arity` parameters whose body is `tree`, if it could
    /// ever be compiled.
    pub(crate) fn new(tree: Tree, arity: usize) -> Option<Rc<FunJit>> {
        (arity > 0 && arity <= MAX_ARITY && nodes(&tree) <= MAX_NODES && pure(&tree)).then(|| {
            let entered = calls(&tree);
            Rc::new(FunJit { tree, arity, entered, off: Cell::new(false), state: RefCell::new(State::Counting(0)) })
        })
    }

    /// True when calls of it may enter machine code (its body calls functions).
    pub(crate) fn entered(&self) -> bool {
        self.entered
    }

    /// True once machine code exists for it.
    pub fn is_compiled(&self) -> bool {
        matches!(*self.state.borrow(), State::Compiled(_))
    }

    /// Runs the body of the call whose frame is `m`'s current one: by machine code when it
    /// can, else by `closure`. (The caller has done `enter`'s part for this call.)
    ///
    /// When the machine code gave up, the closure runs the call with machine code off until
    /// it returns: the calls inside would give up at the same place (a depth limit, say),
    /// and entering them again level by level would make a deep recursion quadratic.
    #[inline]
    pub(crate) fn call(self: &Rc<Self>, m: &mut Machine, closure: &dyn Fn(&mut Machine) -> R<Value>) -> R<Value> {
        if !m.jit_functions || self.off.get() {
            return closure(m);
        }
        match self.run(m) {
            Ran::Done(r) => r,
            Ran::Declined => closure(m),
            Ran::GaveUp => {
                m.jit_functions = false;
                let r = closure(m);
                m.jit_functions = true;
                r
            }
        }
    }

    // (Out of line: its frame, with the compiler's, is gone before the closure runs, so a
    // deep recursion of closures keeps only `call`'s on the host stack.)
    #[inline(never)]
    fn run(self: &Rc<Self>, m: &mut Machine) -> Ran {
        if !m.jit_functions {
            return Ran::Declined;
        }
        let mut kinds: SmallVec<[Kind; 4]> = SmallVec::new();
        let mut words: SmallVec<[u64; 4]> = SmallVec::new();
        let Some(args) = m.stack.get(m.fp..m.fp + self.arity) else { return Ran::Declined };
        for v in args {
            let (k, w) = match *v {
                Value::Int(i) => (Kind::Int, i as u64),
                Value::Real(r) => (Kind::Real, r.to_bits()),
                Value::Bool(b) => (Kind::Bool, u64::from(b)),
                _ => return Ran::Declined,
            };
            kinds.push(k);
            words.push(w);
        }
        let compile = match &mut *self.state.borrow_mut() {
            State::Counting(n) => {
                *n += 1;
                *n >= CALLS_BEFORE_COMPILING
            }
            State::Compiled(_) => false,
            State::Off => return Ran::Declined,
        };
        if compile {
            let compiled = m.unmetered(|m| self.compile(m, kinds.to_vec()));
            *self.state.borrow_mut() = match compiled {
                Some(c) => {
                    m.functions_compiled += 1;
                    State::Compiled(Box::new(c))
                }
                None => {
                    self.off.set(true);
                    State::Off
                }
            };
        }
        let state = self.state.borrow();
        let State::Compiled(code) = &*state else { return Ran::Declined };
        if code.params[..] != kinds[..] || !code.deps.iter().all(|(g, f)| holds(m, *g, f)) {
            return Ran::Declined;
        }
        let saved = m.fuel_state();
        let mut ctx = Ctx {
            fuel: saved.0,
            depth: u64::from(m.depth),
            max_depth: u64::from(m.limits.max_depth),
            interrupt: m.limits.interrupt.as_ptr() as *const u8,
            stack_len: m.stack.len() as u64,
            stack_cap: m.stack.capacity() as u64,
            machine: m as *mut Machine,
            bailed: 0,
        };
        // SAFETY: the code was compiled for arguments of exactly these kinds, reads only
        // `words` and `ctx`, and calls back only `refuel` (with `ctx`); `m` is not used
        // while it runs.
        let word = unsafe { (code.entry)(&mut ctx, words.as_ptr()) };
        if ctx.bailed != 0 {
            m.set_fuel_state(saved);
            return Ran::GaveUp;
        }
        m.set_fuel(ctx.fuel);
        Ran::Done(Ok(match code.result {
            Kind::Int => Value::Int(word as i64),
            Kind::Real => Value::Real(f64::from_bits(word)),
            Kind::Bool => Value::Bool(word & 1 != 0),
        }))
    }

    /// The machine code of this function for arguments of kinds `params`, with every
    /// function it calls as the globals of `m` hold them now.
    #[cold]
    #[inline(never)]
    fn compile(self: &Rc<Self>, m: &Machine, params: Vec<Kind>) -> Option<Compiled> {
        let infer = Infer { m, results: RefCell::new(HashMap::new()), work: Cell::new(0) };
        let result = infer.result(self, &params)?;
        // Every function reachable from this one, each for the kinds it is called with.
        let key = |f: &Rc<FunJit>, k: &[Kind]| (Rc::as_ptr(f) as usize, k.to_vec());
        let mut specs: Vec<(Rc<FunJit>, Vec<Kind>)> = vec![(self.clone(), params.clone())];
        let mut index: HashMap<SpecKey, usize> = HashMap::from([(key(self, &params), 0)]);
        let mut deps: Vec<(u32, Weak<FunJit>)> = Vec::new();
        let empty: Kinds = Vec::new();
        let calls = |g: u32, a: &[Kind]| infer.call(g, a);
        let mut i = 0;
        while i < specs.len() {
            let (f, ks) = specs[i].clone();
            let env = Env { cells: &empty, lists: &empty, params: &ks, calls: &calls };
            let mut found = Vec::new();
            calls_of(&f.tree, &env, &mut found);
            for (g, a) in found {
                let target = infer.target(g)?;
                if !deps.iter().any(|(d, _)| *d == g) {
                    deps.push((g, Rc::downgrade(&target)));
                }
                let k = key(&target, &a);
                if let std::collections::hash_map::Entry::Vacant(e) = index.entry(k) {
                    e.insert(specs.len());
                    specs.push((target, a));
                }
            }
            if specs.len() > MAX_FUNCTIONS {
                return None;
            }
            i += 1;
        }
        let mut fun_specs = Vec::new();
        for (f, ks) in &specs {
            let result = infer.result(f, ks)?;
            fun_specs.push(FunSpec { body: &f.tree, params: ks.clone(), result });
        }
        let find = |g: u32, a: &[Kind]| index.get(&key(&infer.target(g)?, a)).copied();
        // (The code generator should report its failures as errors; a panic in it must not
        // take the program down either: the closures run instead.)
        let compiled = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            codegen::compile_functions(&fun_specs, &calls, &find)
        }))
        .ok()?
        .ok()?;
        // SAFETY: the entry was compiled with exactly this signature.
        let entry = unsafe { std::mem::transmute::<*const u8, EntryFn>(compiled.entry) };
        Some(Compiled { module: Some(compiled.module), entry, params, result, deps })
    }
}

/// True when global `g` holds function `f` (unapplied) in the scope running on `m`.
fn holds(m: &Machine, g: u32, f: &Weak<FunJit>) -> bool {
    if m.shadow(g).is_some() {
        return false;
    }
    match m.globals.get(g as usize).map(|c| &c.val) {
        Some(Value::Closure(c)) => {
            c.env.is_empty() && c.code.jit.as_ref().is_some_and(|j| std::ptr::eq(Rc::as_ptr(j), f.as_ptr()))
        }
        _ => false,
    }
}

/// A function (by address) for arguments of these kinds.
type SpecKey = (usize, Vec<Kind>);

/// The kinds functions return, for arguments of given kinds, as far as compiling needs them.
struct Infer<'m> {
    m: &'m Machine,
    /// Per function (by address) and argument kinds: its result's kind, assumed while its
    /// body is being looked at; `None` when it has none the code could compile.
    results: RefCell<HashMap<SpecKey, Option<Kind>>>,
    work: Cell<usize>,
}

impl Infer<'_> {
    /// The compilable function global `g` holds (unapplied, not shadowed).
    fn target(&self, g: u32) -> Option<Rc<FunJit>> {
        if self.m.shadow(g).is_some() {
            return None;
        }
        match &self.m.globals.get(g as usize)?.val {
            Value::Closure(c) if c.env.is_empty() => c.code.jit.clone(),
            _ => None,
        }
    }

    /// What a call of global `g` with arguments of kinds `args` returns.
    fn call(&self, g: u32, args: &[Kind]) -> Option<Kind> {
        let f = self.target(g)?;
        if f.arity != args.len() {
            return None;
        }
        self.result(&f, args)
    }

    /// What `f` returns for arguments of kinds `params`.
    fn result(&self, f: &Rc<FunJit>, params: &[Kind]) -> Option<Kind> {
        let key = (Rc::as_ptr(f) as usize, params.to_vec());
        if let Some(r) = self.results.borrow().get(&key) {
            return *r;
        }
        self.work.set(self.work.get() + 1);
        if self.work.get() > MAX_INFERENCE {
            return None;
        }
        let before = self.results.borrow().clone();
        let empty: Kinds = Vec::new();
        for k in [Kind::Int, Kind::Real, Kind::Bool] {
            self.results.borrow_mut().insert(key.clone(), Some(k));
            let calls = |g: u32, a: &[Kind]| self.call(g, a);
            let env = Env { cells: &empty, lists: &empty, params, calls: &calls };
            if kind_of(&f.tree, &env) == Some(k) {
                return Some(k);
            }
            *self.results.borrow_mut() = before.clone();
        }
        self.results.borrow_mut().insert(key, None);
        None
    }
}
