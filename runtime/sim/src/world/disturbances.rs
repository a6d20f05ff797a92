//! Injected faults as the world applies them: removals, drops, arm faults and the faults
//! real hardware reports, each with whether it can take effect now.

use super::{Action, ArmStatus, HardwareError, World};
use crate::geometry::{ArmName, position_elem};

impl World {
    /// Whether a removal fault on cradle `pos` of tile `slot` would take effect now: the cradle
    /// holds a resource, and the floor is neither going up nor about to (once every tile asked
    /// for the lift, the elevators engage in this very tick, after every tile's last look).
    pub fn removable(&self, slot: usize, pos: u8) -> bool {
        let (r, c) = (self.tiles[slot].r, self.tiles[slot].c);
        position_elem(r, c, pos)
            .is_some_and(|e| self.lift.until.is_none() && !self.lift_engaging() && self.placed.contains(&e))
    }

    /// Whether a drop fault on an arm would take effect now (the arm is idle and holding).
    pub fn droppable(&self, slot: usize, arm: ArmName) -> bool {
        let a = &self.tiles[slot].arms[arm.index()];
        a.status == ArmStatus::Idle && a.held.is_some()
    }

    /// Injected fault: removes the resource in cradle `pos` of tile `slot` if there is one.
    pub fn remove(&mut self, slot: usize, pos: u8) -> bool {
        if !self.removable(slot, pos) {
            return false;
        }
        let (r, c) = (self.tiles[slot].r, self.tiles[slot].c);
        let Some(e) = position_elem(r, c, pos) else { return false };
        self.placed.remove(&e);
        self.removed_at.insert(e, self.tick);
        self.set_switches(e, false);
        self.counters.removed += 1;
        self.counters.lost_by_kind[e.kind.resource().index()] += 1;
        self.events.push(self.tick, Some(self.tiles[slot].id), "fault_remove", &format!("{pos} {e}"));
        true
    }

    /// Injected fault: the arm drops what it holds (only when idle and holding).
    pub fn drop_held(&mut self, slot: usize, arm: ArmName) -> bool {
        if !self.droppable(slot, arm) {
            return false;
        }
        if let Some(kind) = self.arm_mut(slot, arm.index()).held.take() {
            self.counters.lost_by_kind[kind.index()] += 1;
        }
        self.counters.dropped += 1;
        self.events.push(self.tick, Some(self.tiles[slot].id), "fault_drop", arm.name());
        true
    }

    /// Injected fault: the arm stops for `ticks`; an action in progress is abandoned (a pass
    /// in progress is abandoned on both sides, the sender keeping its resource).
    pub fn arm_fault(&mut self, slot: usize, arm: ArmName, ticks: u64) {
        self.arm_fault_quietly(slot, arm, ticks);
        self.events.push(self.tick, Some(self.tiles[slot].id), "fault_arm", &format!("{} {ticks}", arm.name()));
    }

    fn arm_fault_quietly(&mut self, slot: usize, arm: ArmName, ticks: u64) {
        let ai = arm.index();
        if let ArmStatus::Busy { action, .. } = self.tiles[slot].arms[ai].status.clone() {
            match action {
                Action::PassOut { to } => self.arm_mut(to, ai).status = ArmStatus::Idle,
                Action::PassIn { from } => self.arm_mut(from, ai).status = ArmStatus::Idle,
                _ => {}
            }
        }
        self.arm_mut(slot, ai).status = ArmStatus::Fault { until: self.tick.saturating_add(ticks) };
    }

    /// Real hardware failed: the arms (all three when `arms` is empty) fault for good, so the
    /// tile program sees `"fault"`; an action in progress is abandoned as by an injected arm
    /// fault. Recorded as a `hardware_fault` event and in [`World::hardware_errors`].
    pub fn hardware_fault(&mut self, slot: usize, arms: &[ArmName], message: String) {
        let all = ArmName::ALL;
        for arm in if arms.is_empty() { &all[..] } else { arms } {
            self.arm_fault_quietly(slot, *arm, u64::MAX);
        }
        let t = &self.tiles[slot];
        self.events.push(self.tick, Some(t.id), "hardware_fault", &message);
        self.hardware_errors.push(HardwareError { tile: t.id, row: t.r, col: t.c, tick: self.tick, message });
    }

    /// The tick of the first hardware fault, if any.
    pub fn first_hardware_fault(&self) -> Option<u64> {
        self.hardware_errors.first().map(|e| e.tick)
    }
}
