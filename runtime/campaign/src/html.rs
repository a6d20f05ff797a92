//! `report.html`: a self-contained page (inline CSS and SVG, nothing fetched) with the
//! campaign's completion rates, ticks against the undisturbed runs, repair latency and bus
//! load, plotted and tabulated, and every failed run with the command that reproduces it.

use crate::results::{Group, Summary};
use std::fmt::Write as _;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn loss_label(l: f64) -> String {
    if l < 0.0 { "all".into() } else { format!("{}%", (l * 1000.0).round() / 10.0) }
}

/// One bar of a chart: label, value, an optional upper whisker (e.g. the p95), and a tooltip.
struct Bar {
    label: String,
    value: f64,
    whisker: Option<f64>,
    tip: String,
}

/// A horizontal bar chart as an SVG element; `mark` draws a dashed reference line (a goal).
fn bar_chart(id: &str, title: &str, bars: &[Bar], max: f64, unit: &str, mark: Option<(f64, &str)>) -> String {
    let (left, width, row) = (260.0, 520.0, 18.0);
    let height = 40.0 + bars.len() as f64 * row + 20.0;
    let max = bars.iter().map(|b| b.whisker.unwrap_or(b.value).max(b.value)).fold(max, f64::max).max(1e-9);
    let x = |v: f64| left + v / max * width;
    let mut s = format!(
        "<figure id=\"{id}\"><svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{height}\" viewBox=\"0 0 {} {height}\" role=\"img\" aria-label=\"{}\">\n<text x=\"0\" y=\"16\" font-size=\"14\" font-weight=\"bold\">{}</text>\n",
        left + width + 90.0,
        left + width + 90.0,
        esc(title),
        esc(title)
    );
    for (i, b) in bars.iter().enumerate() {
        let y = 32.0 + i as f64 * row;
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" font-size=\"11\" text-anchor=\"end\">{}</text><rect class=\"bar\" x=\"{left}\" y=\"{y}\" width=\"{:.1}\" height=\"{}\" fill=\"#2e86de\"><title>{}</title></rect>",
            left - 6.0,
            y + 12.0,
            esc(&b.label),
            (x(b.value) - left).max(0.5),
            row - 4.0,
            esc(&b.tip)
        );
        if let Some(w) = b.whisker {
            let _ = writeln!(
                s,
                "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#222\"/><line x1=\"{:.1}\" y1=\"{y}\" x2=\"{:.1}\" y2=\"{}\" stroke=\"#222\"/>",
                x(b.value),
                y + (row - 4.0) / 2.0,
                x(w),
                y + (row - 4.0) / 2.0,
                x(w),
                x(w),
                y + row - 4.0
            );
        }
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{}\" font-size=\"11\">{}</text>",
            x(b.whisker.unwrap_or(b.value).max(b.value)) + 4.0,
            y + 12.0,
            esc(&format!("{}{unit}", trim(b.value)))
        );
    }
    if let Some((v, what)) = mark {
        let _ = writeln!(
            s,
            "<line x1=\"{:.1}\" y1=\"26\" x2=\"{:.1}\" y2=\"{}\" stroke=\"#ee5253\" stroke-dasharray=\"4 3\"/><text x=\"{:.1}\" y=\"{}\" font-size=\"10\" fill=\"#ee5253\">{}</text>",
            x(v),
            x(v),
            height - 14.0,
            x(v) + 3.0,
            height - 4.0,
            esc(what)
        );
    }
    s.push_str("</svg></figure>\n");
    s
}

fn trim(v: f64) -> String {
    if v.fract() == 0.0 { format!("{v:.0}") } else { format!("{v:.3}").trim_end_matches('0').to_string() }
}

fn label(g: &Group) -> String {
    let mut s = if g.structure == "*" { g.class.clone() } else { format!("{} {}", g.structure, g.class) };
    let _ = write!(s, " @{}", loss_label(g.loss));
    s
}

fn group_table(groups: &[Group]) -> String {
    let mut s = String::from(
        "<table><tr><th>structure</th><th>faults</th><th>loss</th><th>runs</th><th>completed</th><th>rate</th><th>ticks median</th><th>ticks p95</th><th>x undisturbed (median / p95)</th><th>repairs</th><th>repair latency median / p95</th><th>backbone peak load (median / max)</th></tr>\n",
    );
    for g in groups {
        let _ = writeln!(
            s,
            "<tr class=\"{}\"><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.1}%</td><td>{}</td><td>{}</td><td>{} / {}</td><td>{}</td><td>{} / {}</td><td>{:.1}% / {:.1}%</td></tr>",
            if g.completed < g.runs { "bad" } else { "ok" },
            esc(&g.structure),
            esc(&g.class),
            loss_label(g.loss),
            g.runs,
            g.completed,
            g.completion_rate * 100.0,
            trim(g.ticks_median),
            trim(g.ticks_p95),
            trim(g.ticks_ratio_median),
            trim(g.ticks_ratio_p95),
            g.repairs,
            trim(g.repair_latency_median),
            trim(g.repair_latency_p95),
            g.peak_load_median * 100.0,
            g.peak_load_max * 100.0
        );
    }
    s.push_str("</table>\n");
    s
}

