//! The `std` native module: printing, exit, conversions, lengths, random numbers, the command
//! line. `stdlib/standard.ccl` declares these and adds the CCL-level list functions.

use super::{NativeError, NativeModule, args};
use crate::value::{MAX_PRINTED, Value, print_form, to_compact_string_within};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg32;
use std::cell::RefCell;
use std::io::Write;
use std::rc::Rc;

/// Where `print` writes.
pub type Output = Rc<RefCell<Box<dyn Write>>>;

/// The run's command line and seed, as the `std` module sees them.
#[derive(Clone, Debug, Default)]
pub struct StdConfig {
    /// `ARGV` (the file first).
    pub argv: Vec<String>,
    /// Initial seed of `rand`.
    pub seed: u64,
}

/// The error of a native whose printed value would be too long.
fn too_long(what: &str) -> NativeError {
    NativeError::msg(format!("memory limit reached: {what} would write more than {} MiB", MAX_PRINTED >> 20))
}

/// Builds the `std` module writing to `out`.
pub fn module(out: Output, cfg: StdConfig) -> NativeModule {
    let mut m = NativeModule::new();
    let o = out.clone();
    m.add_varargs("print", move |a| {
        let mut s = String::new();
        for v in a {
            print_form(v, &mut s).map_err(|_| too_long("print"))?;
        }
        let mut w = o.borrow_mut();
        w.write_all(s.as_bytes())
            .and_then(|_| w.flush())
            .map_err(|e| NativeError::msg(format!("cannot write output: {e}")))?;
        Ok(Value::Unit)
    });
    m.add("exit", 0, |_| Err(NativeError::Exit));
    m.add("skip", 0, |_| Ok(Value::Unit));
    m.add("tostring", 1, |a| Ok(Value::str(to_compact_string_within(&a[0]).map_err(|_| too_long("tostring"))?)));
    m.add("atoi", 1, |a| {
        let s = args::string(a, 0)?;
        s.trim().parse::<i64>().map(Value::Int).map_err(|_| NativeError::msg(format!("{s:?} is not an integer")))
    });
    m.add("atof", 1, |a| {
        let s = args::string(a, 0)?;
        s.trim().parse::<f64>().map(Value::Real).map_err(|_| NativeError::msg(format!("{s:?} is not a number")))
    });
    m.add("length", 1, |a| match &a[0] {
        Value::List(l) => Ok(Value::Int(l.len() as i64)),
        Value::Str(s) => Ok(Value::Int(s.chars().count() as i64)),
        v => Err(NativeError::msg(format!("length of a {}", v.kind()))),
    });
    let rng = Rc::new(RefCell::new(Pcg32::seed_from_u64(cfg.seed)));
    let r = rng.clone();
    m.add("rand", 1, move |a| {
        let n = args::int(a, 0)?;
        if n <= 0 {
            return Err(NativeError::msg(format!("rand({n}): the bound must be positive")));
        }
        Ok(Value::Int(r.borrow_mut().random_range(0..n)))
    });
    m.add("srand", 1, move |a| {
        let s = args::int(a, 0)?;
        *rng.borrow_mut() = Pcg32::seed_from_u64(s as u64);
        Ok(Value::Unit)
    });
    let argv = cfg.argv.clone();
    m.add("argc", 0, move |_| Ok(Value::Int(argv.len() as i64)));
    let argv = cfg.argv;
    m.add("argv", 0, move |_| Ok(Value::list(argv.iter().map(|s| Value::str(s.as_str())).collect())));
    m.add("string_length", 1, |a| Ok(Value::Int(args::string(a, 0)?.chars().count() as i64)));
    m.add("substring", 3, |a| {
        let s = args::string(a, 0)?;
        let (from, len) = (args::int(a, 1)?, args::int(a, 2)?);
        if from < 0 || len < 0 {
            return Err(NativeError::msg("substring: negative position or length"));
        }
        Ok(Value::str(s.chars().skip(from as usize).take(len as usize).collect::<String>()))
    });
    // print, exit, rand and srand have effects or state; the rest are functions of their
    // arguments (argc and argv of the run's fixed arguments).
    if let Some(d) = m.functions.get_mut("length") {
        d.inline = Some(super::Inline::ListLength);
    }
    m.mark_pure(&["skip", "tostring", "atoi", "atof", "length", "argc", "argv", "string_length", "substring"]);
    m
}
