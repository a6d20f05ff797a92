//! Examples of the canonical layout.

use super::*;

fn fmt(src: &str) -> String {
    format_source(src).unwrap_or_else(|d| panic!("{src}: {}", d.message))
}

#[track_caller]
fn check(src: &str, want: &str) {
    let got = fmt(src);
    assert_eq!(got, want, "formatting:\n{src}");
    assert_eq!(fmt(&got), got, "not idempotent:\n{got}");
}

#[test]
fn top_level_statements_get_one_line_and_a_semicolon_each() {
    check(
        "include standard\nx:=1;y  :=x+2*3 ; print(x,y)",
        "include standard\nx := 1;\ny := x + 2 * 3;\nprint(x, y);\n",
    );
    check("fun f x y.x+y", "fun f x y . x + y;\n");
    check("L[ 0 ].f:=(1)", "L[0].f := 1;\n");
    check("", "");
    check(";;", "");
}

#[test]
fn parentheses_are_minimal_and_literals_keep_their_spelling() {
    check("x := ((1 + 2)) * (3);", "x := (1 + 2) * 3;\n");
    check("x := 1.5e3 + .5 + \"a\\qb\";", "x := 1.5e3 + .5 + \"a\\qb\";\n");
    check("x := (1.5e3);", "x := 1500.0;\n");
}

#[test]
fn programs_are_indented_and_short_bodies_stay_on_one_line() {
    let src = "program p(a) := { x := a; needs y; x < 10 : { x := x + 1; print(x) } ; };\n\
               program main() := p(1) + p(2) sharing y + { y := 0; } sharing y";
    let want = "program p(a) := {\n    x := a;\n    needs y;\n    x < 10 : { x := x + 1, print(x) };\n};\n\
                program main() := p(1) + p(2) sharing y + {\n    y := 0;\n} sharing y;\n";
    check(src, want);
    check("program q() := {}", "program q() := { };\n");
    check(
        "program c() := compose i in range 9 : p(i) sharing y",
        "program c() := compose i in range 9 : p(i) sharing y;\n",
    );
    check("program c() := p() + (q() + r())", "program c() := p() + (q() + r());\n");
}

#[test]
fn long_bodies_get_one_command_per_line() {
    let long = "a_rather_long_variable_name";
    let src = format!("program p() := {{ true : {{ {long} := {long} + 1, {long} := {long} * 2, print({long}) }} }}");
    let want = format!(
        "program p() := {{\n    true : {{\n        {long} := {long} + 1,\n        {long} := {long} * 2,\n        print({long})\n    }};\n}};\n"
    );
    check(&src, &want);
}

#[test]
fn comments_and_blank_lines_are_kept() {
    let src = "// header\n\n\n\ninclude standard // the library\n/* block */ x := 1;\n\n// about p\nprogram p() := { // body\n  x := 1; // init\n\n\n  // guard\n  x > 0 : { x := x - 1, // down\n  print(x) }\n  // last\n}\n// end\n";
    let want = "// header\n\ninclude standard // the library\n/* block */\nx := 1;\n\n// about p\nprogram p() := { // body\n    x := 1; // init\n\n    // guard\n    x > 0 : {\n        x := x - 1, // down\n        print(x)\n    };\n    // last\n};\n// end\n";
    check(src, want);
}

#[test]
fn comments_inside_lists_guards_and_fun_bodies_stay_where_they_were() {
    // A list with comments between its elements is laid out one element a line, each comment
    // after the element it followed (or on its own line before the one it preceded).
    check("x := { 1, // one\n 2 /* two */ };\ny := 2;", "x := {\n    1, // one\n    2 /* two */\n};\ny := 2;\n");
    check("x := { // first\n 1,\n // before two\n 2 };", "x := { // first\n    1,\n    // before two\n    2\n};\n");
    check("r := [ a := 1, // first\n  b := 2 ];", "r := [\n    a := 1, // first\n    b := 2\n];\n");
    check("x := f(1, // one\n 2);", "x := f(\n    1, // one\n    2\n);\n");
    // A guard: the comment stays between the operands it was between.
    check(
        "program q() := { x := 0;\n  x < 10 & // small\n  x > -1 : { x := x + 1 } };",
        "program q() := {\n    x := 0;\n    x < 10 // small\n        & x > -1 : {\n        x := x + 1\n    };\n};\n",
    );
    // A fun body: the branches get lines of their own, the comments stay with them.
    check(
        "fun g x . if x > 0 then // positive\n  x\n  // otherwise\n  else 0 - x end;",
        "fun g x . if x > 0 then // positive\n    x\n    // otherwise\nelse\n    0 - x\nend;\n",
    );
    check(
        "fun h x . let a := x, // the input\n b := 2 in a * b end;",
        "fun h x . let\n    a := x, // the input\n    b := 2\nin\n    a * b\nend;\n",
    );
    // Comments where nothing can be broken still move to the end of the line.
    check("x := r /* the record */ .f;", "x := r.f; /* the record */\n");
    check(
        "program p() := { true : { x := 1 } // after\n true : { x := 2 } }",
        "program p() := {\n    true : { x := 1 }; // after\n    true : { x := 2 };\n};\n",
    );
    check("fun f x . x // after\n;", "fun f x . x; // after\n");
    check("x := { 1, 2 } // b\n;", "x := { 1, 2 }; // b\n");
}

