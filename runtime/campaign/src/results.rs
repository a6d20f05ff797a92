//! Campaign results: one record per run (`results.jsonl`), the aggregate (`summary.json`):
//! completion per structure, fault class and frame loss, ticks against the undisturbed run,
//! repair latency, bus load, and every failed run with the command that reproduces it.

use crate::runs::{RunClass, reference_args};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// One run's outcome.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunResult {
    /// Line of the RUNS file (0 for a reference run).
    pub line: usize,
    /// The `ccl sim` arguments.
    pub args: Vec<String>,
    /// The command that reproduces the run.
    pub command: String,
    /// Its structure, fault class and frame loss.
    pub class: RunClass,
    /// The undisturbed run of a structure, run by the campaign itself for comparison.
    pub reference: bool,
    /// Exit status (absent when the run was killed).
    pub exit: Option<i32>,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// The run's `--json` summary.
    pub summary: Option<serde_json::Value>,
    /// What went wrong when there is no summary (stderr's tail, a timeout).
    pub error: Option<String>,
}

impl RunResult {
    /// The structure was built completely, equals the GRS, every invariant held, no tile
    /// stopped: `ccl sim` exited 0.
    pub fn succeeded(&self) -> bool {
        self.exit == Some(0) && self.summary.as_ref().is_some_and(|s| s["complete"] == true)
    }

    fn num(&self, key: &str) -> Option<f64> {
        self.summary.as_ref().and_then(|s| s[key].as_f64())
    }

    /// Ticks the run took.
    pub fn ticks(&self) -> Option<f64> {
        self.num("ticks")
    }

    /// Peak load of the backbone (the first bus).
    pub fn peak_load(&self) -> Option<f64> {
        self.summary.as_ref().and_then(|s| s["buses"][0]["peak_load"].as_f64())
    }

    /// Removal-to-repair latencies.
    pub fn repair_latencies(&self) -> Vec<f64> {
        self.summary
            .as_ref()
            .and_then(|s| s["repair_latencies"].as_array().cloned())
            .unwrap_or_default()
            .iter()
            .filter_map(|v| v.as_f64())
            .collect()
    }

    /// Why a run failed, in a few words.
    pub fn reason(&self) -> String {
        let Some(s) = &self.summary else { return self.error.clone().unwrap_or_else(|| "no result".into()) };
        let mut why = s["ending"].as_str().unwrap_or("?").to_string();
        if let Some(v) = s["violations"].as_array().and_then(|v| v.first()).and_then(|v| v.as_str()) {
            why.push_str(": ");
            why.push_str(v);
        } else if let Some(e) = s["tile_errors"].as_array().and_then(|v| v.first()) {
            why.push_str(&format!(
                ": tile {} stopped: {}",
                e["tile"],
                e["message"].as_str().unwrap_or("").lines().next().unwrap_or("")
            ));
        } else if s["ending"] != "complete" {
            why.push_str(&format!(
                " at tick {} ({} placements, no progress since tick {})",
                s["ticks"], s["placements"], s["last_progress"]
            ));
        }
        why
    }
}

/// Statistics of one group of runs.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Group {
    /// Structure (`*` for all).
    pub structure: String,
    /// Fault class (`*` for all).
    pub class: String,
    /// Frame loss (-1 for all).
    pub loss: f64,
    /// Runs.
    pub runs: usize,
    /// Runs that completed.
    pub completed: usize,
    /// completed / runs.
    pub completion_rate: f64,
    /// Median ticks of the completed runs.
    pub ticks_median: f64,
    /// 95th percentile of ticks of the completed runs.
    pub ticks_p95: f64,
    /// Median of ticks / the undisturbed run's ticks, over completed runs.
    pub ticks_ratio_median: f64,
    /// 95th percentile of that ratio.
    pub ticks_ratio_p95: f64,
    /// Removals repaired.
    pub repairs: usize,
    /// Median removal-to-repair latency, ticks.
    pub repair_latency_median: f64,
    /// 95th percentile of the repair latency, ticks.
    pub repair_latency_p95: f64,
    /// Median peak backbone load.
    pub peak_load_median: f64,
    /// Highest peak backbone load.
    pub peak_load_max: f64,
    /// Wall-clock seconds of all the group's runs.
    pub wall_s: f64,
}

