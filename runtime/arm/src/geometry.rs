//! Tile-level geometry: where a tile's arms stand and where their targets are, in one
//! configuration struct, and the joint configuration that reaches each target.
//!
//! ## Frames
//!
//! The **tile frame** has its origin at the tile's back-left lattice point (`x = 2c`, `y = r`
//! in testbed.md), `x` to the right along the rows, `y` toward the front (the feeder side), `z`
//! up from the floor plane on which the cradles sit. Lattice columns are `tile_size / 2`
//! apart, so cradle positions (testbed.md section 1) are
//!
//! ```text
//!  y = 0       1 (0)  2 (s/4)  3 (s/2)  4 (3s/4)  5 (s)
//!  y = s/2     6 (0)           7 (s/2)            8 (s)
//!  y = s       9 (0) 10 (s/4) 11 (s/2) 12 (3s/4) 13 (s)
//! ```
//!
//! The **arm frame** has its origin at the arm base, `x` (yaw 0) toward the tile's left edge,
//! `y` (yaw +90) toward the front, `z` up. Every arm places only on its own column and to its
//! left (testbed.md), so with yaw 0 pointing left every target lies at a yaw in -90..90.
//!
//! ## Assumptions (all fields of [`TileGeometry`])
//!
//! - The tile is 0.30 m square.
//! - Arm C stands over the left lattice column (`x = 0`), B over the middle (`x = s/2`), A
//!   over the right (`x = s`), all on the tile's centre line `y = s/2` (testbed.md).
//! - The arm bases are 0.08 m above the floor plane (on a gantry). This deviates from a base on
//!   the floor plane on purpose: the middle cradle of an arm's column (6, 7 or 8) lies straight
//!   below its base, and a gripper pointing down can only reach a point on the yaw axis if the
//!   wrist is at least `2 L cos 75 = 0.052 m` from the shoulder (elbow -150 deg); with the base
//!   0.08 m up it is 0.08 m (elbow -133 deg).
//! - Placing: the tip goes 0.02 m above the cradle's floor point, gripper pointing down.
//! - Feeder: each arm of a front tile picks up 0.02 m beyond the front edge in its own column,
//!   at 0.08 m above the floor, pointing down.
//! - Hand-over: two arms of one column in adjacent tiles meet on the shared edge, 0.16 m above
//!   the floor (shoulder height), grippers horizontal: the giver at its back edge
//!   ([`Target::HandOverBack`]), the receiver at its front edge ([`Target::HandOverFront`]).
//! - Home: a folded, low-torque rest pose facing the front.
//!
//! Arm A of one tile and arm C of its right neighbour share a lattice column line; the model
//! does not check collisions between arms.

use nalgebra::{Vector3, Vector4};
use serde::{Deserialize, Serialize};

use crate::config::{ArmId, ArmModel};
use crate::error::{ArmError, finite};
use crate::kinematics::inverse;

/// Where an arm should go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Target {
    /// The feeder pick-up point in front of the arm (front tiles only).
    Feeder,
    /// Cradle position 1-13 on the current floor.
    Cradle(u8),
    /// The hand-over point on the back edge, toward the tile behind (giving in a pass).
    HandOverBack,
    /// The hand-over point on the front edge, toward the tile in front (receiving in a pass).
    HandOverFront,
}

/// A target position in the tile frame with the gripper pitch to reach it with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetPoint {
    /// Tip position in the tile frame, metres.
    pub point: Vector3<f64>,
    /// Absolute gripper pitch, degrees (-90 points down).
    pub pitch_deg: f64,
}

/// The geometry of one tile and its three arms; see the module documentation for frames and
/// assumptions. `Default` is the nominal tile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TileGeometry {
    /// Edge length of the square tile, metres.
    pub tile_size_m: f64,
    /// Distance of the arm bases from the tile's back edge, metres.
    pub base_y_m: f64,
    /// Height of the arm bases above the floor plane, metres.
    pub base_height_m: f64,
    /// Height of the tip above the floor plane when placing into a cradle, metres.
    pub place_height_m: f64,
    /// Gripper pitch when placing, degrees.
    pub place_pitch_deg: f64,
    /// How far beyond the front edge the feeder presents a resource, metres.
    pub feeder_offset_m: f64,
    /// Height of the tip above the floor plane at the feeder, metres.
    pub feeder_height_m: f64,
    /// Gripper pitch at the feeder, degrees.
    pub feeder_pitch_deg: f64,
    /// Height of the tip above the floor plane at a hand-over, metres.
    pub handover_height_m: f64,
    /// Gripper pitch at a hand-over, degrees (0: horizontal, pointing across the edge).
    pub handover_pitch_deg: f64,
    /// Rest configuration of every arm, degrees.
    pub home_deg: [f64; 4],
}

