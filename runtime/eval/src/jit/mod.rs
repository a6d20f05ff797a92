//! Machine code for the plain step loop (issue 19; docs/performance.md, "Machine code for the
//! step").
//!
//! When the guard cache has switched itself off (a program whose guards change at every
//! step, as counters and controllers do), a step runs every guarded command in order. The
//! closures do that at a cost of a call or two per operator and per command; here the whole
//! step becomes one function compiled with Cranelift, in which the guards and whole-variable
//! assignments of numbers and booleans ([`tree`]) are machine code, and everything else is
//! a *point* where the function returns and the closures take over: a guard or command it
//! does not compile, a check that fails (an overflow, a division by zero, a NaN, a variable
//! holding another kind than the code was specialised for), and, when someone listens, a
//! guard that fired. The closures then do exactly what they always do, with their results
//! and their errors, and the function is entered again at the next point.
//!
//! The code is specialised for the kinds the variables hold when it is compiled (the first
//! plain step after the initializers): every read checks its variable's tag, so a variable
//! that later holds something else only sends that guard or command to its closure. The
//! machine code reads and writes [`Cell`]s in place, through the layouts `Value` and `Cell`
//! fix (`repr(u8)`, `repr(C)`); it runs only with no dependents table installed (nothing to
//! tell of a write), which is the plain loop's situation.
//!
//! `CCL_JIT=0` in the environment, or [`crate::sched::Run::set_jit`], keeps the closures: the
//! differential tests run both. `CCL_JIT_DUMP=FILE` writes the machine code of the last step
//! compiled to FILE (`objdump -D -b binary -m i386:x86-64 FILE` shows it).

mod codegen;
mod fun;
mod tree;

pub use fun::FunJit;
pub use tree::JitShape;

use crate::machine::{Cell, Machine, R};
use crate::program::Instantiated;
use crate::value::Value;
use codegen::{Kind, Kinds};
use std::sync::OnceLock;

/// True unless `CCL_JIT=0` (or `off`) is set.
pub fn enabled_by_default() -> bool {
    static ON: OnceLock<bool> = OnceLock::new();
    *ON.get_or_init(|| !matches!(std::env::var("CCL_JIT").as_deref(), Ok("0" | "off" | "false")))
}

/// A place in the step where the closures take over.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Point {
    /// Guard `i`: evaluate it with its closure.
    Guard(u32),
    /// Guard `i` fired in machine code: tell the observer, then run the body.
    Fired(u32),
    /// Command `j` of guarded command `i`'s body: run its closure.
    Body(u32, u32),
    /// The step is over.
    End,
}

/// The numbering of the points: per guarded command its guard, its "fired" and its body's
/// commands, then the end.
struct Points {
    points: Vec<Point>,
    /// Per guarded command, its guard's number.
    guards: Vec<u32>,
}

impl Points {
    fn new(body_lens: impl Iterator<Item = usize>) -> Points {
        let mut points = Vec::new();
        let mut guards = Vec::new();
        for (i, n) in body_lens.enumerate() {
            let i = i as u32;
            guards.push(points.len() as u32);
            points.push(Point::Guard(i));
            points.push(Point::Fired(i));
            points.extend((0..n as u32).map(|j| Point::Body(i, j)));
        }
        guards.push(points.len() as u32);
        points.push(Point::End);
        Points { points, guards }
    }

    fn len(&self) -> usize {
        self.points.len()
    }

    fn point(&self, p: u32) -> Point {
        self.points.get(p as usize).copied().unwrap_or(Point::End)
    }

    fn end(&self) -> u32 {
        self.points.len() as u32 - 1
    }

    fn guard(&self, i: u32) -> u32 {
        self.guards[i as usize]
    }

    fn fired(&self, i: u32) -> u32 {
        self.guard(i) + 1
    }

    fn body(&self, i: u32, j: u32) -> u32 {
        self.guard(i) + 2 + j
    }

    /// Where the step goes after guarded command `i`.
    fn after(&self, i: u32) -> u32 {
        self.guards[i as usize + 1]
    }

