//! The machine code does what the closures do: every program here runs twice, with the JIT
//! and without, and each step must fire the same commands and leave every variable (and its
//! memory) the same, with the same output and the same error.

use crate::machine::Limits;
use crate::sched::{Run, SchedulerKind};
use crate::session::{Session, SessionOptions};
use std::cell::RefCell;
use std::io::Write;
use std::rc::Rc;

/// What a run did: per step the commands that fired and the variables after it; the output;
/// the error that ended it, if one did.
#[derive(Debug, PartialEq)]
struct Trace {
    steps: Vec<(Vec<usize>, Vec<String>)>,
    output: String,
    error: Option<String>,
    jit_units: usize,
}

/// A writer into a shared buffer (the program's `print`; `fun_tests` uses it too).
pub(super) struct Sink(pub(super) Rc<RefCell<Vec<u8>>>);

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Runs `main` of `program` for up to `steps` steps, with the JIT or without.
fn trace(program: &str, steps: usize, jit: bool, observed: bool) -> Trace {
    let buf = Rc::new(RefCell::new(Vec::new()));
    let out: crate::natives::std_lib::Output = Rc::new(RefCell::new(Box::new(Sink(buf.clone()))));
    let mut s = Session::new(&SessionOptions::default(), out, Limits::default());
    s.load_source("jit.ccl", program).unwrap_or_else(|_| panic!("the program loads"));
    let mut run: Run = s.start("main", SchedulerKind::Ordered).unwrap_or_else(|_| panic!("main starts"));
    run.set_jit(jit);
    let mut t = Trace { steps: Vec::new(), output: String::new(), error: None, jit_units: 0 };
    for _ in 0..steps {
        let mut fired = Vec::new();
        let r = if observed {
            run.step(&mut s.machine, &mut |i| fired.push(i))
        } else {
            run.step_unobserved(&mut s.machine)
        };
        let cells = s.machine.cells.iter().map(|c| format!("{:?} / {:?}", c.val, c.prev)).collect();
        t.steps.push((fired, cells));
        if let Err(e) = r {
            t.error = Some(format!("{:?}", crate::program::trap_diag(e, ccl_lang::Span::default())));
            break;
        }
    }
    t.output = String::from_utf8_lossy(&buf.borrow()).into_owned();
    t.jit_units = run.jit_units();
    t
}

/// The run with the JIT is the run without it, observed or not, and the JIT compiled
/// at least `units` guards and assignments (so the test cannot pass by never using it).
#[track_caller]
fn check(program: &str, steps: usize, units: usize) -> Trace {
    let closures = trace(program, steps, false, true);
    assert_eq!(closures.jit_units, 0);
    for observed in [true, false] {
        let mut jit = trace(program, steps, true, observed);
        assert!(jit.jit_units >= units, "only {} units compiled", jit.jit_units);
        jit.jit_units = 0;
        if observed {
            assert_eq!(jit, closures);
        } else {
            // (Unobserved steps report no firing.)
            let strip = |t: &Trace| {
                (t.steps.iter().map(|s| s.1.clone()).collect::<Vec<_>>(), t.output.clone(), t.error.clone())
            };
            assert_eq!(strip(&jit), strip(&closures));
        }
    }
    closures
}

/// Each program runs as [`check`] runs it and ends in an error.
#[track_caller]
fn check_errors(programs: &[&str]) {
    for program in programs {
        let t = check(program, 600, 2);
        assert!(t.error.is_some(), "{program} ends in an error");
    }
}