impl Default for TileGeometry {
    fn default() -> Self {
        TileGeometry {
            tile_size_m: 0.30,
            base_y_m: 0.15,
            base_height_m: 0.08,
            place_height_m: 0.02,
            place_pitch_deg: -90.0,
            feeder_offset_m: 0.02,
            feeder_height_m: 0.08,
            feeder_pitch_deg: -90.0,
            handover_height_m: 0.16,
            handover_pitch_deg: 0.0,
            // Tip 0.1 m in front of the base, 0.02 m above it, pointing down (the acceptance
            // move's start pose, turned to face the front).
            home_deg: [90.0, 60.0, -120.0, -30.0],
        }
    }
}

impl TileGeometry {
    /// Checks that every field is finite and the tile size positive.
    pub fn validate(&self) -> Result<(), ArmError> {
        for (what, v) in [
            ("tile size", self.tile_size_m),
            ("base y", self.base_y_m),
            ("base height", self.base_height_m),
            ("place height", self.place_height_m),
            ("place pitch", self.place_pitch_deg),
            ("feeder offset", self.feeder_offset_m),
            ("feeder height", self.feeder_height_m),
            ("feeder pitch", self.feeder_pitch_deg),
            ("hand-over height", self.handover_height_m),
            ("hand-over pitch", self.handover_pitch_deg),
        ] {
            finite(what, v)?;
        }
        for v in self.home_deg {
            finite("home joint", v)?;
        }
        if self.tile_size_m <= 0.0 {
            return Err(ArmError::InvalidConfig("tile size must be positive".into()));
        }
        Ok(())
    }

    /// The floor point of cradle position `pos` (1-13) in the tile frame (z = 0).
    pub fn cradle_point(&self, pos: u8) -> Result<Vector3<f64>, ArmError> {
        let s = self.tile_size_m;
        let (x, y) = match pos {
            1..=5 => (f64::from(pos - 1) * s / 4.0, 0.0),
            6..=8 => (f64::from(pos - 6) * s / 2.0, s / 2.0),
            9..=13 => (f64::from(pos - 9) * s / 4.0, s),
            _ => {
                return Err(ArmError::InvalidArgument(format!("cradle position {pos} is not in 1..13")));
            }
        };
        Ok(Vector3::new(x, y, 0.0))
    }

    /// The arm's base in the tile frame.
    pub fn base_point(&self, arm: ArmId) -> Vector3<f64> {
        // The same expression as the cradle x coordinates, so a cradle straight below a base
        // gives exactly zero horizontal offset.
        let x = f64::from(arm.column() * 2) * self.tile_size_m / 4.0;
        Vector3::new(x, self.base_y_m, self.base_height_m)
    }

    /// Converts a tile-frame point into `arm`'s base frame (x toward the tile's left, y toward
    /// the front, z up).
    pub fn to_arm_frame(&self, arm: ArmId, p: &Vector3<f64>) -> Vector3<f64> {
        let d = p - self.base_point(arm);
        Vector3::new(-d.x, d.y, d.z)
    }

    /// Where `target` is for `arm`, in the tile frame, and the pitch to reach it with.
    pub fn target_point(&self, arm: ArmId, target: Target) -> Result<TargetPoint, ArmError> {
        let base = self.base_point(arm);
        let s = self.tile_size_m;
        let (point, pitch_deg) = match target {
            Target::Cradle(pos) => {
                let c = self.cradle_point(pos)?;
                (Vector3::new(c.x, c.y, self.place_height_m), self.place_pitch_deg)
            }
            Target::Feeder => {
                (Vector3::new(base.x, s + self.feeder_offset_m, self.feeder_height_m), self.feeder_pitch_deg)
            }
            Target::HandOverBack => (Vector3::new(base.x, 0.0, self.handover_height_m), self.handover_pitch_deg),
            Target::HandOverFront => (Vector3::new(base.x, s, self.handover_height_m), self.handover_pitch_deg),
        };
        Ok(TargetPoint { point, pitch_deg })
    }

    /// The elbow-up joint configuration (degrees) with which `arm` reaches `target`.
    ///
    /// Errors: an invalid cradle number, or [`ArmError::Unreachable`] if the geometry was
    /// configured beyond the arm's reach. (Torque is not checked here; the planner checks it
    /// for the payload actually carried.)
    pub fn target_config(&self, model: &ArmModel, arm: ArmId, target: Target) -> Result<Vector4<f64>, ArmError> {
        let t = self.target_point(arm, target)?;
        inverse(model, &self.to_arm_frame(arm, &t.point), t.pitch_deg)
    }

