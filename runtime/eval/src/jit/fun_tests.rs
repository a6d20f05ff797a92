//! Functions compiled to machine code do what their closures do: every program here runs
//! with compiled functions and without, and must print the same and stop with the same
//! error (message, span and call trace); the compiled run must have compiled something.

use crate::machine::Limits;
use crate::sched::SchedulerKind;
use crate::session::{Session, SessionOptions, Stop};
use std::cell::RefCell;
use std::io::Write;
use std::rc::Rc;

/// A writer into a shared buffer (the program's `print`).
struct Sink(Rc<RefCell<Vec<u8>>>);

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// What a run printed, how it stopped, and how many functions it compiled.
#[derive(Debug)]
struct Outcome {
    output: String,
    stop: Option<String>,
    compiled: u32,
}

fn describe(stop: Stop) -> String {
    match stop {
        Stop::Error(d) => format!("{d:?}"),
        Stop::Exit => "exit".into(),
        Stop::Interrupt => "interrupt".into(),
    }
}

/// Loads `program` (its top-level statements run) and, when it has a `main`, runs up to
/// `steps` steps of it.
fn outcome(program: &str, limits: Limits, steps: usize, jit: bool) -> Outcome {
    let buf = Rc::new(RefCell::new(Vec::new()));
    let out: crate::natives::std_lib::Output = Rc::new(RefCell::new(Box::new(Sink(buf.clone()))));
    let mut s = Session::new(&SessionOptions::default(), out, limits);
    s.machine.jit_functions = jit;
    let mut stop = s.load_source("fun.ccl", program).err().map(describe);
    if stop.is_none() && program.contains("program main") {
        let mut run = s.start("main", SchedulerKind::Ordered).unwrap_or_else(|_| panic!("main starts"));
        for _ in 0..steps {
            if let Err(e) = run.step_unobserved(&mut s.machine) {
                stop = Some(format!("{:?}", crate::program::trap_diag(e, ccl_lang::Span::default())));
                break;
            }
        }
    }
    let output = String::from_utf8_lossy(&buf.borrow()).into_owned();
    Outcome { output, stop, compiled: s.machine.functions_compiled }
}

/// The run with compiled functions is the run without, and compiled at least one function.
#[track_caller]
fn check_with(program: &str, limits: impl Fn() -> Limits, steps: usize) -> Outcome {
    let closures = outcome(program, limits(), steps, false);
    let jit = outcome(program, limits(), steps, true);
    assert_eq!(closures.compiled, 0);
    assert!(jit.compiled > 0, "nothing was compiled: {jit:?}");
    assert_eq!((&jit.output, &jit.stop), (&closures.output, &closures.stop));
    jit
}

#[track_caller]
fn check(program: &str) -> Outcome {
    check_with(program, Limits::default, 0)
}

#[test]
fn recursion_of_integers_matches_the_closures() {
    let o = check(
        "include standard\n\
         fun fib n . if n < 2 then n else fib (n - 1) + fib (n - 2) end;\n\
         print(fib 24, \" \", fib 1, \" \", fib 0, \" \", fib (-3), \"\\n\");\n",
    );
    assert_eq!(o.output, "46368 1 0 -3\n");
}

#[test]
fn several_parameters_nested_calls_and_booleans_match_the_closures() {
    let o = check(
        "include standard\n\
         fun odd n . if n = 0 then false else !(odd (n - 1)) end;\n\
         fun even n . if n = 0 then true else odd (n - 1) end;\n\
         fun ack m n . if m = 0 then n + 1 else if n = 0 then ack (m - 1) 1 else ack (m - 1) (ack m (n - 1)) end end;\n\
         fun gcd a b . if b = 0 then a else gcd b (a % b) end;\n\
         fun count n . if n <= 0 then 0 else (if even n & !odd n then 1 else 0 end) + count (n - 1) end;\n\
         print(even 1001, \" \", odd 1001, \" \", ack 2 3, \" \", gcd 1071 462, \" \", count 500, \"\\n\");\n",
    );
    assert_eq!(o.output, "false true 9 21 250\n");
}

#[test]
fn reals_nan_and_mixed_kinds_match_the_closures() {
    let o = check(
        "include standard\n\
         fun half x n . if n = 0 then x else half (x / 2) (n - 1) end;\n\
         fun nan x n . if n = 0 then x / 0.0 - x / 0.0 else nan x (n - 1) end;\n\
         fun mix n . if n < 1 then 0.5 else mix (n - 1) * 2 - n end;\n\
         print(half 1000.0 10, \" \", half 1000 10, \" \", mix 30, \" \", nan 1.0 300, \" \", -(half (-0.0) 300), \"\\n\");\n",
    );
    assert!(o.output.starts_with("0.976562 0 "), "{}", o.output);
}

