//! `ccl bus ...` subcommands, for the integrator to mount in the `ccl` binary:
//!
//! ```text
//! ccl bus dump   --bus URI [--count N] [--timeout SECS]
//! ccl bus send   --bus URI FRAME...
//! ccl bus replay --bus URI [--realtime] [--iface NAME] FILE.log
//! ccl bus ckbot-sim --bus URI [--nodes tile|arms|ID,...] [--speed DEG/S] [--lag-ms MS]
//!                   [--noise-deg DEG] [--loss P] [--command-loss P] [--seed N] [--duration SECS]
//! ```

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use crate::bus::CanBus;
use crate::candump::{ReplayOptions, format_line, parse_frame, read_log_file, replay};
use crate::ckbot::peer::{PeerConfig, ServoPeer};
use crate::ckbot::{CkbotError, ServoReality, arm_nodes, tile_nodes};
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
    /// Answer as a tile's CKBot modules in real time (a virtual servo peer for hardware-in-the-
    /// loop runs): heartbeats, a 60 Hz servo loop, position reports, with optional lag, noise
    /// and frame loss.
    CkbotSim {
        /// Bus URI, e.g. cannelloni://127.0.0.1:20001?bind=127.0.0.1:20000.
        #[arg(long)]
        bus: String,
        /// The modules: `tile` (arms A, B, C and the elevator), `arms`, or node ids such as
        /// 0x11,0x12.
        #[arg(long, default_value = "tile")]
        nodes: String,
        /// Speed limit of every servo, degrees per second.
        #[arg(long, default_value_t = 120.0)]
        speed: f64,
        /// Time constant of a first-order lag toward the set-point, milliseconds (0 = none).
        #[arg(long, default_value_t = 0.0)]
        lag_ms: f64,
        /// Uniform noise on every position report, up to this many degrees.
        #[arg(long, default_value_t = 0.0)]
        noise_deg: f64,
        /// Probability that a frame a module sends (report, heartbeat) is lost.
        #[arg(long, default_value_t = 0.0)]
        loss: f64,
        /// Probability that a set-point sent to a module is lost.
        #[arg(long, default_value_t = 0.0)]
        command_loss: f64,
        /// Seed of the noise and the losses.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Exit after this many seconds (default: run until interrupted).
        #[arg(long)]
        duration: Option<f64>,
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
        BusCommand::CkbotSim { bus, nodes, speed, lag_ms, noise_deg, loss, command_loss, seed, duration } => {
            let duration = duration.map(seconds).transpose()?;
            let config = PeerConfig {
                nodes: parse_nodes(&nodes)?,
                speed_deg_per_s: speed,
                reality: ServoReality {
                    lag_us: milliseconds_to_us("--lag-ms", lag_ms)?,
                    noise_centideg: centidegrees("--noise-deg", noise_deg)?,
                    send_loss: loss,
                    command_loss,
                    seed,
                },
            };
            let bus = open_bus(&bus)?;
            let name = bus.name().to_string();
            let mut peer = ServoPeer::new(bus, &config).map_err(peer_error)?;
            let say = |out: &mut dyn Write, line: String| {
                writeln!(out, "{line}")
                    .and_then(|()| out.flush())
                    .map_err(|e| BusError::Output { what: "output", reason: io_reason(&e) })
            };
            say(out, format!("ckbot-sim: {} modules answering on {name}", config.nodes.len()))?;
            let until = duration.map(|d| std::time::Instant::now() + d);
            let r = peer.run(until).map_err(peer_error)?;
            say(
                out,
                format!(
                    "ckbot-sim: done: {} frames received, {} sent, {} lost on purpose, {} sends failed",
                    r.received, r.sent, r.lost, r.send_errors
                ),
            )
        }
    }
}

fn peer_error(e: CkbotError) -> BusError {
    match e {
        CkbotError::Bus(b) => b,
        other => BusError::Device(format!("ckbot-sim: {other}")),
    }
}

