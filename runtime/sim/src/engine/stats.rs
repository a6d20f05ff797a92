//! What a run measured, for the summary, the report and the inspector: the buses' loads and
//! frames, the `--profile` table, a tile's inbox.

use super::{SimSetup, Simulation};
use crate::segments::Backbone;
use crate::slot::Tile;

impl Simulation {
    /// The guarded commands that took the most time over every tile (`--profile`): source
    /// location and text, evaluations, firings, milliseconds.
    pub fn profile_report(&self, top: usize) -> String {
        let mut by_site: std::collections::BTreeMap<String, [u64; 5]> = std::collections::BTreeMap::new();
        for t in self.tiles.iter().filter_map(Tile::local) {
            let Some(p) = &t.run.profile else { continue };
            for (gc, gp) in t.run.program.commands.iter().zip(p) {
                let map = &t.session.map;
                let key = format!(
                    "{}  {}",
                    map.location(gc.guard_span),
                    map.snippet(gc.guard_span).lines().next().unwrap_or("")
                );
                let e = by_site.entry(key).or_default();
                for (x, y) in e.iter_mut().zip([gp.visits, gp.evals, gp.fired, gp.cycles, gp.kept_awake]) {
                    *x += y;
                }
            }
        }
        let mut rows: Vec<_> = by_site.into_iter().collect();
        rows.sort_by_key(|b| std::cmp::Reverse(b.1[3]));
        let total: u64 = rows.iter().map(|r| r.1[3]).sum();
        let mut s = format!("guarded commands by CPU time (all tiles, {:.1} Mcycles in total):\n", total as f64 / 1e6);
        for (site, [n, e, f, cy, _]) in rows.iter().take(top) {
            s.push_str(&format!(
                "  {:>9.1} Mcyc {:>5.1}%  {:>10} steps {:>10} evals {:>9} fired  {:>7.0} cyc/step  {}\n",
                *cy as f64 / 1e6,
                100.0 * *cy as f64 / total.max(1) as f64,
                n,
                e,
                f,
                *cy as f64 / (*n).max(1) as f64,
                site
            ));
        }
        // What keeps tiles stepping: after each step, the first guarded command that may do
        // something in the next one (see `SimSetup::sleep`).
        let stepped: u64 = self.tiles.iter().filter_map(Tile::local).map(|t| t.run.steps).sum();
        s.push_str(&format!(
            "tile steps: {stepped} run, {} left out (they would have done nothing); kept awake by:\n",
            self.steps_left_out
        ));
        rows.sort_by_key(|b| std::cmp::Reverse(b.1[4]));
        for (site, c) in rows.iter().take(top).filter(|r| r.1[4] > 0) {
            s.push_str(&format!("  {:>10} steps  {}\n", c[4], site));
        }
        s
    }

    /// The messages waiting in tile `slot`'s inbox (received, not read yet), oldest first.
    pub fn inbox_lines(&self, slot: usize) -> Vec<String> {
        let Some(ctx) = self.ctxs.get(slot) else { return Vec::new() };
        let w = self.world.lock();
        let bb = ctx.backbone.lock();
        bb.inbox()
            .map(|m| {
                let from =
                    w.slot(m.id.source).map_or(String::new(), |s| format!(" ({},{})", w.tiles[s].r, w.tiles[s].c));
                let to =
                    if m.id.dest == ccl_bus::backbone::BROADCAST { "all".to_string() } else { m.id.dest.to_string() };
                format!("from tile {}{from} to {to}: type {} values {:?}", m.id.source, m.id.msg_type, m.values)
            })
            .collect()
    }

    /// The setup the run was built from.
    pub fn setup(&self) -> &SimSetup {
        &self.setup
    }

    /// Frames carried by the backbone.
    pub fn backbone_frames(&self) -> u64 {
        self.backbone.segment_stats().iter().map(|s| s.frames).sum()
    }

    /// Backbone frames destroyed by injected loss.
    pub fn backbone_lost(&self) -> u64 {
        self.backbone.segment_stats().iter().map(|s| s.lost).sum()
    }

    /// Peak load of the backbone: the highest of its segments and trunk.
    pub fn backbone_peak_load(&self) -> f64 {
        let segs = self.backbone.segment_stats().iter().map(|s| s.peak_load).fold(0.0, f64::max);
        self.backbone.trunk_stats().map_or(segs, |t| segs.max(t.peak_load))
    }

    /// The backbone's segments, trunk and gateways.
    pub fn backbone(&self) -> &Backbone {
        &self.backbone
    }

    /// Time the backbone was busy so far, microseconds: its busiest bus's (segment or trunk).
    pub fn backbone_busy_us(&self) -> u64 {
        self.backbone.buses().iter().map(|(_, b)| b.stats().busy_us).max().unwrap_or(0)
    }

    /// Time each arm bus was busy so far, microseconds, by slot.
    pub fn arm_bus_busy_us(&self) -> Vec<u64> {
        self.arm_buses.iter().map(|a| a.lock().busy_us()).collect()
    }

    /// Frames carried by every arm bus together.
    pub fn arm_bus_frames(&self) -> u64 {
        self.arm_buses.iter().map(|a| a.lock().frames()).sum()
    }

    /// (tile id, URI, error frames received) of each hardware arm bus.
    pub fn hardware_arm_buses(&self) -> Vec<(u16, String, u64)> {
        let hw = self.arm_buses.iter().zip(&self.ctxs).filter(|(a, _)| a.lock().sim.is_none());
        hw.map(|(a, c)| {
            let a = a.lock();
            (c.id, a.uri.clone().unwrap_or_default(), a.error_frames())
        })
        .collect()
    }

    /// (tile id, frames, peak load) of each arm bus.
    pub fn arm_bus_stats(&self) -> Vec<(u16, u64, f64)> {
        self.arm_buses
            .iter()
            .zip(&self.ctxs)
            .map(|(a, c)| {
                let a = a.lock();
                (c.id, a.frames(), a.peak_load())
            })
            .collect()
    }
}
