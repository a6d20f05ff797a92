//! Scheduling the yaw joint along a planned pitch path.
//!
//! The yaw produces no torque, so it only matters through the path length: a step costs
//! `sum(tau^2) * max(pitch change, yaw change)`. For a fixed pitch path this is a small linear
//! program with an exact greedy solution:
//!
//! - if the pitch path is at least as long as the yaw change `Y`, spreading the yaw in
//!   proportion to each step's pitch change never makes the yaw the largest change, so the yaw
//!   is free and the cost is the pitch path's cost;
//! - otherwise every step carries as much yaw as its pitch change (still free) and the
//!   remaining yaw is turned on the spot at the waypoint with the smallest `sum(tau^2)`, in
//!   pure-yaw steps of at most the step bound.
//!
//! The yaw is monotone between its endpoint values, so it stays inside its joint range.

use nalgebra::{Vector3, Vector4};

use super::path::pitch_step;
use crate::kinematics::statics::TorqueField;

/// Joins a pitch path with a yaw schedule from `yaw0` to `yaw1`; the result starts at
/// `(yaw0, path[0])` and ends exactly at `(yaw1, path[last])`.
pub(crate) fn schedule_yaw(
    field: &TorqueField,
    path: &[Vector3<f64>],
    yaw0: f64,
    yaw1: f64,
    max_step: f64,
) -> Vec<Vector4<f64>> {
    let Some(first) = path.first() else {
        return Vec::new();
    };
    let with = |yaw: f64, p: &Vector3<f64>| Vector4::new(yaw, p.x, p.y, p.z);
    let (lo, hi) = (yaw0.min(yaw1), yaw0.max(yaw1));
    let total = yaw1 - yaw0;
    let sign = total.signum();
    let steps: Vec<f64> = path.windows(2).map(|w| pitch_step(&w[0], &w[1])).collect();
    let pitch_len: f64 = steps.iter().sum();
    let mut out = Vec::with_capacity(path.len() + 2);
    if total == 0.0 {
        out.extend(path.iter().map(|p| with(yaw0, p)));
    } else if pitch_len >= total.abs() {
        let mut done = 0.0;
        out.push(with(yaw0, first));
        for (p, s) in path[1..].iter().zip(&steps) {
            done += s;
            out.push(with((yaw0 + total * done / pitch_len).clamp(lo, hi), p));
        }
    } else {
        let extra = total.abs() - pitch_len;
        let rest = path
            .iter()
            .enumerate()
            .map(|(i, p)| (i, field.cost_density(p)))
            .fold((0, f64::INFINITY), |best, (i, d)| if d < best.1 { (i, d) } else { best })
            .0;
        let turns = ((extra / max_step).ceil() as usize).clamp(1, 1_000_000);
        let mut yaw = yaw0;
        for (i, p) in path.iter().enumerate() {
            if i > 0 {
                yaw = (yaw + sign * steps[i - 1]).clamp(lo, hi);
            }
            out.push(with(yaw, p));
            if i == rest {
                for _ in 0..turns {
                    yaw = (yaw + sign * extra / turns as f64).clamp(lo, hi);
                    out.push(with(yaw, p));
                }
            }
        }
    }
    if let Some(last) = out.last_mut() {
        last[0] = yaw1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ArmModel, Payload};
    use crate::planner::path::step_length;

    fn field() -> TorqueField {
        TorqueField::new(&ArmModel::default(), Payload::None)
    }

    #[test]
    fn yaw_rides_free_on_a_long_pitch_path() {
        // Pitch path of 10 steps of 2 degrees (20 degrees), yaw change 10: 1 degree per step.
        let p: Vec<_> = (0..=10).map(|k| Vector3::new(2.0 * k as f64, 0.0, 0.0)).collect();
        let q = schedule_yaw(&field(), &p, 5.0, 15.0, 2.0);
        assert_eq!(q.len(), 11);
        assert_eq!(q[0][0], 5.0);
        assert_eq!(q[10][0], 15.0);
        for w in q.windows(2) {
            assert!((w[1][0] - w[0][0] - 1.0).abs() < 1e-12);
            assert!((step_length(&w[0], &w[1]) - 2.0).abs() < 1e-12);
        }
    }

    #[test]
    fn extra_yaw_turns_where_the_torque_is_least() {
        // Pitch path from stretched (0,0,0) to straight up (90,0,0) in 45 steps of 2 degrees;
        // a yaw change of -100 needs 10 extra degrees, turned at the zero-torque end.
        let p: Vec<_> = (0..=45).map(|k| Vector3::new(2.0 * k as f64, 0.0, 0.0)).collect();
        let q = schedule_yaw(&field(), &p, 50.0, -50.0, 2.0);
        assert_eq!(q.first().unwrap()[0], 50.0);
        assert_eq!(q.last().unwrap()[0], -50.0);
        assert_eq!(q.len(), 46 + 5);
        // The five pure-yaw steps are all at the last pitch configuration.
        for w in q[45..].windows(2) {
            assert_eq!(w[0].fixed_rows::<3>(1), w[1].fixed_rows::<3>(1));
            assert!((w[0][0] - w[1][0] - 2.0).abs() < 1e-9);
        }
        assert!(q.windows(2).all(|w| step_length(&w[0], &w[1]) <= 2.0 + 1e-9));
    }

    #[test]
    fn yaw_only_move() {
        let p = vec![Vector3::new(10.0, -20.0, 30.0)];
        let q = schedule_yaw(&field(), &p, 0.0, 7.0, 2.0);
        assert_eq!(q.len(), 5); // 4 steps of 1.75 degrees
        assert_eq!(q[4], Vector4::new(7.0, 10.0, -20.0, 30.0));
    }
}