/// `tile`, `arms` or a comma-separated list of node ids (decimal or 0x hex).
fn parse_nodes(s: &str) -> Result<Vec<u8>> {
    match s {
        "tile" => return Ok(tile_nodes()),
        "arms" => return Ok(arm_nodes()),
        _ => {}
    }
    let bad = |reason| BusError::BadArgument { what: "--nodes", value: s.to_string(), reason };
    let mut out = Vec::new();
    for part in s.split(',') {
        let p = part.trim();
        let n = match p.strip_prefix("0x").or_else(|| p.strip_prefix("0X")) {
            Some(h) => u8::from_str_radix(h, 16),
            None => p.parse(),
        }
        .map_err(|_| bad("expected tile, arms or node ids 0..255 such as 0x11,0x12"))?;
        if out.contains(&n) {
            return Err(bad("a node id is given twice"));
        }
        out.push(n);
    }
    Ok(out)
}

fn milliseconds_to_us(what: &'static str, ms: f64) -> Result<u64> {
    if !ms.is_finite() || !(0.0..=60_000.0).contains(&ms) {
        return Err(BusError::BadArgument { what, value: ms.to_string(), reason: "expected 0..60000 milliseconds" });
    }
    // Range-checked above.
    Ok((ms * 1000.0).round() as u64)
}

fn centidegrees(what: &'static str, deg: f64) -> Result<u16> {
    if !deg.is_finite() || !(0.0..=90.0).contains(&deg) {
        return Err(BusError::BadArgument { what, value: deg.to_string(), reason: "expected 0..90 degrees" });
    }
    // Range-checked above.
    Ok((deg * 100.0).round() as u16)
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
    fn ckbot_sim_arguments_are_checked() {
        let t =
            Top::try_parse_from(["bus", "ckbot-sim", "--bus", "sim://x", "--lag-ms", "80", "--loss", "0.1"]).unwrap();
        let BusCommand::CkbotSim { lag_ms, loss, nodes, .. } = t.cmd else { panic!("not ckbot-sim") };
        assert_eq!((lag_ms, loss, nodes.as_str()), (80.0, 0.1, "tile"));
        assert_eq!(parse_nodes("tile").unwrap().len(), 16);
        assert_eq!(parse_nodes("arms").unwrap().len(), 15);
        assert_eq!(parse_nodes("0x11, 18").unwrap(), vec![0x11, 0x12]);
        assert!(parse_nodes("0x11,0x11").is_err());
        let e = parse_nodes("0x1G").unwrap_err();
        assert_eq!(e.to_string(), "bad --nodes '0x1G': expected tile, arms or node ids 0..255 such as 0x11,0x12");
        let run_with = |loss: f64, noise_deg: f64| {
            let cmd = BusCommand::CkbotSim {
                bus: "sim://ckbot-sim-args".into(),
                nodes: "tile".into(),
                speed: 120.0,
                lag_ms: 0.0,
                noise_deg,
                loss,
                command_loss: 0.0,
                seed: 0,
                duration: Some(0.0),
            };
            run(cmd, &mut Vec::new())
        };
        let e = run_with(1.5, 0.0).unwrap_err();
        assert_eq!(e.to_string(), "ckbot-sim: virtual CKBot: send loss 1.5 is not a probability between 0 and 1");
        assert_eq!(e.exit_code(), 64);
        assert_eq!(run_with(0.0, 100.0).unwrap_err().to_string(), "bad --noise-deg '100': expected 0..90 degrees");
        let mut out = Vec::new();
        let cmd = BusCommand::CkbotSim {
            bus: "sim://ckbot-sim-ok".into(),
            nodes: "arms".into(),
            speed: 120.0,
            lag_ms: 50.0,
            noise_deg: 0.5,
            loss: 0.1,
            command_loss: 0.0,
            seed: 3,
            duration: Some(0.0),
        };
        run(cmd, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.starts_with("ckbot-sim: 15 modules answering on ckbot-sim-ok\n"), "{text}");
        assert!(text.contains("ckbot-sim: done:"), "{text}");
    }

    #[test]
    fn bad_timeout_is_an_error() {
        let cmd = BusCommand::Dump { bus: "sim://x".into(), count: None, timeout: Some(-1.0) };
        let e = run(cmd, &mut Vec::new()).unwrap_err();
        assert_eq!(e.to_string(), "bad --timeout '-1': expected a non-negative number of seconds");
    }
}