#[test]
fn long_lists_arguments_and_expressions_wrap_at_the_width() {
    let names: Vec<String> = (0..12).map(|i| format!("element_number_{i}")).collect();
    // A list: one element a line.
    let src = format!("x := {{ {} }};", names.join(", "));
    let want = format!("x := {{\n{}\n}};\n", names.iter().map(|n| format!("    {n}")).collect::<Vec<_>>().join(",\n"));
    check(&src, &want);
    // An argument list, inside a list.
    let src = format!("x := {{ f({}), 2 }};", names[..6].join(", "));
    let want = format!(
        "x := {{\n    f(\n{}\n    ),\n    2\n}};\n",
        names[..6].iter().map(|n| format!("        {n}")).collect::<Vec<_>>().join(",\n")
    );
    check(&src, &want);
    // An application whose last argument is a list: the list is laid out, the rest stays.
    let src = format!("x := foldl f 0 {{ {} }};", names.join(", "));
    let want = format!(
        "x := foldl f 0 {{\n{}\n}};\n",
        names.iter().map(|n| format!("    {n}")).collect::<Vec<_>>().join(",\n")
    );
    check(&src, &want);
    // Other applications: one argument a line.
    let long = "lambda accumulator . lambda element . accumulator + element * element_number_0";
    check(
        &format!("total := foldl ({long}) 0 (range some_count);"),
        &format!("total := foldl\n    ({long})\n    0\n    (range some_count);\n"),
    );
    // A parenthesised operand of a chain is broken inside its parentheses (and filled).
    let e: Vec<String> = names[..8].to_vec();
    check(
        &format!("ok := ready & ({});", e.join(" | ")),
        &format!("ok := ready\n    & ({}\n        | {});\n", e[..5].join(" | "), e[5..].join(" | ")),
    );
    // No line over the width, unless a single token is longer.
    for src in [
        format!("x := {{ {} }};", names.join(", ")),
        format!("program p() := {{ true : {{ x := g({}) }} }};", names.join(", ")),
        format!("fun f a . if a then {{ {} }} else g({}) end;", names.join(", "), names.join(", ")),
        format!("y := let a := {{ {} }} in a end;", names.join(", ")),
    ] {
        let out = fmt(&src);
        assert!(out.lines().all(|l| l.chars().count() <= WIDTH), "{out}");
        assert_eq!(fmt(&out), out);
    }
}

#[test]
fn long_externals_break_their_record_type_then_their_parameters() {
    let fields = "path := real list list, cost := real, linear_cost := real, max_torque := real";
    check(
        &format!("external [ {fields} ] arm_plan ( real list, real list, string ) \"arm\" \"plan\";"),
        "external [\n    path := real list list,\n    cost := real,\n    linear_cost := real,\n    max_torque := real\n] \
         arm_plan ( real list, real list, string ) \"arm\" \"plan\";\n",
    );
    let params = ["int list list list"; 6].join(", ");
    check(
        &format!("external int a_native_with_many_parameters ( {params} ) \"std\" \"print\";"),
        &format!(
            "external int a_native_with_many_parameters (\n{}\n) \"std\" \"print\";\n",
            ["    int list list list"; 6].join(",\n")
        ),
    );
}

#[test]
fn long_compositions_put_each_part_on_a_line_and_fill_the_sharing_lists() {
    let vars: Vec<String> = (0..14).map(|i| format!("shared_{i}")).collect();
    let src = format!("program main() := a() + b() sharing {} + c() sharing {};", vars.join(", "), vars.join(", "));
    let out = fmt(&src);
    assert!(out.lines().all(|l| l.chars().count() <= WIDTH), "{out}");
    assert!(out.starts_with("program main() := a()\n    + b() sharing shared_0, "), "{out}");
    assert!(out.contains("\n    + c() sharing shared_0, "), "{out}");
    assert!(out.contains("\n        shared_"), "{out}");
    assert_eq!(fmt(&out), out);
}