/// A failed run.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Failure {
    /// RUNS line.
    pub line: usize,
    /// Its class.
    pub class: RunClass,
    /// The command that reproduces it.
    pub command: String,
    /// Why it failed.
    pub reason: String,
}

/// The undisturbed run of a structure.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Reference {
    /// Structure.
    pub structure: String,
    /// The command.
    pub command: String,
    /// It completed.
    pub complete: bool,
    /// Its ticks.
    pub ticks: f64,
    /// Its peak backbone load.
    pub peak_load: f64,
}

/// The aggregate of a campaign.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    /// Runs (reference runs not counted).
    pub runs: usize,
    /// Runs that completed.
    pub completed: usize,
    /// completed / runs.
    pub completion_rate: f64,
    /// Per structure, fault class and frame loss.
    pub groups: Vec<Group>,
    /// Per fault class and frame loss, over every structure.
    pub classes: Vec<Group>,
    /// The undisturbed runs.
    pub references: Vec<Reference>,
    /// Every failed run.
    pub failed: Vec<Failure>,
    /// Wall-clock seconds of all runs together.
    pub wall_s: f64,
}

/// The q-quantile (0..1) of `v` (nearest rank; 0 when empty).
pub fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let k = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[k]
}

fn round(x: f64, digits: i32) -> f64 {
    let m = 10f64.powi(digits);
    (x * m).round() / m
}

fn group(structure: &str, class: &str, loss: f64, runs: &[&RunResult], refs: &HashMap<Vec<String>, f64>) -> Group {
    let done: Vec<&&RunResult> = runs.iter().filter(|r| r.succeeded()).collect();
    let mut ticks: Vec<f64> = done.iter().filter_map(|r| r.ticks()).collect();
    let mut ratio: Vec<f64> = done
        .iter()
        .filter_map(|r| Some(r.ticks()? / refs.get(&reference_args(&r.args)).copied().filter(|t| *t > 0.0)?))
        .collect();
    let mut lat: Vec<f64> = runs.iter().flat_map(|r| r.repair_latencies()).collect();
    let mut load: Vec<f64> = runs.iter().filter_map(|r| r.peak_load()).collect();
    Group {
        structure: structure.into(),
        class: class.into(),
        loss,
        runs: runs.len(),
        completed: done.len(),
        completion_rate: round(done.len() as f64 / runs.len().max(1) as f64, 4),
        ticks_median: quantile(&mut ticks, 0.5),
        ticks_p95: quantile(&mut ticks, 0.95),
        ticks_ratio_median: round(quantile(&mut ratio, 0.5), 3),
        ticks_ratio_p95: round(quantile(&mut ratio, 0.95), 3),
        repairs: lat.len(),
        repair_latency_median: quantile(&mut lat, 0.5),
        repair_latency_p95: quantile(&mut lat, 0.95),
        peak_load_median: round(quantile(&mut load, 0.5), 4),
        peak_load_max: round(load.iter().copied().fold(0.0, f64::max), 4),
        wall_s: round(runs.iter().map(|r| r.wall_s).sum(), 1),
    }
}

