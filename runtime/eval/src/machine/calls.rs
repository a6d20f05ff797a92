//! Calls of closures: applying a function value to its arguments, the frame on the value
//! stack, and what `enter` accounts for around a body (depth, interrupt, fuel). A recursion
//! keeps these functions' host frames once per level, so their common paths are kept small
//! and everything rare is out of line.

use super::{Machine, R, Trap, TrapKind};
use crate::value::{Closure, Value};
use ccl_lang::Span;
use smallvec::SmallVec;
use std::rc::Rc;

impl Machine {
    /// Applies a function value to one argument.
    #[inline]
    pub fn apply(&mut self, f: Value, arg: Value, span: Span) -> R<Value> {
        match f {
            Value::Closure(c) => self.apply1(&c, arg, span),
            other => Err(Trap::error(span, format!("internal error: applied a {} as a function", other.kind()))),
        }
    }

    /// Applies a closure to one argument (moved into the callee's frame).
    ///
    /// A frame is laid out as: the chain's parameters (already applied ones first), then the
    /// captured values, then let slots.
    #[inline]
    pub fn apply1(&mut self, c: &Rc<Closure>, arg: Value, span: Span) -> R<Value> {
        let code = &c.code;
        self.volatile |= code.reads_cells && c.born != self.clock;
        let applied = c.applied();
        if applied + 1 < code.arity {
            let mut env = c.env.clone();
            env.push(arg);
            return Ok(Value::Closure(Rc::new(Closure { code: code.clone(), env, born: c.born })));
        }
        let base = self.stack.len();
        let nc = code.captures.len();
        if applied > 0 {
            self.stack.extend_from_slice(&c.env[nc..]);
        }
        self.stack.push(arg);
        if nc > 0 {
            self.stack.extend_from_slice(&c.env[..nc]);
        }
        self.invoke(code, base, span)
    }

    /// Applies a closure to two arguments: `f a b` for a two-parameter lambda without
    /// applied arguments goes straight to its frame (the fold of a list calls this once per
    /// element); anything else the general way.
    #[inline]
    pub fn apply2(&mut self, c: &Rc<Closure>, a: Value, b: Value, span: Span) -> R<Value> {
        let code = &c.code;
        if code.arity != 2 || c.applied() != 0 {
            return self.apply_closure(c, smallvec::smallvec![a, b], span);
        }
        self.volatile |= code.reads_cells && c.born != self.clock;
        let base = self.stack.len();
        self.stack.push(a);
        self.stack.push(b);
        if !code.captures.is_empty() {
            self.stack.extend_from_slice(&c.env[..code.captures.len()]);
        }
        self.invoke(code, base, span)
    }

    /// Calls closure `c` with the `n` arguments at `stack[base..]` (evaluated there by the
    /// caller, left to right). Builds a partial application when they are too few and applies
    /// the result to the rest when they are too many.
    #[inline(always)]
    pub fn call_on_stack(&mut self, c: &Rc<Closure>, base: usize, n: usize, span: Span) -> R<Value> {
        let code = &c.code;
        // The common call, exactly the arguments an unapplied function takes, goes straight
        // to the body: a deep recursion keeps a frame of this function per level on the
        // host stack, which should not hold the general case's argument buffers.
        if n == code.arity && c.env.len() == code.captures.len() {
            self.volatile |= code.reads_cells && c.born != self.clock;
            if !c.env.is_empty() {
                self.push_captures(&c.env);
            }
            return self.invoke_inline(code, base, span);
        }
        self.call_on_stack_general(c, base, n, span)
    }

    /// [`Machine::call_on_stack`] with too few or too many arguments, or a partial
    /// application.
    #[inline(never)]
    fn call_on_stack_general(&mut self, c: &Rc<Closure>, base: usize, n: usize, span: Span) -> R<Value> {
        let code = &c.code;
        self.volatile |= code.reads_cells && c.born != self.clock;
        let applied = c.applied();
        let need = code.arity - applied;
        if n < need {
            let mut env = c.env.clone();
            env.extend(self.stack.drain(base..));
            return Ok(Value::Closure(Rc::new(Closure { code: code.clone(), env, born: c.born })));
        }
        let rest: SmallVec<[Value; 4]> =
            if n > need { self.stack.drain(base + need..).collect() } else { SmallVec::new() };
        let nc = code.captures.len();
        if applied > 0 {
            // The arguments applied earlier come first.
            let tail: SmallVec<[Value; 4]> = self.stack.drain(base..).collect();
            self.stack.extend_from_slice(&c.env[nc..]);
            self.stack.extend(tail);
        }
        if nc > 0 {
            self.stack.extend_from_slice(&c.env[..nc]);
        }
        let v = self.invoke(code, base, span)?;
        if rest.is_empty() { Ok(v) } else { self.apply_values(v, rest, span) }
    }

