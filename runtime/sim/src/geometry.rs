//! The testbed's geometry in one place (testbed.md section 1): lattice elements, the 13
//! cradle positions of a tile, which arm reaches which position, the per-arm placement order,
//! and ownership. Every assumption of the model that concerns geometry lives here.

use crate::map::TestbedMap;
use std::fmt;

/// What a lattice element is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ElemKind {
    /// A node at a lattice point.
    Node,
    /// A horizontal truss from `(x, y)` to `(x + 1, y)`.
    HTruss,
    /// A vertical truss from `(x, y)` to `(x, y + 1)`.
    VTruss,
}

impl ElemKind {
    /// The name used in `grs()` records and events.
    pub fn name(self) -> &'static str {
        match self {
            ElemKind::Node => "node",
            ElemKind::HTruss => "htruss",
            ElemKind::VTruss => "vtruss",
        }
    }

    /// The resource that fills it.
    pub fn resource(self) -> Resource {
        match self {
            ElemKind::Node => Resource::Node,
            _ => Resource::Truss,
        }
    }
}

/// A physical resource: what a feeder gives and an arm holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Resource {
    /// A node.
    Node,
    /// A truss (horizontal or vertical: the same part).
    Truss,
}

impl Resource {
    /// Both kinds, in index order.
    pub const ALL: [Resource; 2] = [Resource::Node, Resource::Truss];

    /// 0 for a node, 1 for a truss (indexes per-kind counters).
    pub fn index(self) -> usize {
        self as usize
    }

    /// `"node"` or `"truss"`.
    pub fn name(self) -> &'static str {
        match self {
            Resource::Node => "node",
            Resource::Truss => "truss",
        }
    }

    /// Parses `"node"` / `"truss"`.
    pub fn parse(s: &str) -> Option<Resource> {
        match s {
            "node" => Some(Resource::Node),
            "truss" => Some(Resource::Truss),
            _ => None,
        }
    }
}

/// One lattice element of a floor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Elem {
    /// Node, horizontal or vertical truss.
    pub kind: ElemKind,
    /// Lattice x (0..=2C).
    pub x: i32,
    /// Lattice y (0..=R).
    pub y: i32,
}

impl fmt::Display for Elem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}({},{})", self.kind.name(), self.x, self.y)
    }
}

impl Elem {
    /// The two end nodes of a truss (a node has none).
    pub fn ends(&self) -> Option<[Elem; 2]> {
        let n = |x, y| Elem { kind: ElemKind::Node, x, y };
        match self.kind {
            ElemKind::Node => None,
            ElemKind::HTruss => Some([n(self.x, self.y), n(self.x + 1, self.y)]),
            ElemKind::VTruss => Some([n(self.x, self.y), n(self.x, self.y + 1)]),
        }
    }
}

/// The three arms of a tile, over the lattice columns `2c` (C), `2c+1` (B) and `2c+2` (A).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ArmName {
    /// Over `x = 2c + 2`.
    A,
    /// Over `x = 2c + 1`.
    B,
    /// Over `x = 2c`.
    C,
}

impl ArmName {
    /// All arms.
    pub const ALL: [ArmName; 3] = [ArmName::A, ArmName::B, ArmName::C];

    /// `"A"`, `"B"` or `"C"`.
    pub fn name(self) -> &'static str {
        match self {
            ArmName::A => "A",
            ArmName::B => "B",
            ArmName::C => "C",
        }
    }

    /// Parses an arm name.
    pub fn parse(s: &str) -> Option<ArmName> {
        match s {
            "A" | "a" => Some(ArmName::A),
            "B" | "b" => Some(ArmName::B),
            "C" | "c" => Some(ArmName::C),
            _ => None,
        }
    }

    /// Index 0..3 (A, B, C).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The placement order of this arm (seed's iteration table).
    pub fn order(self) -> &'static [u8] {
        match self {
            ArmName::C => &[1, 6, 9],
            ArmName::B => &[3, 2, 7, 11, 10],
            ArmName::A => &[5, 4, 8, 13, 12],
        }
    }

    /// The arm geometry used by the kinematics crate.
    pub fn kinematic(self) -> ccl_arm::ArmId {
        match self {
            ArmName::A => ccl_arm::ArmId::A,
            ArmName::B => ccl_arm::ArmId::B,
            ArmName::C => ccl_arm::ArmId::C,
        }
    }
}

/// The element at cradle position `pos` (1..=13) of tile `(r, c)`.
pub fn position_elem(r: i32, c: i32, pos: u8) -> Option<Elem> {
    let (x0, y0) = (2 * c, r);
    let e = |kind, x, y| Some(Elem { kind, x, y });
    use ElemKind::*;
    match pos {
        1 => e(Node, x0, y0),
        2 => e(HTruss, x0, y0),
        3 => e(Node, x0 + 1, y0),
        4 => e(HTruss, x0 + 1, y0),
        5 => e(Node, x0 + 2, y0),
        6 => e(VTruss, x0, y0),
        7 => e(VTruss, x0 + 1, y0),
        8 => e(VTruss, x0 + 2, y0),
        9 => e(Node, x0, y0 + 1),
        10 => e(HTruss, x0, y0 + 1),
        11 => e(Node, x0 + 1, y0 + 1),
        12 => e(HTruss, x0 + 1, y0 + 1),
        13 => e(Node, x0 + 2, y0 + 1),
        _ => None,
    }
}

