//! The one place for the arm-bus assumptions of bus.md section 1: node ids, timing, ranges.

/// A module silent for longer than this (no heartbeat, no position report) is dead (2 s).
pub const HEARTBEAT_TIMEOUT_US: u64 = 2_000_000;
/// Modules send a heartbeat about once a second.
pub const HEARTBEAT_PERIOD_US: u64 = 1_000_000;
/// The servo loop (and position reports) run at 60 Hz.
pub const SERVO_UPDATE_HZ: u32 = 60;
/// Servo range, in hundredths of a degree (+-90 degrees).
pub const MAX_CENTIDEGREES: i16 = 9000;
/// The set-point value that makes a module go slack.
pub const SLACK_VALUE: i16 = 9001;
/// Node id of the elevator motor.
pub const ELEVATOR_NODE: u8 = 0x40;

/// Module type strings sent in heartbeats by the virtual modules (at most 8 bytes each).
pub mod module_types {
    /// An arm joint.
    pub const JOINT: &str = "joint";
    /// An arm gripper.
    pub const GRIPPER: &str = "gripper";
    /// The elevator motor.
    pub const ELEVATOR: &str = "elevator";
}

/// One of a tile's three arms (C over x = 2c, B over 2c+1, A over 2c+2; see testbed.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Arm {
    /// Arm A: joints 0x11-0x14, gripper 0x15.
    A,
    /// Arm B: joints 0x21-0x24, gripper 0x25.
    B,
    /// Arm C: joints 0x31-0x34, gripper 0x35.
    C,
}

impl Arm {
    /// All arms, A first.
    pub const ALL: [Arm; 3] = [Arm::A, Arm::B, Arm::C];

    fn base(self) -> u8 {
        match self {
            Arm::A => 0x10,
            Arm::B => 0x20,
            Arm::C => 0x30,
        }
    }

    /// Joint node ids, base to tip.
    pub fn joints(self) -> [u8; 4] {
        let b = self.base();
        [b + 1, b + 2, b + 3, b + 4]
    }

    /// Gripper node id.
    pub fn gripper(self) -> u8 {
        self.base() + 5
    }

    /// Joints then gripper.
    pub fn nodes(self) -> [u8; 5] {
        let j = self.joints();
        [j[0], j[1], j[2], j[3], self.gripper()]
    }

    /// The arm a node belongs to, if any.
    pub fn of_node(node: u8) -> Option<Arm> {
        Arm::ALL.into_iter().find(|a| a.nodes().contains(&node))
    }
}

/// The modules of a tile's three arms (joints and grippers, A first: 15 nodes), the ones a
/// hardware tile must have answering before a run starts.
pub fn arm_nodes() -> Vec<u8> {
    Arm::ALL.into_iter().flat_map(Arm::nodes).collect()
}

/// Every module on one tile's arm bus: arms A, B, C, then the elevator (16 nodes).
pub fn tile_nodes() -> Vec<u8> {
    let mut v: Vec<u8> = Arm::ALL.into_iter().flat_map(Arm::nodes).collect();
    v.push(ELEVATOR_NODE);
    v
}

/// The module type a node of a standard tile has.
pub fn module_type_of(node: u8) -> Option<&'static str> {
    if node == ELEVATOR_NODE {
        return Some(module_types::ELEVATOR);
    }
    let arm = Arm::of_node(node)?;
    Some(if node == arm.gripper() { module_types::GRIPPER } else { module_types::JOINT })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_ids_match_the_spec() {
        assert_eq!(Arm::A.joints(), [0x11, 0x12, 0x13, 0x14]);
        assert_eq!(Arm::A.gripper(), 0x15);
        assert_eq!(Arm::B.nodes(), [0x21, 0x22, 0x23, 0x24, 0x25]);
        assert_eq!(Arm::C.nodes(), [0x31, 0x32, 0x33, 0x34, 0x35]);
        let all = tile_nodes();
        assert_eq!(all.len(), 16);
        assert_eq!(all.last(), Some(&0x40));
        assert_eq!(Arm::of_node(0x23), Some(Arm::B));
        assert_eq!(Arm::of_node(0x40), None);
        assert_eq!(module_type_of(0x35), Some("gripper"));
        assert_eq!(module_type_of(0x31), Some("joint"));
        assert_eq!(module_type_of(0x40), Some("elevator"));
        assert_eq!(module_type_of(0x01), None);
    }
}
