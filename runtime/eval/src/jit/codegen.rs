//! Cranelift code for one step of the plain loop (see [`super`]): one function
//! `step(cells, pc, notify) -> point` that starts at point `pc` and runs guarded commands until
//! it reaches a point the closures must handle, whose number it returns.
//!
//! Every read of a program variable checks the variable's tag against the kind the code was
//! specialised for; every operation checks what the general code checks (overflow, division
//! by zero, a NaN result). Any check that fails jumps to the point's "ask the closures" exit,
//! before the point has changed anything: a guard only reads, and an assignment writes after
//! its value is computed.

use super::tree::{Arith, Compare, JitShape, Tree};
use super::{Point, Points};
use crate::machine::Cell;
use crate::value::Value;
use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{self, AbiParam, BlockArg, InstBuilder, JumpTableData, MemFlags, UserFuncName, types};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{Linkage, Module, default_libcall_names};
use std::collections::HashMap;

mod function;
mod kinds;

pub(super) use function::{FunSpec, compile_functions};
pub(super) use kinds::{calls_of, kind_of, plan};

/// The tag bytes of [`Value`]'s scalar variants (`repr(u8)`: the declaration order).
pub(super) const TAG_BOOL: u8 = 1;
pub(super) const TAG_INT: u8 = 2;
pub(super) const TAG_REAL: u8 = 3;
/// Where a scalar's payload sits in a [`Value`].
const BOOL_OFFSET: i64 = 1;
const NUMBER_OFFSET: i64 = 8;
/// Where [`Cell::prev`] sits in a [`Cell`].
const PREV_OFFSET: i64 = std::mem::size_of::<Value>() as i64;
const CELL_SIZE: i64 = std::mem::size_of::<Cell>() as i64;

/// What a value is at run time, as the code is specialised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum Kind {
    Int,
    Real,
    Bool,
}

impl Kind {
    /// The kind of a scalar value (`None` for any other).
    pub(super) fn of(v: &Value) -> Option<Kind> {
        match v {
            Value::Int(_) => Some(Kind::Int),
            Value::Real(_) => Some(Kind::Real),
            Value::Bool(_) => Some(Kind::Bool),
            _ => None,
        }
    }

    fn tag(self) -> u8 {
        match self {
            Kind::Int => TAG_INT,
            Kind::Real => TAG_REAL,
            Kind::Bool => TAG_BOOL,
        }
    }

    fn ty(self) -> ir::Type {
        match self {
            Kind::Int => types::I64,
            Kind::Real => types::F64,
            Kind::Bool => types::I8,
        }
    }

    fn offset(self) -> i64 {
        if self == Kind::Bool { BOOL_OFFSET } else { NUMBER_OFFSET }
    }
}

/// The kinds the program variables hold now, which the code is specialised for: `(value,
/// memory)` per cell.
pub(super) type Kinds = Vec<(Option<Kind>, Option<Kind>)>;

/// The kind of the elements of the list `v` is (by its first: the checker gives a list one
/// element type, and every read checks its element's tag), `None` for anything else.
pub(super) fn element_kind(v: &Value) -> Option<Kind> {
    match v {
        Value::List(l) => l.head().and_then(Kind::of),
        _ => None,
    }
}

/// What the leaves of a tree are: the program variables of a step, or a function's
/// parameters and the results of the functions it calls.
pub(super) struct Env<'a> {
    pub(super) cells: &'a Kinds,
    /// Per cell, the kind of the elements of the list it (and its memory) holds.
    pub(super) lists: &'a Kinds,
    pub(super) params: &'a [Kind],
    /// The kind of what global function `global` returns for arguments of these kinds, if
    /// it is compiled for them.
    pub(super) calls: &'a dyn Fn(u32, &[Kind]) -> Option<Kind>,
}

/// A step calls no functions in machine code.
fn no_calls(_: u32, _: &[Kind]) -> Option<Kind> {
    None
}

impl<'a> Env<'a> {
    /// The leaves of a step: program variables of these kinds, holding lists of these.
    pub(super) fn step(cells: &'a Kinds, lists: &'a Kinds) -> Env<'a> {
        Env { cells, lists, params: &[], calls: &no_calls }
    }
}

