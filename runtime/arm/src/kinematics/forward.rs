//! Forward kinematics (tip position, reach and height) and the tip Jacobian.

use nalgebra::{Matrix3x4, Vector3, Vector4};

use super::link_pitches;
use crate::config::ArmModel;

/// Reach `r` (horizontal distance of the tip from the yaw axis, signed along the yaw direction)
/// and height `z` of the tip above the base, metres, for joint angles `q` in degrees.
///
/// Non-finite angles give non-finite results; validate with [`ArmModel::check_joints`] first
/// when the input is untrusted.
pub fn reach_height(model: &ArmModel, q: &Vector4<f64>) -> (f64, f64) {
    let [l1, l2, l3] = model.link_lengths_m;
    let (p1, p2, p3) = link_pitches(q[1], q[2], q[3]);
    let (s1, c1) = p1.to_radians().sin_cos();
    let (s2, c2) = p2.to_radians().sin_cos();
    let (s3, c3) = p3.to_radians().sin_cos();
    let r = l1 * c1 + l2 * c2 + l3 * c3;
    let z = model.shoulder_height_m + l1 * s1 + l2 * s2 + l3 * s3;
    (r, z)
}

/// Tip position `(r cos q1, r sin q1, z)` in the base frame, metres, for joint angles in degrees.
pub fn forward(model: &ArmModel, q: &Vector4<f64>) -> Vector3<f64> {
    let (r, z) = reach_height(model, q);
    let (s, c) = q[0].to_radians().sin_cos();
    Vector3::new(r * c, r * s, z)
}

/// The 3x4 Jacobian of the tip position with respect to the joint angles, in metres per
/// **radian** (the usual robotics unit; multiply by `pi/180` for metres per degree).
///
/// Column 1 is the yaw: `(-r sin q1, r cos q1, 0)`. For a pitch joint `j` the reach and height
/// change by `dr/dq_j = -sum_{k>=j} L_k sin p_k` and `dz/dq_j = sum_{k>=j} L_k cos p_k` (every
/// link beyond the joint turns with it), and the column is `(dr cos q1, dr sin q1, dz)`.
pub fn jacobian(model: &ArmModel, q: &Vector4<f64>) -> Matrix3x4<f64> {
    let [l1, l2, l3] = model.link_lengths_m;
    let (p1, p2, p3) = link_pitches(q[1], q[2], q[3]);
    let (s1, c1) = p1.to_radians().sin_cos();
    let (s2, c2) = p2.to_radians().sin_cos();
    let (s3, c3) = p3.to_radians().sin_cos();
    let (sy, cy) = q[0].to_radians().sin_cos();
    let r = l1 * c1 + l2 * c2 + l3 * c3;
    // Partial derivatives of (r, z) for joints 2, 3, 4: suffix sums over the outer links.
    let dr = [-(l1 * s1 + l2 * s2 + l3 * s3), -(l2 * s2 + l3 * s3), -(l3 * s3)];
    let dz = [l1 * c1 + l2 * c2 + l3 * c3, l2 * c2 + l3 * c3, l3 * c3];
    let mut j = Matrix3x4::zeros();
    j[(0, 0)] = -r * sy;
    j[(1, 0)] = r * cy;
    for k in 0..3 {
        j[(0, k + 1)] = dr[k] * cy;
        j[(1, k + 1)] = dr[k] * sy;
        j[(2, k + 1)] = dz[k];
    }
    j
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn all_zero_is_stretched_horizontally() {
        // Every link horizontal: r = 0.10 + 0.10 + 0.06 = 0.26, z = shoulder height 0.08.
        let p = forward(&ArmModel::default(), &Vector4::zeros());
        assert!(close(p.x, 0.26, 1e-12) && close(p.y, 0.0, 1e-12) && close(p.z, 0.08, 1e-12));
    }

    #[test]
    fn hand_computed_cli_example() {
        // q = (30, 45, -60, -75): p1 = 45, p2 = -15, p3 = -90.
        // r = 0.1 cos45 + 0.1 cos15 + 0.06 cos90 = 0.0707107 + 0.0965926 + 0 = 0.1673033
        // z = 0.08 + 0.0707107 - 0.0258819 - 0.06 = 0.0648288
        // x = r cos30 = 0.1448889, y = r sin30 = 0.0836516
        let m = ArmModel::default();
        let p = forward(&m, &Vector4::new(30.0, 45.0, -60.0, -75.0));
        assert!(close(p.x, 0.1448889, 1e-6), "{p}");
        assert!(close(p.y, 0.0836516, 1e-6), "{p}");
        assert!(close(p.z, 0.0648288, 1e-6), "{p}");
        let (r, z) = reach_height(&m, &Vector4::new(30.0, 45.0, -60.0, -75.0));
        assert!(close(r, 0.1673033, 1e-6) && close(z, 0.0648288, 1e-6));
    }

    #[test]
    fn hand_computed_acceptance_endpoints() {
        // Start (0, 60, -120, -30): p = (60, -60, -90): r = 0.05 + 0.05 = 0.1,
        // z = 0.08 + 0.0866025 - 0.0866025 - 0.06 = 0.02.
        let m = ArmModel::default();
        let p = forward(&m, &Vector4::new(0.0, 60.0, -120.0, -30.0));
        assert!(close(p.x, 0.1, 1e-12) && close(p.y, 0.0, 1e-12) && close(p.z, 0.02, 1e-12));
        // Goal (60, 20, -40, -70): p = (20, -20, -90): r = 0.2 cos20 = 0.1879385, z = 0.02,
        // x = r cos60 = 0.0939693, y = r sin60 = 0.1627595.
        let p = forward(&m, &Vector4::new(60.0, 20.0, -40.0, -70.0));
        assert!(close(p.x, 0.0939693, 1e-6) && close(p.y, 0.1627595, 1e-6));
        assert!(close(p.z, 0.02, 1e-12));
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let m = ArmModel::default();
        let h = 1e-6; // degrees
        for q in [
            Vector4::new(30.0, 45.0, -60.0, -75.0),
            Vector4::new(-70.0, -10.0, -140.0, 80.0),
            Vector4::new(0.0, 0.0, 0.0, 0.0),
            Vector4::new(89.0, 88.0, 25.0, -89.0),
        ] {
            let j = jacobian(&m, &q);
            for k in 0..4 {
                let mut dq = Vector4::zeros();
                dq[k] = h;
                // Central difference per degree, converted to per radian.
                let num =
                    (forward(&m, &(q + dq)) - forward(&m, &(q - dq))) / (2.0 * h) * (180.0 / std::f64::consts::PI);
                for row in 0..3 {
                    assert!(close(j[(row, k)], num[row], 1e-6), "q={q:?} J[{row},{k}]={} fd={}", j[(row, k)], num[row]);
                }
            }
        }
    }

    #[test]
    fn jacobian_hand_value_at_zero() {
        // At q = 0: r = 0.26, all sines 0, all cosines 1. Yaw column (0, 0.26, 0);
        // pitch columns (0, 0, 0.26), (0, 0, 0.16), (0, 0, 0.06).
        let j = jacobian(&ArmModel::default(), &Vector4::zeros());
        let expect = Matrix3x4::new(
            0.0, 0.0, 0.0, 0.0, //
            0.26, 0.0, 0.0, 0.0, //
            0.0, 0.26, 0.16, 0.06,
        );
        assert!((j - expect).abs().max() < 1e-12, "{j}");
    }

    #[test]
    fn nan_does_not_panic() {
        let p = forward(&ArmModel::default(), &Vector4::new(f64::NAN, 0.0, 0.0, 0.0));
        assert!(p.x.is_nan());
    }
}
