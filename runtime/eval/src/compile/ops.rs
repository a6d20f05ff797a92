//! The arithmetic and comparison semantics of section 5, shared by every compiled form.
//!
//! Integer arithmetic is checked (overflow is an error); mixed arithmetic is real.

use crate::machine::{R, Trap};
use crate::value::Value;
use ccl_lang::Span;
use ccl_lang::ast::BinOp;

#[cold]
fn overflow(span: Span, op: BinOp) -> Trap {
    Trap::error_hint(
        span,
        format!("integer overflow in {}", op.symbol()),
        "integers are 64-bit; use reals for larger magnitudes",
    )
}

#[cold]
fn not_numbers(span: Span, op: BinOp, a: &Value, b: &Value) -> Trap {
    Trap::error(span, format!("internal error: {} applied to {} and {}", op.symbol(), a.kind(), b.kind()))
}

/// Integer `^`: negative exponents give 0 (as the reference says), otherwise the exact power.
#[inline]
pub fn int_pow(x: i64, y: i64) -> Option<i64> {
    if y < 0 {
        return Some(0);
    }
    match x {
        0 => Some(if y == 0 { 1 } else { 0 }),
        1 => Some(1),
        -1 => Some(if y % 2 == 0 { 1 } else { -1 }),
        _ => u32::try_from(y).ok().and_then(|y| x.checked_pow(y)),
    }
}

/// `a op b` for the numeric operators `+ - * / % ^`.
#[inline]
pub fn arith(op: BinOp, a: &Value, b: &Value, span: Span) -> R<Value> {
    match (a, b) {
        (Value::Int(x), Value::Int(y)) => int_arith(op, *x, *y, span).map(Value::Int),
        _ => {
            let (Some(x), Some(y)) = (a.as_real(), b.as_real()) else {
                return Err(not_numbers(span, op, a, b));
            };
            Ok(Value::Real(match op {
                BinOp::Add => x + y,
                BinOp::Sub => x - y,
                BinOp::Mul => x * y,
                BinOp::Div => x / y,
                BinOp::Pow => x.powf(y),
                BinOp::Rem => {
                    return Err(Trap::error(span, "% needs integers"));
                }
                _ => return Err(not_numbers(span, op, a, b)),
            }))
        }
    }
}

/// Integer arithmetic with the reference's rules.
#[inline]
pub fn int_arith(op: BinOp, x: i64, y: i64, span: Span) -> R<i64> {
    let r = match op {
        BinOp::Add => x.checked_add(y),
        BinOp::Sub => x.checked_sub(y),
        BinOp::Mul => x.checked_mul(y),
        BinOp::Div => {
            if y == 0 {
                return Err(Trap::error(span, "division by zero"));
            }
            x.checked_div(y)
        }
        BinOp::Rem => {
            if y == 0 {
                return Err(Trap::error(span, "remainder (%) by zero"));
            }
            Some(x.wrapping_rem(y))
        }
        BinOp::Pow => int_pow(x, y),
        _ => None,
    };
    r.ok_or_else(|| overflow(span, op))
}

/// `a op b` for `< <= > >=`.
#[inline]
pub fn compare(op: BinOp, a: &Value, b: &Value, span: Span) -> R<bool> {
    match (a, b) {
        (Value::Int(x), Value::Int(y)) => Ok(int_compare(op, *x, *y)),
        _ => {
            let (Some(x), Some(y)) = (a.as_real(), b.as_real()) else {
                return Err(not_numbers(span, op, a, b));
            };
            Ok(match op {
                BinOp::Lt => x < y,
                BinOp::Le => x <= y,
                BinOp::Gt => x > y,
                _ => x >= y,
            })
        }
    }
}

/// Integer comparison.
#[inline]
pub fn int_compare(op: BinOp, x: i64, y: i64) -> bool {
    match op {
        BinOp::Lt => x < y,
        BinOp::Le => x <= y,
        BinOp::Gt => x > y,
        _ => x >= y,
    }
}

/// Unary minus.
#[inline]
pub fn negate(v: &Value, span: Span) -> R<Value> {
    match v {
        Value::Int(x) => x.checked_neg().map(Value::Int).ok_or_else(|| overflow(span, BinOp::Sub)),
        Value::Real(x) => Ok(Value::Real(-x)),
        other => Err(Trap::error(span, format!("internal error: - applied to {}", other.kind()))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn i(op: BinOp, x: i64, y: i64) -> Result<i64, String> {
        int_arith(op, x, y, Span::default()).map_err(|t| t.to_diagnostic().map(|d| d.message).unwrap_or_default())
    }

    #[test]
    fn integer_rules_of_section_5() {
        assert_eq!(i(BinOp::Div, -7, 2), Ok(-3));
        assert_eq!(i(BinOp::Rem, -7, 3), Ok(-1));
        assert_eq!(i(BinOp::Pow, 2, -1), Ok(0));
        assert_eq!(i(BinOp::Pow, 2, 62), Ok(1 << 62));
        assert_eq!(i(BinOp::Pow, 2, 63), Err("integer overflow in ^".into()));
        assert_eq!(i(BinOp::Add, i64::MAX, 1), Err("integer overflow in +".into()));
        assert_eq!(i(BinOp::Div, 1, 0), Err("division by zero".into()));
        assert_eq!(i(BinOp::Div, i64::MIN, -1), Err("integer overflow in /".into()));
        assert_eq!(i(BinOp::Rem, i64::MIN, -1), Ok(0));
    }
}
