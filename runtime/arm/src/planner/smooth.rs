//! Local refinement of a grid path by coordinate descent on its interior waypoints.
//!
//! A grid path can only bend at grid nodes. Nudging single waypoint coordinates by a shrinking
//! step (1, 0.5, 0.25, 0.1, 0.05 degrees) and keeping every nudge that lowers the cost of the
//! two adjacent segments lets the path settle into the continuous torque valley. Every
//! accepted nudge keeps the joint range, the step bound and the torque limit, and the path
//! cost never increases, so refinement can only improve on the grid result.

use nalgebra::Vector3;

use super::path::{pitch_step, segment_max_torque, simpson_with};
use crate::kinematics::statics::TorqueField;

/// The constraints a refined waypoint must keep.
pub(crate) struct Bounds {
    /// Lower pitch-joint limits, degrees.
    pub min: Vector3<f64>,
    /// Upper pitch-joint limits, degrees.
    pub max: Vector3<f64>,
    /// Largest joint change per step, degrees.
    pub max_step: f64,
    /// The torque limit, N m (checked by sampling on segments that touch an endpoint).
    pub limit: f64,
    /// The limit minus the chord margin of a `max_step` segment: interior waypoints stay under
    /// it, so segments between them cannot exceed `limit`.
    pub inner_limit: f64,
}

/// Nudge sizes in degrees, coarse to fine.
const NUDGES: [f64; 5] = [1.0, 0.5, 0.25, 0.1, 0.05];

/// Refines `path` in place (its first and last points stay fixed), with at most `passes`
/// sweeps per nudge size.
pub(crate) fn smooth(field: &TorqueField, b: &Bounds, path: &mut [Vector3<f64>], passes: usize) {
    let n = path.len();
    if n < 3 {
        return;
    }
    let mut dens: Vec<f64> = path.iter().map(|p| field.cost_density(p)).collect();
    let seg =
        |a: &Vector3<f64>, c: &Vector3<f64>, fa: f64, fc: f64| simpson_with(field, a, c, pitch_step(a, c), fa, fc);
    let mut segc: Vec<f64> = (0..n - 1).map(|i| seg(&path[i], &path[i + 1], dens[i], dens[i + 1])).collect();
    for delta in NUDGES {
        for _ in 0..passes {
            let mut improved = false;
            for i in 1..n - 1 {
                for axis in 0..3 {
                    for sign in [1.0, -1.0] {
                        let mut cand = path[i];
                        cand[axis] += sign * delta;
                        let (prev, next) = (path[i - 1], path[i + 1]);
                        if !admissible(field, b, &cand, &prev, &next, i == 1, i == n - 2) {
                            continue;
                        }
                        let fc = field.cost_density(&cand);
                        let before = segc[i - 1] + segc[i];
                        let s1 = seg(&prev, &cand, dens[i - 1], fc);
                        let s2 = seg(&cand, &next, fc, dens[i + 1]);
                        if s1 + s2 < before - 1e-15 {
                            path[i] = cand;
                            dens[i] = fc;
                            segc[i - 1] = s1;
                            segc[i] = s2;
                            improved = true;
                        }
                    }
                }
            }
            if !improved {
                break;
            }
        }
    }
}

/// Whether `cand` may replace a waypoint between `prev` and `next`; `prev_is_end` /
/// `next_is_end` say the neighbour is the fixed start or goal, whose torque may sit right at
/// the limit, so those segments are checked by sampling instead of by the chord margin.
fn admissible(
    field: &TorqueField,
    b: &Bounds,
    cand: &Vector3<f64>,
    prev: &Vector3<f64>,
    next: &Vector3<f64>,
    prev_is_end: bool,
    next_is_end: bool,
) -> bool {
    for k in 0..3 {
        if !(cand[k] >= b.min[k] && cand[k] <= b.max[k]) {
            return false;
        }
    }
    if pitch_step(prev, cand) > b.max_step || pitch_step(cand, next) > b.max_step {
        return false;
    }
    let t = field.max_abs(cand);
    if t.is_nan() || t > b.inner_limit {
        return false;
    }
    let ends_ok = |end: &Vector3<f64>| segment_max_torque(field, end, cand) <= b.limit;
    (!prev_is_end || ends_ok(prev)) && (!next_is_end || ends_ok(next))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ArmModel, Payload};
    use crate::planner::path::simpson;

    fn cost(field: &TorqueField, p: &[Vector3<f64>]) -> f64 {
        p.windows(2).map(|w| simpson(field, &w[0], &w[1], pitch_step(&w[0], &w[1]))).sum()
    }

    #[test]
    fn smoothing_never_raises_cost_and_keeps_constraints() {
        let m = ArmModel::default();
        let f = TorqueField::new(&m, Payload::Truss);
        let b = Bounds {
            min: Vector3::new(-90.0, -150.0, -90.0),
            max: Vector3::new(90.0, 30.0, 90.0),
            max_step: 2.0,
            limit: m.torque_limit_nm,
            inner_limit: m.torque_limit_nm - f.chord_margin(2.0),
        };
        // A straight 2-degree staircase in the elbow only.
        let mut p: Vec<Vector3<f64>> = (0..=20).map(|k| Vector3::new(40.0, -120.0 + 2.0 * k as f64, -30.0)).collect();
        let before = cost(&f, &p);
        let (first, last) = (p[0], p[20]);
        smooth(&f, &b, &mut p, 20);
        let after = cost(&f, &p);
        assert!(after <= before, "{after} > {before}");
        assert_eq!((p[0], p[20]), (first, last));
        for w in p.windows(2) {
            assert!(pitch_step(&w[0], &w[1]) <= 2.0);
        }
        assert!(p.iter().all(|q| f.max_abs(q) <= m.torque_limit_nm));
    }
}
