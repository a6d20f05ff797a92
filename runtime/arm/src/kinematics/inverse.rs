//! Inverse kinematics for a tip position and a given gripper pitch.
//!
//! With the gripper pitch `p3` fixed, the wrist point is known: `W = tip - L3 (cos p3, sin p3)`
//! in the arm's vertical (reach, height) plane. The shoulder-elbow-wrist pair is then a planar
//! two-link arm: with `d` the shoulder-to-wrist distance, the law of cosines gives
//! `cos q3 = (d^2 - L1^2 - L2^2) / (2 L1 L2)`, and the shoulder is
//! `q2 = atan2(Wz, Wr) - atan2(L2 sin q3, L1 + L2 cos q3)`; finally `q4 = p3 - q2 - q3`.

use nalgebra::{Vector3, Vector4};

use super::wrap_deg;
use crate::config::{ArmModel, JOINT_NAMES};
use crate::error::{ArmError, finite};

/// Gripper pitch used when none is given: -90 deg, pointing straight down, as needed to place
/// into cradles.
pub const DEFAULT_PITCH_DEG: f64 = -90.0;

/// Angles this close outside a joint limit (degrees) are float noise and are snapped onto the
/// limit instead of rejected: a yaw of exactly 90 deg from `atan2`, or a stretched elbow, where
/// `acos` near 1 loses half the digits (an error of about `sqrt(2 eps)` rad = 1e-6 deg). The
/// snap moves the tip by at most about 1e-8 m.
const LIMIT_SNAP_DEG: f64 = 2e-6;

/// Which of the two planar two-link solutions to take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Elbow {
    /// Elbow-up: the elbow joint bends downward, `q3 <= 0`. Equivalently, in the arm's
    /// vertical (reach, height) plane the elbow lies on the counter-clockwise side of the
    /// line from shoulder to wrist (`(W - S) x (E - S) >= 0`), i.e. above that line when the
    /// wrist is in front of the shoulder. This is the branch the nominal elbow range
    /// (-150..30 deg) is built for.
    Up,
    /// Elbow-down: `q3 >= 0`, the elbow below the shoulder-wrist line.
    Down,
}

/// Elbow-up inverse kinematics: joint angles (degrees) that put the tip at `tip` (base frame,
/// metres) with gripper pitch `pitch_deg` (absolute, `p3`; -90 points down).
///
/// The yaw points the arm at the target (`q1 = atan2(y, x)`); if that yaw is outside its range
/// the arm tries reaching backwards over its base (`q1 +- 180`, negative reach). A target on
/// the yaw axis keeps yaw 0. Errors: [`ArmError::NotFinite`] for NaN input and
/// [`ArmError::Unreachable`] (with the reason) when no in-range elbow-up solution exists.
pub fn inverse(model: &ArmModel, tip: &Vector3<f64>, pitch_deg: f64) -> Result<Vector4<f64>, ArmError> {
    inverse_with(model, tip, pitch_deg, Elbow::Up)
}

/// Inverse kinematics for a chosen elbow branch; see [`inverse`].
pub fn inverse_with(
    model: &ArmModel,
    tip: &Vector3<f64>,
    pitch_deg: f64,
    elbow: Elbow,
) -> Result<Vector4<f64>, ArmError> {
    finite("target x", tip.x)?;
    finite("target y", tip.y)?;
    finite("target z", tip.z)?;
    finite("pitch", pitch_deg)?;
    let unreachable = |reason: String| ArmError::Unreachable { x: tip.x, y: tip.y, z: tip.z, pitch: pitch_deg, reason };
    let rho = tip.x.hypot(tip.y);
    // Candidate (yaw, signed reach) pairs, the natural one first.
    let candidates: Vec<(f64, f64)> = if rho < 1e-12 {
        vec![(0.0_f64.clamp(model.joint_min_deg[0], model.joint_max_deg[0]), 0.0)]
    } else {
        let yaw = tip.y.atan2(tip.x).to_degrees();
        vec![(yaw, rho), (wrap_deg(yaw + 180.0), -rho)]
    };
    let mut first_reason = None;
    for (yaw, reach) in candidates {
        let attempt = snap_joint(model, 0, yaw).and_then(|yaw| {
            planar_inverse(model, reach, tip.z, pitch_deg, elbow).map(|[q2, q3, q4]| Vector4::new(yaw, q2, q3, q4))
        });
        match attempt {
            Ok(q) => return Ok(q),
            Err(reason) => {
                first_reason.get_or_insert(reason);
            }
        }
    }
    Err(unreachable(first_reason.unwrap_or_else(|| "no solution".to_string())))
}

