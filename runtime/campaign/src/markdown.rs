//! `ccl campaign table DIR`: a campaign's results as Markdown tables, the way
//! `docs/campaigns.md` records them.

use crate::results::{Group, Summary};
use std::fmt::Write as _;

fn loss(l: f64) -> String {
    format!("{}%", (l * 1000.0).round() / 10.0)
}

fn rows(groups: &[Group], with_structure: bool) -> String {
    let mut s = String::new();
    if with_structure {
        s.push_str("| structure | faults | loss | runs | completed | x undisturbed (median / p95) | repair latency (median / p95) | peak load (max) |\n|---|---|---:|---:|---:|---:|---:|---:|\n");
    } else {
        s.push_str("| faults | loss | runs | completed | x undisturbed (median / p95) | repair latency (median / p95) | peak load (max) |\n|---|---:|---:|---:|---:|---:|---:|\n");
    }
    for g in groups {
        if with_structure {
            let _ = write!(s, "| {} ", g.structure);
        }
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} ({:.2}%) | {:.2} / {:.2} | {} | {:.1}% |",
            g.class,
            loss(g.loss),
            g.runs,
            g.completed,
            g.completion_rate * 100.0,
            g.ticks_ratio_median,
            g.ticks_ratio_p95,
            if g.repairs > 0 {
                format!("{:.0} / {:.0}", g.repair_latency_median, g.repair_latency_p95)
            } else {
                "-".into()
            },
            g.peak_load_max * 100.0
        );
    }
    s
}

/// The summary as Markdown: totals, the table by fault class, the one by structure, and the
/// failed runs.
pub fn render(s: &Summary) -> String {
    let mut out = format!(
        "{} of {} runs completed ({:.2}%), {:.0} s of run time.\n\n",
        s.completed,
        s.runs,
        s.completion_rate * 100.0,
        s.wall_s
    );
    out.push_str(&rows(&s.classes, false));
    out.push('\n');
    out.push_str(&rows(&s.groups, true));
    if !s.failed.is_empty() {
        out.push_str("\nFailed runs:\n\n");
        for f in &s.failed {
            let _ = writeln!(out, "- `{}`: {}", f.command, f.reason);
        }
    }
    out
}
