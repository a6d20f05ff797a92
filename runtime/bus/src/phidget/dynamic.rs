//! The real board through libphidget22, loaded at run time (libloading), so the default binary
//! reads a real board and needs nothing to build.
//!
//! The library is `$CCL_PHIDGET_LIB` when that is set, else the system's `libphidget22.so.0`
//! (or `libphidget22.so`). libphidget22's sequence per input: create a DigitalInput channel, set
//! the device serial number, the hub port for a VINT device, and the channel index, open with a
//! timeout (waiting for attachment), then read the state.

use std::collections::BTreeMap;
use std::ffi::{CStr, c_char, c_int, c_void};
use std::path::Path;
use std::sync::Mutex;
use std::time::Duration;

use super::{DigitalInputs, PhidgetError};

/// The environment variable naming the library file to load instead of the system's.
pub const LIBRARY_ENV: &str = "CCL_PHIDGET_LIB";

/// The library names tried when [`LIBRARY_ENV`] is not set, in order.
#[cfg(target_os = "macos")]
pub const LIBRARY_NAMES: &[&str] = &["/Library/Frameworks/Phidget22.framework/Phidget22", "libphidget22.dylib"];
/// The library names tried when [`LIBRARY_ENV`] is not set, in order.
#[cfg(windows)]
pub const LIBRARY_NAMES: &[&str] = &["phidget22.dll"];
/// The library names tried when [`LIBRARY_ENV`] is not set, in order (the first is the
/// library's SONAME, what its packages install).
#[cfg(not(any(target_os = "macos", windows)))]
pub const LIBRARY_NAMES: &[&str] = &["libphidget22.so.0", "libphidget22.so"];

/// `EPHIDGET_OK`.
const OK: c_int = 0;
/// `EPHIDGET_TIMEOUT`: nothing attached within the open timeout.
const TIMEOUT: c_int = 3;

type Handle = *mut c_void;
type Create = unsafe extern "C" fn(*mut Handle) -> c_int;
type Delete = unsafe extern "C" fn(*mut Handle) -> c_int;
type SetInt = unsafe extern "C" fn(Handle, c_int) -> c_int;
type SetSerial = unsafe extern "C" fn(Handle, i32) -> c_int;
type OpenWait = unsafe extern "C" fn(Handle, u32) -> c_int;
type Close = unsafe extern "C" fn(Handle) -> c_int;
type GetState = unsafe extern "C" fn(Handle, *mut c_int) -> c_int;
type Describe = unsafe extern "C" fn(c_int, *mut *const c_char) -> c_int;

/// The functions of libphidget22 this backend calls, resolved once per load.
struct Api {
    create: Create,
    delete: Delete,
    set_serial: SetSerial,
    set_hub_port: SetInt,
    set_is_hub_port_device: SetInt,
    set_channel: SetInt,
    open_wait: OpenWait,
    close: Close,
    get_state: GetState,
    describe: Describe,
    /// Keeps the functions above mapped. Never dropped: libphidget22 starts threads of its
    /// own, and unloading it under them would crash the process.
    _library: libloading::Library,
}

/// Every library loaded so far, by the name it was loaded as; loaded once, kept for ever.
static LOADED: Mutex<BTreeMap<String, &'static Api>> = Mutex::new(BTreeMap::new());

