//! The invariants a run is judged by: the structure built equals the GRS, resources are
//! conserved, and none was taken beyond need or left stranded.

use super::World;
use crate::geometry::{ArmName, Elem, ElemKind, Resource, arm_for_position, elem_position, owner};
use std::collections::BTreeSet;

impl World {
    /// True when the lifted floors equal the structure.
    pub fn structure_matches(&self) -> bool {
        self.built.len() == self.grs.floors.len() && self.built.iter().zip(self.grs.floors.iter()).all(|(a, b)| a == b)
    }

    /// Resources taken beyond what the structure and the replacements of dropped and removed
    /// resources need, per kind (node, truss): an algorithm that keeps its books right takes
    /// none.
    pub fn over_taken(&self) -> [u64; 2] {
        let mut need = [0u64; 2];
        for e in self.grs.floors.iter().flatten() {
            need[e.kind.resource().index()] += 1;
        }
        let c = &self.counters;
        [0, 1].map(|k| c.taken_by_kind[k].saturating_sub(need[k] + c.lost_by_kind[k] + c.returned_by_kind[k]))
    }

    /// Resources that arms hold beyond what their arm column still needs on the current floor
    /// (every resource travels in one arm column, from its front tile's feeder to the tile
    /// that places it, so more than that cannot all be placed): one message per arm column
    /// and kind. After the last floor every held resource is stranded.
    pub fn stranded(&self) -> Vec<String> {
        use std::collections::BTreeMap;
        // (column, arm index, kind index) -> (held, still needed)
        let mut books: BTreeMap<(i32, usize, usize), (u64, u64)> = BTreeMap::new();
        for t in &self.tiles {
            for (ai, a) in t.arms.iter().enumerate() {
                if let Some(kind) = a.held {
                    books.entry((t.c, ai, kind.index())).or_default().0 += 1;
                }
            }
        }
        if let Some(floor) = self.grs.floors.get(self.floor) {
            for e in floor.difference(&self.placed) {
                let Some((r, c)) = owner(*e, &self.map) else { continue };
                let Some(arm) = elem_position(r, c, *e).and_then(arm_for_position) else { continue };
                books.entry((c, arm.index(), e.kind.resource().index())).or_default().1 += 1;
            }
        }
        let floor_name = if self.floor < self.grs.floors.len() {
            format!("floor {}", self.floor + 1)
        } else {
            "the structure".into()
        };
        books
            .into_iter()
            .filter(|(_, (held, need))| held > need)
            .map(|((c, ai, k), (held, need))| {
                format!(
                    "stranded: arms {} of column {c} hold {held} {}(s) where {floor_name} still needs {need}",
                    ArmName::ALL[ai].name(),
                    Resource::ALL[k].name()
                )
            })
            .collect()
    }

    /// Checks resource conservation: taken = in structure + held + dropped + removed + put back.
    pub fn conservation(&self) -> Result<(), String> {
        let c = &self.counters;
        let accounted = self.in_structure() + self.held() + c.dropped + c.removed + c.returned;
        if c.resources_taken == accounted {
            Ok(())
        } else {
            Err(format!(
                "resources taken {} != in structure {} + held {} + dropped {} + removed {} + put back {}",
                c.resources_taken,
                self.in_structure(),
                self.held(),
                c.dropped,
                c.removed,
                c.returned
            ))
        }
    }

    /// Number of elements a floor of the structure has on the current floor, for progress.
    pub fn current_floor_size(&self) -> usize {
        self.grs.floors.get(self.floor).map_or(0, BTreeSet::len)
    }

    /// True when an element kind counts as a node.
    pub fn is_node(e: &Elem) -> bool {
        e.kind == ElemKind::Node
    }
}
