//! Which asleep tiles the engine must look at: those the world changed (its wake flags) and
//! those frames arrived for (the backbone segments' arrivals, mapped to tile slots here).

use super::Simulation;
use crate::natives::TileCtx;
use crate::segments::Backbone;
use std::sync::Arc;

impl Simulation {
    /// Wakes the tiles that frames arrived for in this tick.
    pub(super) fn wake_receivers(&mut self) {
        for (s, bus) in self.backbone.segments().iter().enumerate() {
            bus.take_arrivals(&mut self.arrivals);
            for port in self.arrivals.drain(..) {
                if let Some(&slot) = self.slot_of_port.get(s).and_then(|p| p.get(port))
                    && let Some(w) = self.wakes.get(slot)
                {
                    w.store(true, std::sync::atomic::Ordering::Relaxed);
                }
            }
        }
    }
}

/// Per backbone segment, the slot of the tile at each port (`usize::MAX` where none is);
/// starts listing the ports that frames arrive at (see [`Simulation::wake_receivers`]).
pub(super) fn slots_of_ports(backbone: &Backbone, ctxs: &[Arc<TileCtx>]) -> Vec<Vec<usize>> {
    let segments = backbone.segments();
    let mut slots: Vec<Vec<usize>> = vec![Vec::new(); segments.len()];
    for ctx in ctxs {
        let s = backbone.segment_index(ctx.id);
        let port = ctx.backbone.lock().bus().port();
        let v = &mut slots[s];
        if v.len() <= port {
            v.resize(port + 1, usize::MAX);
        }
        v[port] = ctx.slot;
    }
    for bus in segments {
        bus.watch_arrivals();
    }
    slots
}
