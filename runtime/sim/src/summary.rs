//! The result of a run: the final table and the `--json` object, with the invariant checks.

use crate::diagnosis::Diagnosis;
use crate::engine::{Ending, Simulation, TileError};
use serde::Serialize;

/// Per-bus traffic.
#[derive(Clone, Debug, Serialize)]
pub struct BusSummary {
    /// Bus name (candump interface).
    pub bus: String,
    /// Frames carried.
    pub frames: u64,
    /// Highest load in a 10 ms window.
    pub peak_load: f64,
    /// Frames destroyed by injected loss.
    pub lost: u64,
    /// The URI of a hardware bus (hardware in the loop).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uri: Option<String>,
    /// Error frames received (a hardware bus).
    #[serde(skip_serializing_if = "is_zero")]
    pub error_frames: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// Everything a run reports.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Every tile is C* and the built structure equals the GRS.
    pub complete: bool,
    /// The lifted floors equal the structure.
    pub structure_matches_grs: bool,
    /// Why the run ended.
    pub ending: Ending,
    /// Floors lifted.
    pub floors: usize,
    /// Floors in the structure.
    pub floors_total: usize,
    /// Ticks run.
    pub ticks: u64,
    /// Simulated seconds.
    pub seconds: f64,
    /// Number of tiles.
    pub tiles: usize,
    /// Placements (including repairs).
    pub placements: u64,
    /// Arm-to-arm passes.
    pub passes: u64,
    /// Placements that repaired a disturbance.
    pub repairs: u64,
    /// Resources taken from feeders.
    pub resources_taken: u64,
    /// Resources in the structure (lifted floors and current cradles).
    pub resources_placed: u64,
    /// Resources unaccounted for (taken - placed - held - dropped - removed - put back); 0 when nothing
    /// was lost or duplicated.
    pub resources_lost: i64,
    /// Resources held by arms at the end.
    pub resources_held: u64,
    /// Resources dropped by injected faults.
    pub resources_dropped: u64,
    /// Resources removed from cradles by injected faults.
    pub resources_removed: u64,
    /// Resources put back into a feeder (sent back from a blocked arm column).
    pub resources_returned: u64,
    /// Actions refused by physical rules.
    pub refused_actions: u64,
    /// Tiles that stopped on a run-time error.
    pub tile_errors: Vec<TileError>,
    /// Tile processes that went away during the run (`ccl world` only; absent otherwise).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tile_processes_lost: Vec<crate::engine::LostProcess>,
    /// Frames on the backbone.
    pub backbone_frames: u64,
    /// Frames on all arm buses.
    pub arm_bus_frames: u64,
    /// Traffic per bus.
    pub buses: Vec<BusSummary>,
    /// The backbone's segments (one when it is a single bus), then the trunk joining their
    /// gateways when there is more than one.
    pub segments: Vec<crate::segments::SegmentStats>,
    /// What each segment's gateway forwarded (none for a single segment).
    pub gateways: Vec<crate::segments::GatewayStats>,
    /// Invariant violations (empty when every invariant held).
    pub violations: Vec<String>,
    /// True when no invariant was violated.
    pub invariants_hold: bool,
    /// The last tick with progress (a placement, lift, pass or C*) or a fault applied.
    pub last_progress: u64,
    /// For every element a fault removed and the tiles placed again: ticks from the removal
    /// to the repair.
    pub repair_latencies: Vec<u64>,
    /// Resources taken beyond what the structure and the replacements need: nodes, trusses.
    pub over_taken: [u64; 2],
    /// Why a run that did not complete stopped (absent when it completed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diagnosis: Option<Diagnosis>,
    /// Injected faults that never found their condition (a drop whose arm never held anything
    /// while idle, a removal whose cradle stayed empty), in their command-line form.
    pub faults_not_applied: Vec<String>,
    /// What real hardware reported wrong (hardware in the loop; absent when nothing).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub hardware_errors: Vec<crate::world::HardwareError>,
    /// How simulated time kept to the wall clock (only with the real clock: hardware attached,
    /// `ccl world --clock real`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pacing: Option<crate::clock::PacingReport>,
}

