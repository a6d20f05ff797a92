//! Functions compiled to machine code do what their closures do: every program here runs
//! with compiled functions and without, and must print the same and stop with the same
//! error (message, span and call trace); the compiled run must have compiled something.

use super::tests::Sink;
use crate::machine::Limits;
use crate::sched::SchedulerKind;
use crate::session::{Session, SessionOptions, Stop};
use std::cell::RefCell;
use std::rc::Rc;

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

mod random {
    //! Random recursive functions of numbers: with compiled functions and without, the same
    //! output and the same error, whatever the body does (overflow, division by zero, `%` of
    //! reals, branches of two kinds, a type error).

    use super::outcome;
    use crate::machine::Limits;
    use proptest::prelude::*;
    use std::cell::Cell;

    /// An expression over the parameters `n` and `m`, of integers or of reals (the checker
    /// does not mix them).
    fn expr(real: bool) -> impl Strategy<Value = String> {
        let lit = move |i: i64| {
            let t = if real { format!("{i}.5") } else { i.to_string() };
            if i < 0 { format!("(0 - {})", t.trim_start_matches('-')) } else { t }
        };
        let leaf = prop_oneof![(-5i64..20).prop_map(lit), Just("n".to_string()), Just("m".to_string())];
        leaf.prop_recursive(4, 24, 3, move |inner| {
            let op = prop_oneof![Just("+"), Just("-"), Just("*")];
            let cmp = prop_oneof![Just("<"), Just("<="), Just("="), Just("!=")];
            // (Mostly by constants: a divisor that can be 0 stops most integer runs before
            // anything is compiled; the error cases have their own tests above.)
            let div = prop_oneof![4 => (1i64..9).prop_map(lit), 1 => Just("(n - m)".to_string())];
            let divide = if real { prop_oneof![Just("/")].boxed() } else { prop_oneof![Just("/"), Just("%")].boxed() };
            prop_oneof![
                (inner.clone(), op, inner.clone()).prop_map(|(a, op, b)| format!("({a} {op} {b})")),
                (inner.clone(), divide, div).prop_map(|(a, op, k)| format!("({a} {op} {k})")),
                (inner.clone(), cmp, inner.clone(), inner.clone(), inner)
                    .prop_map(|(a, c, b, t, e)| format!("(if {a} {c} {b} then {t} else {e} end)")),
            ]
        })
    }

    thread_local! {
        static COMPILED: Cell<u32> = const { Cell::new(0) };
        static CASES: Cell<u32> = const { Cell::new(0) };
    }

    proptest! {
        // (A fixed seed: the suite runs the same programs every time; `ccl` campaigns and
        // the fuzz targets are where new ones come from.)
        #![proptest_config(ProptestConfig {
            cases: 96,
            failure_persistence: None,
            rng_seed: proptest::test_runner::RngSeed::Fixed(19),
            ..ProptestConfig::default()
        })]
        #[test]
        fn random_recursions_match_the_closures(
            (real, base, a, b) in any::<bool>().prop_flat_map(|r| (Just(r), expr(r), expr(r), expr(r))),
            neg in any::<bool>(),
        ) {
            let (one, zero, args) = if real { ("1.0", "0.0", ["250.0 3.0", "250.0 (0.0 - 2.0)", "40.0 7.0"]) } else { ("1", "0", ["250 3", "250 (0 - 2)", "40 7"]) };
            let step = if neg { format!("f (n - {one}) ({zero} - m)") } else { format!("f (n - {one}) m") };
            let program = format!(
                "include standard\n\
                 fun f n m . if n <= {zero} then {base} else {a} + {step} + ({b}) * {zero} end;\n\
                 print(f {}, \" \", f {}, \" \", f {}, \"\\n\");\n",
                args[0], args[1], args[2]
            );
            let closures = outcome(&program, Limits::default(), 0, false);
            let jit = outcome(&program, Limits::default(), 0, true);
            prop_assert_eq!((&jit.output, &jit.stop), (&closures.output, &closures.stop), "{}", program);
            if std::env::var_os("CCL_SHOW_RANDOM").is_some() {
                eprintln!("{program}=> {} {:?} {:?}", jit.compiled, jit.output, jit.stop.as_deref().map(|s| &s[..s.len().min(120)]));
            }
            COMPILED.with(|c| c.set(c.get() + u32::from(jit.compiled > 0)));
            CASES.with(|c| c.set(c.get() + 1));
        }
    }

    #[test]
    fn random_recursions_compile_often_enough_to_test_something() {
        random_recursions_match_the_closures();
        let (compiled, cases) = (COMPILED.with(Cell::get), CASES.with(Cell::get));
        assert!(compiled * 4 >= cases, "only {compiled} of {cases} random programs compiled");
    }
}