/// Planar inverse kinematics: pitch joints `[q2, q3, q4]` (degrees) that put the tip at signed
/// reach `reach` and height `height` (metres) with gripper pitch `pitch_deg`. The error is a
/// short reason (too far, too close, which joint limit) for the caller to wrap.
pub fn planar_inverse(
    model: &ArmModel,
    reach: f64,
    height: f64,
    pitch_deg: f64,
    elbow: Elbow,
) -> Result<[f64; 3], String> {
    let [l1, l2, l3] = model.link_lengths_m;
    let (sp, cp) = pitch_deg.to_radians().sin_cos();
    let wr = reach - l3 * cp;
    let wz = height - model.shoulder_height_m - l3 * sp;
    let d2 = wr * wr + wz * wz;
    let cos_q3 = (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    // A tolerance of 1e-12 keeps exactly-stretched or exactly-folded targets (which FK of a
    // limit configuration produces) reachable despite rounding.
    if cos_q3 > 1.0 + 1e-12 {
        return Err(format!(
            "the wrist would be {:.4} m from the shoulder, beyond the reach {:.4} m",
            d2.sqrt(),
            l1 + l2
        ));
    }
    if cos_q3 < -1.0 - 1e-12 {
        return Err(format!(
            "the wrist would be {:.4} m from the shoulder, closer than {:.4} m",
            d2.sqrt(),
            (l1 - l2).abs()
        ));
    }
    let bend = cos_q3.clamp(-1.0, 1.0).acos();
    let q3 = match elbow {
        Elbow::Up => -bend,
        Elbow::Down => bend,
    };
    let q2 = wz.atan2(wr) - (l2 * q3.sin()).atan2(l1 + l2 * q3.cos());
    let q2d = wrap_deg(q2.to_degrees());
    let q3d = q3.to_degrees();
    let q4d = wrap_deg(pitch_deg - q2d - q3d);
    Ok([snap_joint(model, 1, q2d)?, snap_joint(model, 2, q3d)?, snap_joint(model, 3, q4d)?])
}

/// Returns the angle if it is inside joint `j`'s range (snapping float noise onto the limit),
/// else a reason naming the joint.
fn snap_joint(model: &ArmModel, j: usize, v: f64) -> Result<f64, String> {
    let (lo, hi) = (model.joint_min_deg[j], model.joint_max_deg[j]);
    if v >= lo - LIMIT_SNAP_DEG && v <= hi + LIMIT_SNAP_DEG {
        Ok(v.clamp(lo, hi))
    } else {
        Err(format!("joint {} ({}) would be {v:.3} deg, outside {lo}..{hi}", j + 1, JOINT_NAMES[j]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward::{forward, reach_height};

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn hand_computed_cli_example() {
        // Tip (0.12, -0.08, 0.05), pitch -90:
        //   yaw = atan2(-0.08, 0.12) = -33.6901 deg, reach = sqrt(0.0208) = 0.1442221
        //   wrist = (0.1442221, 0.05 + 0.06) -> relative to the shoulder (0.1442221, 0.03)
        //   d^2 = 0.0208 + 0.0009 = 0.0217, cos q3 = (0.0217 - 0.02) / 0.02 = 0.085
        //   q3 = -acos(0.085) = -85.1240 deg
        //   q2 = atan2(0.03, 0.1442221) + 85.1240 / 2 (L1 = L2) = 11.7505 + 42.5620 = 54.3125
        //   q4 = -90 - q2 - q3 = -59.1885
        let m = ArmModel::default();
        let q = inverse(&m, &Vector3::new(0.12, -0.08, 0.05), -90.0).unwrap();
        assert!(close(q[0], -33.6901, 1e-3), "{q}");
        assert!(close(q[1], 54.3125, 1e-3), "{q}");
        assert!(close(q[2], -85.1240, 1e-3), "{q}");
        assert!(close(q[3], -59.1885, 1e-3), "{q}");
    }

    #[test]
    fn acceptance_endpoints_are_elbow_up_solutions() {
        // The acceptance start (0, 60, -120, -30) puts the tip at (0.1, 0, 0.02) pointing down.
        let m = ArmModel::default();
        let q = inverse(&m, &Vector3::new(0.1, 0.0, 0.02), -90.0).unwrap();
        let want = [0.0, 60.0, -120.0, -30.0];
        for k in 0..4 {
            assert!(close(q[k], want[k], 1e-9), "{q}");
        }
    }

    #[test]
    fn elbow_up_puts_the_elbow_above_the_shoulder_wrist_line() {
        let m = ArmModel::default();
        let [l1, _, _] = m.link_lengths_m;
        for (r, z, pitch) in [(0.15, 0.0, -90.0), (0.12, 0.1, 0.0), (0.08, -0.1, -45.0)] {
            let q = inverse(&m, &Vector3::new(r, 0.0, z), pitch).unwrap();
            assert!(q[2] <= 0.0, "elbow-up means q3 <= 0: {q}");
            let (sp, cp) = f64::to_radians(pitch).sin_cos();
            let w = (r - 0.06 * cp, z - 0.08 - 0.06 * sp); // wrist relative to the shoulder
            let (se, ce) = q[1].to_radians().sin_cos();
            let e = (l1 * ce, l1 * se); // elbow relative to the shoulder
            assert!(w.0 * e.1 - w.1 * e.0 >= 0.0, "elbow below the line: {q}");
            // The other branch mirrors the elbow to the other side.
            let qd = inverse_with(&m, &Vector3::new(r, 0.0, z), pitch, Elbow::Down);
            if let Ok(qd) = qd {
                assert!(qd[2] >= 0.0);
            }
        }
    }

    #[test]
    fn fk_of_ik_returns_the_target() {
        let m = ArmModel::default();
        for &(x, y, z, p) in &[
            (0.12, -0.08, 0.05, -90.0),
            (0.0, 0.15, -0.06, -90.0),
            (0.05, 0.17, 0.0, -90.0),
            (0.1, 0.1, 0.10, 0.0),
            (0.0, 0.0, -0.06, -90.0),
        ] {
            let target = Vector3::new(x, y, z);
            let q = inverse(&m, &target, p).unwrap();
            m.check_joints(&q).unwrap();
            assert!((forward(&m, &q) - target).norm() < 1e-9, "{q}");
            let (_, _) = reach_height(&m, &q);
            let p3 = q[1] + q[2] + q[3];
            assert!(close(wrap_deg(p3 - p), 0.0, 1e-9), "pitch {p3}");
        }
    }

    #[test]
    fn unreachable_targets_are_errors_not_panics() {
        let m = ArmModel::default();
        let far = inverse(&m, &Vector3::new(0.5, 0.0, 0.0), -90.0).unwrap_err();
        assert!(far.to_string().contains("beyond the reach"), "{far}");
        let nan = inverse(&m, &Vector3::new(f64::NAN, 0.0, 0.0), -90.0).unwrap_err();
        assert!(matches!(nan, ArmError::NotFinite { .. }));
        let inf = inverse(&m, &Vector3::new(0.1, 0.0, 0.0), f64::INFINITY).unwrap_err();
        assert!(matches!(inf, ArmError::NotFinite { .. }));
        // Just below the base, pointing down: the wrist would be 0.02 m from the shoulder,
        // needing an elbow bend far beyond -150 deg.
        let close_in = inverse(&m, &Vector3::new(0.0, 0.0, 0.0), -90.0).unwrap_err();
        assert!(matches!(close_in, ArmError::Unreachable { .. }), "{close_in}");
    }

    #[test]
    fn target_behind_reaches_over_the_base_or_fails_cleanly() {
        let m = ArmModel::default();
        // Straight behind (yaw would be 180, outside +-90): the flipped candidate needs a
        // negative reach, which the nominal arm cannot do with the gripper down here.
        match inverse(&m, &Vector3::new(-0.15, 0.0, 0.0), -90.0) {
            Ok(q) => {
                m.check_joints(&q).unwrap();
                assert!((forward(&m, &q) - Vector3::new(-0.15, 0.0, 0.0)).norm() < 1e-9);
            }
            Err(e) => assert!(matches!(e, ArmError::Unreachable { .. })),
        }
    }
}
