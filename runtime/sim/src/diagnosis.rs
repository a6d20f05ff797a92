//! Why a run that did not complete stopped making progress: for every tile, the job it shows,
//! what each arm does and holds, and what the world refused it since the last progress. Built
//! from the world and the event log only, so it describes any tile program.

use crate::engine::Simulation;
use crate::geometry::ArmName;
use serde::Serialize;
use std::fmt::Write as _;

/// One arm at the end of the run.
#[derive(Clone, Debug, Serialize, PartialEq, Eq)]
pub struct ArmDiagnosis {
    /// `A`, `B` or `C`.
    pub arm: &'static str,
    /// `idle`, `busy`, `holding` or `fault`.
    pub state: &'static str,
    /// `node`, `truss` or empty.
    pub holding: &'static str,
}

/// One tile at the end of the run.
#[derive(Clone, Debug, Serialize, PartialEq, Eq)]
pub struct TileDiagnosis {
    /// Tile id.
    pub tile: u16,
    /// Row.
    pub row: i32,
    /// Column.
    pub col: i32,
    /// The job the tile showed last (its last `job` event), `-` before any.
    pub job: String,
    /// The tile stopped on an error.
    pub stopped: bool,
    /// The tile program called `exit()`.
    pub exited: bool,
    /// The last event of the tile program that is not a job change (`kind detail`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub last_event: Option<String>,
    /// Its arms.
    pub arms: Vec<ArmDiagnosis>,
    /// Actions the world refused this tile since the last progress.
    pub refused: u64,
    /// Why the last of those was refused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub last_refusal: Option<String>,
}

/// The state of a run that ended without completing.
#[derive(Clone, Debug, Serialize, PartialEq, Eq)]
pub struct Diagnosis {
    /// The last tick with progress (a placement, lift, pass or C*) or a fault applied.
    pub last_progress: u64,
    /// Every tile.
    pub tiles: Vec<TileDiagnosis>,
}

impl Diagnosis {
    /// Describes `sim` as it is now.
    pub fn of(sim: &Simulation) -> Diagnosis {
        let w = sim.world.lock();
        let since = sim.last_progress;
        let mut tiles: Vec<TileDiagnosis> = w
            .tiles
            .iter()
            .enumerate()
            .map(|(slot, t)| TileDiagnosis {
                tile: t.id,
                row: t.r,
                col: t.c,
                job: "-".into(),
                stopped: sim.tiles[slot].stopped().is_some(),
                exited: sim.tiles[slot].exited(),
                last_event: None,
                arms: t
                    .arms
                    .iter()
                    .zip(ArmName::ALL)
                    .map(|(a, n)| ArmDiagnosis {
                        arm: n.name(),
                        state: a.state_name(),
                        holding: a.held.map_or("", crate::geometry::Resource::name),
                    })
                    .collect(),
                refused: 0,
                last_refusal: None,
            })
            .collect();
        for e in &w.events.events {
            let Some(slot) = e.tile.and_then(|id| w.slot(id)) else { continue };
            match e.kind.as_str() {
                "job" => tiles[slot].job = e.detail.clone(),
                "repair" | "floor" | "precondition" => {
                    let said = if e.detail.starts_with(e.kind.as_str()) {
                        e.detail.clone()
                    } else {
                        format!("{} {}", e.kind, e.detail)
                    };
                    tiles[slot].last_event = Some(said);
                }
                "refused" | "place_failed" if e.tick > since => {
                    tiles[slot].refused += 1;
                    tiles[slot].last_refusal = Some(e.detail.clone());
                }
                _ => {}
            }
        }
        Diagnosis { last_progress: since, tiles }
    }

    /// The diagnosis as lines for the final table: tiles that hold something, refuse, or
    /// stopped, then one line for the others.
    pub fn lines(&self) -> String {
        let mut s = format!("  diagnosis: no progress since tick {}\n", self.last_progress);
        let mut quiet = Vec::new();
        for t in &self.tiles {
            let arms: Vec<String> = t
                .arms
                .iter()
                .filter(|a| a.state != "idle")
                .map(|a| {
                    if a.holding.is_empty() {
                        format!("{} {}", a.arm, a.state)
                    } else {
                        format!("{} {} {}", a.arm, a.state, a.holding)
                    }
                })
                .collect();
            if arms.is_empty() && t.refused == 0 && !t.stopped && !t.exited {
                quiet.push(format!("{} ({},{}) {}", t.tile, t.row, t.col, t.job));
                continue;
            }
            let _ = write!(s, "    tile {} ({},{}) {}", t.tile, t.row, t.col, t.job);
            if t.stopped {
                s.push_str(", stopped");
            }
            if t.exited {
                s.push_str(", exited");
                if let Some(e) = &t.last_event {
                    let _ = write!(s, " after \"{e}\"");
                }
            }
            if !arms.is_empty() {
                let _ = write!(s, ", arms: {}", arms.join(", "));
            }
            if let Some(why) = &t.last_refusal {
                let _ = write!(s, ", refused {} times: {why}", t.refused);
            }
            s.push('\n');
        }
        if !quiet.is_empty() {
            let _ = writeln!(s, "    idle, arms empty: {}", quiet.join(", "));
        }
        s
    }
}
