//! Injected faults (`--fault`): parsing and the schedule of a run.

use crate::geometry::ArmName;
use ccl_lang::diagnostic::clip;

/// One fault specification.
#[derive(Clone, Debug, PartialEq)]
pub enum Fault {
    /// `remove:TICK:R,C:POS`: remove the resource in cradle POS of tile (R,C) at TICK, or as
    /// soon after as the cradle holds one.
    Remove {
        /// When.
        tick: u64,
        /// Tile.
        rc: (i32, i32),
        /// Cradle position.
        pos: u8,
    },
    /// `drop:TICK:R,C:ARM`: the arm drops what it holds (at TICK or as soon after as it holds).
    Drop {
        /// When.
        tick: u64,
        /// Tile.
        rc: (i32, i32),
        /// Arm.
        arm: ArmName,
    },
    /// `arm:TICK:R,C:ARM:TICKS`: the arm faults for TICKS.
    Arm {
        /// When.
        tick: u64,
        /// Tile.
        rc: (i32, i32),
        /// Arm.
        arm: ArmName,
        /// For how long.
        ticks: u64,
    },
    /// `frame-loss:RATE`: each backbone frame is lost with probability RATE (seeded).
    FrameLoss(f64),
    /// `restart:TICK:R,C`: the tile's runtime restarts from scratch.
    Restart {
        /// When.
        tick: u64,
        /// Tile.
        rc: (i32, i32),
    },
}

impl std::fmt::Display for Fault {
    /// The fault as it is written on the command line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fault::Remove { tick, rc, pos } => write!(f, "remove:{tick}:{},{}:{pos}", rc.0, rc.1),
            Fault::Drop { tick, rc, arm } => write!(f, "drop:{tick}:{},{}:{}", rc.0, rc.1, arm.name()),
            Fault::Arm { tick, rc, arm, ticks } => write!(f, "arm:{tick}:{},{}:{}:{ticks}", rc.0, rc.1, arm.name()),
            Fault::FrameLoss(rate) => write!(f, "frame-loss:{rate}"),
            Fault::Restart { tick, rc } => write!(f, "restart:{tick}:{},{}", rc.0, rc.1),
        }
    }
}

fn num<T: std::str::FromStr>(s: &str, what: &str, spec: &str) -> Result<T, String> {
    s.trim().parse().map_err(|_| format!("fault '{spec}': {what} '{}' is not a number", clip(s, 20)))
}

fn tile(s: &str, spec: &str) -> Result<(i32, i32), String> {
    let (r, c) = s.split_once(',').ok_or_else(|| format!("fault '{spec}': tile '{}' is not R,C", clip(s, 20)))?;
    Ok((num(r, "row", spec)?, num(c, "column", spec)?))
}

fn arm(s: &str, spec: &str) -> Result<ArmName, String> {
    ArmName::parse(s.trim()).ok_or_else(|| format!("fault '{spec}': arm '{}' is not A, B or C", clip(s, 20)))
}

impl Fault {
    /// Parses a `--fault` value.
    pub fn parse(full: &str) -> Result<Fault, String> {
        // What the messages quote back: a pasted megabyte is not echoed.
        let spec = &clip(full, 60);
        let parts: Vec<&str> = full.split(':').collect();
        let usage =
            "remove:TICK:R,C:POS, drop:TICK:R,C:ARM, arm:TICK:R,C:ARM:TICKS, frame-loss:RATE or restart:TICK:R,C";
        match parts.as_slice() {
            ["remove", t, rc, pos] => {
                let pos: u8 = num(pos, "position", spec)?;
                if !(1..=13).contains(&pos) {
                    return Err(format!("fault '{spec}': cradle position {pos} is not 1..13"));
                }
                Ok(Fault::Remove { tick: num(t, "tick", spec)?, rc: tile(rc, spec)?, pos })
            }
            ["drop", t, rc, a] => {
                Ok(Fault::Drop { tick: num(t, "tick", spec)?, rc: tile(rc, spec)?, arm: arm(a, spec)? })
            }
            ["arm", t, rc, a, n] => Ok(Fault::Arm {
                tick: num(t, "tick", spec)?,
                rc: tile(rc, spec)?,
                arm: arm(a, spec)?,
                ticks: num(n, "duration", spec)?,
            }),
            ["frame-loss", rate] => {
                let r: f64 = num(rate, "rate", spec)?;
                if !(0.0..=1.0).contains(&r) {
                    return Err(format!("fault '{spec}': rate {r} is not between 0 and 1"));
                }
                Ok(Fault::FrameLoss(r))
            }
            ["restart", t, rc] => Ok(Fault::Restart { tick: num(t, "tick", spec)?, rc: tile(rc, spec)? }),
            [kind, ..] if !["remove", "drop", "arm", "frame-loss", "restart"].contains(kind) => {
                Err(format!("fault '{spec}': unknown kind '{}'; expected {usage}", clip(kind, 20)))
            }
            _ => Err(format!("fault '{spec}': wrong number of fields; expected {usage}")),
        }
    }

    /// The tile the fault concerns, if any.
    pub fn tile(&self) -> Option<(i32, i32)> {
        match self {
            Fault::Remove { rc, .. } | Fault::Drop { rc, .. } | Fault::Arm { rc, .. } | Fault::Restart { rc, .. } => {
                Some(*rc)
            }
            Fault::FrameLoss(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_parses_and_errors_are_specific() {
        assert_eq!(Fault::parse("remove:100:1,2:5"), Ok(Fault::Remove { tick: 100, rc: (1, 2), pos: 5 }));
        assert_eq!(Fault::parse("drop:7:0,0:B"), Ok(Fault::Drop { tick: 7, rc: (0, 0), arm: ArmName::B }));
        assert_eq!(Fault::parse("arm:7:0,0:C:30"), Ok(Fault::Arm { tick: 7, rc: (0, 0), arm: ArmName::C, ticks: 30 }));
        assert_eq!(Fault::parse("frame-loss:0.02"), Ok(Fault::FrameLoss(0.02)));
        assert_eq!(Fault::parse("restart:9:2,1"), Ok(Fault::Restart { tick: 9, rc: (2, 1) }));
        assert!(Fault::parse("remove:1:1,1:14").unwrap_err().contains("not 1..13"));
        assert!(Fault::parse("explode:1").unwrap_err().contains("unknown kind"));
        assert!(Fault::parse("drop:x:1,1:A").unwrap_err().contains("tick 'x'"));
        assert!(Fault::parse("frame-loss:2").unwrap_err().contains("between 0 and 1"));
    }
}