#[test]
fn a_broken_composition_breaks_at_every_plus_and_sharing_groups_fill_their_lines() {
    // The inner `a() + b() sharing state` would fit on the first line: a broken chain breaks
    // at every `+` all the same, so that every part reads alike.
    let parts: Vec<String> = (1..8).map(|i| format!("job_number_{i}() sharing state")).collect();
    let src = format!("program main() := job_number_0() + {};", parts.join(" + "));
    let out = fmt(&src);
    assert_eq!(out.lines().count(), 8, "{out}");
    assert!(out.lines().skip(1).all(|l| l.starts_with("    + job_number_")), "{out}");
    assert_eq!(fmt(&out), out);
    let members: Vec<String> = (0..20).map(|i| format!("member_{i}")).collect();
    let out = fmt(&format!("sharing state := {}", members.join(",")));
    assert!(out.starts_with("sharing state := member_0, member_1, "), "{out}");
    assert!(out.lines().count() > 1 && out.lines().all(|l| l.chars().count() <= WIDTH), "{out}");
    assert!(out.lines().skip(1).all(|l| l.starts_with("    member_")) && out.ends_with("member_19;\n"), "{out}");
    assert_eq!(fmt(&out), out);
}

#[test]
fn externals_are_written_as_in_the_reference() {
    check("external real cos(real) \"math\" \"cos\"", "external real cos ( real ) \"math\" \"cos\";\n");
    check(
        "external unit print(...) \"std\" \"print\"; external unit exit() \"std\" \"exit\"",
        "external unit print ( ... ) \"std\" \"print\";\nexternal unit exit ( ) \"std\" \"exit\";\n",
    );
    check(
        "external 'a list f((int->int) list, [x:=int,...], 'b) \"m\" \"f\"",
        "external 'a list f ( (int -> int) list, [ x := int, ... ], 'b ) \"m\" \"f\";\n",
    );
}

#[test]
fn syntax_errors_are_reported() {
    let e = format_source("x := (1 + ;").unwrap_err();
    assert!(e.message.starts_with("syntax error"), "{}", e.message);
}

#[test]
fn long_operator_chains_continue_on_the_next_lines() {
    let cond = (0..12).map(|i| format!("flag_number_{i}")).collect::<Vec<_>>().join(" & ");
    let got = fmt(&format!("ready := {cond};"));
    assert!(got.lines().all(|l| l.len() <= WIDTH), "{got}");
    assert!(got.lines().skip(1).all(|l| l.starts_with("    & ")), "{got}");
    assert_eq!(fmt(&got), got);
    let names = (0..30).map(|i| format!("name_{i}")).collect::<Vec<_>>().join(", ");
    let got = fmt(&format!("program p() := {{ needs {names}; }}"));
    assert!(got.lines().all(|l| l.len() <= WIDTH), "{got}");
    assert!(got.contains("\n        name_"), "{got}");
}

#[test]
fn one_argument_calls_written_as_applications_keep_their_space() {
    check("x := map (lambda i . i) (range 3) # f(1);", "x := map (lambda i . i) (range 3) # f(1);\n");
    check("x := atan (1.0, 2.0);", "x := atan(1.0, 2.0);\n");
}

#[test]
fn a_file_with_the_off_directive_is_left_as_written_even_with_a_syntax_error() {
    let src = "// fmt: off\nx:=(\\x.x*x) 5;;\n";
    assert_eq!(format_source(src).unwrap(), src);
    let broken = "x := ( ;\n  // fmt: off\n";
    assert_eq!(format_source(broken).unwrap(), broken);
    // Only a line that is the directive counts.
    assert!(format_source("x:=1; // fmt: off please\n").unwrap() != "x:=1; // fmt: off please\n");
}

#[test]
fn very_deep_nesting_stops_breaking_where_the_indentation_fills_the_line() {
    let n = 300;
    let src = format!("x := {} 2{};", vec!["if c then 1 else"; n].join(" "), " end".repeat(n));
    let out = fmt(&src);
    assert!(out.len() < 20 * src.len(), "{} bytes from {}", out.len(), src.len());
    assert!(out.lines().count() < 200, "{} lines", out.lines().count());
}
