//! Kinematics and statics of one arm: forward kinematics and the Jacobian ([`mod@forward`]),
//! inverse kinematics ([`mod@inverse`]) and static gravity torques ([`statics`]).
//!
//! Conventions (issue 8): angles in degrees at the API, lengths in metres, the tip position in
//! the arm's base frame (x along yaw 0, z up, origin at the base). With `p1 = q2`,
//! `p2 = q2 + q3`, `p3 = q2 + q3 + q4` the absolute link pitches, the reach is
//! `r = L1 cos p1 + L2 cos p2 + L3 cos p3`, the height `z = h + L1 sin p1 + L2 sin p2 + L3 sin p3`
//! and the tip `(r cos q1, r sin q1, z)`.

pub mod forward;
pub mod inverse;
pub mod statics;

pub use forward::{forward, jacobian, reach_height};
pub use inverse::{DEFAULT_PITCH_DEG, Elbow, inverse, inverse_with, planar_inverse};
pub use statics::{check_torque, gravity_torques, max_abs_torque, torque_squared_sum};

/// Absolute link pitches `(p1, p2, p3)` in degrees for the pitch joints `q2, q3, q4`.
pub(crate) fn link_pitches(q2: f64, q3: f64, q4: f64) -> (f64, f64, f64) {
    let p1 = q2;
    let p2 = p1 + q3;
    (p1, p2, p2 + q4)
}

/// Wraps an angle in degrees into (-180, 180].
pub(crate) fn wrap_deg(a: f64) -> f64 {
    let w = a.rem_euclid(360.0);
    if w > 180.0 { w - 360.0 } else { w }
}
