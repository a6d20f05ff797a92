//! Configuration of a simulated bus: bitrate, clock mode, seeded faults, limits.

use crate::timing::{BitTiming, DEFAULT_BITRATE, Stuffing};

/// Who advances a simulated bus's clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ClockMode {
    /// Only the owner advances time (`SimBus::advance_to`); `recv` returns what has already been
    /// delivered and ignores its timeout. This is what the deterministic simulator uses.
    #[default]
    Manual,
    /// `recv` advances simulated time itself: it transmits pending frames until one arrives for
    /// the caller, then (if none did) lets the timeout pass in simulated time. Never waits on the
    /// wall clock. Used by the process-wide network behind `sim://NAME` URIs, so buses opened
    /// from the CLI or a lone runtime work without a simulator driving them.
    OnDemand,
}

/// Seeded fault injection. Loss and delay draw from separate random streams, so enabling one
/// does not change the pattern of the other.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultConfig {
    /// Probability (0.0-1.0) that a transmitted frame reaches no receiver. The frame still
    /// occupies the bus for its duration, like a frame destroyed by noise.
    pub loss_probability: f64,
    /// Each sent frame is held back at its sender by a uniformly drawn extra delay in
    /// `0..=max_extra_delay_us` before it enters arbitration (like retransmissions after
    /// errors). Frames of one sender stay in order, so a delayed frame also holds back the
    /// frames queued behind it.
    pub max_extra_delay_us: u64,
}

impl FaultConfig {
    /// Checks the probability is a number in 0.0..=1.0.
    pub fn validate(&self) -> Result<(), String> {
        let p = self.loss_probability;
        if !(0.0..=1.0).contains(&p) {
            return Err(format!("loss probability {p} is not between 0 and 1"));
        }
        Ok(())
    }
}

/// Everything that defines one simulated bus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimBusConfig {
    /// Bits per second (default 1 Mbit/s, as on every testbed bus).
    pub bitrate: u32,
    /// How stuff bits are counted (default: the frame's actual stuffing).
    pub stuffing: Stuffing,
    /// Who advances the clock.
    pub clock: ClockMode,
    /// Seed of the fault-injection random streams.
    pub seed: u64,
    /// Faults to inject.
    pub faults: FaultConfig,
    /// Length of a bus-load measurement window in microseconds (default 10 ms, one sim tick).
    pub load_window_us: u64,
    /// Frames an endpoint may hold unread before new ones are dropped (like a socket buffer).
    pub rx_queue_limit: usize,
    /// Frames an endpoint may have waiting to transmit before `send` fails.
    pub tx_queue_limit: usize,
}

impl Default for SimBusConfig {
    fn default() -> Self {
        SimBusConfig {
            bitrate: DEFAULT_BITRATE,
            stuffing: Stuffing::Actual,
            clock: ClockMode::Manual,
            seed: 0,
            faults: FaultConfig::default(),
            load_window_us: 10_000,
            rx_queue_limit: 65_536,
            tx_queue_limit: 4_096,
        }
    }
}

impl SimBusConfig {
    /// The default configuration with the clock advanced on demand (see [`ClockMode`]).
    pub fn on_demand() -> Self {
        SimBusConfig { clock: ClockMode::OnDemand, ..SimBusConfig::default() }
    }

    /// Checks every field, returning the bit timing it implies.
    pub fn validate(&self) -> Result<BitTiming, String> {
        let timing = BitTiming::new(self.bitrate, self.stuffing)
            .ok_or_else(|| format!("bitrate {} is not between 1 and 10^9", self.bitrate))?;
        self.faults.validate()?;
        if self.load_window_us == 0 {
            return Err("load window must be longer than 0 us".to_string());
        }
        if self.rx_queue_limit == 0 || self.tx_queue_limit == 0 {
            return Err("queue limits must be at least 1".to_string());
        }
        Ok(timing)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_rejects_nonsense() {
        assert!(SimBusConfig::default().validate().is_ok());
        let bad = SimBusConfig { bitrate: 0, ..SimBusConfig::default() };
        assert!(bad.validate().unwrap_err().contains("bitrate 0"));
        let bad = SimBusConfig {
            faults: FaultConfig { loss_probability: f64::NAN, max_extra_delay_us: 0 },
            ..SimBusConfig::default()
        };
        assert!(bad.validate().unwrap_err().contains("loss probability"));
        let bad = SimBusConfig { load_window_us: 0, ..SimBusConfig::default() };
        assert!(bad.validate().is_err());
    }
}
