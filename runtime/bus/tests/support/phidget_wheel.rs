//! Finding a real libphidget22 for tests (included with `#[path]` by
//! `runtime/bus/tests/phidget_lib.rs` and `tests/hil.rs`): `$CCL_PHIDGET_LIB`, else the
//! system's, else the one in the `phidget22` PyPI wheel, found in the target directory's cache
//! or downloaded there with `pip download` and unpacked with Python's zipfile module.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

use ccl_bus::phidget::{LIBRARY_ENV, PhidgetAddress, PhidgetBoard};

/// Where the wheel is downloaded and unpacked (kept between runs).
fn wheel_cache() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("phidget22-wheel")
}

/// Runs a command, `Err` with its last line of output when it fails.
fn run(cmd: &mut Command) -> Result<(), String> {
    let shown = format!("{cmd:?}");
    let out = cmd.output().map_err(|e| format!("cannot run {shown}: {e}"))?;
    if out.status.success() {
        return Ok(());
    }
    let text = String::from_utf8_lossy(&out.stderr).trim().lines().last().unwrap_or_default().to_string();
    Err(format!("{shown} failed ({}): {text}", out.status))
}

/// The library of the `phidget22` wheel: from the cache, else downloaded with pip and unpacked
/// with Python's zipfile module.
fn wheel_library() -> Result<PathBuf, String> {
    let dir = wheel_cache();
    let lib = dir.join("unpacked").join("Phidget22").join(".libs").join("libphidget22.so");
    if lib.is_file() {
        return Ok(lib);
    }
    let wheels = dir.join("wheels");
    std::fs::create_dir_all(&wheels).map_err(|e| format!("cannot create {}: {e}", wheels.display()))?;
    let mut reasons = Vec::new();
    let downloaded = ["python3", "python"].iter().any(|py| {
        let got = run(Command::new(py)
            .args([
                "-m",
                "pip",
                "download",
                "--quiet",
                "--disable-pip-version-check",
                "--timeout",
                "20",
                "--no-deps",
                "--only-binary=:all:",
                "phidget22",
                "-d",
            ])
            .arg(&wheels));
        got.map_err(|e| reasons.push(e)).is_ok()
    });
    if !downloaded {
        return Err(format!("cannot download the phidget22 wheel: {}", reasons.join("; ")));
    }
    let wheel = std::fs::read_dir(&wheels)
        .map_err(|e| format!("cannot read {}: {e}", wheels.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "whl"))
        .ok_or_else(|| format!("pip left no .whl in {}", wheels.display()))?;
    for py in ["python3", "python"] {
        if run(Command::new(py).args(["-m", "zipfile", "-e"]).arg(&wheel).arg(dir.join("unpacked"))).is_ok() {
            break;
        }
    }
    if lib.is_file() { Ok(lib) } else { Err(format!("{} holds no Phidget22/.libs/libphidget22.so", wheel.display())) }
}

/// Finds the library once for all tests: `$CCL_PHIDGET_LIB`, the system's, the wheel's.
fn find_library() -> Result<Option<PathBuf>, String> {
    if let Some(p) = std::env::var_os(LIBRARY_ENV).filter(|p| !p.is_empty()).map(PathBuf::from) {
        return if p.is_file() { Ok(Some(p)) } else { Err(format!("{LIBRARY_ENV}={} is not a file", p.display())) };
    }
    // The system's, if the dynamic loader finds one (zero inputs: nothing to attach).
    if PhidgetBoard::open(PhidgetAddress::interface_kit(1), 0, Duration::from_millis(1)).is_ok() {
        return Ok(None);
    }
    let lib = wheel_library().map_err(|e| format!("no system libphidget22, and {e}"))?;
    // The wheel's library loads only with libusb-1.0 present.
    match PhidgetBoard::open_with(Some(&lib), PhidgetAddress::interface_kit(1), 0, Duration::from_millis(1)) {
        Ok(_) => Ok(Some(lib)),
        Err(e) => Err(format!("the wheel's library does not load: {e} (it needs libusb-1.0)")),
    }
}

/// The library to test with (`Some(None)`: the system's), or `None` after printing why the
/// test is skipped (a failure under `CCL_CI=1`).
pub fn library() -> Option<Option<PathBuf>> {
    static FOUND: OnceLock<Result<Option<PathBuf>, String>> = OnceLock::new();
    match FOUND.get_or_init(find_library) {
        Ok(lib) => Some(lib.clone()),
        Err(why) => {
            assert!(std::env::var("CCL_CI").as_deref() != Ok("1"), "{why}: required under CCL_CI=1");
            eprintln!("note: skipped, no libphidget22 to test with: {why}");
            None
        }
    }
}