#[test]
fn integer_overflow_is_the_closures_error() {
    let o = check(
        "include standard\n\
         fun fact n . if n = 0 then 1 else n * fact (n - 1) end;\n\
         fun rep k . if k = 0 then fact 20 else rep (k - 1) + 0 * fact 20 end;\n\
         print(rep 20, \"\\n\");\n\
         print(fact 25, \"\\n\");\n",
    );
    assert_eq!(o.output, "2432902008176640000\n");
    assert!(o.stop.as_deref().is_some_and(|s| s.contains("overflow")), "{o:?}");
}

#[test]
fn division_by_zero_deep_in_a_recursion_is_the_closures_error() {
    let o = check(
        "include standard\n\
         fun f n d . if n = 0 then 10 / d else 1 + f (n - 1) d end;\n\
         print(f 300 1, \"\\n\");\n\
         print(f 300 0, \"\\n\");\n",
    );
    assert_eq!(o.output, "310\n");
    assert!(o.stop.as_deref().is_some_and(|s| s.contains("division by zero")), "{o:?}");
    check(
        "include standard\n\
         fun g n . if n < 300 then 1 + g (n + 1) else 7 % (n - n) end;\n\
         print(g 0);\n",
    );
}

#[test]
fn the_depth_limit_is_the_closures_error() {
    let o = check_with(
        "include standard\n\
         fun down n . if n = 0 then 0 else 1 + down (n - 1) end;\n\
         print(down 900, \"\\n\");\n\
         print(down 5000, \"\\n\");\n",
        || Limits { max_depth: 1000, ..Limits::default() },
        0,
    );
    assert_eq!(o.output, "900\n");
    assert!(o.stop.as_deref().is_some_and(|s| s.contains("depth limit")), "{o:?}");
    // Right at the limit: the last depth that runs and the first that does not.
    let o = check_with(
        "include standard\n\
         fun down n . if n = 0 then 0 else 1 + down (n - 1) end;\n\
         program main() := {\n\
             n := 980;\n\
             true : { print(down n, \" \"), n := n + 1 };\n\
         };\n",
        || Limits { max_depth: 1000, ..Limits::default() },
        100,
    );
    assert!(o.output.ends_with(" 998 999 "), "{o:?}");
    assert!(o.stop.as_deref().is_some_and(|s| s.contains("depth limit")), "{o:?}");
}

#[test]
fn a_step_budget_that_runs_out_inside_the_code_is_the_closures_error() {
    let o = check_with(
        "include standard\n\
         fun fib n . if n < 2 then n else fib (n - 1) + fib (n - 2) end;\n\
         program main() := {\n\
             n := 2;\n\
             total := 0;\n\
             true : { total := total + fib n, n := n + 1 };\n\
             n > 30 : { print(total, \"\\n\"), exit() };\n\
         };\n",
        || Limits { step_calls: Some(50_000), ..Limits::default() },
        40,
    );
    assert!(o.stop.as_deref().is_some_and(|s| s.contains("step budget")), "{o:?}");
}

#[test]
fn a_program_variable_shadowing_a_called_function_is_read_instead() {
    // `twice` calls `h`: applied in `main`, whose `h` shadows the global, it calls that.
    let o = check_with(
        "include standard\n\
         fun h x . x * 2;\n\
         fun twice n . if n = 0 then 0 else h n + twice (n - 1) end;\n\
         print(twice 300, \"\\n\");\n\
         program main() := {\n\
             h := lambda x . x + 1000;\n\
             done := false;\n\
             !done : { print(twice 300, \"\\n\"), done := true };\n\
         };\n",
        Limits::default,
        3,
    );
    assert_eq!(o.output, "90300\n345150\n");
}

#[test]
fn a_redefined_function_is_called_as_redefined() {
    let o = check(
        "include standard\n\
         fun sq x . x * x;\n\
         fun sum n . if n = 0 then 0 else sq n + sum (n - 1) end;\n\
         print(sum 300, \"\\n\");\n\
         fun sq x . x + 1;\n\
         print(sum 300, \"\\n\");\n",
    );
    assert_eq!(o.output, "9045050\n45450\n");
}

#[test]
fn arguments_of_another_kind_run_the_closure() {
    let o = check(
        "include standard\n\
         fun tri n . if n <= 0 then n else n + tri (n - 1) end;\n\
         print(tri 300, \" \", tri 300.5, \" \", tri 10, \"\\n\");\n",
    );
    assert!(o.output.starts_with("45150 45300") && o.output.ends_with(" 55\n"), "{}", o.output);
}