#[test]
fn integer_counters_and_their_memory_match_the_closures() {
    let t = check(
        r#"
include standard
program main() := {
    i := 0;
    acc := 0;
    evens := 0;
    sevens := 0;
    d := 0;
    neg := 0;
    i % 2 = 0 : { evens := evens + 1, acc := acc + i * 3 % 1000 };
    i % 2 = 1 : { acc := acc - i % 1000 };
    i % 7 = 3 & acc > 0 : { sevens := sevens + 1, acc := acc + 7 };
    i % 5 = 1 | i % 11 <= 2 : { d := (acc - 5000) / 7 + (0 - acc) % 13 + 'i };
    i % 13 >= 11 & i % 3 < 2 | d > acc : { d := d - 1 };
    !(i < 3) & i != 'i + 5 : { neg := -d - -i };
    true : { i := i + 1 };
    i >= 900 : { print(acc, " ", evens, " ", sevens, " ", d, " ", neg, "\n"), exit() };
};
"#,
        1000,
        10,
    );
    assert!(t.output.ends_with('\n') && t.error.is_some(), "the run printed and exited: {t:?}");
}

#[test]
fn reals_with_integers_mixed_in_match_the_closures() {
    check(
        r#"
include standard
program main() := {
    x := 0.0;
    v := 1.0;
    e := 0.0;
    t := 0;
    u := 0.0;
    z := 0.0 / 0.0;
    c := 0.0;
    true : { e := 1.0 - x, u := 40.0 * e + 5 * (e - 'e) / 0.001 };
    u > 25.0 : { u := 25.0 };
    u < 0.0 - 25.0 : { u := 0.0 - 25.0 };
    u <= 0.5 & u >= 0.0 - 0.5 : { u := u * 1.5 };
    true : { v := v + (u - 3.0 * x - 0.5 * v) / 2 * 0.001, x := x + v * 0.001, t := t + 1 };
    t % 100 = 0 & z != z : { x := -x, z := z * 2.0 };
    x >= 1.0e300 : { v := v / 0.0 };
    true : { c := c + 0.25 };
    c >= 2.0 & c <= 2.0 : { c := 0.0 - 2.0 };
    c > 1.75 | c < 0.0 - 1.75 : { c := c + 0.25 };
};
"#,
        800,
        8,
    );
}

#[test]
fn errors_come_from_the_closures_with_their_spans() {
    check_errors(&[
        // An overflow, a division by zero and a remainder by zero after the cache gave up.
        "program main() := { i := 0; x := 9223372036854775000; true : { i := i + 1 }; i > 400 : { x := x + i }; };",
        "program main() := { i := 0; x := 7; true : { i := i + 1 }; i > 400 : { x := x / (500 - i) }; };",
        "program main() := { i := 0; x := 7; true : { i := i + 1 }; i > 400 : { x := x % (450 - i) }; };",
        "program main() := { i := 0; x := 7; true : { i := i + 1 }; i > 300 & x / (420 - i) > 0 : { x := x + 1 }; };",
        "program main() := { i := 0; x := 0 - 9223372036854775807 - 1; true : { i := i + 1 }; i > 300 : { x := -x }; };",
    ]);
}

#[test]
fn a_variable_that_changes_kind_goes_to_its_closure() {
    // `x` is an integer when the code is compiled and becomes a real: the code specialised
    // for an integer must hand every use of it back.
    check(
        r#"
program main() := {
    i := 0;
    x := 0;
    y := 0;
    b := false;
    true : { i := i + 1 };
    i = 500 : { x := 1.5 };
    true : { y := x * 2 + y / 7, b := !b };
    b & x > 1 : { y := y + 1 };
};
"#,
        800,
        4,
    );
}

#[test]
fn composed_programs_sharing_variables_match_the_closures() {
    check(
        r#"
include standard
program worker(k) := {
    x := k;
    total := 0;
    events := 0;
    true : { x := (x * 75 + k + 74) % 65537 };
    x % 16 = k : { total := total + x % 100, events := events + 1 };
    x < 1000 : { total := total - 1 };
};
program monitor(limit) := {
    needs total, events;
    steps := 0;
    true : { steps := steps + 1 };
    steps >= limit : { print(total, " ", events, "\n"), exit() };
};
program main() := (compose i in range 4 : worker(i) sharing total, events) + monitor(700) sharing total, events;
"#,
        800,
        8,
    );
}

#[test]
fn the_layouts_the_code_relies_on_hold() {
    use super::codegen::{TAG_BOOL, TAG_INT, TAG_REAL};
    use crate::machine::Cell;
    use crate::value::Value;
    let bytes = |v: &Value, at: usize, n: usize| -> Vec<u8> {
        // SAFETY: the tag byte and a scalar's payload are initialised bytes of the value.
        unsafe { std::slice::from_raw_parts((v as *const Value as *const u8).add(at), n).to_vec() }
    };
    assert_eq!(bytes(&Value::Int(-3), 0, 1), [TAG_INT]);
    assert_eq!(bytes(&Value::Int(-3), 8, 8), (-3i64).to_ne_bytes());
    assert_eq!(bytes(&Value::Real(2.5), 0, 1), [TAG_REAL]);
    assert_eq!(bytes(&Value::Real(2.5), 8, 8), 2.5f64.to_ne_bytes());
    assert_eq!(bytes(&Value::Bool(true), 0, 2), [TAG_BOOL, 1]);
    assert_eq!(std::mem::offset_of!(Cell, prev), std::mem::size_of::<Value>());
}

#[test]
fn a_program_compiled_in_several_pieces_matches_the_closures() {
    // 80 workers of 6 points each: the step is compiled as several functions, and the step
    // goes from one to the next.
    check(
        r#"
include standard
program worker(k) := {
    x := k;
    total := 0;
    true : { x := (x * 75 + k + 74) % 65537 };
    x % 16 = k % 16 : { total := total + x % 100 };
    x < 1000 : { total := total - 1 };
};
program main() := compose i in range 80 : worker(i) sharing total;
"#,
        700,
        400,
    );
}

#[test]
fn list_elements_read_and_written_in_place_match_the_closures() {
    // Element reads and writes of lists of integers, reals and booleans: indices computed,
    // nested (`L[L[i] % n]`), read through the memory (`'L[i]`), an element write while
    // another variable shares the list (the closure copies; the code goes on once the list
    // is its own again), and a whole-list assignment between element writes.
    let t = check(
        r#"
include standard
program main() := {
    n := 16;
    i := 0;
    L := range n;
    R := { 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0, 6.5, 7.0, 7.5, 8.0 };
    B := map (lambda x . x % 3 = 0) L;
    M := { 0 };
    s := 0;
    r := 0.0;
    c := 0;
    true : { L[i % n] := (L[i % n] * 7 + i) % 1000, i := i + 1 };
    true : { s := s + L[L[i % n] % n] - 'L[(i + 3) % n] };
    i % 3 = 0 : { R[(i * 5) % n] := R[i % n] * 1.5 - R[(i + 1) % n], r := r + R[i % n] };
    B[i % n] : { c := c + 1, B[(i * 7) % n] := !B[i % n] };
    i % 50 = 0 : { M := L };
    i % 97 = 0 : { L := tail L # { head L } };
    i >= 700 : { print(s, " ", r, " ", c, " ", M[3], "\n"), exit() };
};
"#,
        800,
        8,
    );
    assert!(t.output.ends_with('\n'), "the run printed: {t:?}");
}

#[test]
fn list_element_errors_come_from_the_closures() {
    check_errors(&[
        // A read and a write out of range, a negative index, after the cache gave up.
        "program main() := { i := 0; L := { 1, 2, 3 }; x := 0; true : { i := i + 1 }; i > 300 : { x := x + L[i - 298] }; };",
        "program main() := { i := 0; L := { 1, 2, 3 }; true : { i := i + 1 }; i > 300 : { L[i - 298] := i }; };",
        "program main() := { i := 0; L := { 1, 2, 3 }; x := 0; true : { i := i + 1 }; i > 300 : { x := L[302 - i] }; };",
        // An overflow in the value written: nothing is written before the closure runs.
        "program main() := { i := 0; L := { 9223372036854775000, 2 }; true : { i := i + 1 }; i > 300 : { L[0] := L[0] + i, L[1] := i }; };",
    ]);
}