impl Summary {
    /// Summarises a finished simulation.
    pub fn of(sim: &Simulation, ending: Ending) -> Summary {
        // (Diagnosis::of takes the world itself: before the world is held here.)
        let matches = sim.world.lock().structure_matches();
        let complete = ending == Ending::Complete && matches;
        let diagnosis = (!complete).then(|| Diagnosis::of(sim));
        let w = sim.world.lock();
        let c = &w.counters;
        let mut violations = w.violations.clone();
        if let Err(m) = w.conservation() {
            violations.push(m);
        }
        let over_taken = w.over_taken();
        for (k, n) in over_taken.iter().enumerate() {
            if *n > 0 {
                let kind = crate::geometry::Resource::ALL[k].name();
                violations.push(format!(
                    "over-taken: {n} {kind}(s) taken beyond what the structure and the replacements of lost ones need"
                ));
            }
        }
        violations.extend(w.stranded());
        let placed = w.in_structure();
        let lost = c.resources_taken as i64 - (placed + w.held() + c.dropped + c.removed + c.returned) as i64;
        let mut buses = vec![BusSummary {
            bus: "backbone".into(),
            frames: sim.backbone_frames(),
            peak_load: sim.backbone_peak_load(),
            lost: sim.backbone_lost(),
            uri: sim.bridge.as_ref().map(|b| b.uri.clone()),
            error_frames: sim.bridge.as_ref().map_or(0, |b| b.stats().error_frames),
        }];
        let hardware = sim.hardware_arm_buses();
        for (id, frames, peak) in sim.arm_bus_stats() {
            let hw = hardware.iter().find(|h| h.0 == id);
            buses.push(BusSummary {
                bus: format!("arm{id}"),
                frames,
                peak_load: peak,
                lost: 0,
                uri: hw.map(|h| h.1.clone()),
                error_frames: hw.map_or(0, |h| h.2),
            });
        }
        Summary {
            complete,
            structure_matches_grs: matches,
            ending,
            floors: w.built.len(),
            floors_total: w.grs.floors.len(),
            ticks: sim.tick,
            seconds: sim.tick as f64 * crate::config::TICK_US as f64 / 1e6,
            tiles: w.tiles.len(),
            placements: c.placements,
            passes: c.passes,
            repairs: c.repairs,
            resources_taken: c.resources_taken,
            resources_placed: placed,
            resources_lost: lost,
            resources_held: w.held(),
            resources_dropped: c.dropped,
            resources_removed: c.removed,
            resources_returned: c.returned,
            refused_actions: c.refused,
            tile_errors: sim.errors.clone(),
            tile_processes_lost: sim.lost.clone(),
            backbone_frames: sim.backbone_frames(),
            arm_bus_frames: sim.arm_bus_frames(),
            invariants_hold: violations.is_empty(),
            violations,
            buses,
            segments: {
                let bb = sim.backbone();
                let mut v = bb.segment_stats();
                v.extend(bb.trunk_stats());
                v
            },
            gateways: sim.backbone().gateway_stats(),
            last_progress: sim.last_progress,
            over_taken,
            repair_latencies: w.repair_latencies.clone(),
            diagnosis,
            faults_not_applied: sim.pending_faults().iter().map(|f| f.to_string()).collect(),
            hardware_errors: w.hardware_errors.clone(),
            pacing: sim.pacer.as_ref().map(crate::clock::Pacer::report),
        }
    }

    /// True when the run should exit 0.
    pub fn success(&self) -> bool {
        self.complete
            && self.invariants_hold
            && self.tile_errors.is_empty()
            && self.tile_processes_lost.iter().all(|l| l.rejoined.is_some())
            && self.hardware_errors.is_empty()
    }

