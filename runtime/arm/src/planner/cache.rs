//! Memoised planning for repeated motions.
//!
//! A simulated testbed plans the same few motions over and over (feeder to hand-over, hand-over
//! to cradle k, with one of three payloads), always between the same IK-computed
//! configurations. [`PlanCache`] remembers each result, failures included, keyed on the exact
//! bits of both endpoints and the payload, so a repeated motion costs one hash lookup and a
//! clone. Keys are exact, so a hit always returns a path whose endpoints are exactly the
//! requested ones; configurations that differ in the last bit miss.

use std::collections::HashMap;

use nalgebra::Vector4;

use super::{Plan, Planner};
use crate::config::Payload;
use crate::error::ArmError;

type Key = ([u64; 4], [u64; 4], Payload);

/// A [`Planner`] with a bounded memo of its results.
#[derive(Debug, Clone)]
pub struct PlanCache {
    planner: Planner,
    capacity: usize,
    entries: HashMap<Key, Result<Plan, ArmError>>,
    hits: u64,
    misses: u64,
}

impl PlanCache {
    /// A cache in front of `planner` holding at most `capacity` results (at least 1). When it
    /// is full it is emptied and refilled, which keeps behaviour deterministic and memory
    /// bounded; a testbed needs a few dozen distinct motions per arm.
    pub fn new(planner: Planner, capacity: usize) -> Self {
        PlanCache { planner, capacity: capacity.max(1), entries: HashMap::new(), hits: 0, misses: 0 }
    }

    /// The planner behind the cache.
    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// Same as [`Planner::plan`], answered from the cache when the exact motion was planned
    /// before.
    pub fn plan(&mut self, from: &Vector4<f64>, to: &Vector4<f64>, payload: Payload) -> Result<Plan, ArmError> {
        let key = (bits(from), bits(to), payload);
        if let Some(r) = self.entries.get(&key) {
            self.hits += 1;
            return r.clone();
        }
        self.misses += 1;
        let result = self.planner.plan(from, to, payload);
        if self.entries.len() >= self.capacity {
            self.entries.clear();
        }
        self.entries.insert(key, result.clone());
        result
    }

    /// Number of lookups answered from the cache.
    pub fn hits(&self) -> u64 {
        self.hits
    }

    /// Number of lookups that ran the planner.
    pub fn misses(&self) -> u64 {
        self.misses
    }

    /// Number of remembered results.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether nothing is remembered.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Forgets every result.
    pub fn clear(&mut self) {
        self.entries.clear();
    }
}

/// Exact bits of each coordinate; adding 0.0 maps -0.0 to 0.0 so both spell one key.
fn bits(q: &Vector4<f64>) -> [u64; 4] {
    [0, 1, 2, 3].map(|k| (q[k] + 0.0).to_bits())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_motion_hits() {
        let mut c = PlanCache::new(Planner::default(), 8);
        let a = Vector4::new(0.0, 60.0, -120.0, -30.0);
        let b = Vector4::new(20.0, 40.0, -90.0, -40.0);
        let p1 = c.plan(&a, &b, Payload::Node).unwrap();
        let p2 = c.plan(&a, &b, Payload::Node).unwrap();
        assert_eq!(p1, p2);
        assert_eq!((c.hits(), c.misses(), c.len()), (1, 1, 1));
        let neg = Vector4::new(-0.0, 60.0, -120.0, -30.0);
        c.plan(&neg, &b, Payload::Node).unwrap();
        assert_eq!(c.hits(), 2);
        // A different payload is a different motion.
        c.plan(&a, &b, Payload::Truss).unwrap();
        assert_eq!(c.misses(), 2);
        // Failures are remembered too.
        let bad = Vector4::new(0.0, 0.0, 0.0, 0.0);
        assert!(c.plan(&a, &bad, Payload::Truss).is_err());
        assert!(c.plan(&a, &bad, Payload::Truss).is_err());
        assert_eq!(c.hits(), 3);
    }

    #[test]
    fn capacity_bounds_memory() {
        let mut c = PlanCache::new(Planner::default(), 2);
        let a = Vector4::new(0.0, 60.0, -120.0, -30.0);
        for k in 0..5 {
            let b = Vector4::new(k as f64, 60.0, -120.0, -30.0);
            c.plan(&a, &b, Payload::None).unwrap();
            assert!(c.len() <= 2);
        }
    }
}
