//! A virtual CKBot module that answers on a bus like a real one: heartbeats, a 60 Hz servo
//! loop moving toward the set-point at a fixed speed, position reports, slack on 9001.
//!
//! It runs only when ticked with the current time, and all its arithmetic is on integers
//! (position in millionths of a hundredth of a degree), so a simulation is exactly repeatable.
//!
//! Servo reality is optional ([`ServoReality`]): a first-order lag toward the set-point (on
//! top of the speed limit), uniform noise on the reported positions, and lost frames (reports
//! and heartbeats the module sends, set-points it receives), all drawn from a seeded random
//! stream, so a lagging, noisy module repeats exactly too.

use std::time::Duration;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::CkbotError;
use super::nodes::{HEARTBEAT_PERIOD_US, SERVO_UPDATE_HZ};
use super::protocol::{CkbotMessage, FN_SET_POSITION, MAX_TYPE_LEN, SetPoint, can_id};
use crate::bus::CanBus;
use crate::filter::CanFilter;
use crate::frame::CanFrame;

/// Position unit: 1e-6 centidegree, so `speed [centideg/s] * dt [us]` is exact.
const MICRO: i64 = 1_000_000;
/// A tick this many servo periods late sends one report, not a burst.
const MAX_REPORT_BURST: u64 = 60;

/// How a virtual module behaves.
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualModuleConfig {
    /// Node id.
    pub node: u8,
    /// Heartbeat type string (at most 8 bytes).
    pub module_type: String,
    /// Speed toward the set-point, degrees per second.
    pub speed_deg_per_s: f64,
    /// Start position, hundredths of a degree.
    pub initial_centideg: i16,
    /// Heartbeat period (default 1 s).
    pub heartbeat_period_us: u64,
    /// Servo loop and report rate (default 60 Hz).
    pub update_hz: u32,
    /// Report on every servo update even when the position did not change (a real module's
    /// behaviour; a large simulation turns it off to report only motion).
    pub report_when_idle: bool,
    /// Lag, noise and frame loss (none by default).
    pub reality: ServoReality,
}

/// How far a virtual module departs from an ideal servo. The default is ideal.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ServoReality {
    /// Time constant of a first-order lag toward the set-point, microseconds (0 = none): each
    /// servo update of `dt` closes `dt / (lag + dt)` of the remaining distance, at most the
    /// speed limit.
    pub lag_us: u64,
    /// Reported positions carry uniform noise of up to this many hundredths of a degree.
    pub noise_centideg: u16,
    /// Probability that a frame the module sends (position report, heartbeat) is lost.
    pub send_loss: f64,
    /// Probability that a set-point sent to the module is lost.
    pub command_loss: f64,
    /// Seed of the noise and loss (mixed with the node id).
    pub seed: u64,
}

impl ServoReality {
    fn check(&self) -> Result<(), CkbotError> {
        for (what, p) in [("send loss", self.send_loss), ("command loss", self.command_loss)] {
            if !(0.0..=1.0).contains(&p) {
                return Err(CkbotError::Config(format!("{what} {p} is not a probability between 0 and 1")));
            }
        }
        Ok(())
    }

    fn is_ideal(&self) -> bool {
        self.noise_centideg == 0 && self.send_loss == 0.0 && self.command_loss == 0.0
    }
}

impl VirtualModuleConfig {
    /// Defaults for `node`: its standard module type, 90 deg/s, starting at 0.
    pub fn new(node: u8) -> Self {
        VirtualModuleConfig {
            node,
            module_type: super::nodes::module_type_of(node).unwrap_or(super::nodes::module_types::JOINT).to_string(),
            speed_deg_per_s: 90.0,
            initial_centideg: 0,
            heartbeat_period_us: HEARTBEAT_PERIOD_US,
            update_hz: SERVO_UPDATE_HZ,
            report_when_idle: true,
            reality: ServoReality::default(),
        }
    }
}

/// A simulated CKBot module attached to a bus endpoint.
#[derive(Debug)]
pub struct VirtualCkbot<B: CanBus> {
    bus: B,
    config: VirtualModuleConfig,
    speed_centideg_per_s: i64,
    position: i64,
    last_reported: Option<i64>,
    target: Option<i64>,
    slack: bool,
    started_us: Option<u64>,
    last_update_us: u64,
    updates_done: u64,
    next_heartbeat_us: u64,
    /// The heartbeat frame (the same every time).
    heartbeat: CanFrame,
    /// The random stream of noise and loss (absent for an ideal module).
    rng: Option<Pcg64Mcg>,
    lost: u64,
}

