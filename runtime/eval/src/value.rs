//! Run-time values and their printed forms.

use crate::compile::LambdaCode;
use crate::list::List;
use crate::symbols::{self, Sym};
use std::fmt::Write as _;
use std::rc::Rc;

/// A CCL value. Scalars are unboxed; strings, lists, records and closures are shared and
/// copied on write, which gives value semantics cheaply.
///
/// The layout is fixed (`repr(u8)`: a tag byte, the declaration index, then the variant's
/// fields laid out as a `repr(C)` struct after it), because machine code compiled by the JIT
/// (crate::jit) reads and writes the numbers and booleans of program variables in place: the
/// tag at offset 0, a `bool` at offset 1, an `i64` or `f64` at offset 8.
#[derive(Clone, Default)]
#[repr(u8)]
pub enum Value {
    /// `.`, the value of commands and of natives that return nothing.
    #[default]
    Unit,
    /// A boolean.
    Bool(bool),
    /// A 64-bit integer.
    Int(i64),
    /// An IEEE double.
    Real(f64),
    /// A string.
    Str(Rc<str>),
    /// A list.
    List(List),
    /// A record.
    Record(Rc<Record>),
    /// A lambda (possibly partially applied).
    Closure(Rc<Closure>),
}

/// One shared `Rc<str>` per distinct short text (string literals of compiled code, fixed
/// strings of natives), so equal strings are usually the same pointer. Texts longer than 64
/// bytes, and any beyond the first 4096 distinct ones, are not shared (the table stays small).
pub fn shared_str(s: &str) -> Rc<str> {
    thread_local! {
        static SHARED: std::cell::RefCell<rustc_hash::FxHashMap<Box<str>, Rc<str>>> =
            std::cell::RefCell::new(rustc_hash::FxHashMap::default());
    }
    if s.len() > 64 {
        return Rc::from(s);
    }
    SHARED.with(|t| {
        let mut t = t.borrow_mut();
        if let Some(rc) = t.get(s) {
            return rc.clone();
        }
        let rc: Rc<str> = Rc::from(s);
        if t.len() < 4096 {
            t.insert(s.into(), rc.clone());
        }
        rc
    })
}

/// A record: field symbols in written order and their values.
#[derive(Clone)]
pub struct Record {
    /// Field names, shared by all records made at one literal.
    pub fields: Rc<[Sym]>,
    /// Values, parallel to `fields`.
    pub values: Vec<Value>,
}

impl Record {
    /// The index of a field.
    #[inline]
    pub fn index_of(&self, f: Sym) -> Option<usize> {
        self.fields.iter().position(|s| *s == f)
    }

    /// The value of a field.
    #[inline]
    pub fn get(&self, f: Sym) -> Option<&Value> {
        self.index_of(f).map(|i| &self.values[i])
    }

    /// Interned field names, for [`Value::record_with`].
    pub fn fields_of(names: &[&str]) -> Rc<[Sym]> {
        names.iter().map(|n| symbols::intern(n)).collect::<Vec<_>>().into()
    }

    /// Builds a record from (name, value) pairs (used by natives).
    pub fn from_pairs(pairs: &[(&str, Value)]) -> Record {
        Record {
            fields: pairs.iter().map(|(n, _)| symbols::intern(n)).collect::<Vec<_>>().into(),
            values: pairs.iter().map(|(_, v)| v.clone()).collect(),
        }
    }
}

/// A lambda value: compiled code plus its environment (captured values, then the arguments
/// of a partial application).
pub struct Closure {
    /// The compiled lambda (a chain `lambda x . lambda y . body` is one code of arity 2).
    pub code: Rc<LambdaCode>,
    /// Captured values followed by already-applied arguments.
    pub env: Vec<Value>,
    /// The machine's clock when the lambda was made (partial applications keep it). A lambda
    /// that reads program variables when applied, and was made by the guard or assignment
    /// running now, reads only variables that code lists; one made earlier could read any,
    /// so applying it makes the run uncacheable.
    pub born: u64,
}