/// The cradle position of `e` on tile `(r, c)`, if the tile covers it.
pub fn elem_position(r: i32, c: i32, e: Elem) -> Option<u8> {
    (1..=13).find(|&p| position_elem(r, c, p) == Some(e))
}

/// The arm that reaches position `pos` (it places the nodes and vertical truss of its column
/// and the horizontal trusses to its left).
pub fn arm_for_position(pos: u8) -> Option<ArmName> {
    match pos {
        1 | 6 | 9 => Some(ArmName::C),
        2 | 3 | 7 | 10 | 11 => Some(ArmName::B),
        4 | 5 | 8 | 12 | 13 => Some(ArmName::A),
        _ => None,
    }
}

/// The tiles that cover `e` (at most four), as `(r, c)`.
pub fn covering_tiles(e: Elem, map: &TestbedMap) -> Vec<(i32, i32)> {
    let mut out = Vec::new();
    for r in (e.y - 1).max(0)..=e.y.min(map.rows as i32 - 1) {
        for c in ((e.x - 2) / 2).max(0)..=(e.x / 2).min(map.cols as i32 - 1) {
            if map.exists(r, c) && elem_position(r, c, e).is_some() {
                out.push((r, c));
            }
        }
    }
    out
}

/// The tile that places `e` (testbed.md ownership rules), or `None` when no tile covers it.
pub fn owner(e: Elem, map: &TestbedMap) -> Option<(i32, i32)> {
    let (rows, cols) = (map.rows as i32, map.cols as i32);
    let (r, c) = match e.kind {
        ElemKind::Node => ((e.y - 1).max(0), (e.x / 2).min(cols - 1)),
        ElemKind::HTruss => ((e.y - 1).max(0), e.x / 2),
        ElemKind::VTruss => (e.y, (e.x / 2).min(cols - 1)),
    };
    if r < rows && c >= 0 && c < cols && map.exists(r, c) && elem_position(r, c, e).is_some() {
        return Some((r, c));
    }
    // The formula's tile is absent: the existing covering tile, preferring the right one,
    // then the back one.
    let mut cands = covering_tiles(e, map);
    cands.sort_by_key(|&(r, c)| (-c, r));
    cands.first().copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_follow_the_seed_table() {
        assert_eq!(position_elem(0, 0, 1), Some(Elem { kind: ElemKind::Node, x: 0, y: 0 }));
        assert_eq!(position_elem(1, 2, 13), Some(Elem { kind: ElemKind::Node, x: 6, y: 2 }));
        assert_eq!(position_elem(0, 0, 8), Some(Elem { kind: ElemKind::VTruss, x: 2, y: 0 }));
        assert_eq!(position_elem(0, 0, 12), Some(Elem { kind: ElemKind::HTruss, x: 1, y: 1 }));
        for arm in ArmName::ALL {
            for &p in arm.order() {
                assert_eq!(arm_for_position(p), Some(arm));
            }
        }
    }

    #[test]
    fn shared_columns_belong_to_the_right_tile_and_shared_rows_to_the_back_tile() {
        let map = TestbedMap::rect(3, 3);
        // Node at x = 2 is position 5 of tile (0,0) and position 1 of tile (0,1).
        let n = Elem { kind: ElemKind::Node, x: 2, y: 0 };
        assert_eq!(owner(n, &map), Some((0, 1)));
        // The far-right column belongs to the last tile.
        assert_eq!(owner(Elem { kind: ElemKind::Node, x: 6, y: 0 }, &map), Some((0, 2)));
        // A row between tiles (0,c) and (1,c) belongs to the back tile.
        assert_eq!(owner(Elem { kind: ElemKind::Node, x: 1, y: 1 }, &map), Some((0, 0)));
        assert_eq!(owner(Elem { kind: ElemKind::HTruss, x: 1, y: 1 }, &map), Some((0, 0)));
        assert_eq!(owner(Elem { kind: ElemKind::VTruss, x: 2, y: 1 }, &map), Some((1, 1)));
        assert_eq!(owner(Elem { kind: ElemKind::VTruss, x: 6, y: 2 }, &map), Some((2, 2)));
        assert_eq!(covering_tiles(Elem { kind: ElemKind::Node, x: 2, y: 1 }, &map).len(), 4);
    }

    #[test]
    fn absent_owner_falls_back_to_a_covering_tile() {
        // Tile (0,1) missing: its column must still reach the front (not checked here).
        let map = TestbedMap::from_rows(&[vec![true, false], vec![true, true]]);
        let n = Elem { kind: ElemKind::Node, x: 2, y: 0 };
        assert_eq!(owner(n, &map), Some((0, 0)));
    }
}
