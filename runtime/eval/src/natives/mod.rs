//! Native functions: a registry of modules written in Rust that `external` declarations bind to.
//!
//! A module is a named table of functions. `external real cos(real) "math" "cos"` binds the CCL
//! name `cos` to symbol `cos` of module `math`. The legacy library names of ccli
//! (`"libcclmath.so"`, `"libccl_std.so"`) are accepted as aliases: `lib` and `.so` are stripped
//! and a `ccl`/`ccl_` prefix is ignored. Natives get evaluated arguments and return a value or an
//! error; they never panic the interpreter.
//!
//! Modules: `std`, `math`, `udp`, `arm` (kinematics, see [`arm`]), and stubs of the host
//! bindings `tile` (real inside `ccl sim`) and `bus` (real in `ccl run --bus URI`), see
//! [`testbed_stub`].

pub mod arm;
pub mod math;
pub mod std_lib;
pub mod testbed_stub;
pub mod udp;

use crate::value::Value;
use rustc_hash::FxHashMap as HashMap;
use std::rc::Rc;

/// Why a native call did not return a value.
#[derive(Debug, Clone, PartialEq)]
pub enum NativeError {
    /// A failed call; the message says why.
    Failed(String),
    /// The call ends the run (`exit()`).
    Exit,
}

impl NativeError {
    /// A failure with a message.
    pub fn msg(m: impl Into<String>) -> NativeError {
        NativeError::Failed(m.into())
    }
}

/// The Rust side of a native function.
pub type NativeFn = Rc<dyn Fn(&[Value]) -> Result<Value, NativeError>>;

/// A native function with the number of arguments it accepts.
#[derive(Clone)]
pub struct NativeDef {
    /// Minimum number of arguments.
    pub min_args: usize,
    /// Maximum, `None` for any number.
    pub max_args: Option<usize>,
    /// The function.
    pub func: NativeFn,
    /// The result depends only on the arguments and the call has no effect (`length`, `sin`):
    /// guards calling only pure natives can be cached. Natives are impure unless marked.
    pub pure: bool,
    /// The result depends only on the arguments and on the host state behind this signal
    /// (a tile's arms, its inbox); the host marks the signal on the machine whenever that
    /// state may have changed between steps ([`crate::machine::Machine::touch_signal`]), and
    /// natives that change it declare so with `touches`. Guards calling such natives stay
    /// cached while the signal is quiet.
    pub reads: Option<u8>,
    /// The call may change the host state behind this signal (taking a message, starting an
    /// arm action): the machine marks the signal after the call.
    pub touches: Option<u8>,
    /// The compiler may inline the common case of this native (see [`Inline`]).
    pub inline: Option<Inline>,
    /// The native is the host's clock: it takes no argument and returns the current tick, an
    /// integer that never decreases, and `reads` is the signal the host raises whenever it
    /// moves. Guards comparing it with what the cells hold get a [`crate::compile::Due`], which
    /// tells a host when they can next be true (see [`crate::sched::Run::idle_until`]).
    pub clock: bool,
}

/// Natives whose common case the compiler writes inline instead of calling through the
/// registry (other arguments still go to the native, so results and errors are the same).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Inline {
    /// `length` of a list.
    ListLength,
}

/// A native module: symbols to functions.
#[derive(Clone, Default)]
pub struct NativeModule {
    /// The functions by symbol.
    pub functions: HashMap<String, NativeDef>,
}

impl NativeModule {
    /// An empty module.
    pub fn new() -> NativeModule {
        NativeModule::default()
    }

    /// Adds a function taking exactly `n` arguments.
    pub fn add(
        &mut self,
        name: &str,
        n: usize,
        f: impl Fn(&[Value]) -> Result<Value, NativeError> + 'static,
    ) -> &mut Self {
        self.insert(name, n, Some(n), Rc::new(f))
    }

    /// Adds a function taking any number of arguments.
    pub fn add_varargs(
        &mut self,
        name: &str,
        f: impl Fn(&[Value]) -> Result<Value, NativeError> + 'static,
    ) -> &mut Self {
        self.insert(name, 0, None, Rc::new(f))
    }

    /// An impure native (until marked otherwise) with this arity.
    fn insert(&mut self, name: &str, min_args: usize, max_args: Option<usize>, func: NativeFn) -> &mut Self {
        let def =
            NativeDef { min_args, max_args, func, pure: false, reads: None, touches: None, inline: None, clock: false };
        self.functions.insert(name.to_string(), def);
        self
    }
}

impl NativeModule {
    /// Marks these functions pure: their result depends only on their arguments and calling
    /// them changes nothing (see [`NativeDef::pure`]). Unknown names are ignored.
    pub fn mark_pure(&mut self, names: &[&str]) -> &mut Self {
        for n in names {
            if let Some(d) = self.functions.get_mut(*n) {
                d.pure = true;
            }
        }
        self
    }

