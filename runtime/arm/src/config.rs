//! The arm model (every constant of issue 8, configurable), payloads and arm identities.

use std::fmt;
use std::str::FromStr;

use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

use crate::error::{ArmError, finite};

/// Human names of the four joints, index 0 = joint 1.
pub const JOINT_NAMES: [&str; 4] = ["yaw", "shoulder", "elbow", "wrist"];

/// Physical constants of one arm: geometry, masses, joint ranges, servo mounting and torque limit.
///
/// Angles are degrees, lengths metres, masses kilograms. Joint 1 is a yaw about the vertical
/// axis at the base; joints 2, 3, 4 are pitch joints (shoulder, elbow, wrist). All-zero angles
/// put every link horizontal along the yaw direction; positive pitch raises a link.
///
/// `Default` is the nominal arm of issue 8 with one documented deviation: the elbow range.
/// The issue lists -90..90 for every joint, but its own acceptance move starts at an elbow
/// angle of -120 deg, and a gripper pointing down can only reach points closer than 0.14 m with
/// an elbow bent beyond -90 deg. We keep every *servo* at its +-90 deg travel (bus.md) and
/// mount the elbow servo 60 deg pre-bent ([`ArmModel::servo_zero_deg`]), so the elbow's joint
/// range is -150..30 deg. Set `joint_min_deg[2] = -90`, `joint_max_deg[2] = 90` and
/// `servo_zero_deg[2] = 0` for the literal issue values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmModel {
    /// Height of the shoulder (joint 2) above the arm base, metres.
    pub shoulder_height_m: f64,
    /// Link lengths: shoulder to elbow, elbow to wrist, wrist to gripper tip (metres).
    pub link_lengths_m: [f64; 3],
    /// Link masses in the same order (kilograms); each link's centre of mass is its midpoint.
    pub link_masses_kg: [f64; 3],
    /// Mass of a carried node (kilograms), held at the gripper tip.
    pub node_mass_kg: f64,
    /// Mass of a carried truss (kilograms), held at the gripper tip.
    pub truss_mass_kg: f64,
    /// Gravitational acceleration (m/s^2).
    pub gravity_m_s2: f64,
    /// Lower joint limits, degrees (yaw, shoulder, elbow, wrist).
    pub joint_min_deg: [f64; 4],
    /// Upper joint limits, degrees.
    pub joint_max_deg: [f64; 4],
    /// Joint angle at which each servo reads 0 (its mounting offset), degrees. A set-position
    /// command carries `joint angle - servo_zero_deg` (see [`crate::stream`]).
    pub servo_zero_deg: [f64; 4],
    /// Largest static torque any servo can hold (N m), compared with the absolute torque.
    pub torque_limit_nm: f64,
}

impl Default for ArmModel {
    fn default() -> Self {
        ArmModel {
            shoulder_height_m: 0.08,
            link_lengths_m: [0.10, 0.10, 0.06],
            link_masses_kg: [0.15, 0.15, 0.08],
            node_mass_kg: 0.05,
            truss_mass_kg: 0.08,
            gravity_m_s2: 9.81,
            joint_min_deg: [-90.0, -90.0, -150.0, -90.0],
            joint_max_deg: [90.0, 90.0, 30.0, 90.0],
            servo_zero_deg: [0.0, 0.0, -60.0, 0.0],
            torque_limit_nm: 0.6,
        }
    }
}

/// Largest servo travel either side of its zero (bus.md: +-90 degrees).
pub const SERVO_TRAVEL_DEG: f64 = 90.0;

