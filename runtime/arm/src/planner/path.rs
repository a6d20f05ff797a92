//! Joint-space paths: step length, cost integration, straight paths and verification.
//!
//! A path is a list of joint configurations joined by straight joint-space segments. The
//! length of a segment is its largest joint change in degrees (the Chebyshev distance, issue
//! 8's "largest joint change of each step"), and the cost is `integral of sum(tau^2) ds`, which
//! each segment integrates with Simpson's rule (ends and midpoint). The unit is N^2 m^2 deg.

use nalgebra::{Vector3, Vector4};

use crate::config::{ArmModel, Payload};
use crate::kinematics::statics::TorqueField;

/// Spacing (degrees of the largest joint change) at which [`path_max_torque`] and the planner's
/// final check sample each segment. Between samples a torque can exceed the sampled maximum by
/// at most `K s^2 / 8` (see `TorqueField::chord_margin`), about 5e-7 N m for the nominal arm.
pub const SAMPLE_DEG: f64 = 0.1;

/// The pitch joints `(q2, q3, q4)` of a configuration; only they produce torque.
pub(crate) fn pitch(q: &Vector4<f64>) -> Vector3<f64> {
    Vector3::new(q[1], q[2], q[3])
}

/// Largest joint change between two configurations, degrees.
pub fn step_length(a: &Vector4<f64>, b: &Vector4<f64>) -> f64 {
    (b - a).amax()
}

/// Largest pitch-joint change, degrees.
pub(crate) fn pitch_step(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    (b - a).amax()
}

/// Simpson estimate of `integral sum(tau^2) ds` over the straight segment between two pitch
/// triples, given the segment length `len` and the cost densities at its ends.
pub(crate) fn simpson(field: &TorqueField, a: &Vector3<f64>, b: &Vector3<f64>, len: f64) -> f64 {
    simpson_with(field, a, b, len, field.cost_density(a), field.cost_density(b))
}

/// [`simpson`] with the end densities already known (the planner caches them).
pub(crate) fn simpson_with(field: &TorqueField, a: &Vector3<f64>, b: &Vector3<f64>, len: f64, fa: f64, fb: f64) -> f64 {
    if len == 0.0 {
        return 0.0;
    }
    let fm = field.cost_density(&((a + b) * 0.5));
    len * (fa + 4.0 * fm + fb) / 6.0
}

/// Path cost `integral sum(tau^2) ds` (N^2 m^2 deg) of a joint path carrying `payload`, with
/// `ds` the largest joint change; a path of fewer than two points costs 0.
pub fn path_cost(model: &ArmModel, path: &[Vector4<f64>], payload: Payload) -> f64 {
    let field = TorqueField::new(model, payload);
    path.windows(2).map(|w| simpson(&field, &pitch(&w[0]), &pitch(&w[1]), step_length(&w[0], &w[1]))).sum()
}

/// Largest absolute static torque (N m) along a path, sampling every segment at least every
/// [`SAMPLE_DEG`] degrees; NaN if the path contains NaN.
pub fn path_max_torque(model: &ArmModel, path: &[Vector4<f64>], payload: Payload) -> f64 {
    let field = TorqueField::new(model, payload);
    let mut worst = match path.first() {
        Some(q) => field.max_abs(&pitch(q)),
        None => return 0.0,
    };
    for w in path.windows(2) {
        worst = worst.max(segment_max_torque(&field, &pitch(&w[0]), &pitch(&w[1])));
        if worst.is_nan() {
            return f64::NAN;
        }
    }
    worst
}

/// Largest sampled absolute torque on the straight pitch segment `a..b` (ends included).
pub(crate) fn segment_max_torque(field: &TorqueField, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let len = pitch_step(a, b);
    // The sample count is bounded because the planner only checks short segments; a NaN
    // length gives 1 sample and a NaN torque.
    let n = ((len / SAMPLE_DEG).ceil() as usize).clamp(1, 1_000_000);
    let mut worst = field.max_abs(a).max(field.max_abs(b));
    for k in 1..n {
        let p = a + (b - a) * (k as f64 / n as f64);
        let t = field.max_abs(&p);
        if t.is_nan() {
            return f64::NAN;
        }
        worst = worst.max(t);
    }
    worst
}

/// The straight joint-space path from `from` to `to`, cut into equal steps of at most
/// `max_step_deg` in every joint (but never more than 1,000,000 steps, so absurd inputs cannot
/// exhaust memory); the endpoints are exactly `from` and `to`. Identical endpoints give the
/// one-point path `[from]`.
pub fn linear_path(from: &Vector4<f64>, to: &Vector4<f64>, max_step_deg: f64) -> Vec<Vector4<f64>> {
    let len = step_length(from, to);
    if len.is_nan() || len <= 0.0 || max_step_deg.is_nan() || max_step_deg <= 0.0 {
        return vec![*from];
    }
    let n = ((len / max_step_deg).ceil() as usize).clamp(1, 1_000_000);
    let mut path: Vec<Vector4<f64>> = (0..n).map(|k| from + (to - from) * (k as f64 / n as f64)).collect();
    path.push(*to);
    path
}