impl Closure {
    /// How many arguments were applied so far.
    pub fn applied(&self) -> usize {
        self.env.len() - self.code.captures.len()
    }
}

impl Value {
    /// A string value.
    pub fn str(s: impl Into<Rc<str>>) -> Value {
        Value::Str(s.into())
    }

    /// A string value for a `&'static str`, shared: natives that return one of a few fixed
    /// names every step (`arm_state`) then allocate nothing, and since string literals of
    /// compiled code are shared the same way ([`shared_str`]), comparing the two is a pointer
    /// comparison.
    pub fn static_str(s: &'static str) -> Value {
        // Natives call this every step with a handful of literals: look them up by address
        // first, so the hot path hashes nothing.
        thread_local! {
            static BY_ADDRESS: std::cell::RefCell<Vec<(usize, usize, Rc<str>)>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        BY_ADDRESS.with(|t| {
            let key = (s.as_ptr() as usize, s.len());
            let mut t = t.borrow_mut();
            if let Some((_, _, rc)) = t.iter().find(|(p, l, _)| (*p, *l) == key) {
                return Value::Str(rc.clone());
            }
            let rc = shared_str(s);
            if t.len() < 64 {
                t.push((key.0, key.1, rc.clone()));
            }
            Value::Str(rc)
        })
    }

    /// A record with the field names of [`Record::fields_of`] (computed once by the caller).
    pub fn record_with(fields: &Rc<[Sym]>, values: Vec<Value>) -> Value {
        Value::Record(Rc::new(Record { fields: fields.clone(), values }))
    }

    /// A list value.
    pub fn list(items: Vec<Value>) -> Value {
        Value::List(List::from_vec(items))
    }

    /// A record value from (name, value) pairs.
    pub fn record(pairs: &[(&str, Value)]) -> Value {
        Value::Record(Rc::new(Record::from_pairs(pairs)))
    }

    /// The type's name, for internal error messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Value::Unit => "unit",
            Value::Bool(_) => "boolean",
            Value::Int(_) => "integer",
            Value::Real(_) => "real",
            Value::Str(_) => "string",
            Value::List(_) => "list",
            Value::Record(_) => "record",
            Value::Closure(_) => "function",
        }
    }

    /// The integer, if this is one.
    pub fn as_int(&self) -> Option<i64> {
        match self {
            Value::Int(i) => Some(*i),
            _ => None,
        }
    }

    /// True for the values that own nothing on the heap (unit, booleans, numbers).
    #[inline]
    pub fn is_scalar(&self) -> bool {
        matches!(self, Value::Unit | Value::Bool(_) | Value::Int(_) | Value::Real(_))
    }

    /// The number as a real (integers convert).
    pub fn as_real(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Real(r) => Some(*r),
            _ => None,
        }
    }

    /// The boolean, if this is one.
    pub fn as_bool(&self) -> Option<bool> {
        match self {
            Value::Bool(b) => Some(*b),
            _ => None,
        }
    }

    /// The string, if this is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }

    /// The list, if this is one.
    pub fn as_list(&self) -> Option<&List> {
        match self {
            Value::List(l) => Some(l),
            _ => None,
        }
    }

    /// True for unit.
    pub fn is_unit(&self) -> bool {
        matches!(self, Value::Unit)
    }
}

impl std::fmt::Debug for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&show(self))
    }
}