impl ArmModel {
    /// Checks that every constant is finite and physically meaningful and that each joint range
    /// fits inside its servo's +-90 deg travel.
    pub fn validate(&self) -> Result<(), ArmError> {
        let bad = |msg: String| Err(ArmError::InvalidConfig(msg));
        let scalars = [
            ("shoulder height", self.shoulder_height_m),
            ("node mass", self.node_mass_kg),
            ("truss mass", self.truss_mass_kg),
            ("gravity", self.gravity_m_s2),
            ("torque limit", self.torque_limit_nm),
        ];
        for (what, v) in scalars {
            finite(what, v)?;
        }
        for i in 0..3 {
            finite("link length", self.link_lengths_m[i])?;
            finite("link mass", self.link_masses_kg[i])?;
            if self.link_lengths_m[i] <= 0.0 {
                return bad(format!("link {} length must be positive", i + 1));
            }
            if self.link_masses_kg[i] < 0.0 {
                return bad(format!("link {} mass must not be negative", i + 1));
            }
        }
        if self.node_mass_kg < 0.0 || self.truss_mass_kg < 0.0 || self.gravity_m_s2 < 0.0 {
            return bad("masses and gravity must not be negative".into());
        }
        if self.torque_limit_nm <= 0.0 {
            return bad("torque limit must be positive".into());
        }
        for j in 0..4 {
            let (lo, hi, zero) = (
                finite("joint limit", self.joint_min_deg[j])?,
                finite("joint limit", self.joint_max_deg[j])?,
                finite("servo zero", self.servo_zero_deg[j])?,
            );
            if lo >= hi || lo < -180.0 || hi > 180.0 {
                return bad(format!("joint {} range {lo}..{hi} must be increasing and within -180..180", j + 1));
            }
            if lo < zero - SERVO_TRAVEL_DEG - 1e-9 || hi > zero + SERVO_TRAVEL_DEG + 1e-9 {
                return bad(format!(
                    "joint {} range {lo}..{hi} exceeds the servo travel {}..{}",
                    j + 1,
                    zero - SERVO_TRAVEL_DEG,
                    zero + SERVO_TRAVEL_DEG
                ));
            }
        }
        Ok(())
    }

    /// Mass held at the tip for `payload`, kilograms.
    pub fn payload_mass_kg(&self, payload: Payload) -> f64 {
        match payload {
            Payload::None => 0.0,
            Payload::Node => self.node_mass_kg,
            Payload::Truss => self.truss_mass_kg,
        }
    }

    /// Lower joint limits as a vector (degrees).
    pub fn min_vector(&self) -> Vector4<f64> {
        Vector4::from(self.joint_min_deg)
    }

    /// Upper joint limits as a vector (degrees).
    pub fn max_vector(&self) -> Vector4<f64> {
        Vector4::from(self.joint_max_deg)
    }

    /// Checks that `q` is finite and inside every joint range; the error names the first bad
    /// joint.
    pub fn check_joints(&self, q: &Vector4<f64>) -> Result<(), ArmError> {
        for j in 0..4 {
            let v = q[j];
            finite(&format!("joint {}", j + 1), v)?;
            let (lo, hi) = (self.joint_min_deg[j], self.joint_max_deg[j]);
            if v < lo || v > hi {
                return Err(ArmError::JointOutOfRange {
                    joint: j + 1,
                    name: JOINT_NAMES[j],
                    value: v,
                    min: lo,
                    max: hi,
                });
            }
        }
        Ok(())
    }
}

/// What the gripper carries; its mass sits at the tip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Payload {
    /// Empty gripper.
    #[default]
    None,
    /// A lattice node.
    Node,
    /// A truss.
    Truss,
}

impl Payload {
    /// The lowercase name used on the command line ("none", "node", "truss").
    pub fn name(self) -> &'static str {
        match self {
            Payload::None => "none",
            Payload::Node => "node",
            Payload::Truss => "truss",
        }
    }
}

impl fmt::Display for Payload {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Payload {
    type Err = ArmError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "none" => Ok(Payload::None),
            "node" => Ok(Payload::Node),
            "truss" => Ok(Payload::Truss),
            other => Err(ArmError::InvalidArgument(format!("payload `{other}` is not one of none, node, truss"))),
        }
    }
}

/// One of a tile's three arms (testbed.md: C over the left lattice column, B the middle, A the
/// right).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ArmId {
    /// Over the tile's right column (`x = 2c + 2`).
    A,
    /// Over the tile's middle column (`x = 2c + 1`).
    B,
    /// Over the tile's left column (`x = 2c`).
    C,
}

impl ArmId {
    /// All arms, in the order A, B, C.
    pub const ALL: [ArmId; 3] = [ArmId::A, ArmId::B, ArmId::C];

    /// CKBot node ids of joints 1-4 on the tile's arm bus (bus.md: A 0x11-0x14, B 0x21-0x24,
    /// C 0x31-0x34).
    pub fn joint_node_ids(self) -> [u8; 4] {
        let base = self.node_base();
        [base + 1, base + 2, base + 3, base + 4]
    }

