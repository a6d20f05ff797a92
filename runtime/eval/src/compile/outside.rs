//! Values from outside the program (a datagram's data) checked against the type the program
//! gives them at the call that asked for them: a value of another shape is dropped and counted,
//! and the native is asked for the next one.

use crate::machine::{Machine, Trap};
use crate::natives::{NativeError, NativeFn};
use crate::value::Value;
use ccl_lang::source::Span;
use ccl_lang::types::Shape;

/// How many values one call drops at most before it gives up (a native that keeps returning
/// the same wrong value must not spin).
const MAX_DROPS_PER_CALL: u64 = 10_000;

/// True when `v` has shape `s`.
pub fn conforms(s: &Shape, v: &Value) -> bool {
    match (s, v) {
        (Shape::Any, _) => true,
        (Shape::Unit, Value::Unit) | (Shape::Bool, Value::Bool(_)) | (Shape::Int, Value::Int(_)) => true,
        (Shape::Real, Value::Real(_) | Value::Int(_)) => true,
        (Shape::Str, Value::Str(_)) => true,
        (Shape::Fun, Value::Closure(_)) => true,
        (Shape::List(x), Value::List(l)) => l.iter().all(|e| conforms(x, e)),
        (Shape::Record(fields, open), Value::Record(r)) => {
            (*open || r.fields.len() == fields.len())
                && fields.iter().all(|(n, fs)| r.get(crate::symbols::intern(n)).is_some_and(|fv| conforms(fs, fv)))
        }
        _ => false,
    }
}

/// Calls `func` until it returns a value of shape `shape` (or fails), dropping and counting
/// the others on `m`.
pub fn call_checked(
    m: &mut Machine,
    func: &NativeFn,
    vals: &[Value],
    shape: &Shape,
    name: &str,
    span: Span,
) -> Result<Value, Trap> {
    let mut dropped = 0u64;
    loop {
        match func(vals) {
            Ok(v) if conforms(shape, &v) => return Ok(v),
            Ok(v) => {
                dropped += 1;
                m.outside_dropped += 1;
                if dropped >= MAX_DROPS_PER_CALL {
                    return Err(Trap::error(
                        span,
                        format!(
                            "{name}: {dropped} values in a row did not have type {shape} (the last: a {})",
                            v.kind()
                        ),
                    ));
                }
            }
            Err(NativeError::Exit) => return Err(Trap(Box::new(crate::machine::TrapKind::Exit))),
            Err(NativeError::Failed(msg)) if dropped > 0 => {
                let what = if dropped == 1 { "value was" } else { "values were" };
                return Err(Trap::error(
                    span,
                    format!("{name}: {msg} ({dropped} {what} dropped: the program expects {shape} here)"),
                ));
            }
            Err(NativeError::Failed(msg)) => return Err(Trap::error(span, format!("{name}: {msg}"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::rc::Rc;

    #[test]
    fn records_lists_and_numbers_conform_by_their_parts() {
        let data = Shape::Record(vec![(Rc::from("data"), Shape::List(Box::new(Shape::Int)))], false);
        let good = Value::record(&[("data", Value::list(vec![Value::Int(1), Value::Int(2)]))]);
        let bad = Value::record(&[("data", Value::list(vec![Value::Int(1), Value::str("x")]))]);
        assert!(conforms(&data, &good));
        assert!(!conforms(&data, &bad));
        assert!(conforms(&Shape::Real, &Value::Int(3)), "an integer is a real");
        assert!(!conforms(&Shape::Int, &Value::Real(3.0)));
        let extra = Value::record(&[("data", Value::list(vec![])), ("more", Value::Unit)]);
        assert!(!conforms(&data, &extra), "a closed record has exactly its fields");
    }
}