/// `=` on values: numbers compare numerically across integer and real, lists element-wise.
/// Records and functions are refused by the type checker; here they compare unequal.
pub fn values_equal(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Unit, Value::Unit) => true,
        (Value::Bool(x), Value::Bool(y)) => x == y,
        (Value::Int(x), Value::Int(y)) => x == y,
        (Value::Int(x), Value::Real(y)) | (Value::Real(y), Value::Int(x)) => (*x as f64) == *y,
        (Value::Real(x), Value::Real(y)) => x == y,
        (Value::Str(x), Value::Str(y)) => Rc::ptr_eq(x, y) || x == y,
        (Value::List(x), Value::List(y)) => {
            x.len() == y.len() && x.iter().zip(y.iter()).all(|(p, q)| values_equal(p, q))
        }
        (Value::Record(x), Value::Record(y)) => {
            x.fields.len() == y.fields.len()
                && x.fields.iter().zip(x.values.iter()).all(|(f, v)| y.get(*f).is_some_and(|w| values_equal(v, w)))
        }
        _ => false,
    }
}

/// True when `a` and `b` are the same value in every observable way: equal reals by their
/// bits (so `0.0` and `-0.0` differ, and a NaN is identical to itself), closures only when
/// they are the same object. The guard cache uses it to tell a write that changes nothing
/// from one that does.
pub fn identical(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Unit, Value::Unit) => true,
        (Value::Bool(x), Value::Bool(y)) => x == y,
        (Value::Int(x), Value::Int(y)) => x == y,
        (Value::Real(x), Value::Real(y)) => x.to_bits() == y.to_bits(),
        (Value::Str(x), Value::Str(y)) => Rc::ptr_eq(x, y) || x == y,
        (Value::List(x), Value::List(y)) => {
            x.shares_elements(y) || (x.len() == y.len() && x.iter().zip(y.iter()).all(|(p, q)| identical(p, q)))
        }
        (Value::Record(x), Value::Record(y)) => {
            Rc::ptr_eq(x, y)
                || ((Rc::ptr_eq(&x.fields, &y.fields) || x.fields == y.fields)
                    && x.values.iter().zip(y.values.iter()).all(|(p, q)| identical(p, q)))
        }
        (Value::Closure(x), Value::Closure(y)) => Rc::ptr_eq(x, y),
        _ => false,
    }
}

/// A real as C's `%f` prints it.
pub fn format_real(x: f64, out: &mut String) {
    if x.is_nan() {
        out.push_str(if x.is_sign_negative() { "-nan" } else { "nan" });
    } else if x.is_infinite() {
        out.push_str(if x < 0.0 { "-inf" } else { "inf" });
    } else {
        let _ = write!(out, "{x:.6}");
    }
}

/// Printing style.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Style {
    /// The value format of print and echo: `{ 1, 2 }`, `[ x := 5 ]`.
    Spaced,
    /// The compact `tostring` format: `{1,2}`, `[x:=5]`.
    Compact,
}

/// The longest text `tostring` and `print` make of one value (64 MiB): a value that shares
/// its parts can print exponentially longer than the memory it holds.
pub const MAX_PRINTED: usize = 64 << 20;

/// Writes `v` in the value format; strings are quoted (as they appear inside values).
pub fn write_value(v: &Value, style: Style, out: &mut String) {
    let _ = write_value_within(v, style, out, usize::MAX);
}

