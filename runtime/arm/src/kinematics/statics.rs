//! Static gravity torques at the joints.
//!
//! Issue 8: the torque at a pitch joint is `g` times the sum, over the links beyond the joint
//! and the payload, of mass times the signed horizontal distance (along the reach) from the
//! joint to the mass; the yaw torque is 0. Link centres of mass are at the link midpoints and
//! the payload is at the tip. Collecting the terms per link cosine gives three coefficients
//!
//! ```text
//! a = g L1 (m1/2 + m2 + m3 + mp)    b = g L2 (m2/2 + m3 + mp)    c = g L3 (m3/2 + mp)
//! tau4 = c cos p3    tau3 = b cos p2 + tau4    tau2 = a cos p1 + tau3
//! ```
//!
//! which the crate-internal `TorqueField` precomputes for the planner's inner loops.

use nalgebra::{Vector3, Vector4};

use super::link_pitches;
use crate::config::{ArmModel, JOINT_NAMES, Payload};
use crate::error::ArmError;

/// Static gravity torques `(0, tau2, tau3, tau4)` in N m for joint angles `q` (degrees).
///
/// Positive torque means gravity pulls the outer links down (the mass is in front of the joint
/// along the reach); the servo has to supply the opposite torque.
pub fn gravity_torques(model: &ArmModel, q: &Vector4<f64>, payload: Payload) -> Vector4<f64> {
    let t = TorqueField::new(model, payload).pitch_torques(&Vector3::new(q[1], q[2], q[3]));
    Vector4::new(0.0, t.x, t.y, t.z)
}

/// Sum of the squared joint torques (N^2 m^2), the integrand of the planner's path cost.
pub fn torque_squared_sum(model: &ArmModel, q: &Vector4<f64>, payload: Payload) -> f64 {
    gravity_torques(model, q, payload).norm_squared()
}

/// The largest absolute torque and its 0-based joint index; a NaN torque is reported as the
/// largest so that limit checks reject it.
pub fn max_abs_torque(tau: &Vector4<f64>) -> (usize, f64) {
    let mut best = (0, tau[0].abs());
    for j in 1..4 {
        if tau[j].is_nan() {
            return (j, f64::NAN);
        }
        if tau[j].abs() > best.1 {
            best = (j, tau[j].abs());
        }
    }
    best
}

/// `Err(TorqueLimit)` if any joint's static torque at `q` exceeds the model's limit;
/// `which` names the configuration in the message ("start", "goal", ...).
pub fn check_torque(model: &ArmModel, q: &Vector4<f64>, payload: Payload, which: &'static str) -> Result<(), ArmError> {
    let (j, t) = max_abs_torque(&gravity_torques(model, q, payload));
    if t.is_nan() || t > model.torque_limit_nm {
        return Err(ArmError::TorqueLimit {
            which,
            joint: j + 1,
            name: JOINT_NAMES[j],
            torque: t,
            limit: model.torque_limit_nm,
        });
    }
    Ok(())
}

/// Precomputed torque coefficients of one model and payload, for fast evaluation on pitch
/// triples `(q2, q3, q4)` in degrees.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TorqueField {
    a: f64,
    b: f64,
    c: f64,
}

impl TorqueField {
    /// Coefficients for `model` carrying `payload`.
    pub(crate) fn new(model: &ArmModel, payload: Payload) -> Self {
        let g = model.gravity_m_s2;
        let [l1, l2, l3] = model.link_lengths_m;
        let [m1, m2, m3] = model.link_masses_kg;
        let mp = model.payload_mass_kg(payload);
        TorqueField {
            a: g * l1 * (m1 / 2.0 + m2 + m3 + mp),
            b: g * l2 * (m2 / 2.0 + m3 + mp),
            c: g * l3 * (m3 / 2.0 + mp),
        }
    }

    /// `(tau2, tau3, tau4)` in N m at pitch joints `p = (q2, q3, q4)` degrees.
    pub(crate) fn pitch_torques(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let (p1, p2, p3) = link_pitches(p.x, p.y, p.z);
        let t4 = self.c * p3.to_radians().cos();
        let t3 = self.b * p2.to_radians().cos() + t4;
        let t2 = self.a * p1.to_radians().cos() + t3;
        Vector3::new(t2, t3, t4)
    }

    /// Sum of squared torques at `p`.
    pub(crate) fn cost_density(&self, p: &Vector3<f64>) -> f64 {
        self.pitch_torques(p).norm_squared()
    }

    /// Largest absolute torque at `p`.
    pub(crate) fn max_abs(&self, p: &Vector3<f64>) -> f64 {
        self.pitch_torques(p).amax()
    }

