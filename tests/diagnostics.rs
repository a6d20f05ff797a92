//! Snapshot tests of the diagnostics for the commonest mistakes: each `tests/diagnostics/NAME.ccl`
//! is checked with `ccl check`, and what it prints on stderr (no colour) must equal
//! `NAME.stderr` next to it, so source and rendered error are read together. After an intended
//! change, regenerate the snapshots and review their diff:
//!
//!     DIAGNOSTICS_BLESS=1 cargo test --test diagnostics

use libtest_mimic::{Arguments, Failed, Trial};
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_ccl");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn check(file: &Path) -> Result<(), Failed> {
    let rel = file.strip_prefix(ROOT).unwrap_or(file);
    let o = Command::new(BIN)
        .arg("check")
        .arg(rel)
        .current_dir(ROOT)
        .env("NO_COLOR", "1")
        .output()
        .map_err(|e| format!("cannot run ccl: {e}"))?;
    if o.status.code() != Some(65) {
        return Err(format!("ccl check exited {:?}, not 65 (a load-time error)", o.status.code()).into());
    }
    let got = String::from_utf8_lossy(&o.stderr).into_owned();
    let snap = file.with_extension("stderr");
    if std::env::var_os("DIAGNOSTICS_BLESS").is_some() {
        std::fs::write(&snap, &got).map_err(|e| format!("cannot write {}: {e}", snap.display()))?;
        return Ok(());
    }
    let want = std::fs::read_to_string(&snap).map_err(|e| {
        format!("no snapshot {} ({e}); run DIAGNOSTICS_BLESS=1 cargo test --test diagnostics", snap.display())
    })?;
    if got != want {
        return Err(format!("{}: the diagnostic changed\n--- expected\n{want}\n--- got\n{got}", rel.display()).into());
    }
    Ok(())
}

fn main() {
    let dir = PathBuf::from(ROOT).join("tests/diagnostics");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/diagnostics")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "ccl"))
        .collect();
    files.sort();
    let trials = files
        .into_iter()
        .map(|f| {
            let name = f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            Trial::test(name, move || check(&f))
        })
        .collect();
    libtest_mimic::run(&Arguments::from_args(), trials).exit();
}
