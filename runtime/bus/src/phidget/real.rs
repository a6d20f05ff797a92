//! The real board through libphidget22 (cargo feature `phidget`).
//!
//! libphidget22's sequence per input: create a DigitalInput channel, set the device serial
//! number and channel index, open with a timeout (waiting for attachment), then read the state.

use std::time::Duration;

use phidget::{Phidget, ReturnCode, devices::DigitalInput};

use super::{DigitalInputs, PhidgetError};

/// An InterfaceKit's digital inputs, one libphidget22 channel each.
pub struct PhidgetBoard {
    serial: i32,
    channels: Vec<DigitalInput>,
}

impl std::fmt::Debug for PhidgetBoard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PhidgetBoard").field("serial", &self.serial).field("channels", &self.channels.len()).finish()
    }
}

impl PhidgetBoard {
    /// Opens inputs `0..count` of the device with `serial` (`phidget::PHIDGET_SERIALNUMBER_ANY`
    /// for any), waiting up to `timeout` for each to attach.
    pub fn open(serial: i32, count: usize, timeout: Duration) -> Result<Self, PhidgetError> {
        let mut channels = Vec::with_capacity(count);
        for channel in 0..count {
            let fail = |op, rc: ReturnCode| PhidgetError::Device { serial, channel, op, reason: rc.to_string() };
            let mut input = DigitalInput::new();
            input.set_serial_number(serial).map_err(|rc| fail("set the serial number", rc))?;
            let index = i32::try_from(channel).map_err(|_| fail("set the channel", ReturnCode::InvalidArg))?;
            input.set_channel(index).map_err(|rc| fail("set the channel", rc))?;
            match input.open_wait(timeout) {
                Ok(()) => {}
                Err(ReturnCode::Timeout) => {
                    return Err(PhidgetError::Timeout { serial, channel, timeout_ms: timeout.as_millis() });
                }
                Err(rc) => return Err(fail("open", rc)),
            }
            channels.push(input);
        }
        Ok(PhidgetBoard { serial, channels })
    }
}

impl DigitalInputs for PhidgetBoard {
    fn count(&self) -> usize {
        self.channels.len()
    }

    fn read(&self, index: usize) -> Result<bool, PhidgetError> {
        let input = self.channels.get(index).ok_or(PhidgetError::NoSuchInput { index, count: self.channels.len() })?;
        input.state().map(|s| s != 0).map_err(|rc| PhidgetError::Device {
            serial: self.serial,
            channel: index,
            op: "read",
            reason: rc.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Needs libphidget22 at link time (and libusb at run time); with no device attached the
    /// open must time out naming the serial number and channel.
    #[test]
    fn open_without_device_times_out_naming_serial_and_channel() {
        let e = PhidgetBoard::open(424242, 1, Duration::from_millis(200)).unwrap_err();
        assert_eq!(e.to_string(), "Phidget digital input (serial 424242, channel 0): no device attached within 200 ms");
    }
}