impl<B: CanBus> VirtualCkbot<B> {
    /// A module on `bus`; it listens only to its own set-position id.
    pub fn new(mut bus: B, config: VirtualModuleConfig) -> Result<Self, CkbotError> {
        if config.module_type.len() > MAX_TYPE_LEN {
            return Err(CkbotError::ModuleType(config.module_type));
        }
        let speed = config.speed_deg_per_s;
        if !speed.is_finite() || !(0.0..=100_000.0).contains(&speed) {
            return Err(CkbotError::Config(format!("speed {speed} deg/s is not between 0 and 100000")));
        }
        if config.update_hz == 0 || config.heartbeat_period_us == 0 {
            return Err(CkbotError::Config("update rate and heartbeat period must be above 0".to_string()));
        }
        config.reality.check()?;
        let rng = (!config.reality.is_ideal())
            .then(|| Pcg64Mcg::seed_from_u64(config.reality.seed ^ (u64::from(config.node) << 32)));
        let own = can_id(FN_SET_POSITION, config.node).raw();
        // Checked to fit 11 bits by construction of the id.
        bus.set_filters(&[CanFilter::standard(own as u16)])?;
        let heartbeat =
            CkbotMessage::Heartbeat { node: config.node, module_type: config.module_type.clone() }.to_frame()?;
        Ok(VirtualCkbot {
            bus,
            // Range-checked above; rounding to whole centidegrees per second.
            speed_centideg_per_s: (speed * 100.0).round() as i64,
            position: i64::from(config.initial_centideg) * MICRO,
            last_reported: None,
            target: None,
            slack: false,
            started_us: None,
            last_update_us: 0,
            updates_done: 0,
            next_heartbeat_us: 0,
            heartbeat,
            rng,
            lost: 0,
            config,
        })
    }

    /// Runs the module up to `now_us` (the bus's timebase): applies received set-points at
    /// their arrival times, performs every servo update due (each sends a position report),
    /// and sends the heartbeat when due. The first tick starts the schedule.
    pub fn tick(&mut self, now_us: u64) -> Result<(), CkbotError> {
        let start = *self.started_us.get_or_insert_with(|| {
            self.last_update_us = now_us;
            self.next_heartbeat_us = now_us;
            now_us
        });
        // (A tick brings a module a few set-points at most: no allocation for them.)
        let mut commands: smallvec::SmallVec<[(u64, SetPoint); 4]> = smallvec::SmallVec::new();
        while let Some(rx) = self.bus.recv(Some(Duration::ZERO))? {
            if let Ok(Some(CkbotMessage::SetPosition { node, set_point })) = CkbotMessage::from_frame(&rx.frame)
                && node == self.config.node
                && !self.lose(self.config.reality.command_loss)
            {
                commands.push((rx.timestamp_us, set_point));
            }
        }
        let mut commands = commands.into_iter().peekable();
        let hz = u64::from(self.config.update_hz);
        let update_time = |k: u64| start + k.saturating_mul(1_000_000) / hz;
        let due = (now_us.saturating_sub(start)).saturating_mul(hz) / 1_000_000;
        let first_reported = due.saturating_sub(MAX_REPORT_BURST);
        while self.updates_done < due {
            // At rest with its position reported, the updates before the next set-point
            // change nothing (a module idle since its last tick has many): count them at once,
            // up to one whose time is still before the set-point's arrival.
            if self.idle_until_us().is_some() {
                let before_next = match commands.peek() {
                    Some((ts, _)) => (ts.saturating_sub(start)).saturating_mul(hz) / 1_000_000,
                    None => due + 1,
                };
                let to = before_next.saturating_sub(1).min(due);
                if to > self.updates_done {
                    self.updates_done = to;
                    self.last_update_us = update_time(to);
                    continue;
                }
            }
            let k = self.updates_done + 1;
            let t = update_time(k);
            while let Some((_, sp)) = commands.next_if(|(ts, _)| *ts <= t) {
                self.apply(sp);
            }
            self.step(t - self.last_update_us);
            self.last_update_us = t;
            self.updates_done = k;
            if k > first_reported && (self.config.report_when_idle || self.last_reported != Some(self.position)) {
                self.report()?;
            }
        }
        for (_, sp) in commands {
            self.apply(sp);
        }
        if self.next_heartbeat_us <= now_us {
            if !self.lose(self.config.reality.send_loss) {
                self.bus.send(&self.heartbeat)?;
            }
            let period = self.config.heartbeat_period_us;
            let missed = (now_us - self.next_heartbeat_us) / period;
            self.next_heartbeat_us += (missed + 1) * period;
        }
        Ok(())
    }