/// Checks a finished path: every point inside the joint range, every step at most
/// `max_step_deg`, and the sampled torque never above the limit. Returns the sampled maximum
/// torque, or a one-line reason.
pub(crate) fn verify(
    model: &ArmModel,
    field: &TorqueField,
    path: &[Vector4<f64>],
    max_step_deg: f64,
) -> Result<f64, String> {
    for q in path {
        model.check_joints(q).map_err(|e| e.to_string())?;
    }
    for w in path.windows(2) {
        let s = step_length(&w[0], &w[1]);
        if s.is_nan() || s > max_step_deg + 1e-9 {
            return Err(format!("a step of {s} deg exceeds {max_step_deg} deg"));
        }
    }
    let mut worst = path.first().map_or(0.0, |q| field.max_abs(&pitch(q)));
    for w in path.windows(2) {
        worst = worst.max(segment_max_torque(field, &pitch(&w[0]), &pitch(&w[1])));
    }
    if worst.is_nan() || worst > model.torque_limit_nm {
        return Err(format!("the path needs {worst} N m, above the limit {}", model.torque_limit_nm));
    }
    Ok(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_path_has_exact_ends_and_short_steps() {
        let a = Vector4::new(0.0, 60.0, -120.0, -30.0);
        let b = Vector4::new(60.0, 20.0, -40.0, -70.0);
        let p = linear_path(&a, &b, 2.0);
        assert_eq!(p.first(), Some(&a));
        assert_eq!(p.last(), Some(&b));
        // The elbow moves 80 degrees: 40 steps of exactly 2 degrees, 41 points.
        assert_eq!(p.len(), 41);
        assert!(p.windows(2).all(|w| step_length(&w[0], &w[1]) <= 2.0 + 1e-12));
        assert_eq!(linear_path(&a, &a, 2.0), vec![a]);
    }

    #[test]
    fn cost_of_a_pure_yaw_move_by_hand() {
        // Turning the yaw by 10 degrees at the stretched empty arm: sum(tau^2) is constant,
        // 0.474804^2 + 0.175599^2 + 0.023544^2 = 0.2563608, so the cost is 10 x that.
        let m = ArmModel::default();
        let a = Vector4::zeros();
        let b = Vector4::new(10.0, 0.0, 0.0, 0.0);
        let c = path_cost(&m, &linear_path(&a, &b, 2.0), Payload::None);
        let density = 0.474804f64.powi(2) + 0.175599f64.powi(2) + 0.023544f64.powi(2);
        assert!((c - 10.0 * density).abs() < 1e-9, "{c}");
        assert!((path_max_torque(&m, &[a, b], Payload::None) - 0.474804).abs() < 1e-9);
    }

    #[test]
    fn cost_of_a_wrist_move_by_hand() {
        // Empty arm with shoulder and elbow at 0, wrist from 0 to 90: tau4 = c cos q4 with
        // c = 9.81*0.08*0.03 = 0.023544; tau3 = 0.152055 + tau4 and tau2 = 0.299205 + tau3
        // (a = 9.81*0.1*(0.075+0.15+0.08), b = 9.81*0.1*(0.075+0.08)). Integrating over
        // 90 degrees (u = q4 in radians, ds = 180/pi du):
        //   int tau4^2 = c^2 pi/4,  int tau3^2 = b^2 pi/2 + 2 b c + c^2 pi/4,
        //   int tau2^2 = (a+b)^2 pi/2 + 2 (a+b) c + c^2 pi/4   (all per radian).
        let (a, b, c) = (0.299205f64, 0.152055f64, 0.023544f64);
        let pi = std::f64::consts::PI;
        let per_rad = c * c * pi / 4.0
            + (b * b * pi / 2.0 + 2.0 * b * c + c * c * pi / 4.0)
            + ((a + b).powi(2) * pi / 2.0 + 2.0 * (a + b) * c + c * c * pi / 4.0);
        let expect = per_rad * 180.0 / pi;
        let m = ArmModel::default();
        let path = linear_path(&Vector4::zeros(), &Vector4::new(0.0, 0.0, 0.0, 90.0), 2.0);
        let got = path_cost(&m, &path, Payload::None);
        assert!((got - expect).abs() < 1e-6 * expect, "{got} vs {expect}");
    }

    #[test]
    fn verify_rejects_long_steps_and_overload() {
        let m = ArmModel::default();
        let f = TorqueField::new(&m, Payload::Truss);
        let a = Vector4::new(0.0, 60.0, -120.0, -30.0);
        let b = Vector4::new(3.0, 60.0, -120.0, -30.0);
        assert!(verify(&m, &f, &[a, b], 2.0).is_err());
        assert!(verify(&m, &f, &[a, b], 3.0).is_ok());
        let stretched = Vector4::zeros(); // 0.679 N m with a truss
        assert!(verify(&m, &f, &[stretched], 2.0).is_err());
    }
}