impl Api {
    /// Loads `library` (else `$CCL_PHIDGET_LIB`, else the system's) and resolves every
    /// function, or says in one line why not.
    fn load(library: Option<&Path>) -> Result<&'static Api, PhidgetError> {
        let candidates: Vec<String> =
            match library.map(|p| p.as_os_str().to_owned()).or_else(|| std::env::var_os(LIBRARY_ENV)) {
                Some(p) if !p.is_empty() => vec![p.to_string_lossy().into_owned()],
                _ => LIBRARY_NAMES.iter().map(|s| s.to_string()).collect(),
            };
        let mut loaded = LOADED.lock().unwrap_or_else(|p| p.into_inner());
        let mut reasons = Vec::new();
        for name in &candidates {
            if let Some(api) = loaded.get(name) {
                return Ok(api);
            }
            // SAFETY: loading libphidget22 runs its initialisers, which only set up the
            // library's own state; nothing else in this process depends on them.
            match unsafe { libloading::Library::new(name) } {
                Ok(lib) => {
                    let api: &'static Api = Box::leak(Box::new(Api::resolve(lib, name)?));
                    loaded.insert(name.clone(), api);
                    return Ok(api);
                }
                Err(e) => reasons.push(one_line(&e.to_string())),
            }
        }
        Err(PhidgetError::Library { tried: candidates.join(", "), reason: reasons.last().cloned().unwrap_or_default() })
    }

    fn resolve(lib: libloading::Library, name: &str) -> Result<Api, PhidgetError> {
        fn sym<T: Copy>(lib: &libloading::Library, name: &str, symbol: &str) -> Result<T, PhidgetError> {
            // SAFETY: each symbol is looked up with the C signature libphidget22 declares for
            // it (phidget22.h), written out in the type aliases above.
            unsafe { lib.get::<T>(symbol.as_bytes()) }.map(|s| *s).map_err(|e| PhidgetError::Library {
                tried: name.to_string(),
                reason: format!("{symbol}: {}", one_line(&e.to_string())),
            })
        }
        Ok(Api {
            create: sym(&lib, name, "PhidgetDigitalInput_create")?,
            delete: sym(&lib, name, "PhidgetDigitalInput_delete")?,
            set_serial: sym(&lib, name, "Phidget_setDeviceSerialNumber")?,
            set_hub_port: sym(&lib, name, "Phidget_setHubPort")?,
            set_is_hub_port_device: sym(&lib, name, "Phidget_setIsHubPortDevice")?,
            set_channel: sym(&lib, name, "Phidget_setChannel")?,
            open_wait: sym(&lib, name, "Phidget_openWaitForAttachment")?,
            close: sym(&lib, name, "Phidget_close")?,
            get_state: sym(&lib, name, "PhidgetDigitalInput_getState")?,
            describe: sym(&lib, name, "Phidget_getErrorDescription")?,
            _library: lib,
        })
    }

    /// libphidget22's description of a return code.
    fn reason(&self, code: c_int) -> String {
        let mut text: *const c_char = std::ptr::null();
        // SAFETY: the function writes a pointer to a static string of the library, or fails.
        let got = unsafe { (self.describe)(code, &mut text) };
        if got != OK || text.is_null() {
            return format!("libphidget22 error 0x{code:02x}");
        }
        // SAFETY: a NUL-terminated static string, checked not null above.
        let s = unsafe { CStr::from_ptr(text) }.to_string_lossy();
        format!("{} (libphidget22 error 0x{code:02x})", one_line(&s))
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Which device the inputs are on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhidgetAddress {
    /// Device serial number: the InterfaceKit's, or the VINT hub's (-1 = any).
    pub serial: i32,
    /// For a VINT device (e.g. a DAQ1301 16-input board), the hub port it is plugged into;
    /// `None` for a USB InterfaceKit.
    pub hub_port: Option<i32>,
}

impl PhidgetAddress {
    /// A USB InterfaceKit with this serial number.
    pub fn interface_kit(serial: i32) -> Self {
        PhidgetAddress { serial, hub_port: None }
    }

    /// A VINT device on port `hub_port` of the hub with this serial number.
    pub fn vint(serial: i32, hub_port: i32) -> Self {
        PhidgetAddress { serial, hub_port: Some(hub_port) }
    }
}

impl std::fmt::Display for PhidgetAddress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.hub_port {
            None => write!(f, "serial {}", self.serial),
            Some(p) => write!(f, "hub {} port {p}", self.serial),
        }
    }
}

/// One opened DigitalInput channel.
struct Channel {
    api: &'static Api,
    handle: Handle,
}

// SAFETY: libphidget22 channel handles may be used from any thread (the library serialises
// access to a channel internally); `Channel` is only moved, never shared without `&mut`/`&`.
unsafe impl Send for Channel {}

impl Drop for Channel {
    fn drop(&mut self) {
        // SAFETY: `handle` came from `create` and is closed and deleted exactly once here.
        unsafe {
            (self.api.close)(self.handle);
            (self.api.delete)(&mut self.handle);
        }
    }
}