    /// The rest configuration, degrees.
    pub fn home_config(&self) -> Vector4<f64> {
        Vector4::from(self.home_deg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Payload;
    use crate::kinematics::{check_torque, forward};

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    fn all_targets(arm: ArmId) -> Vec<Target> {
        let mut t: Vec<Target> = arm.placement_order().iter().map(|&p| Target::Cradle(p)).collect();
        t.extend([Target::Feeder, Target::HandOverBack, Target::HandOverFront]);
        t
    }

    #[test]
    fn cradle_coordinates() {
        let g = TileGeometry::default();
        assert_eq!(g.cradle_point(1).unwrap(), Vector3::new(0.0, 0.0, 0.0));
        assert!((g.cradle_point(4).unwrap() - Vector3::new(0.225, 0.0, 0.0)).norm() < 1e-15);
        assert_eq!(g.cradle_point(7).unwrap(), Vector3::new(0.15, 0.15, 0.0));
        assert_eq!(g.cradle_point(13).unwrap(), Vector3::new(0.3, 0.3, 0.0));
        assert!(g.cradle_point(0).is_err() && g.cradle_point(14).is_err());
        // Each arm's middle cradle is straight below its base.
        for (arm, pos) in [(ArmId::C, 6), (ArmId::B, 7), (ArmId::A, 8)] {
            let d = g.to_arm_frame(arm, &g.cradle_point(pos).unwrap());
            assert_eq!((d.x, d.y), (0.0, 0.0));
        }
    }

    #[test]
    fn hand_computed_cradle_configs() {
        // Arm C to cradle 1: arm-frame point (0, -0.15, 0.02 - 0.08) -> yaw -90, reach 0.15.
        // Wrist (0.15, -0.06 + 0.06) relative to the base, (0.15, -0.08) to the shoulder:
        // d^2 = 0.0289, cos q3 = (0.0289 - 0.02)/0.02 = 0.445, q3 = -63.5767;
        // q2 = atan2(-0.08, 0.15) + 63.5767/2 = -28.0725 + 31.7883 = 3.7158; q4 = -30.1392.
        let g = TileGeometry::default();
        let m = ArmModel::default();
        let q = g.target_config(&m, ArmId::C, Target::Cradle(1)).unwrap();
        let want = [-90.0, 3.7158, -63.5767, -30.1392];
        for k in 0..4 {
            assert!(close(q[k], want[k], 1e-3), "{q}");
        }
        // Arm C to cradle 6, straight below: wrist 0.08 m below the shoulder, cos q3 =
        // (0.0064 - 0.02)/0.02 = -0.68, q3 = -132.8436, q2 = -90 + 66.4218 = -23.5782,
        // q4 = -90 - q2 - q3 = 66.4218; yaw stays 0.
        let q = g.target_config(&m, ArmId::C, Target::Cradle(6)).unwrap();
        let want = [0.0, -23.5782, -132.8436, 66.4218];
        for k in 0..4 {
            assert!(close(q[k], want[k], 1e-3), "{q}");
        }
        // Arm B to cradle 2 at (0.075, 0): to its left and back, arm frame (0.075, -0.15):
        // yaw = atan2(-0.15, 0.075) = -63.4349.
        let q = g.target_config(&m, ArmId::B, Target::Cradle(2)).unwrap();
        assert!(close(q[0], -63.4349, 1e-3), "{q}");
    }

    #[test]
    fn every_target_is_reachable_and_holdable_with_a_truss() {
        let g = TileGeometry::default();
        let m = ArmModel::default();
        for arm in ArmId::ALL {
            for t in all_targets(arm) {
                let q = g.target_config(&m, arm, t).unwrap_or_else(|e| panic!("{arm} {t:?}: {e}"));
                m.check_joints(&q).unwrap();
                check_torque(&m, &q, Payload::Truss, "target").unwrap_or_else(|e| panic!("{arm} {t:?}: {e}"));
                let tp = g.target_point(arm, t).unwrap();
                let want = g.to_arm_frame(arm, &tp.point);
                assert!((forward(&m, &q) - want).norm() < 1e-9, "{arm} {t:?}");
            }
        }
        check_torque(&m, &g.home_config(), Payload::Truss, "home").unwrap();
        m.check_joints(&g.home_config()).unwrap();
    }

    #[test]
    fn hand_over_points_coincide_in_the_world() {
        // The giver's back-edge point of tile (r, c) is the receiver's front-edge point of
        // tile (r - 1, c): world y differs by one tile size.
        let g = TileGeometry::default();
        for arm in ArmId::ALL {
            let give = g.target_point(arm, Target::HandOverBack).unwrap().point;
            let take = g.target_point(arm, Target::HandOverFront).unwrap().point;
            let take_world = take - Vector3::new(0.0, g.tile_size_m, 0.0);
            assert!((give - take_world).norm() < 1e-12);
        }
    }

    #[test]
    fn invalid_geometry_is_rejected() {
        let g = TileGeometry { tile_size_m: f64::NAN, ..TileGeometry::default() };
        assert!(g.validate().is_err());
        // Cradle 3 is then 0.5 m from arm B's base.
        let g = TileGeometry { tile_size_m: 1.0, base_y_m: 0.5, ..TileGeometry::default() };
        let e = g.target_config(&ArmModel::default(), ArmId::B, Target::Cradle(3)).unwrap_err();
        assert!(matches!(e, ArmError::Unreachable { .. }), "{e}");
    }
}
