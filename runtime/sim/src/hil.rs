//! Hardware in the loop (docs/deployment.md): `--hil R,C:arm=URI,inputs=phidget:SERIAL[:hub=PORT]`
//! maps one tile to real backends.
//!
//! Everything is opened before the run starts, and a hardware arm bus must show that its
//! modules are there: every module of the three arms must send a heartbeat or a position
//! report within [`DISCOVERY_TIMEOUT`], else the run is refused with one line naming the tile,
//! the bus and the silent modules. During the run, what the bus finds wrong (a module silent
//! for longer than 2 s, a refused set-point, an arm that does not settle) faults the arm in the
//! world, so the tile program sees `"fault"`, and is a hardware error naming the tile and the
//! bus; the run ends [`FAULT_GRACE_TICKS`] later (`hardware_fault`).

use crate::shared::Shared;
use std::time::Duration;

use crate::armbus::{ArmBus, ArmMotion, SharedPlanner};
use crate::world::World;
use ccl_bus::phidget::{DigitalInputs, PhidgetAddress, PhidgetBoard};
use ccl_lang::diagnostic::clip;

/// How long a hardware arm bus may take to show every arm module (heartbeats come once a
/// second, so this is three chances).
pub const DISCOVERY_TIMEOUT: Duration = Duration::from_millis(3000);

/// How long a Phidget board may take to attach, per input.
pub const PHIDGET_TIMEOUT: Duration = Duration::from_millis(2000);

/// Inputs opened on a hardware tile's board: the 13 cradles and the two elevator limits.
pub const PHIDGET_INPUTS: usize = 15;

/// Ticks the run goes on after the first hardware fault (1 s), so the tile program sees it.
pub const FAULT_GRACE_TICKS: u64 = 100;

/// A parsed `--hil` mapping.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HilSpec {
    /// The tile.
    pub rc: (i32, i32),
    /// Bus URI of its arms.
    pub arm: Option<String>,
    /// The Phidget device of its inputs.
    pub inputs: Option<PhidgetAddress>,
}

impl HilSpec {
    /// Parses `R,C:arm=URI,inputs=phidget:SERIAL[:hub=PORT]` (either part may be left out).
    pub fn parse(full: &str) -> Result<HilSpec, String> {
        // What the messages quote back: a pasted megabyte is not echoed.
        let spec = &clip(full, 60);
        let c20 = |t: &str| clip(t, 20);
        let (tile, rest) =
            full.split_once(':').ok_or_else(|| format!("hil '{spec}': expected R,C:arm=URI,inputs=phidget:SERIAL"))?;
        let (r, c) = tile.split_once(',').ok_or_else(|| format!("hil '{spec}': tile '{}' is not R,C", c20(tile)))?;
        let r: i32 = r.trim().parse().map_err(|_| format!("hil '{spec}': row '{}' is not a number", c20(r)))?;
        let c: i32 = c.trim().parse().map_err(|_| format!("hil '{spec}': column '{}' is not a number", c20(c)))?;
        let mut out = HilSpec { rc: (r, c), arm: None, inputs: None };
        // Split on commas that start a new key (URIs may contain commas only in queries; keep
        // it simple: keys are `arm=` and `inputs=`).
        for part in split_keys(rest) {
            if let Some(uri) = part.strip_prefix("arm=") {
                out.arm = Some(uri.to_string());
            } else if let Some(inp) = part.strip_prefix("inputs=") {
                let device = inp
                    .strip_prefix("phidget:")
                    .ok_or_else(|| format!("hil '{spec}': inputs '{}' must be phidget:SERIAL", c20(inp)))?;
                let (serial, port) = match device.split_once(":hub=") {
                    Some((s, p)) => (s, Some(p)),
                    None => (device, None),
                };
                let serial: i32 = serial
                    .parse()
                    .map_err(|_| format!("hil '{spec}': phidget serial '{}' is not a number", c20(serial)))?;
                out.inputs = Some(match port {
                    None => PhidgetAddress::interface_kit(serial),
                    Some(p) => {
                        let port =
                            p.parse().ok().filter(|p| (0..=15).contains(p)).ok_or_else(|| {
                                format!("hil '{spec}': hub port '{}' is not a port number 0..15", c20(p))
                            })?;
                        PhidgetAddress::vint(serial, port)
                    }
                });
            } else {
                return Err(format!(
                    "hil '{spec}': unknown part '{}' (expected arm=URI or inputs=phidget:SERIAL)",
                    c20(part)
                ));
            }
        }
        if out.arm.is_none() && out.inputs.is_none() {
            return Err(format!("hil '{spec}': nothing to map (give arm=URI and/or inputs=phidget:SERIAL)"));
        }
        Ok(out)
    }

    fn tile(&self) -> String {
        format!("hardware tile ({},{})", self.rc.0, self.rc.1)
    }
}

fn split_keys(s: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, _) in s.match_indices(',') {
        let next = &s[i + 1..];
        if next.starts_with("arm=") || next.starts_with("inputs=") {
            out.push(&s[start..i]);
            start = i + 1;
        }
    }
    out.push(&s[start..]);
    out.into_iter().filter(|p| !p.is_empty()).collect()
}

/// Opens the arm bus of a hardware tile.
pub fn open_arm_bus(spec: &HilSpec) -> Result<Option<Box<dyn ccl_bus::CanBus>>, String> {
    match &spec.arm {
        None => Ok(None),
        Some(uri) => {
            ccl_bus::open_bus(uri).map(Some).map_err(|e| format!("{}: cannot open its arm bus {uri}: {e}", spec.tile()))
        }
    }
}