/// A tile's digital inputs on a real board, one libphidget22 channel each.
pub struct PhidgetBoard {
    address: PhidgetAddress,
    channels: Vec<Channel>,
}

impl std::fmt::Debug for PhidgetBoard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PhidgetBoard").field("address", &self.address).field("channels", &self.channels.len()).finish()
    }
}

impl PhidgetBoard {
    /// Loads libphidget22 (`$CCL_PHIDGET_LIB`, else the system's) and opens inputs `0..count`
    /// of the device at `address`, waiting up to `timeout` for each to attach. A missing
    /// library, a missing board and every other failure are one-line errors naming the library
    /// or the device and channel.
    pub fn open(address: PhidgetAddress, count: usize, timeout: Duration) -> Result<Self, PhidgetError> {
        PhidgetBoard::open_with(None, address, count, timeout)
    }

    /// [`open`](Self::open) with the library file given (`None`: as `open`).
    pub fn open_with(
        library: Option<&Path>,
        address: PhidgetAddress,
        count: usize,
        timeout: Duration,
    ) -> Result<Self, PhidgetError> {
        let api = Api::load(library)?;
        let timeout_ms = u32::try_from(timeout.as_millis()).unwrap_or(u32::MAX).max(1);
        let mut channels = Vec::with_capacity(count);
        for channel in 0..count {
            let fail = |op, code| PhidgetError::Device { address, channel, op, reason: api.reason(code) };
            let mut handle: Handle = std::ptr::null_mut();
            // SAFETY: `create` writes a new handle into `handle`.
            let code = unsafe { (api.create)(&mut handle) };
            if code != OK || handle.is_null() {
                return Err(fail("create a channel", code));
            }
            // Owned from here on: dropped (closed and deleted) on every early return.
            let ch = Channel { api, handle };
            let index = c_int::try_from(channel).unwrap_or(c_int::MAX);
            // SAFETY: `ch.handle` is a live DigitalInput handle; the setters take ints.
            let setup = unsafe {
                let mut steps = vec![("set the serial number", (api.set_serial)(ch.handle, address.serial))];
                if let Some(port) = address.hub_port {
                    steps.push(("set the hub port", (api.set_hub_port)(ch.handle, port)));
                    steps.push(("address a VINT device", (api.set_is_hub_port_device)(ch.handle, 0)));
                }
                steps.push(("set the channel", (api.set_channel)(ch.handle, index)));
                steps
            };
            if let Some((op, code)) = setup.into_iter().find(|(_, c)| *c != OK) {
                return Err(fail(op, code));
            }
            // SAFETY: as above; blocks at most `timeout_ms`.
            match unsafe { (api.open_wait)(ch.handle, timeout_ms) } {
                OK => {}
                TIMEOUT => return Err(PhidgetError::Timeout { address, channel, timeout_ms: timeout.as_millis() }),
                code => return Err(fail("open", code)),
            }
            channels.push(ch);
        }
        Ok(PhidgetBoard { address, channels })
    }
}

impl DigitalInputs for PhidgetBoard {
    fn count(&self) -> usize {
        self.channels.len()
    }

    fn read(&self, index: usize) -> Result<bool, PhidgetError> {
        let ch = self.channels.get(index).ok_or(PhidgetError::NoSuchInput { index, count: self.channels.len() })?;
        let mut state: c_int = 0;
        // SAFETY: a live, attached DigitalInput handle and a valid out pointer.
        let code = unsafe { (ch.api.get_state)(ch.handle, &mut state) };
        if code != OK {
            return Err(PhidgetError::Device {
                address: self.address,
                channel: index,
                op: "read",
                reason: ch.api.reason(code),
            });
        }
        Ok(state != 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_read_as_devices() {
        assert_eq!(PhidgetAddress::interface_kit(1234).to_string(), "serial 1234");
        assert_eq!(PhidgetAddress::vint(5678, 2).to_string(), "hub 5678 port 2");
    }

    #[test]
    fn one_line_joins_white_space() {
        assert_eq!(one_line("a\n  b\tc "), "a b c");
    }
}