/// Renders the report of a campaign.
pub fn render(s: &Summary) -> String {
    let mut h = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>ccl campaign report</title>\n<style>body{font-family:sans-serif;margin:2em;color:#222}h1{font-size:1.4em}table{border-collapse:collapse;margin-bottom:1em}td,th{padding:2px 8px;border-bottom:1px solid #ddd;text-align:left;font-size:13px}tr.bad td{background:#fde2e2}code{font-size:12px}figure{margin:1em 0}</style></head><body>\n",
    );
    let _ = writeln!(
        h,
        "<h1>Fault campaign: {} of {} runs completed ({:.2}%)</h1>\n<p id=\"totals\">{} failed; {:.0} s of run time in all.</p>",
        s.completed,
        s.runs,
        s.completion_rate * 100.0,
        s.failed.len(),
        s.wall_s
    );
    let rate_bars: Vec<Bar> = s
        .classes
        .iter()
        .map(|g| Bar {
            label: label(g),
            value: (g.completion_rate * 1000.0).round() / 10.0,
            whisker: None,
            tip: format!("{} of {} runs completed", g.completed, g.runs),
        })
        .collect();
    h.push_str(&bar_chart(
        "completion",
        "Completion rate by fault class and frame loss",
        &rate_bars,
        100.0,
        "%",
        Some((100.0, "100%")),
    ));
    h.push_str("<h2>By fault class</h2>\n");
    h.push_str(&group_table(&s.classes));
    let tick_bars: Vec<Bar> = s
        .classes
        .iter()
        .filter(|g| g.completed > 0)
        .map(|g| Bar {
            label: label(g),
            value: g.ticks_ratio_median,
            whisker: Some(g.ticks_ratio_p95),
            tip: format!("median {} and p95 {} times the undisturbed run", g.ticks_ratio_median, g.ticks_ratio_p95),
        })
        .collect();
    h.push_str(&bar_chart(
        "ticks",
        "Ticks to complete, as a multiple of the undisturbed run (median, whisker p95)",
        &tick_bars,
        1.0,
        "x",
        Some((1.0, "undisturbed")),
    ));
    let lat_bars: Vec<Bar> = s
        .groups
        .iter()
        .filter(|g| g.repairs > 0)
        .map(|g| Bar {
            label: label(g),
            value: g.repair_latency_median,
            whisker: Some(g.repair_latency_p95),
            tip: format!("{} repairs", g.repairs),
        })
        .collect();
    if !lat_bars.is_empty() {
        h.push_str(&bar_chart(
            "latency",
            "Repair latency in ticks, removal to refill (median, whisker p95)",
            &lat_bars,
            0.0,
            "",
            None,
        ));
    }
    let load_bars: Vec<Bar> = s
        .groups
        .iter()
        .map(|g| Bar {
            label: label(g),
            value: (g.peak_load_median * 1000.0).round() / 10.0,
            whisker: Some((g.peak_load_max * 1000.0).round() / 10.0),
            tip: "peak backbone load in a 10 ms window".into(),
        })
        .collect();
    h.push_str(&bar_chart(
        "load",
        "Backbone peak load, % (median, whisker max)",
        &load_bars,
        50.0,
        "%",
        Some((50.0, "50%")),
    ));
    h.push_str("<h2>By structure</h2>\n");
    h.push_str(&group_table(&s.groups));
    h.push_str("<h2>Undisturbed runs</h2>\n<table><tr><th>structure</th><th>complete</th><th>ticks</th><th>peak load</th><th>command</th></tr>\n");
    for r in &s.references {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.1}%</td><td><code>{}</code></td></tr>",
            esc(&r.structure),
            if r.complete { "yes" } else { "NO" },
            trim(r.ticks),
            r.peak_load * 100.0,
            esc(&r.command)
        );
    }
    h.push_str("</table>\n");
    let _ = writeln!(h, "<h2>Failed runs ({})</h2>", s.failed.len());
    h.push_str("<table id=\"failed\"><tr><th>line</th><th>structure</th><th>faults</th><th>loss</th><th>why</th><th>reproduce</th></tr>\n");
    for f in &s.failed {
        let _ = writeln!(
            h,
            "<tr class=\"bad\"><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td><code>{}</code></td></tr>",
            f.line,
            esc(&f.class.structure),
            esc(&f.class.class),
            loss_label(f.class.loss),
            esc(&f.reason),
            esc(&f.command)
        );
    }
    h.push_str("</table>\n</body></html>\n");
    h
}