    /// Where guarded command `i`'s body starts (after it, for an empty body).
    fn body_start(&self, i: u32) -> u32 {
        self.guard(i) + 2
    }

    /// Where the step goes after command `j` of guarded command `i`'s body.
    fn next_in_body(&self, i: u32, j: u32) -> u32 {
        // (The body's commands are numbered in order, and the next guard right after them.)
        self.guard(i) + 3 + j
    }
}

/// `step(cells, pc, notify) -> point`.
type StepFn = unsafe extern "C" fn(*mut Cell, u32, u32) -> u32;

/// At most this many points in one compiled function: a program of thousands of guarded
/// commands (a big composition) is compiled in pieces, so the code generator's memory and
/// time stay bounded per piece.
const CHUNK_POINTS: usize = 256;

/// One program's step as machine code.
pub struct JitStep {
    /// Owns the code (freed on drop).
    module: Option<cranelift_jit::JITModule>,
    /// Per chunk of guarded commands, its function.
    code: Vec<StepFn>,
    /// Per point, the chunk it belongs to.
    chunk_of: Vec<u32>,
    points: Points,
    /// The variables the code addresses: it runs only on a machine with at least these.
    cells: usize,
    /// Per point, true when it is machine code: the others run their closures without
    /// entering the code.
    compiled: Vec<bool>,
    /// How many guards and assignments are machine code.
    pub units: usize,
}

impl Drop for JitStep {
    fn drop(&mut self) {
        if let Some(module) = self.module.take() {
            // SAFETY: the only pointer into the module's memory is `code`, which is dropped
            // with `self` and never called after this.
            unsafe { module.free_memory() };
        }
    }
}