    /// Bound on how far any torque can rise above the chord between two configurations at most
    /// `step_deg` apart in every joint: `K h^2 / 8` with `h` the step in radians and
    /// `K = a + 4b + 9c` a bound on the second derivative of `tau2` along such a segment (the
    /// link pitches change at most 1, 2 and 3 times as fast as the fastest joint). Requiring
    /// `|tau| <= limit - margin` at both ends of a segment therefore keeps its whole interior
    /// under the limit.
    pub(crate) fn chord_margin(&self, step_deg: f64) -> f64 {
        let k = self.a.abs() + 4.0 * self.b.abs() + 9.0 * self.c.abs();
        let h = step_deg.to_radians();
        k * h * h / 8.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn stretched_arm_by_hand() {
        // All links horizontal. Horizontal distances from the shoulder: link 1 COM 0.05,
        // link 2 COM 0.15, link 3 COM 0.23, tip 0.26.
        // Empty: tau2 = 9.81 (0.15*0.05 + 0.15*0.15 + 0.08*0.23) = 9.81 * 0.0484 = 0.474804
        //        tau3 = 9.81 (0.15*0.05 + 0.08*0.13)             = 9.81 * 0.0179 = 0.175599
        //        tau4 = 9.81 (0.08*0.03)                          = 0.023544
        let m = ArmModel::default();
        let t = gravity_torques(&m, &Vector4::zeros(), Payload::None);
        assert!(close(t[0], 0.0, 1e-15));
        assert!(close(t[1], 0.474804, 1e-9), "{t}");
        assert!(close(t[2], 0.175599, 1e-9), "{t}");
        assert!(close(t[3], 0.023544, 1e-9), "{t}");
        // Truss 0.08 kg at the tip adds 9.81*0.08*(0.26, 0.16, 0.06) = (0.204048, 0.125568,
        // 0.047088): tau2 = 0.678852, above the 0.6 N m limit.
        let t = gravity_torques(&m, &Vector4::zeros(), Payload::Truss);
        assert!(close(t[1], 0.678852, 1e-9) && close(t[2], 0.301167, 1e-9));
        assert!(close(t[3], 0.070632, 1e-9));
        let e = check_torque(&m, &Vector4::zeros(), Payload::Truss, "start").unwrap_err();
        assert!(matches!(e, ArmError::TorqueLimit { joint: 2, .. }), "{e}");
    }

    #[test]
    fn acceptance_endpoints_by_hand() {
        // Start (0, 60, -120, -30) with a truss: p = (60, -60, -90), cos = (0.5, 0.5, 0).
        // Horizontal positions from the shoulder: link1 COM 0.025, elbow 0.05, link2 COM 0.075,
        // wrist 0.1, link3 COM 0.1, tip 0.1.
        // tau2 = 9.81 (0.15*0.025 + 0.15*0.075 + 0.08*0.1 + 0.08*0.1) = 9.81*0.031 = 0.30411
        // tau3 = 9.81 (0.15*0.025 + 0.08*0.05 + 0.08*0.05) = 9.81*0.01175 = 0.1152675
        // tau4 = 0 (link 3 and the truss hang vertically below the wrist).
        let m = ArmModel::default();
        let t = gravity_torques(&m, &Vector4::new(0.0, 60.0, -120.0, -30.0), Payload::Truss);
        assert!(close(t[1], 0.30411, 1e-9), "{t}");
        assert!(close(t[2], 0.1152675, 1e-9), "{t}");
        assert!(close(t[3], 0.0, 1e-12), "{t}");
        // Goal (60, 20, -40, -70): p = (20, -20, -90), cos20 = 0.9396926.
        // tau2 = 9.81 cos20 (0.15*0.05 + 0.15*0.15 + 0.08*0.2 + 0.08*0.2) = 9.81*0.9396926*0.062
        //      = 0.5715398; tau3 = 9.81 cos20 (0.15*0.05 + 0.08*0.1 + 0.08*0.1) = 0.2166320
        let t = gravity_torques(&m, &Vector4::new(60.0, 20.0, -40.0, -70.0), Payload::Truss);
        assert!(close(t[1], 0.5715398, 1e-6), "{t}");
        assert!(close(t[2], 0.2166320, 1e-6), "{t}");
        check_torque(&m, &Vector4::new(60.0, 20.0, -40.0, -70.0), Payload::Truss, "goal").unwrap();
    }

    #[test]
    fn torques_do_not_depend_on_yaw() {
        let m = ArmModel::default();
        let a = gravity_torques(&m, &Vector4::new(-80.0, 10.0, -30.0, 5.0), Payload::Node);
        let b = gravity_torques(&m, &Vector4::new(75.0, 10.0, -30.0, 5.0), Payload::Node);
        assert!((a - b).norm() < 1e-15);
    }

    #[test]
    fn arm_straight_up_needs_no_torque() {
        // (., 90, 0, 0): every link vertical above the shoulder, all horizontal distances 0.
        let m = ArmModel::default();
        let t = gravity_torques(&m, &Vector4::new(0.0, 90.0, 0.0, 0.0), Payload::Truss);
        assert!(t.norm() < 1e-12, "{t}");
    }

    #[test]
    fn nan_torque_is_rejected() {
        let m = ArmModel::default();
        let q = Vector4::new(0.0, f64::NAN, 0.0, 0.0);
        assert!(check_torque(&m, &q, Payload::None, "start").is_err());
    }

    #[test]
    fn chord_margin_bounds_the_excess() {
        // Sample many 2-degree segments and check the torque never exceeds the chord's larger
        // end by more than the margin.
        let m = ArmModel::default();
        let f = TorqueField::new(&m, Payload::Truss);
        let margin = f.chord_margin(2.0);
        assert!(margin > 0.0 && margin < 1e-3);
        let mut worst: f64 = 0.0;
        for i in 0..30 {
            let a = Vector3::new(-90.0 + 6.0 * i as f64, -150.0 + 5.0 * i as f64, 90.0 - 6.0 * i as f64);
            for d in [Vector3::new(2.0, -2.0, 2.0), Vector3::new(2.0, 2.0, 2.0)] {
                let b = a + d;
                let ends = f.max_abs(&a).max(f.max_abs(&b));
                for s in 1..20 {
                    let p = a + d * (s as f64 / 20.0);
                    worst = worst.max(f.max_abs(&p) - ends);
                }
            }
        }
        assert!(worst <= margin, "excess {worst} > margin {margin}");
    }
}