    /// Applies a closure to several arguments (moved).
    pub fn apply_closure(&mut self, c: &Rc<Closure>, args: SmallVec<[Value; 4]>, span: Span) -> R<Value> {
        let base = self.stack.len();
        let n = args.len();
        self.stack.extend(args);
        self.call_on_stack(c, base, n, span)
    }

    fn apply_values(&mut self, f: Value, args: SmallVec<[Value; 4]>, span: Span) -> R<Value> {
        match f {
            Value::Closure(c) => self.apply_closure(&c, args, span),
            other => Err(Trap::error(span, format!("internal error: applied a {} as a function", other.kind()))),
        }
    }

    /// Runs the body on the frame assembled at `stack[base..]` and pops it.
    #[inline(never)]
    fn invoke(&mut self, code: &crate::compile::LambdaCode, base: usize, span: Span) -> R<Value> {
        self.invoke_inline(code, base, span)
    }

    /// [`Machine::invoke`], always inlined: in [`Machine::call_on_stack`], which a call of
    /// several arguments inlines in turn, one host frame per level of a recursion holds the
    /// call and the body's entry. (Not everywhere: inlined into `apply1`, it makes the
    /// one-argument call's frame 77 bytes larger.)
    #[inline(always)]
    fn invoke_inline(&mut self, code: &crate::compile::LambdaCode, base: usize, span: Span) -> R<Value> {
        let size = base + code.frame_size;
        if self.stack.len() < size {
            self.grow_frame(size);
        }
        let result = self.enter(code, base, span);
        self.pop_frame(base);
        result
    }

    /// Pops the frame at `stack[base..]`. A frame of numbers and booleans (most calls of
    /// number functions) has nothing to drop: its values are left without a call of the
    /// general drop loop.
    #[inline]
    fn pop_frame(&mut self, base: usize) {
        let scalars = self.stack.get(base..).is_some_and(|f| f.iter().all(Value::is_scalar));
        if scalars {
            // SAFETY: `base` is at most the length, and the values past it need no drop.
            unsafe { self.stack.set_len(base) }
        } else {
            self.stack.truncate(base);
        }
    }

    /// Extends the value stack to `size` with units (a body's local slots). Out of line, as
    /// every part of the call path is that a recursion keeps on the host stack per level.
    #[inline(never)]
    fn grow_frame(&mut self, size: usize) {
        self.stack.resize(size, Value::Unit);
    }

    /// Pushes a closure's captured values after its arguments.
    #[inline(never)]
    fn push_captures(&mut self, env: &[Value]) {
        self.stack.extend_from_slice(env);
    }

    /// What [`Machine::enter`] checks before a call, when one of its checks needs a look: the
    /// depth limit, an interrupt, the fuel. (Out of line, so the call path's host frame
    /// stays small.)
    #[cold]
    #[inline(never)]
    fn before_enter(&mut self, span: Span) -> R<()> {
        if self.depth >= self.limits.max_depth {
            return Err(Trap::error_hint(
                span,
                format!("depth limit reached: more than {} nested calls", self.limits.max_depth),
                "is the recursion missing a base case? (--max-depth raises the limit)",
            ));
        }
        if self.interrupted() {
            return Err(Trap(Box::new(TrapKind::Interrupt)));
        }
        if self.fuel == 0 {
            self.refuel(span)?;
        }
        Ok(())
    }

    /// Runs a lambda body whose frame starts at `base`.
    #[inline]
    fn enter(&mut self, code: &crate::compile::LambdaCode, base: usize, span: Span) -> R<Value> {
        if self.depth >= self.limits.max_depth || self.interrupted() || self.fuel == 0 {
            self.before_enter(span)?;
        }
        self.fuel -= 1;
        let saved = self.fp;
        self.fp = base;
        self.depth += 1;
        let r = (code.body)(self);
        self.depth -= 1;
        self.fp = saved;
        r.map_err(|t| t.called_from(span))
    }
}
