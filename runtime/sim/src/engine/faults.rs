//! Injected faults as the engine applies them, and tile runtimes started again (a restart
//! fault, or a tile process that joined again).

use super::{LostProcess, SetupError, Simulation, TileError, first_line};
use crate::faults::Fault;
use crate::slot::Tile;

impl Simulation {
    /// Applies the injected faults whose moment came by `tick` (a removal or drop waits until
    /// it can take effect).
    pub(super) fn apply_faults(&mut self, tick: u64) {
        let mut still = Vec::new();
        let pending = std::mem::take(&mut self.pending);
        for f in pending {
            let due = match &f {
                Fault::Remove { tick: t, .. }
                | Fault::Drop { tick: t, .. }
                | Fault::Arm { tick: t, .. }
                | Fault::Restart { tick: t, .. } => *t <= tick,
                Fault::FrameLoss(_) => false,
            };
            if !due {
                still.push(f);
                continue;
            }
            let slot = f.tile().and_then(|(r, c)| self.world.lock().slot_at(r, c));
            let Some(slot) = slot else { continue };
            let done = match f {
                Fault::Remove { pos, .. } => self.world.lock().remove(slot, pos),
                Fault::Drop { arm, .. } => self.world.lock().drop_held(slot, arm),
                Fault::Arm { arm, ticks, .. } => {
                    self.world.lock().arm_fault(slot, arm, ticks);
                    true
                }
                Fault::Restart { .. } => {
                    self.restart(slot);
                    true
                }
                Fault::FrameLoss(_) => true,
            };
            if !done {
                still.push(f);
            }
        }
        self.pending = still;
    }

    fn restart(&mut self, slot: usize) {
        self.reboot(slot, "fault_restart", "runtime restarted");
    }

    /// Starts the runtime of tile `slot` again from scratch (its physical state stays), logging
    /// `kind` and `detail`.
    pub(super) fn reboot(&mut self, slot: usize, kind: &str, detail: &str) {
        let ctx = self.ctxs[slot].clone();
        {
            let mut w = self.world.lock();
            let tick = w.tick;
            w.events.push(tick, Some(ctx.id), kind, detail);
        }
        // Messages that arrived for the old runtime are gone with it, and so is what it asked
        // of the inbox (the new runtime's tables start empty: it must hear every message).
        {
            let mut bb = ctx.backbone.lock();
            while bb.has_msg().unwrap_or(false) {
                let _ = bb.recv();
            }
            bb.deliver_repeats();
        }
        self.seen[slot] = None;
        self.asleep[slot] = 0;
        if let Some(l) = self.lanes.as_mut().filter(|l| l.elsewhere(slot)) {
            match l.reboot(slot) {
                Ok(()) => self.tiles[slot] = Tile::Threaded { stopped: None, exited: false },
                Err(message) => {
                    self.tiles[slot].stop(message.clone());
                    let (row, col) = ctx.rc;
                    self.errors.push(TileError { tile: ctx.id, row, col, tick: self.tick, message });
                }
            }
            self.cstar[slot] = false;
            return;
        }
        let booted = match self.host.boot(&ctx, &self.setup) {
            Ok(Err((t, why))) if t.process_lost() => {
                let tick = self.tick;
                self.lost.push(LostProcess {
                    tile: ctx.id,
                    row: ctx.rc.0,
                    col: ctx.rc.1,
                    tick,
                    why: why.clone(),
                    rejoined: None,
                });
                self.world.lock().events.push(tick, Some(ctx.id), "tile_process_lost", first_line(&why));
                self.tiles[slot] = t;
                self.cstar[slot] = false;
                return;
            }
            other => other,
        };
        let booted = booted.and_then(|b| {
            b.map_err(|(_, rendered)| SetupError {
                diagnostic: Box::new(ccl_lang::diagnostic::Diagnostic::bare(first_line(&rendered))),
                rendered: Some(rendered),
                bad_input: true,
            })
        });
        match booted {
            Ok(mut t) => {
                if self.setup.share_code {
                    t.share_code_of(crate::slot::code_lender(&self.tiles, slot));
                }
                self.tiles[slot] = t;
            }
            Err(e) => {
                let msg = e.rendered.unwrap_or_else(|| e.diagnostic.message.clone());
                self.tiles[slot].stop(msg.clone());
                self.errors.push(TileError {
                    tile: ctx.id,
                    row: ctx.rc.0,
                    col: ctx.rc.1,
                    tick: self.tick,
                    message: msg,
                });
            }
        }
        self.cstar[slot] = false;
    }
}
