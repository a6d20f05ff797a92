//! The Phidget backend against the real libphidget22, loaded at run time: with no board
//! attached, opening a channel gives the clear no-device error after the timeout, for a USB
//! InterfaceKit and for a VINT device on a hub port alike.
//!
//! The library is, in order: the file `$CCL_PHIDGET_LIB` names; the system's; the one shipped
//! in the `phidget22` PyPI wheel (`Phidget22/.libs/libphidget22.so`, which needs libusb-1.0),
//! found in this target directory's cache or downloaded there with `pip download`. Only when
//! none of these can be had do the tests skip, printing why; under `CCL_CI=1` they fail.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use ccl_bus::phidget::{DigitalInputs, LIBRARY_ENV, PhidgetAddress, PhidgetBoard, PhidgetError};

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
fn library() -> Option<Option<PathBuf>> {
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

fn open_without_board(address: PhidgetAddress) -> Option<(PhidgetError, Duration)> {
    let lib = library()?;
    let t0 = Instant::now();
    let e = PhidgetBoard::open_with(lib.as_deref(), address, 15, Duration::from_millis(300)).unwrap_err();
    Some((e, t0.elapsed()))
}

#[test]
fn an_interface_kit_that_is_not_attached_times_out_naming_it() {
    let Some((e, took)) = open_without_board(PhidgetAddress::interface_kit(424242)) else { return };
    assert_eq!(e.to_string(), "Phidget digital input (serial 424242, channel 0): no device attached within 300 ms");
    assert!(took >= Duration::from_millis(290) && took < Duration::from_secs(5), "took {took:?}");
}

#[test]
fn a_vint_device_that_is_not_attached_times_out_naming_hub_and_port() {
    let Some((e, took)) = open_without_board(PhidgetAddress::vint(424243, 2)) else { return };
    assert_eq!(e.to_string(), "Phidget digital input (hub 424243 port 2, channel 0): no device attached within 300 ms");
    assert!(took >= Duration::from_millis(290) && took < Duration::from_secs(5), "took {took:?}");
}

#[test]
fn zero_inputs_open_without_a_board_and_read_nothing() {
    let Some(lib) = library() else { return };
    let b = PhidgetBoard::open_with(lib.as_deref(), PhidgetAddress::interface_kit(1), 0, Duration::ZERO).unwrap();
    assert_eq!(b.count(), 0);
    assert_eq!(b.read(0).unwrap_err().to_string(), "digital input 0 does not exist (the board has 0)");
}

/// Needs no library: a file that is not there is one line naming it.
#[test]
fn a_missing_library_is_one_line_naming_it() {
    let missing = std::env::temp_dir().join("no-such-dir-ccl").join("libphidget22.so");
    let e = PhidgetBoard::open_with(Some(&missing), PhidgetAddress::interface_kit(1), 1, Duration::from_millis(10))
        .unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, PhidgetError::Library { .. }), "{text}");
    assert!(text.starts_with(&format!("cannot load libphidget22 (tried {})", missing.display())), "{text}");
    assert!(text.ends_with("install it or set CCL_PHIDGET_LIB to its path"), "{text}");
    assert_eq!(text.lines().count(), 1, "{text}");
}