    fn apply(&mut self, sp: SetPoint) {
        match sp {
            SetPoint::Slack => {
                self.slack = true;
                self.target = None;
            }
            SetPoint::Position(c) => {
                self.slack = false;
                self.target = Some(i64::from(c) * MICRO);
            }
        }
    }

    /// Draws whether a frame is lost (never without a random stream).
    fn lose(&mut self, p: f64) -> bool {
        let lost = p > 0.0 && self.rng.as_mut().is_some_and(|r| r.random_bool(p));
        if lost {
            self.lost += 1;
        }
        lost
    }

    fn step(&mut self, dt_us: u64) {
        let Some(target) = self.target else { return };
        let dt = i64::try_from(dt_us).unwrap_or(i64::MAX);
        let max_move = self.speed_centideg_per_s.saturating_mul(dt);
        let diff = target - self.position;
        let lag = i64::try_from(self.config.reality.lag_us).unwrap_or(i64::MAX);
        let want = if lag == 0 {
            diff
        } else {
            // dt / (lag + dt) of the way; the quotient is at most |diff|, so it fits.
            let part = i128::from(diff) * i128::from(dt) / (i128::from(lag) + i128::from(dt));
            let part = part as i64;
            // An exponential approach never arrives: the last millionths go at once.
            if part == 0 { diff } else { part }
        };
        self.position += want.clamp(-max_move, max_move);
    }

    fn report(&mut self) -> Result<(), CkbotError> {
        self.last_reported = Some(self.position);
        let noise = i16::try_from(self.config.reality.noise_centideg).unwrap_or(i16::MAX);
        let jitter = match self.rng.as_mut() {
            Some(r) if noise > 0 => r.random_range(-noise..=noise),
            _ => 0,
        };
        let centidegrees = self.position_centideg().saturating_add(jitter);
        if self.lose(self.config.reality.send_loss) {
            return Ok(());
        }
        let msg = CkbotMessage::PositionReport { node: self.config.node, centidegrees };
        self.bus.send(&msg.to_frame()?)?;
        Ok(())
    }

    /// While nothing is sent to the module, the time before which its ticks do nothing but
    /// count the servo updates that pass (an idle module at its set-point, its position already
    /// reported): its next heartbeat. `None` when a tick may do more (it is moving, has a
    /// position to report, reports when idle, or has not started).
    pub fn idle_until_us(&self) -> Option<u64> {
        let at_rest = self.target.is_none_or(|t| t == self.position);
        let reported = !self.config.report_when_idle && self.last_reported == Some(self.position);
        (self.started_us.is_some() && at_rest && reported).then_some(self.next_heartbeat_us)
    }

    /// What [`tick`](Self::tick) does at `now_us` for a module idle until later
    /// ([`idle_until_us`](Self::idle_until_us)) with nothing to read: it counts the servo
    /// updates due, which change nothing. (Counting them now, not at the next full tick, keeps
    /// a set-point that arrives later from being applied at an update that has passed.)
    pub fn idle_tick(&mut self, now_us: u64) {
        let Some(start) = self.started_us else { return };
        let hz = u64::from(self.config.update_hz);
        let due = (now_us.saturating_sub(start)).saturating_mul(hz) / 1_000_000;
        if self.updates_done < due {
            self.updates_done = due;
            self.last_update_us = start + due.saturating_mul(1_000_000) / hz;
        }
    }

    /// Frames lost so far (sent and received, by [`ServoReality`]).
    pub fn lost_frames(&self) -> u64 {
        self.lost
    }

    /// Current position, hundredths of a degree (rounded).
    pub fn position_centideg(&self) -> i16 {
        let c = (self.position + self.position.signum() * MICRO / 2) / MICRO;
        // Positions stay within the i16 set-point range; clamp for safety anyway.
        c.clamp(i64::from(i16::MIN), i64::from(i16::MAX)) as i16
    }

    /// Whether the module is slack.
    pub fn is_slack(&self) -> bool {
        self.slack
    }

    /// The set-point being moved to, hundredths of a degree.
    pub fn target_centideg(&self) -> Option<i16> {
        self.target.map(|t| (t / MICRO) as i16)
    }

    /// Node id.
    pub fn node(&self) -> u8 {
        self.config.node
    }

    /// The bus, to look at.
    pub fn bus(&self) -> &B {
        &self.bus
    }

    /// The bus.
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// Unwraps the bus.
    pub fn into_inner(self) -> B {
        self.bus
    }
}
