//! `ccl fmt` as a command: stdin to stdout, in place, `--check`, and syntax errors.

use std::io::Write;
use std::process::{Command, Output, Stdio};

fn ccl(args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ccl"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run ccl");
    child.stdin.take().expect("stdin").write_all(stdin.as_bytes()).expect("write stdin");
    child.wait_with_output().expect("wait")
}

#[test]
fn fmt_formats_stdin_files_in_place_and_checks() {
    let out = ccl(&["fmt"], "x:=1+2;y:=x");
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(String::from_utf8_lossy(&out.stdout), "x := 1 + 2;\ny := x;\n");

    let dir = std::env::temp_dir().join(format!("ccl-fmt-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (messy, tidy, broken) = (dir.join("messy.ccl"), dir.join("tidy.ccl"), dir.join("broken.ccl"));
    std::fs::write(&messy, "x:=1;").unwrap();
    std::fs::write(&tidy, "x := 1;\n").unwrap();
    std::fs::write(&broken, "x := (1 + ;\n").unwrap();
    let path = |p: &std::path::Path| p.to_str().expect("utf-8 path").to_string();

    // --check lists what would change, changes nothing, exits 1.
    let out = ccl(&["fmt", "--check", &path(&messy), &path(&tidy)], "");
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), path(&messy));
    assert_eq!(std::fs::read_to_string(&messy).unwrap(), "x:=1;");
    let out = ccl(&["fmt", "--check", &path(&tidy)], "");
    assert_eq!(out.status.code(), Some(0));

    // In place; a syntax error is reported, exits 65 and leaves that file alone.
    let out = ccl(&["fmt", &path(&messy), &path(&broken)], "");
    assert_eq!(out.status.code(), Some(65));
    assert!(String::from_utf8_lossy(&out.stderr).contains("syntax error"), "{out:?}");
    assert_eq!(std::fs::read_to_string(&messy).unwrap(), "x := 1;\n");
    assert_eq!(std::fs::read_to_string(&broken).unwrap(), "x := (1 + ;\n");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
