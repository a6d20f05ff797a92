//! `ccl bus ...` subcommands, for the integrator to mount in the `ccl` binary:
//!
//! ```text
//! ccl bus dump   --bus URI [--count N] [--timeout SECS]
//! ccl bus send   --bus URI FRAME...
//! ccl bus replay --bus URI [--realtime] [--iface NAME] FILE.log
//! ```

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use crate::bus::CanBus;
use crate::candump::{ReplayOptions, format_line, parse_frame, read_log_file, replay};
use crate::error::{BusError, Result, io_reason};
use crate::uri::open_bus;

/// The `bus` subcommands.
#[derive(Debug, Clone, PartialEq, clap::Subcommand)]
pub enum BusCommand {
    /// Print received frames as candump log lines.
    Dump {
        /// Bus URI: sim://NAME, socketcan://IFACE, cannelloni://HOST:PORT?bind=HOST:PORT,
        /// cannelloni+tcp://HOST:PORT[?listen].
        #[arg(long)]
        bus: String,
        /// Exit after this many frames.
        #[arg(long)]
        count: Option<u64>,
        /// Exit after this many seconds (in the bus's time; simulated time on sim://).
        #[arg(long)]
        timeout: Option<f64>,
    },
    /// Send frames written in candump syntax, e.g. 123#DEADBEEF, 12345678#01, 7FF#R4.
    Send {
        /// Bus URI.
        #[arg(long)]
        bus: String,
        /// Frames to send, in order.
        #[arg(required = true)]
        frames: Vec<String>,
    },
    /// Send the frames of a candump log onto a bus.
    Replay {
        /// Bus URI.
        #[arg(long)]
        bus: String,
        /// Wait between frames as the log's timestamps do (wall-clock time).
        #[arg(long)]
        realtime: bool,
        /// Only replay lines of this interface.
        #[arg(long)]
        iface: Option<String>,
        /// The candump log file.
        file: PathBuf,
    },
}

/// Runs a `bus` subcommand, writing its output to `out`. Errors are one line; the caller
/// prints them and exits non-zero.
pub fn run(cmd: BusCommand, out: &mut dyn Write) -> Result<()> {
    match cmd {
        BusCommand::Dump { bus, count, timeout } => {
            let timeout = timeout.map(seconds).transpose()?;
            let mut bus = open_bus(&bus)?;
            dump(bus.as_mut(), count, timeout, out)
        }
        BusCommand::Send { bus, frames } => {
            // Parse everything first: a typo in the third frame must not send the first two.
            let frames = frames.iter().map(|f| parse_frame(f)).collect::<std::result::Result<Vec<_>, _>>()?;
            let mut bus = open_bus(&bus)?;
            for f in &frames {
                bus.send(f)?;
            }
            bus.flush()
        }
        BusCommand::Replay { bus, realtime, iface, file } => {
            let entries = read_log_file(&file)?;
            let mut bus = open_bus(&bus)?;
            let options = ReplayOptions { iface, honour_gaps: realtime };
            replay(&entries, bus.as_mut(), &options, &mut std::thread::sleep)?;
            Ok(())
        }
    }
}

fn seconds(s: f64) -> Result<Duration> {
    Duration::try_from_secs_f64(s).map_err(|_| BusError::BadArgument {
        what: "--timeout",
        value: s.to_string(),
        reason: "expected a non-negative number of seconds",
    })
}

/// Prints frames from `bus` as candump lines until `count` frames, `timeout` (measured in the
/// bus's own time) or the bus reports that nothing more can arrive.
pub fn dump(bus: &mut dyn CanBus, count: Option<u64>, timeout: Option<Duration>, out: &mut dyn Write) -> Result<()> {
    let start = bus.now_us();
    let limit_us = timeout.map(|t| u64::try_from(t.as_micros()).unwrap_or(u64::MAX));
    let mut seen = 0u64;
    while count.is_none_or(|n| seen < n) {
        let wait = match limit_us {
            Some(limit) => {
                let elapsed = bus.now_us().saturating_sub(start);
                if elapsed >= limit {
                    break;
                }
                Some(Duration::from_micros(limit - elapsed))
            }
            None => None,
        };
        let Some(rx) = bus.recv(wait)? else {
            if wait.is_none() {
                break;
            }
            continue;
        };
        let line = format_line(rx.timestamp_us, bus.name(), &rx.frame);
        writeln!(out, "{line}")
            .and_then(|()| out.flush())
            .map_err(|e| BusError::Output { what: "output", reason: io_reason(&e) })?;
        seen += 1;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Top {
        #[command(subcommand)]
        cmd: BusCommand,
    }

    #[test]
    fn arguments_parse_as_documented() {
        let t = Top::try_parse_from(["bus", "dump", "--bus", "sim://x", "--count", "3"]).unwrap();
        assert_eq!(t.cmd, BusCommand::Dump { bus: "sim://x".into(), count: Some(3), timeout: None });
        let t = Top::try_parse_from(["bus", "send", "--bus", "sim://x", "123#00", "7FF#R"]).unwrap();
        assert!(matches!(t.cmd, BusCommand::Send { frames, .. } if frames.len() == 2));
        assert!(Top::try_parse_from(["bus", "send", "--bus", "sim://x"]).is_err());
        let t = Top::try_parse_from(["bus", "replay", "--bus", "sim://x", "a.log"]).unwrap();
        assert!(matches!(t.cmd, BusCommand::Replay { realtime: false, .. }));
    }

    #[test]
    fn bad_timeout_is_an_error() {
        let cmd = BusCommand::Dump { bus: "sim://x".into(), count: None, timeout: Some(-1.0) };
        let e = run(cmd, &mut Vec::new()).unwrap_err();
        assert_eq!(e.to_string(), "bad --timeout '-1': expected a non-negative number of seconds");
    }
}
