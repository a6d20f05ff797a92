//! The Phidget backend against the real libphidget22, loaded at run time: with no board
//! attached, opening a channel gives the clear no-device error after the timeout, for a USB
//! InterfaceKit and for a VINT device on a hub port alike.
//!
//! The library is, in order: the file `$CCL_PHIDGET_LIB` names; the system's; the one shipped
//! in the `phidget22` PyPI wheel (`Phidget22/.libs/libphidget22.so`, which needs libusb-1.0),
//! found in this target directory's cache or downloaded there with `pip download`. Only when
//! none of these can be had do the tests skip, printing why; under `CCL_CI=1` they fail.

use std::time::{Duration, Instant};

use ccl_bus::phidget::{DigitalInputs, PhidgetAddress, PhidgetBoard, PhidgetError};

#[path = "support/phidget_wheel.rs"]
mod phidget_wheel;
use phidget_wheel::library;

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