/// [`write_value`], giving up (`Err`) once `out` is longer than `max` bytes.
pub fn write_value_within(v: &Value, style: Style, out: &mut String, max: usize) -> Result<(), TooLong> {
    if out.len() > max {
        return Err(TooLong);
    }
    let sp = style == Style::Spaced;
    match v {
        Value::Unit => out.push('.'),
        Value::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        Value::Int(i) => {
            let _ = write!(out, "{i}");
        }
        Value::Real(r) => format_real(*r, out),
        Value::Str(s) => {
            out.push('"');
            if sp {
                out.push_str(s);
            } else {
                // tostring's form must read back (udp carries values this way).
                for c in s.chars() {
                    match c {
                        '"' => out.push_str("\\\""),
                        '\\' => out.push_str("\\\\"),
                        '\n' => out.push_str("\\n"),
                        c => out.push(c),
                    }
                }
            }
            out.push('"');
        }
        Value::List(l) => {
            if l.is_empty() {
                out.push_str(if sp { "{ }" } else { "{}" });
                return Ok(());
            }
            out.push_str(if sp { "{ " } else { "{" });
            for (i, x) in l.iter().enumerate() {
                if i > 0 {
                    out.push_str(if sp { ", " } else { "," });
                }
                write_value_within(x, style, out, max)?;
            }
            out.push_str(if sp { " }" } else { "}" });
        }
        Value::Record(r) => {
            if r.fields.is_empty() {
                out.push_str(if sp { "[ ]" } else { "[]" });
                return Ok(());
            }
            out.push_str(if sp { "[ " } else { "[" });
            for (i, (f, x)) in r.fields.iter().zip(r.values.iter()).enumerate() {
                if i > 0 {
                    out.push_str(if sp { ", " } else { "," });
                }
                out.push_str(&symbols::name(*f));
                out.push_str(if sp { " := " } else { ":=" });
                write_value_within(x, style, out, max)?;
            }
            out.push_str(if sp { " ]" } else { "]" });
        }
        Value::Closure(c) => c.code.write_closure(&c.env, style, out),
    }
    if out.len() > max { Err(TooLong) } else { Ok(()) }
}

/// A printed value would be longer than the limit given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TooLong;

/// The value format as a `String` (strings quoted).
pub fn show(v: &Value) -> String {
    let mut s = String::new();
    write_value(v, Style::Spaced, &mut s);
    s
}

/// How `print` writes one argument: strings raw, everything else in the value format (at most
/// [`MAX_PRINTED`] bytes of it).
pub fn print_form(v: &Value, out: &mut String) -> Result<(), TooLong> {
    match v {
        Value::Str(s) => {
            out.push_str(s);
            Ok(())
        }
        other => write_value_within(other, Style::Spaced, out, MAX_PRINTED),
    }
}

/// The compact format with strings quoted (how a string travels inside a datagram).
pub fn show_compact(v: &Value) -> String {
    let mut s = String::new();
    write_value(v, Style::Compact, &mut s);
    s
}

/// `tostring(v)` within [`MAX_PRINTED`] bytes.
pub fn to_compact_string_within(v: &Value) -> Result<String, TooLong> {
    match v {
        Value::Str(s) => Ok(s.to_string()),
        other => {
            let mut s = String::new();
            write_value_within(other, Style::Compact, &mut s, MAX_PRINTED)?;
            Ok(s)
        }
    }
}

/// `tostring(v)`: compact, no spaces; a string argument is returned as is.
pub fn to_compact_string(v: &Value) -> String {
    match v {
        Value::Str(s) => s.to_string(),
        other => {
            let mut s = String::new();
            write_value(other, Style::Compact, &mut s);
            s
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_format_matches_the_reference() {
        let l = Value::list(vec![Value::Int(1), Value::Real(2.5)]);
        assert_eq!(show(&l), "{ 1, 2.500000 }");
        assert_eq!(show(&Value::list(vec![])), "{ }");
        let r = Value::record(&[("x", Value::Int(5)), ("y", Value::list(vec![])), ("z", Value::str("ccl"))]);
        assert_eq!(show(&r), "[ x := 5, y := { }, z := \"ccl\" ]");
        let r = Value::record(&[("a", Value::Int(1)), ("b", Value::list(vec![Value::Int(1), Value::Int(2)]))]);
        assert_eq!(to_compact_string(&r), "[a:=1,b:={1,2}]");
        assert_eq!(to_compact_string(&Value::Real(3.5)), "3.500000");
        assert_eq!(show(&Value::Unit), ".");
        assert_eq!(show(&Value::Real(0.0314159)), "0.031416");
    }

    #[test]
    fn equality_is_numeric_across_integer_and_real() {
        assert!(values_equal(&Value::Int(2), &Value::Real(2.0)));
        assert!(!values_equal(&Value::list(vec![Value::Int(1)]), &Value::list(vec![])));
    }
}