/// Aggregates results.
pub fn summarize(results: &[RunResult]) -> Summary {
    let refs: HashMap<Vec<String>, f64> = results
        .iter()
        .filter(|r| r.reference && r.succeeded())
        .filter_map(|r| Some((r.args.clone(), r.ticks()?)))
        .collect();
    let runs: Vec<&RunResult> = results.iter().filter(|r| !r.reference).collect();
    let loss_key = |l: f64| (l * 1e6).round() as i64;
    let mut by_group: BTreeMap<(String, String, i64), Vec<&RunResult>> = BTreeMap::new();
    let mut by_class: BTreeMap<(String, i64), Vec<&RunResult>> = BTreeMap::new();
    for r in &runs {
        by_group.entry((r.class.structure.clone(), r.class.class.clone(), loss_key(r.class.loss))).or_default().push(r);
        by_class.entry((r.class.class.clone(), loss_key(r.class.loss))).or_default().push(r);
    }
    let groups = by_group.into_iter().map(|((s, c, l), v)| group(&s, &c, l as f64 / 1e6, &v, &refs)).collect();
    let classes = by_class.into_iter().map(|((c, l), v)| group("*", &c, l as f64 / 1e6, &v, &refs)).collect();
    let references = results
        .iter()
        .filter(|r| r.reference)
        .map(|r| Reference {
            structure: r.class.structure.clone(),
            command: r.command.clone(),
            complete: r.succeeded(),
            ticks: r.ticks().unwrap_or(0.0),
            peak_load: r.peak_load().unwrap_or(0.0),
        })
        .collect();
    let failed: Vec<Failure> = runs
        .iter()
        .filter(|r| !r.succeeded())
        .map(|r| Failure { line: r.line, class: r.class.clone(), command: r.command.clone(), reason: r.reason() })
        .collect();
    let completed = runs.len() - failed.len();
    Summary {
        runs: runs.len(),
        completed,
        completion_rate: round(completed as f64 / runs.len().max(1) as f64, 4),
        groups,
        classes,
        references,
        failed,
        wall_s: round(results.iter().map(|r| r.wall_s).sum(), 1),
    }
}

/// Reads a `results.jsonl`.
pub fn read(path: &Path) -> Result<Vec<RunResult>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read '{}': {e}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| format!("{}:{}: not a campaign result: {e}", path.display(), i + 1))
        })
        .collect()
}

/// Writes `results.jsonl` (in the order given), `summary.json` and `report.html` into `dir`.
pub fn write_all(dir: &Path, results: &[RunResult]) -> Result<Summary, String> {
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("cannot write '{}': {e}", p.display()))
    };
    let mut lines = String::new();
    for r in results {
        lines.push_str(&serde_json::to_string(r).map_err(|e| e.to_string())?);
        lines.push('\n');
    }
    write("results.jsonl", lines)?;
    let summary = summarize(results);
    write("summary.json", serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())? + "\n")?;
    write("report.html", crate::html::render(&summary))?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(line: usize, class: &str, complete: bool, ticks: u64, reference: bool) -> RunResult {
        RunResult {
            line,
            args: if reference { vec![] } else { vec!["--seed".into(), line.to_string()] },
            command: String::new(),
            class: RunClass { structure: "default".into(), class: class.into(), faults: 1, loss: 0.0 },
            reference,
            exit: Some(if complete { 0 } else { 1 }),
            wall_s: 1.0,
            summary: Some(serde_json::json!({
                "complete": complete, "ticks": ticks, "ending": if complete { "complete" } else { "stalled" },
                "placements": 3, "last_progress": 10, "violations": [], "tile_errors": [],
                "buses": [{ "peak_load": 0.25 }], "repair_latencies": [100, 300]
            })),
            error: None,
        }
    }

    #[test]
    fn quantiles_are_nearest_rank() {
        assert_eq!(quantile(&mut [3.0, 1.0, 2.0, 4.0], 0.5), 2.0);
        assert_eq!(quantile(&mut [3.0, 1.0, 2.0, 4.0], 0.95), 4.0);
        assert_eq!(quantile(&mut [], 0.5), 0.0);
    }

    #[test]
    fn summary_counts_failures_and_compares_with_the_reference() {
        let rs = vec![
            result(0, "none", true, 1000, true),
            result(1, "remove", true, 1100, false),
            result(2, "remove", false, 30000, false),
            result(3, "restart", true, 1500, false),
        ];
        let s = summarize(&rs);
        assert_eq!((s.runs, s.completed), (3, 2));
        assert_eq!(s.failed.len(), 1);
        assert_eq!(s.failed[0].line, 2);
        assert!(s.failed[0].reason.starts_with("stalled at tick 30000"), "{}", s.failed[0].reason);
        let remove = s.groups.iter().find(|g| g.class == "remove").unwrap();
        assert_eq!((remove.runs, remove.completed), (2, 1));
        assert_eq!(remove.ticks_ratio_median, 1.1);
        assert_eq!(remove.repairs, 4);
        assert_eq!(remove.repair_latency_p95, 300.0);
        assert_eq!(s.references.len(), 1);
    }
}