/// The compiled step: the module that owns the machine code, and per chunk of guarded
/// commands the address of its function.
pub(super) struct Compiled {
    pub(super) module: JITModule,
    pub(super) code: Vec<*const u8>,
}

/// A returned point with this bit set says "go on at this point" (the next chunk's first
/// guard, or the end) rather than "the closures take over here".
pub(super) const CONTINUE: u32 = 1 << 31;

/// Compiles the step of the guarded commands `shapes` (in order), with `points` numbering the
/// places the closures take over, for variables of the kinds in `kinds`; the points of `plan`
/// become machine code. One function per chunk of `chunks` (ranges of guarded commands), so
/// that a program of thousands of commands is compiled in pieces of bounded size.
pub(super) fn compile(
    shapes: &[&JitShape],
    points: &Points,
    kinds: &Kinds,
    lists: &Kinds,
    plan: &[bool],
    chunks: &[std::ops::Range<u32>],
) -> Result<Compiled, String> {
    let cells = kinds.len();
    if (cells as i64).checked_mul(CELL_SIZE).is_none_or(|b| b > i64::from(i32::MAX)) {
        return Err("too many variables".into());
    }
    let mut module = new_module()?;
    let mut ctx = module.make_context();
    let mut sig = module.make_signature();
    sig.params.push(AbiParam::new(types::I64));
    sig.params.push(AbiParam::new(types::I32));
    sig.params.push(AbiParam::new(types::I32));
    sig.returns.push(AbiParam::new(types::I32));
    // The element helpers: `(list, index) -> element`.
    let mut elem_sig = module.make_signature();
    elem_sig.params.push(AbiParam::new(types::I64));
    elem_sig.params.push(AbiParam::new(types::I64));
    elem_sig.returns.push(AbiParam::new(types::I64));
    let mut fctx = FunctionBuilderContext::new();
    let mut ids = Vec::new();
    let mut dump = Vec::new();
    for (k, chunk) in chunks.iter().enumerate() {
        let id = module.declare_function(&format!("ccl_step_{k}"), Linkage::Local, &sig).map_err(|e| e.to_string())?;
        ctx.func.signature = sig.clone();
        ctx.func.name = UserFuncName::user(0, id.as_u32());
        let elem = ctx.func.import_signature(elem_sig.clone());
        {
            let b = FunctionBuilder::new(&mut ctx.func, &mut fctx);
            let mut g = Gen::new(b);
            g.elem = Some(elem);
            g.chunk(shapes, points, kinds, lists, plan, chunk.clone());
            g.b.seal_all_blocks();
            g.b.finalize();
        }
        module.define_function(id, &mut ctx).map_err(|e| format!("{e:?}"))?;
        if let Some(code) = ctx.compiled_code() {
            dump.extend_from_slice(code.code_buffer());
        }
        module.clear_context(&mut ctx);
        ids.push(id);
    }
    if let Ok(path) = std::env::var("CCL_JIT_DUMP") {
        let _ = std::fs::write(path, dump);
    }
    module.finalize_definitions().map_err(|e| e.to_string())?;
    let code = ids.iter().map(|id| module.get_finalized_function(*id)).collect();
    Ok(Compiled { module, code })
}

/// A module for this machine's code.
fn new_module() -> Result<JITModule, String> {
    let mut flags = settings::builder();
    let set = |f: &mut settings::Builder, k: &str, v: &str| f.set(k, v).map_err(|e| e.to_string());
    set(&mut flags, "use_colocated_libcalls", "false")?;
    set(&mut flags, "is_pic", "false")?;
    set(&mut flags, "opt_level", "speed")?;
    // (The verifier checks the generator's output; it is a third of a small function's
    // compile time, so release builds leave it to the tests, which run debug builds.)
    if !cfg!(debug_assertions) {
        set(&mut flags, "enable_verifier", "false")?;
    }
    let isa = cranelift_native::builder()
        .map_err(|e| e.to_string())?
        .finish(settings::Flags::new(flags))
        .map_err(|e| e.to_string())?;
    Ok(JITModule::new(JITBuilder::with_isa(isa, default_libcall_names())))
}

/// Where a point hands back to the closures: a block that returns the point's number. (One
/// per point, not one taking the number as an argument: that would cost a move before every
/// check.)
#[derive(Clone, Copy)]
struct Exit {
    block: ir::Block,
}