    /// These functions read the host state behind `signal` (see [`NativeDef::reads`]).
    pub fn mark_reads(&mut self, names: &[&str], signal: u8) -> &mut Self {
        for n in names {
            if let Some(d) = self.functions.get_mut(*n) {
                d.reads = Some(signal);
            }
        }
        self
    }

    /// This function is the host's clock, read behind `signal` (see [`NativeDef::clock`]).
    pub fn mark_clock(&mut self, name: &str, signal: u8) -> &mut Self {
        if let Some(d) = self.functions.get_mut(name) {
            d.reads = Some(signal);
            d.clock = true;
        }
        self
    }

    /// These functions change the host state behind `signal` (see [`NativeDef::touches`]).
    pub fn mark_touches(&mut self, names: &[&str], signal: u8) -> &mut Self {
        for n in names {
            if let Some(d) = self.functions.get_mut(*n) {
                d.touches = Some(signal);
            }
        }
        self
    }
}

/// A module with the given (symbol, arity) signatures whose functions all fail with `why`:
/// lets tools check programs against bindings that only exist inside a host (the simulator).
pub fn stub_module(signatures: &[(&str, usize)], why: &'static str) -> NativeModule {
    let mut m = NativeModule::new();
    for (name, n) in signatures {
        m.add(name, *n, move |_| Err(NativeError::msg(why)));
    }
    m
}

/// All native modules available to a session.
#[derive(Clone, Default)]
pub struct NativeRegistry {
    modules: HashMap<String, NativeModule>,
}

impl NativeRegistry {
    /// A registry with no modules.
    pub fn empty() -> NativeRegistry {
        NativeRegistry::default()
    }

    /// Adds (or replaces) a module.
    pub fn insert(&mut self, name: &str, m: NativeModule) {
        self.modules.insert(name.to_string(), m);
    }

    /// The module of this (possibly legacy) name.
    pub fn module(&self, name: &str) -> Option<&NativeModule> {
        self.modules.get(name).or_else(|| self.modules.get(&normalize_module(name)))
    }

    /// Names of all modules, sorted.
    pub fn module_names(&self) -> Vec<String> {
        let mut v: Vec<_> = self.modules.keys().cloned().collect();
        v.sort();
        v
    }

    /// Every symbol of every module (for completion).
    pub fn all_symbols(&self) -> Vec<String> {
        let mut v: Vec<_> = self.modules.values().flat_map(|m| m.functions.keys().cloned()).collect();
        v.sort();
        v.dedup();
        v
    }
}

/// `libcclmath.so` -> `math`, `libccl_std.so` -> `std`.
fn normalize_module(name: &str) -> String {
    let mut n = name.trim();
    n = n.strip_prefix("lib").unwrap_or(n);
    n = n.strip_suffix(".so").unwrap_or(n);
    n = n.strip_suffix(".dylib").unwrap_or(n);
    n = n.strip_prefix("ccl_").or_else(|| n.strip_prefix("ccl")).unwrap_or(n);
    n.to_string()
}

/// Helpers natives use to read arguments with clear errors.
pub mod args {
    use super::NativeError;
    use crate::value::Value;

    /// Argument `i` as an integer.
    pub fn int(a: &[Value], i: usize) -> Result<i64, NativeError> {
        match a.get(i) {
            Some(Value::Int(v)) => Ok(*v),
            Some(Value::Real(r)) if r.fract() == 0.0 && r.abs() < 9.0e18 => Ok(*r as i64),
            Some(v) => Err(NativeError::msg(format!("argument {} must be an integer, not a {}", i + 1, v.kind()))),
            None => Err(NativeError::msg(format!("missing argument {}", i + 1))),
        }
    }

    /// Argument `i` as a real (integers convert).
    pub fn real(a: &[Value], i: usize) -> Result<f64, NativeError> {
        match a.get(i) {
            Some(v) => v
                .as_real()
                .ok_or_else(|| NativeError::msg(format!("argument {} must be a number, not a {}", i + 1, v.kind()))),
            None => Err(NativeError::msg(format!("missing argument {}", i + 1))),
        }
    }

    /// Argument `i` as a string.
    pub fn string(a: &[Value], i: usize) -> Result<&str, NativeError> {
        match a.get(i) {
            Some(Value::Str(s)) => Ok(s),
            Some(v) => Err(NativeError::msg(format!("argument {} must be a string, not a {}", i + 1, v.kind()))),
            None => Err(NativeError::msg(format!("missing argument {}", i + 1))),
        }
    }

    /// Argument `i` as a boolean.
    pub fn boolean(a: &[Value], i: usize) -> Result<bool, NativeError> {
        match a.get(i) {
            Some(Value::Bool(b)) => Ok(*b),
            Some(v) => Err(NativeError::msg(format!("argument {} must be a boolean, not a {}", i + 1, v.kind()))),
            None => Err(NativeError::msg(format!("missing argument {}", i + 1))),
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn legacy_library_names_are_aliases() {
        assert_eq!(super::normalize_module("libcclmath.so"), "math");
        assert_eq!(super::normalize_module("libccl_std.so"), "std");
        assert_eq!(super::normalize_module("udp"), "udp");
    }
}