impl JitStep {
    /// Compiles the step of `program`, specialised for the kinds `m`'s variables hold now;
    /// `None` when nothing of it would be machine code or the code generator declines.
    pub fn compile(program: &Instantiated, m: &Machine) -> Option<JitStep> {
        let shapes: Vec<&JitShape> = program.commands.iter().map(|gc| &gc.jit).collect();
        if shapes.iter().all(|s| s.is_opaque()) {
            return None;
        }
        let kinds: Kinds = m.cells.iter().map(|c| (Kind::of(&c.val), Kind::of(&c.prev))).collect();
        let lists: Kinds =
            m.cells.iter().map(|c| (codegen::element_kind(&c.val), codegen::element_kind(&c.prev))).collect();
        let points = Points::new(program.commands.iter().map(|gc| gc.body.len()));
        let plan = codegen::plan(&shapes, &points, &kinds, &lists);
        // Entering the code and handing back to the closures costs a few closure calls: a
        // step whose machine code would come in short runs between closures (one guard here,
        // one assignment there) runs faster as closures alone. (Runs in the order of the
        // step; a "fired" point hands over only when someone listens.)
        let units = plan.iter().filter(|c| **c).count();
        let mut runs = 0;
        let mut before = false;
        for (p, &compiled) in plan.iter().enumerate() {
            if matches!(points.point(p as u32), Point::Fired(_)) {
                continue;
            }
            runs += usize::from(compiled && !before);
            before = compiled;
        }
        if units < 2 * runs.max(1) {
            return None;
        }
        // Chunks of whole guarded commands, each of at most CHUNK_POINTS points (or one
        // command).
        let mut chunks: Vec<std::ops::Range<u32>> = Vec::new();
        let mut chunk_of = vec![0u32; points.len()];
        let mut start = 0u32;
        for i in 0..shapes.len() as u32 {
            let next = i + 1;
            let end = if next as usize >= shapes.len() { points.end() } else { points.guard(next) };
            if (end - points.guard(start)) as usize > CHUNK_POINTS && i > start {
                chunks.push(start..i);
                start = i;
            }
            for p in points.guard(i)..end {
                chunk_of[p as usize] = chunks.len() as u32;
            }
        }
        chunks.push(start..shapes.len() as u32);
        // (The code generator should report its failures as errors; a panic in it must not
        // take the program down either: the closures run instead.)
        let compiled = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            codegen::compile(&shapes, &points, &kinds, &lists, &plan, &chunks)
        }))
        .ok()?
        .ok()?;
        // SAFETY: the functions were compiled with exactly this signature.
        let code = compiled.code.iter().map(|&f| unsafe { std::mem::transmute::<*const u8, StepFn>(f) }).collect();
        let cells = kinds.len();
        Some(JitStep { module: Some(compiled.module), code, chunk_of, points, cells, compiled: plan, units })
    }

    /// True when this code can run on `m` (it addresses `m`'s variables unchecked).
    pub fn fits(&self, m: &Machine) -> bool {
        m.cells.len() >= self.cells && m.deps.is_empty()
    }

    /// One step of the plain loop: what [`crate::sched::Run`]'s closure loop does, `fired`
    /// called for each guarded command that fires when `notify`. The caller checked
    /// [`JitStep::fits`].
    pub fn step(&self, program: &Instantiated, m: &mut Machine, fired: &mut dyn FnMut(usize), notify: bool) -> R<()> {
        let points = &self.points;
        let end = points.end();
        // `pc`: where the step goes on.
        let mut pc = points.guard(0);
        loop {
            if pc >= end {
                return Ok(());
            }
            // The points that are not machine code run their closures here, one after the
            // other, without entering the code.
            let p = if self.compiled.get(pc as usize).copied().unwrap_or(false) {
                let chunk = self.chunk_of.get(pc as usize).and_then(|&c| self.code.get(c as usize));
                let Some(code) = chunk else { return Ok(()) };
                // SAFETY: the code reads and writes only the scalars of variables below
                // `self.cells` (checked by `fits`), after checking their tags, and returns.
                let r = unsafe { code(m.cells.as_mut_ptr(), pc, u32::from(notify)) };
                if r & codegen::CONTINUE != 0 {
                    pc = r & !codegen::CONTINUE;
                    continue;
                }
                r
            } else {
                pc
            };
            pc = match points.point(p) {
                Point::End => return Ok(()),
                Point::Guard(i) => {
                    let gc = &program.commands[i as usize];
                    m.scope = gc.instance as u32 + 1;
                    m.command = i;
                    if (gc.guard.code)(m)? {
                        fired(i as usize);
                        points.body_start(i)
                    } else {
                        points.after(i)
                    }
                }
                Point::Fired(i) => {
                    fired(i as usize);
                    points.body_start(i)
                }
                Point::Body(i, j) => {
                    let gc = &program.commands[i as usize];
                    m.scope = gc.instance as u32 + 1;
                    m.command = i;
                    (gc.body[j as usize].code)(m)?;
                    points.next_in_body(i, j)
                }
            };
        }
    }
}

/// The machine code's read of `L[i]`: the address of element `i` of the list `list` holds,
/// null when it is no list or `i` is out of range (the closure then reports it).
///
/// # Safety
/// `list` points to a live value.
pub(crate) unsafe extern "C" fn element(list: *const Value, i: i64) -> *const Value {
    // SAFETY: the caller's.
    match unsafe { &*list } {
        Value::List(l) => usize::try_from(i).ok().and_then(|i| l.get(i)).map_or(std::ptr::null(), |v| v),
        _ => std::ptr::null(),
    }
}

/// The machine code's write of `L[i]`: the address of element `i` of the list `list` holds,
/// when its storage is not shared (a write in place changes no other list); null otherwise
/// (the closure then copies, or reports the index).
///
/// # Safety
/// `list` points to a live value that nothing else borrows.
pub(crate) unsafe extern "C" fn element_mut(list: *mut Value, i: i64) -> *mut Value {
    // SAFETY: the caller's.
    match unsafe { &mut *list } {
        Value::List(l) => {
            usize::try_from(i).ok().and_then(|i| l.get_unshared_mut(i)).map_or(std::ptr::null_mut(), |v| v)
        }
        _ => std::ptr::null_mut(),
    }
}

#[cfg(test)]
mod fun_tests;
#[cfg(test)]
mod tests;