/// The function being built.
struct Gen<'a> {
    b: FunctionBuilder<'a>,
    /// The `cells` parameter.
    cells: Option<ir::Value>,
    /// The first point of the chunk, and per point of it from there, its exit.
    first: u32,
    exits: Vec<ir::Block>,
    /// In a function: its context parameter and its parameters' values.
    ctx: Option<ir::Value>,
    params: Vec<ir::Value>,
    /// In a function: the functions it calls, by global and argument kinds, and the
    /// signature of the refuelling helper.
    callees: HashMap<(u32, Vec<Kind>), ir::FuncRef>,
    refuel: Option<ir::SigRef>,
    /// In a step: the signature of the list element helpers.
    elem: Option<ir::SigRef>,
}

impl<'a> Gen<'a> {
    fn new(b: FunctionBuilder<'a>) -> Gen<'a> {
        Gen {
            b,
            cells: None,
            first: 0,
            exits: Vec::new(),
            ctx: None,
            params: Vec::new(),
            callees: HashMap::new(),
            refuel: None,
            elem: None,
        }
    }

    /// The function of guarded commands `range`, with the points of `plan` as machine code.
    fn chunk(
        &mut self,
        shapes: &[&JitShape],
        points: &Points,
        kinds: &Kinds,
        lists: &Kinds,
        plan: &[bool],
        range: std::ops::Range<u32>,
    ) {
        let env = Env::step(kinds, lists);
        let entry = self.b.create_block();
        self.b.append_block_params_for_function_params(entry);
        self.b.switch_to_block(entry);
        let params = self.b.block_params(entry).to_vec();
        let (cells, pc, notify) = (params[0], params[1], params[2]);
        self.cells = Some(cells);
        // The chunk's points, from its first guard to the next chunk's (or the end).
        let first = points.guard(range.start);
        let after = if range.end as usize >= shapes.len() { points.end() } else { points.guard(range.end) };
        // One block per point the step can go on at (a guard or a body command); going past
        // the chunk returns "go on at" its next point.
        let blocks: Vec<Option<ir::Block>> = (first..after)
            .map(|p| matches!(points.point(p), Point::Guard(_) | Point::Body(..)).then(|| self.b.create_block()))
            .collect();
        let leave = self.b.create_block();
        let index = self.b.ins().iadd_imm(pc, -i64::from(first));
        let table: Vec<ir::BlockCall> =
            blocks.iter().map(|b| self.b.func.dfg.block_call(b.unwrap_or(leave), &[])).collect();
        let default = self.b.func.dfg.block_call(leave, &[]);
        let jt = self.b.create_jump_table(JumpTableData::new(default, &table));
        self.b.ins().br_table(index, jt);
        // Every exit first (a block must be filled before the builder moves to another).
        self.first = first;
        self.exits = (first..after)
            .map(|p| {
                let b = self.b.create_block();
                self.b.switch_to_block(b);
                let v = self.b.ins().iconst(types::I32, i64::from(p));
                self.b.ins().return_(&[v]);
                b
            })
            .collect();
        self.b.switch_to_block(leave);
        let next = self.b.ins().iconst(types::I32, i64::from(after | CONTINUE));
        self.b.ins().return_(&[next]);
        let at = |p: u32| if p >= first && p < after { blocks[(p - first) as usize].unwrap_or(leave) } else { leave };
        for i in range {
            let shape = shapes[i as usize];
            let g = points.guard(i);
            self.b.switch_to_block(at(g));
            let fired = self.b.create_block();
            let exit = self.exit_at(g);
            match shape.guard.as_ref().filter(|_| plan[g as usize]) {
                Some(t) => {
                    let v = self.emit(t, &env, exit);
                    self.b.ins().brif(v, fired, &[], at(points.after(i)), &[]);
                }
                None => self.leave_at(exit),
            }
            // A guard that fired: the observer hears of it (when one listens), then the body.
            self.b.switch_to_block(fired);
            let tell = self.exit_at(points.fired(i));
            self.b.ins().brif(notify, tell.block, &[], at(points.body_start(i)), &[]);
            for (j, assign) in shape.body.iter().enumerate() {
                let p = points.body(i, j as u32);
                self.b.switch_to_block(at(p));
                let next = at(points.next_in_body(i, j as u32));
                let exit = self.exit_at(p);
                match assign.as_ref().filter(|_| plan[p as usize]) {
                    Some(a) => {
                        match &a.index {
                            None => self.assign(a.cell, &a.value, &env, exit),
                            Some(i) => self.assign_element(a.cell, i, &a.value, &env, exit),
                        }
                        self.b.ins().jump(next, &[]);
                    }
                    None => self.leave_at(exit),
                }
            }
        }
    }

    /// The exit of `point`, a point of the chunk.
    fn exit_at(&self, point: u32) -> Exit {
        Exit { block: self.exits[(point - self.first) as usize] }
    }

    /// Hands back to the closures at `exit`.
    fn leave_at(&mut self, exit: Exit) {
        self.b.ins().jump(exit.block, &[]);
    }

    /// Continues in a new block when `cond` is false; goes to `bail` when it is true.
    fn bail_if(&mut self, cond: ir::Value, bail: Exit) {
        let cont = self.b.create_block();
        self.b.ins().brif(cond, bail.block, &[], cont, &[]);
        self.b.switch_to_block(cont);
    }

    fn cells(&self) -> ir::Value {
        self.cells.expect("the entry block sets the cells parameter")
    }

    /// The address offset of variable `cell`'s value (or memory).
    fn offset(cell: u32, prev: bool) -> i64 {
        i64::from(cell) * CELL_SIZE + if prev { PREV_OFFSET } else { 0 }
    }

    /// Reads variable `cell` (or its memory) as a `kind`, going to `bail` if it holds another.
    fn read(&mut self, cell: u32, prev: bool, kind: Kind, bail: Exit) -> ir::Value {
        let at = Self::offset(cell, prev);
        let cells = self.cells();
        let tag = self.b.ins().load(types::I8, MemFlags::trusted(), cells, at as i32);
        let other = self.b.ins().icmp_imm(IntCC::NotEqual, tag, i64::from(kind.tag()));
        self.bail_if(other, bail);
        self.b.ins().load(kind.ty(), MemFlags::trusted(), cells, (at + kind.offset()) as i32)
    }

    /// `x := t`: the new value is computed first; the variable and its memory must hold the
    /// value's kind (the general code's fast write: the old value becomes the memory).
    fn assign(&mut self, cell: u32, t: &Tree, env: &Env, bail: Exit) {
        let v = self.emit(t, env, bail);
        let Some(kind) = kind_of(t, env) else { return };
        let cells = self.cells();
        let old = self.read(cell, false, kind, bail);
        let at = Self::offset(cell, true);
        let tag = self.b.ins().load(types::I8, MemFlags::trusted(), cells, at as i32);
        let other = self.b.ins().icmp_imm(IntCC::NotEqual, tag, i64::from(kind.tag()));
        self.bail_if(other, bail);
        self.b.ins().store(MemFlags::trusted(), old, cells, (at + kind.offset()) as i32);
        let at = Self::offset(cell, false);
        self.b.ins().store(MemFlags::trusted(), v, cells, (at + kind.offset()) as i32);
    }

    /// Calls element helper `helper` on the list in variable `cell` (or its memory) and
    /// index `i`; goes to `bail` when it finds no element, or one of another kind than `kind`.
    /// Returns the element's address.
    fn element(&mut self, helper: usize, cell: u32, prev: bool, i: ir::Value, kind: Kind, bail: Exit) -> ir::Value {
        let sig = self.elem.expect("a step imports the element helpers' signature");
        let cells = self.cells();
        let list = self.b.ins().iadd_imm(cells, Self::offset(cell, prev));
        let f = self.b.ins().iconst(types::I64, helper as i64);
        let call = self.b.ins().call_indirect(sig, f, &[list, i]);
        let at = self.b.inst_results(call)[0];
        let none = self.b.ins().icmp_imm(IntCC::Equal, at, 0);
        self.bail_if(none, bail);
        let tag = self.b.ins().load(types::I8, MemFlags::trusted(), at, 0);
        let other = self.b.ins().icmp_imm(IntCC::NotEqual, tag, i64::from(kind.tag()));
        self.bail_if(other, bail);
        at
    }

    /// `L[i] := t`: the index, then the value, then the write in place, when the list's
    /// storage is its own (the general code would copy it first: the closure does that) and
    /// the element holds the value's kind (so nothing needs dropping).
    fn assign_element(&mut self, cell: u32, index: &Tree, t: &Tree, env: &Env, bail: Exit) {
        let i = self.emit(index, env, bail);
        let v = self.emit(t, env, bail);
        let Some(kind) = kind_of(t, env) else { return };
        let helper = super::element_mut as unsafe extern "C" fn(*mut Value, i64) -> *mut Value;
        let at = self.element(helper as usize, cell, false, i, kind, bail);
        self.b.ins().store(MemFlags::trusted(), v, at, kind.offset() as i32);
    }

    /// `t` as a real (an integer converted as the general code converts it).
    fn real(&mut self, t: &Tree, env: &Env, bail: Exit) -> ir::Value {
        let v = self.emit(t, env, bail);
        if kind_of(t, env) == Some(Kind::Int) { self.b.ins().fcvt_from_sint(types::F64, v) } else { v }
    }

    /// A real result: a NaN goes the general way (which operand's NaN, and its sign, depends
    /// on the order a compiler chose; `print` shows it).
    fn not_nan(&mut self, r: ir::Value, bail: Exit) -> ir::Value {
        let nan = self.b.ins().fcmp(FloatCC::Unordered, r, r);
        self.bail_if(nan, bail);
        r
    }

    /// The code of `t` (its kind is `kind_of(t)`, which the caller checked is `Some`).
    fn emit(&mut self, t: &Tree, env: &Env, bail: Exit) -> ir::Value {
        match t {
            Tree::Int(i) => self.b.ins().iconst(types::I64, *i),
            Tree::Real(r) => self.b.ins().f64const(*r),
            Tree::Bool(v) => self.b.ins().iconst(types::I8, i64::from(*v)),
            Tree::Cell { cell, prev } => {
                let kind = kind_of(t, env).unwrap_or(Kind::Int);
                self.read(*cell, *prev, kind, bail)
            }
            Tree::Neg(x) => {
                let v = self.emit(x, env, bail);
                if kind_of(x, env) == Some(Kind::Int) {
                    let min = self.b.ins().icmp_imm(IntCC::Equal, v, i64::MIN);
                    self.bail_if(min, bail);
                    self.b.ins().ineg(v)
                } else {
                    let v = self.not_nan(v, bail);
                    self.b.ins().fneg(v)
                }
            }
            Tree::Not(x) => {
                let v = self.emit(x, env, bail);
                self.b.ins().bxor_imm(v, 1)
            }
            Tree::Arith(op, a, b) if kind_of(t, env) == Some(Kind::Int) => {
                let x = self.emit(a, env, bail);
                let y = self.emit(b, env, bail);
                let k = if let Tree::Int(k) = **b { Some(k) } else { None };
                self.int_arith(*op, x, y, k, bail)
            }
            Tree::Arith(op, a, b) => {
                let x = self.real(a, env, bail);
                let y = self.real(b, env, bail);
                let r = match op {
                    Arith::Add => self.b.ins().fadd(x, y),
                    Arith::Sub => self.b.ins().fsub(x, y),
                    Arith::Mul => self.b.ins().fmul(x, y),
                    // (`%` of reals has no tree kind: never here.)
                    Arith::Div | Arith::Rem => self.b.ins().fdiv(x, y),
                };
                self.not_nan(r, bail)
            }
            Tree::Compare(op, a, b) => {
                let real = kind_of(a, env) == Some(Kind::Real);
                let x = self.emit(a, env, bail);
                let y = self.emit(b, env, bail);
                if real {
                    let cc = match op {
                        Compare::Lt => FloatCC::LessThan,
                        Compare::Le => FloatCC::LessThanOrEqual,
                        Compare::Gt => FloatCC::GreaterThan,
                        Compare::Ge => FloatCC::GreaterThanOrEqual,
                        Compare::Eq => FloatCC::Equal,
                        // (Rust's `!=` on reals: true for a NaN.)
                        Compare::Ne => FloatCC::NotEqual,
                    };
                    self.b.ins().fcmp(cc, x, y)
                } else {
                    let cc = match op {
                        Compare::Lt => IntCC::SignedLessThan,
                        Compare::Le => IntCC::SignedLessThanOrEqual,
                        Compare::Gt => IntCC::SignedGreaterThan,
                        Compare::Ge => IntCC::SignedGreaterThanOrEqual,
                        Compare::Eq => IntCC::Equal,
                        Compare::Ne => IntCC::NotEqual,
                    };
                    self.b.ins().icmp(cc, x, y)
                }
            }
            Tree::Elem { cell, prev, index } => {
                let kind = kind_of(t, env).unwrap_or(Kind::Int);
                let i = self.emit(index, env, bail);
                let helper = super::element as unsafe extern "C" fn(*const Value, i64) -> *const Value;
                let at = self.element(helper as usize, *cell, *prev, i, kind, bail);
                self.b.ins().load(kind.ty(), MemFlags::trusted(), at, kind.offset() as i32)
            }
            Tree::Param(i) => self.params[*i as usize],
            Tree::If(c, a, b) => {
                let ty = kind_of(t, env).unwrap_or(Kind::Int).ty();
                let v = self.emit(c, env, bail);
                let yes = self.b.create_block();
                let no = self.b.create_block();
                let done = self.b.create_block();
                let r = self.b.append_block_param(done, ty);
                self.b.ins().brif(v, yes, &[], no, &[]);
                self.b.switch_to_block(yes);
                let x = self.emit(a, env, bail);
                self.b.ins().jump(done, &[BlockArg::Value(x)]);
                self.b.switch_to_block(no);
                let y = self.emit(b, env, bail);
                self.b.ins().jump(done, &[BlockArg::Value(y)]);
                self.b.switch_to_block(done);
                r
            }
            Tree::Call { global, args } => self.call(*global, args, env, bail),
            Tree::And(a, b) | Tree::Or(a, b) => {
                let and = matches!(t, Tree::And(..));
                let x = self.emit(a, env, bail);
                let right = self.b.create_block();
                let done = self.b.create_block();
                let r = self.b.append_block_param(done, types::I8);
                let decided = [BlockArg::Value(x)];
                if and {
                    self.b.ins().brif(x, right, &[], done, &decided);
                } else {
                    self.b.ins().brif(x, done, &decided, right, &[]);
                }
                self.b.switch_to_block(right);
                let y = self.emit(b, env, bail);
                self.b.ins().jump(done, &[BlockArg::Value(y)]);
                self.b.switch_to_block(done);
                r
            }
        }
    }

    /// Integer `x op y` as the general code computes it: overflow, division by zero and
    /// `i64::MIN / -1` go the general way; `%` is the truncating remainder (`x % -1` is 0).
    /// `k`: `y` is this constant (`i % 2`), so the checks on it are decided here.
    fn int_arith(&mut self, op: Arith, x: ir::Value, y: ir::Value, k: Option<i64>, bail: Exit) -> ir::Value {
        match (op, k) {
            (Arith::Div, Some(k)) if k != 0 && k != -1 => return self.b.ins().sdiv(x, y),
            (Arith::Rem, Some(k)) if k != 0 && k != -1 => return self.b.ins().srem(x, y),
            _ => {}
        }
        match op {
            Arith::Add | Arith::Sub | Arith::Mul => {
                let (r, overflow) = match op {
                    Arith::Add => self.b.ins().sadd_overflow(x, y),
                    Arith::Sub => self.b.ins().ssub_overflow(x, y),
                    _ => self.b.ins().smul_overflow(x, y),
                };
                self.bail_if(overflow, bail);
                r
            }
            Arith::Div => {
                let zero = self.b.ins().icmp_imm(IntCC::Equal, y, 0);
                self.bail_if(zero, bail);
                let min = self.b.ins().icmp_imm(IntCC::Equal, x, i64::MIN);
                let minus_one = self.b.ins().icmp_imm(IntCC::Equal, y, -1);
                let both = self.b.ins().band(min, minus_one);
                self.bail_if(both, bail);
                self.b.ins().sdiv(x, y)
            }
            Arith::Rem => {
                let zero = self.b.ins().icmp_imm(IntCC::Equal, y, 0);
                self.bail_if(zero, bail);
                // (`srem` may trap on `i64::MIN % -1`; `x % 1` is the same 0.)
                let minus_one = self.b.ins().icmp_imm(IntCC::Equal, y, -1);
                let one = self.b.ins().iconst(types::I64, 1);
                let d = self.b.ins().select(minus_one, one, y);
                self.b.ins().srem(x, d)
            }
        }
    }
}
