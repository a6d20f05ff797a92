//! The `math` native module: C's math functions on reals.

use super::{NativeModule, args};
use crate::value::Value;

/// A C math function on reals.
type RealFn = fn(f64) -> f64;

/// Builds the `math` module.
pub fn module() -> NativeModule {
    let mut m = NativeModule::new();
    let unary: [(&str, RealFn); 18] = [
        ("sin", f64::sin),
        ("cos", f64::cos),
        ("tan", f64::tan),
        ("asin", f64::asin),
        ("acos", f64::acos),
        ("sinh", f64::sinh),
        ("cosh", f64::cosh),
        ("tanh", f64::tanh),
        ("asinh", f64::asinh),
        ("acosh", f64::acosh),
        ("atanh", f64::atanh),
        ("log", f64::ln),
        ("log10", f64::log10),
        ("exp", f64::exp),
        ("sqrt", f64::sqrt),
        ("ceil", f64::ceil),
        ("floor", f64::floor),
        ("fabs", f64::abs),
    ];
    for (name, f) in unary {
        m.add(name, 1, move |a| Ok(Value::Real(f(args::real(a, 0)?))));
    }
    // The reference's atan(x, y) is C's atan2(y, x).
    m.add("atan", 2, |a| Ok(Value::Real(args::real(a, 1)?.atan2(args::real(a, 0)?))));
    m.add("pow", 2, |a| Ok(Value::Real(args::real(a, 0)?.powf(args::real(a, 1)?))));
    m.add("to_int", 1, |a| {
        let x = args::real(a, 0)?;
        if !x.is_finite() || x.abs() >= 9.2e18 {
            return Err(super::NativeError::msg(format!("{x} does not fit an integer")));
        }
        Ok(Value::Int(x.trunc() as i64))
    });
    m.add("to_real", 1, |a| Ok(Value::Real(args::real(a, 0)?)));
    // Every function of the module is a function of its arguments.
    for d in m.functions.values_mut() {
        d.pure = true;
    }
    m
}