    /// CKBot node id of the arm's gripper (0x15, 0x25, 0x35).
    pub fn gripper_node_id(self) -> u8 {
        self.node_base() + 5
    }

    fn node_base(self) -> u8 {
        match self {
            ArmId::A => 0x10,
            ArmId::B => 0x20,
            ArmId::C => 0x30,
        }
    }

    /// Lattice column of the arm inside its tile, in lattice units from the tile's left edge
    /// (C 0, B 1, A 2).
    pub fn column(self) -> u8 {
        match self {
            ArmId::C => 0,
            ArmId::B => 1,
            ArmId::A => 2,
        }
    }

    /// Cradle positions this arm places, in its placement order (testbed.md section 3).
    pub fn placement_order(self) -> &'static [u8] {
        match self {
            ArmId::C => &[1, 6, 9],
            ArmId::B => &[3, 2, 7, 11, 10],
            ArmId::A => &[5, 4, 8, 13, 12],
        }
    }
}

impl fmt::Display for ArmId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ArmId::A => "A",
            ArmId::B => "B",
            ArmId::C => "C",
        })
    }
}

impl FromStr for ArmId {
    type Err = ArmError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "A" | "a" => Ok(ArmId::A),
            "B" | "b" => Ok(ArmId::B),
            "C" | "c" => Ok(ArmId::C),
            other => Err(ArmError::InvalidArgument(format!("arm `{other}` is not one of A, B, C"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_matches_issue() {
        let m = ArmModel::default();
        m.validate().unwrap();
        assert_eq!(m.link_lengths_m, [0.10, 0.10, 0.06]);
        assert_eq!(m.payload_mass_kg(Payload::Truss), 0.08);
        assert_eq!(m.payload_mass_kg(Payload::Node), 0.05);
        assert_eq!(m.payload_mass_kg(Payload::None), 0.0);
    }

    #[test]
    fn literal_issue_ranges_are_also_valid() {
        let mut m = ArmModel::default();
        m.joint_min_deg[2] = -90.0;
        m.joint_max_deg[2] = 90.0;
        m.servo_zero_deg[2] = 0.0;
        m.validate().unwrap();
    }

    #[test]
    fn validate_rejects_nonsense() {
        let mut m = ArmModel::default();
        m.link_lengths_m[1] = f64::NAN;
        assert!(matches!(m.validate(), Err(ArmError::NotFinite { .. })));
        let mut m = ArmModel::default();
        m.joint_max_deg[2] = 60.0; // -150..60 spans more than the servo's 180 degrees
        assert!(matches!(m.validate(), Err(ArmError::InvalidConfig(_))));
        let m = ArmModel { torque_limit_nm: 0.0, ..ArmModel::default() };
        assert!(m.validate().is_err());
    }

    #[test]
    fn payload_parses() {
        assert_eq!("truss".parse::<Payload>().unwrap(), Payload::Truss);
        assert_eq!(" Node ".parse::<Payload>().unwrap(), Payload::Node);
        assert_eq!("none".parse::<Payload>().unwrap(), Payload::None);
        let e = "brick".parse::<Payload>().unwrap_err();
        assert!(e.to_string().contains("brick"));
    }

    #[test]
    fn check_joints_names_the_joint() {
        let m = ArmModel::default();
        m.check_joints(&Vector4::new(0.0, 60.0, -120.0, -30.0)).unwrap();
        let e = m.check_joints(&Vector4::new(0.0, 0.0, 45.0, 0.0)).unwrap_err();
        assert!(matches!(e, ArmError::JointOutOfRange { joint: 3, .. }), "{e}");
        let e = m.check_joints(&Vector4::new(f64::NAN, 0.0, 0.0, 0.0)).unwrap_err();
        assert!(matches!(e, ArmError::NotFinite { .. }));
    }

    #[test]
    fn node_ids_follow_bus_spec() {
        assert_eq!(ArmId::A.joint_node_ids(), [0x11, 0x12, 0x13, 0x14]);
        assert_eq!(ArmId::B.joint_node_ids(), [0x21, 0x22, 0x23, 0x24]);
        assert_eq!(ArmId::C.joint_node_ids(), [0x31, 0x32, 0x33, 0x34]);
        assert_eq!(ArmId::B.gripper_node_id(), 0x25);
    }
}
