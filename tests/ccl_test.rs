//! `ccl test` itself, driving the binary: the report's line diff, `--bless` keeping the
//! expectations where they are and refusing to bless a test that did not finish, and the
//! warning for a named file that is not a test.

use std::path::PathBuf;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_ccl");

fn tmp(name: &str, text: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("ccl-test-tests-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("create the test's temporary directory");
    let p = d.join(name);
    std::fs::write(&p, text).expect("write the test file");
    p
}

fn ccl_test(args: &[&str]) -> Output {
    Command::new(BIN).arg("test").args(args).env("NO_COLOR", "1").output().expect("run ccl test")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn the_report_is_a_line_diff_with_line_numbers_and_unchanged_lines_once() {
    let f = tmp(
        "diff.ccl",
        "include standard\nprint(\"a\\n\");\nprint(\"b\\n\");\nprint(\"x\\n\");\nprint(\"done\\n\");\n\
         // expect: a\n// expect: b\n// expect: c\n// expect: done\n",
    );
    let o = ccl_test(&[f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let out = text(&o.stdout);
    assert!(out.contains("   3 - c\n"), "{out}");
    assert!(out.contains("   3 + x\n"), "{out}");
    assert!(out.contains("   4   done\n"), "the last line, unchanged, is context: {out}");
    assert!(!out.contains("- done") && !out.contains("+ done"), "{out}");
}

#[test]
fn bless_keeps_inline_expectations_where_they_are() {
    let f = tmp("bless.ccl", "include standard\nprint(\"1\\n\");   // expect: 0\nprint(\"2\\n\");\n");
    let o = ccl_test(&["--bless", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stdout));
    let blessed = std::fs::read_to_string(&f).unwrap();
    assert_eq!(blessed, "include standard\nprint(\"1\\n\");   // expect: 1\n// expect: 2\nprint(\"2\\n\");\n");
    assert_eq!(ccl_test(&[f.to_str().unwrap()]).status.code(), Some(0), "the blessed test passes");
}

#[test]
fn a_test_that_does_not_finish_is_not_blessed() {
    let source = "program main() := { n := 0; true : { n := n + 1 } };\n// expect: never\n";
    let f = tmp("forever.ccl", source);
    let o = ccl_test(&["--bless", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let out = text(&o.stdout);
    assert!(out.contains("not blessed: the test did not finish"), "{out}");
    assert_eq!(std::fs::read_to_string(&f).unwrap(), source, "its expectation is kept");
}

#[test]
fn a_named_file_without_expectations_is_a_warning() {
    let f = tmp("library.ccl", "x := 1;\n");
    let o = ccl_test(&[f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    assert!(text(&o.stderr).contains("has no expectations"), "{}", text(&o.stderr));
}

#[test]
fn ccl_with_a_program_on_stdin_runs_it_as_ccl_run_dash() {
    use std::io::Write;
    let run = |args: &[&str], input: &str| {
        let mut child = Command::new(BIN)
            .args(args)
            .env("NO_COLOR", "1")
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("run ccl");
        child.stdin.take().expect("stdin").write_all(input.as_bytes()).expect("write the program");
        child.wait_with_output().expect("wait for ccl")
    };
    let o = run(&[], "include standard\nprint(\"hi\\n\");\n");
    assert_eq!((o.status.code(), text(&o.stdout)), (Some(0), "hi\n".to_string()), "{}", text(&o.stderr));
    let o = run(&["run", "-"], "x := ;\n");
    assert_eq!(o.status.code(), Some(65));
    assert!(
        text(&o.stderr).contains("<stdin>:1:6"),
        "piped diagnostics name stdin and count its lines: {}",
        text(&o.stderr)
    );
}