/// The arm bus of a hardware tile on the opened `bus`, once every arm module has answered
/// (waiting at most [`DISCOVERY_TIMEOUT`]); otherwise one line naming the tile, the bus and
/// the silent modules.
pub fn attach_arm_bus(
    spec: &HilSpec,
    bus: Box<dyn ccl_bus::CanBus>,
    planner: SharedPlanner,
    mode: ArmMotion,
) -> Result<ArmBus, String> {
    let uri = spec.arm.clone().unwrap_or_default();
    let mut ab = ArmBus::hardware(bus, &uri, planner, mode);
    ab.await_modules(DISCOVERY_TIMEOUT).map_err(|why| format!("{}: arm bus {uri}: {why}", spec.tile()))?;
    Ok(ab)
}

/// Opens the digital inputs of a hardware tile.
pub fn open_inputs(spec: &HilSpec) -> Result<Option<Box<dyn DigitalInputs>>, String> {
    let Some(address) = spec.inputs else { return Ok(None) };
    PhidgetBoard::open(address, PHIDGET_INPUTS, PHIDGET_TIMEOUT)
        .map(|b| Some(Box::new(b) as Box<dyn DigitalInputs>))
        .map_err(|e| format!("{}: {e}", spec.tile()))
}

/// Hands what every hardware arm bus found wrong this tick to the world: the arm faults and a
/// hardware error names the tile, the bus and the module.
pub fn apply_bus_faults(arm_buses: &[Shared<ArmBus>], world: &Shared<World>) {
    for (slot, ab) in arm_buses.iter().enumerate() {
        let (faults, uri) = {
            let mut ab = ab.lock();
            if ab.sim.is_some() {
                continue;
            }
            (ab.take_faults(), ab.uri.clone().unwrap_or_default())
        };
        for f in faults {
            let mut w = world.lock();
            let (r, c) = (w.tiles[slot].r, w.tiles[slot].c);
            let arms: Vec<_> = f.arm.into_iter().collect();
            w.hardware_fault(slot, &arms, format!("hardware tile ({r},{c}): arm bus {uri}: {}", f.message));
        }
    }
}

/// Frames moved across a [`BackboneBridge`] in one direction in one tick, at most (a flood on
/// the real bus cannot hold a tick up for ever).
const BRIDGE_BURST: usize = 4096;

/// A real backbone bus joined to the simulated one of a hardware tile process (`ccl tile
/// --backbone URI`): at the end of every tick, the frames the tile sent on the simulated
/// backbone go out on the real bus, and the frames received on the real bus are sent on the
/// simulated one (the tile reads them in the next tick).
pub struct BackboneBridge {
    /// The real bus's URI.
    pub uri: String,
    local: ccl_bus::SimEndpoint,
    real: Box<dyn ccl_bus::CanBus>,
    /// Sends and receives that failed on the real bus.
    pub errors: u64,
    /// The first failure, for the report.
    pub first_error: Option<String>,
}

impl BackboneBridge {
    /// Opens the real bus at `uri`, joined to the simulated backbone through `local`.
    pub fn open(uri: &str, local: ccl_bus::SimEndpoint) -> Result<BackboneBridge, String> {
        let real = ccl_bus::open_bus(uri).map_err(|e| format!("cannot open the backbone {uri}: {e}"))?;
        Ok(BackboneBridge { uri: uri.to_string(), local, real, errors: 0, first_error: None })
    }

    fn failed(&mut self, what: &str, e: impl std::fmt::Display) {
        self.errors += 1;
        if self.first_error.is_none() {
            self.first_error = Some(format!("backbone {}: cannot {what}: {e}", self.uri));
        }
    }

    /// Moves the frames waiting on either side to the other.
    pub fn pump(&mut self) {
        use ccl_bus::CanBus;
        for _ in 0..BRIDGE_BURST {
            match self.local.recv(Some(Duration::ZERO)) {
                Ok(Some(rx)) => {
                    if let Err(e) = self.real.send(&rx.frame) {
                        self.failed("send", e);
                    }
                }
                _ => break,
            }
        }
        for _ in 0..BRIDGE_BURST {
            match self.real.recv(Some(Duration::ZERO)) {
                Ok(Some(rx)) => {
                    let _ = self.local.send(&rx.frame);
                }
                Ok(None) => break,
                Err(e) => {
                    self.failed("receive", e);
                    break;
                }
            }
        }
    }

    /// The real bus's counters.
    pub fn stats(&self) -> ccl_bus::BusStats {
        self.real.stats()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse() {
        let s = HilSpec::parse("1,2:arm=socketcan://can0,inputs=phidget:12345").unwrap();
        assert_eq!(
            s,
            HilSpec {
                rc: (1, 2),
                arm: Some("socketcan://can0".into()),
                inputs: Some(PhidgetAddress::interface_kit(12345))
            }
        );
        let v = HilSpec::parse("0,0:inputs=phidget:600123:hub=3").unwrap();
        assert_eq!(v.inputs, Some(PhidgetAddress::vint(600123, 3)));
        assert!(HilSpec::parse("0,0:inputs=phidget:1:hub=16").unwrap_err().contains("hub port '16'"));
        assert!(HilSpec::parse("1,2").is_err());
        assert!(HilSpec::parse("1,2:inputs=usb:1").unwrap_err().contains("phidget:SERIAL"));
    }

    #[test]
    fn a_missing_interface_is_named() {
        let s = HilSpec::parse("0,0:arm=socketcan://nosuchcan0").unwrap();
        let e = open_arm_bus(&s).err().unwrap();
        assert!(e.contains("nosuchcan0"), "{e}");
    }
}