    /// The human-readable final table.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let yes = |b: bool| if b { "yes" } else { "NO" };
        let row = |s: &mut String, k: &str, v: String| s.push_str(&format!("  {k:<22} {v}\n"));
        s.push_str(if self.complete { "Structure complete.\n" } else { "Structure NOT complete.\n" });
        row(&mut s, "ending", format!("{:?}", self.ending).to_lowercase());
        row(&mut s, "ticks", format!("{} ({:.2} s simulated)", self.ticks, self.seconds));
        row(&mut s, "floors", format!("{} of {}", self.floors, self.floors_total));
        row(&mut s, "tiles", self.tiles.to_string());
        row(&mut s, "placements", self.placements.to_string());
        row(&mut s, "passes", self.passes.to_string());
        row(&mut s, "repairs", self.repairs.to_string());
        row(&mut s, "resources taken", self.resources_taken.to_string());
        row(&mut s, "resources placed", self.resources_placed.to_string());
        row(&mut s, "resources held", self.resources_held.to_string());
        row(&mut s, "dropped / removed", format!("{} / {}", self.resources_dropped, self.resources_removed));
        if self.resources_returned > 0 {
            row(&mut s, "put back", self.resources_returned.to_string());
        }
        row(&mut s, "resources lost", self.resources_lost.to_string());
        row(&mut s, "refused actions", self.refused_actions.to_string());
        row(&mut s, "tile errors", self.tile_errors.len().to_string());
        if !self.tile_processes_lost.is_empty() {
            let back = self.tile_processes_lost.iter().filter(|l| l.rejoined.is_some()).count();
            row(&mut s, "processes lost", format!("{} ({back} rejoined)", self.tile_processes_lost.len()));
        }
        let arm_peak = self.buses.iter().skip(1).map(|b| b.peak_load).fold(0.0, f64::max);
        row(
            &mut s,
            "backbone frames",
            format!(
                "{} (peak load {:.1}%, {} lost)",
                self.backbone_frames,
                self.buses[0].peak_load * 100.0,
                self.buses[0].lost
            ),
        );
        if self.segments.len() > 1 {
            for seg in &self.segments {
                let what = if seg.tiles > 0 { format!("{} tiles", seg.tiles) } else { "gateways".into() };
                row(
                    &mut s,
                    &format!("  {}", seg.bus),
                    format!(
                        "{} frames, {what}, peak load {:.1}%, {} lost",
                        seg.frames,
                        seg.peak_load * 100.0,
                        seg.lost
                    ),
                );
            }
            let to: u64 = self.gateways.iter().map(|g| g.to_trunk).sum();
            let from: u64 = self.gateways.iter().map(|g| g.from_trunk).sum();
            let q = self.gateways.iter().map(|g| g.peak_queue).max().unwrap_or(0);
            let dropped: u64 = self.gateways.iter().map(|g| g.dropped).sum();
            row(
                &mut s,
                "gateways",
                format!("{} to the trunk, {from} from it (longest queue {q}, {dropped} dropped)", to),
            );
        }
        row(&mut s, "arm bus frames", format!("{} (peak load per tile {:.1}%)", self.arm_bus_frames, arm_peak * 100.0));
        for b in self.buses.iter().filter(|b| b.uri.is_some()) {
            row(
                &mut s,
                &format!("{} (hardware)", b.bus),
                format!("{} frames, {} error frames, {}", b.frames, b.error_frames, b.uri.as_deref().unwrap_or("")),
            );
        }
        if let Some(p) = &self.pacing {
            row(
                &mut s,
                "real time",
                format!(
                    "{} ticks paced, {} late (worst by {:.1} ms)",
                    p.ticks,
                    p.late_ticks,
                    p.max_late_us as f64 / 1000.0
                ),
            );
            for t in &p.late_tiles {
                row(
                    &mut s,
                    &format!("  tile {} ({},{})", t.tile, t.row, t.col),
                    format!("late for {} ticks (first tick {})", t.late_steps, t.first_tick),
                );
            }
        }
        row(&mut s, "structure = GRS", yes(self.structure_matches_grs).into());
        row(&mut s, "resources conserved", yes(self.resources_lost == 0).into());
        row(
            &mut s,
            "invariants",
            match (self.invariants_hold, self.complete) {
                (true, true) => "all hold".into(),
                (true, false) => "none violated so far (the run did not complete)".into(),
                (false, _) => format!("{} violated", self.violations.len()),
            },
        );
        if !self.faults_not_applied.is_empty() {
            row(&mut s, "faults not applied", self.faults_not_applied.join(" "));
        }
        for v in self.violations.iter().take(10) {
            s.push_str(&format!("    violation: {v}\n"));
        }
        if let Some(d) = &self.diagnosis {
            s.push_str(&d.lines());
        }
        for e in &self.hardware_errors {
            s.push_str(&format!("    hardware fault at tick {}: {}\n", e.tick, e.message));
        }
        for l in self.tile_processes_lost.iter().take(5) {
            let back = l.rejoined.map_or("never came back".to_string(), |t| format!("rejoined at tick {t}"));
            s.push_str(&format!(
                "    tile {} ({},{}) lost its process at tick {}, {back}\n",
                l.tile, l.row, l.col, l.tick
            ));
        }
        for e in self.tile_errors.iter().take(5) {
            s.push_str(&format!("    tile {} ({},{}) stopped at tick {}:\n", e.tile, e.row, e.col, e.tick));
            for l in e.message.lines() {
                s.push_str(&format!("      {l}\n"));
            }
        }
        s
    }
}
