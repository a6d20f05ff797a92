//! `--report FILE.html`: a self-contained page with an SVG drawing of each floor as built, a
//! timeline of the tiles' jobs, and the viewer ([`crate::viewer`]): the run replayed in a top
//! view at any tick, and the bus load over time.

use crate::engine::Simulation;
use crate::geometry::ElemKind;
use crate::summary::Summary;
use std::fmt::Write as _;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn job_color(job: &str) -> &'static str {
    match job {
        "B" => "#2e86de",
        "P" => "#a4b0be",
        "FC" => "#10ac84",
        "R" => "#ee5253",
        "EP" => "#ff9f43",
        "CF" => "#1dd1a1",
        "C*" => "#222f3e",
        _ => "#c8d6e5",
    }
}

/// Renders the report page.
pub fn render(sim: &Simulation, summary: &Summary) -> String {
    let w = sim.world.lock();
    let (rows, cols) = (w.map.rows as i32, w.map.cols as i32);
    let cell = 40.0;
    let mut html = String::new();
    html.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>ccl sim report</title>\n<style>body{font-family:sans-serif;margin:2em;color:#222}h1{font-size:1.4em}table{border-collapse:collapse}td{padding:2px 10px;border-bottom:1px solid #ddd}.floors{display:flex;flex-wrap:wrap;gap:2em}.legend span{display:inline-block;padding:2px 8px;margin-right:6px;color:#fff;border-radius:3px}</style></head><body>\n");
    let _ = writeln!(
        html,
        "<h1>Factory Floor Testbed: {}</h1>",
        if summary.complete { "structure complete" } else { "structure NOT complete" }
    );
    html.push_str("<table>");
    for (k, v) in [
        ("ticks", summary.ticks.to_string()),
        ("floors", format!("{} of {}", summary.floors, summary.floors_total)),
        ("tiles", summary.tiles.to_string()),
        ("placements", summary.placements.to_string()),
        ("passes", summary.passes.to_string()),
        ("repairs", summary.repairs.to_string()),
        (
            "resources taken / placed / lost",
            format!("{} / {} / {}", summary.resources_taken, summary.resources_placed, summary.resources_lost),
        ),
        ("backbone frames", summary.backbone_frames.to_string()),
        ("arm bus frames", summary.arm_bus_frames.to_string()),
        ("invariants", if summary.invariants_hold { "all hold".to_string() } else { summary.violations.join("; ") }),
    ] {
        let _ = write!(html, "<tr><td>{}</td><td>{}</td></tr>", esc(k), esc(&v));
    }
    html.push_str("</table>\n");
    backbone_section(&mut html, sim, &w, summary);
    html.push_str("<h2>Floors as built</h2>\n<div class=\"floors\">\n");
    // Each floor as built: lifted, being built (what its cradles hold now), or never started.
    let empty = crate::grs::Floor::new();
    let floors: Vec<(usize, &crate::grs::Floor, &str)> = w
        .grs
        .floors
        .iter()
        .enumerate()
        .map(|(i, _)| match w.built.get(i) {
            Some(b) => (i, b, " (lifted)"),
            None if i == w.floor => (i, &w.placed, " (being built)"),
            None => (i, &empty, " (not started)"),
        })
        .collect();
    for (i, floor, state) in floors {
        let width = (2 * cols) as f64 * cell + 40.0;
        let height = rows as f64 * cell + 60.0;
        let _ = writeln!(
            html,
            "<figure><svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" role=\"img\" aria-label=\"floor {}\">",
            i + 1
        );
        for (r, c) in w.map.tiles() {
            let _ = writeln!(
                html,
                "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#f1f2f6\" stroke=\"#dfe4ea\"/>",
                20.0 + 2.0 * c as f64 * cell,
                20.0 + r as f64 * cell,
                2.0 * cell,
                cell
            );
        }
        let want = &w.grs.floors[i];
        for e in want.iter().chain(floor.iter()) {
            let built = floor.contains(e);
            let color = if built && want.contains(e) {
                "#2f3542"
            } else if built {
                "#ee5253"
            } else {
                "#ced6e0"
            };
            let (x, y) = (20.0 + e.x as f64 * cell, 20.0 + e.y as f64 * cell);
            match e.kind {
                ElemKind::Node => {
                    let _ = writeln!(html, "<circle cx=\"{x}\" cy=\"{y}\" r=\"6\" fill=\"{color}\"/>");
                }
                ElemKind::HTruss => {
                    let _ = writeln!(
                        html,
                        "<line x1=\"{x}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{color}\" stroke-width=\"4\"/>",
                        x + cell
                    );
                }
                ElemKind::VTruss => {
                    let _ = writeln!(
                        html,
                        "<line x1=\"{x}\" y1=\"{y}\" x2=\"{x}\" y2=\"{}\" stroke=\"{color}\" stroke-width=\"4\"/>",
                        y + cell
                    );
                }
            }
        }
        let _ = writeln!(
            html,
            "<text x=\"20\" y=\"{}\" font-size=\"14\">floor {}{state}</text></svg></figure>",
            height - 10.0,
            i + 1
        );
    }
    html.push_str("</div>\n<h2>Tile jobs over time</h2>\n<p class=\"legend\">");
    for j in ["P", "B", "FC", "R", "EP", "CF", "C*"] {
        let _ = write!(html, "<span style=\"background:{}\">{}</span>", job_color(j), j);
    }
    html.push_str("</p>\n");
    // Timeline: one row per tile, a segment per job; under it a time axis in ticks and seconds
    // with the run's markers (faults, repairs, lifts, tile errors), each on its tile's row.
    let total = sim.tick.max(1) as f64;
    let (left, tw, th) = (80.0, 900.0, 16.0);
    let n = w.tiles.len();
    let axis_y = 10.0 + n as f64 * (th + 4.0) + 6.0;
    let _ = writeln!(
        html,
        "<svg id=\"timeline\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\">",
        left + tw + 20.0,
        axis_y + 40.0
    );
    let x_of = |tick: u64| left + tick as f64 / total * tw;
    for (row, t) in w.tiles.iter().enumerate() {
        let y = 10.0 + row as f64 * (th + 4.0);
        let _ =
            writeln!(html, "<text x=\"0\" y=\"{}\" font-size=\"12\">tile {} ({},{})</text>", y + 12.0, t.id, t.r, t.c);
        let jobs: Vec<(u64, &str)> = w
            .events
            .events
            .iter()
            .filter(|e| e.tile == Some(t.id) && e.kind == "job")
            .map(|e| (e.tick, e.detail.as_str()))
            .collect();
        for (k, (start, job)) in jobs.iter().enumerate() {
            let end = jobs.get(k + 1).map_or(sim.tick, |(s, _)| *s);
            let width = ((end - start) as f64 / total * tw).max(1.0);
            let _ = writeln!(
                html,
                "<rect x=\"{:.1}\" y=\"{y}\" width=\"{width:.1}\" height=\"{th}\" fill=\"{}\"><title>{} from tick {start}</title></rect>",
                x_of(*start),
                job_color(job),
                esc(job)
            );
        }
    }
    // The markers: a shape per kind, on the row of the tile (world events across every row).
    for e in &w.events.events {
        let (shape, color) = match e.kind.as_str() {
            k if k.starts_with("fault_") => ("fault", "#ee5253"),
            "repair" if e.detail.starts_with("done") => ("repair", "#10ac84"),
            "lift" | "lifted" => ("lift", "#5f27cd"),
            "tile_error" => ("error", "#000000"),
            _ => continue,
        };
        let x = x_of(e.tick);
        let (y0, y1) = match e.tile.and_then(|id| w.slot(id)) {
            Some(slot) => (10.0 + slot as f64 * (th + 4.0), 10.0 + slot as f64 * (th + 4.0) + th),
            None => (10.0, axis_y),
        };
        let tip = format!(
            "{} {} at tick {} ({:.2} s)",
            e.kind,
            e.detail,
            e.tick,
            e.tick as f64 * crate::config::TICK_US as f64 / 1e6
        );
        if shape == "lift" {
            let _ = writeln!(
                html,
                "<line class=\"marker {shape}\" x1=\"{x:.1}\" y1=\"{y0}\" x2=\"{x:.1}\" y2=\"{y1}\" stroke=\"{color}\" stroke-dasharray=\"3 2\"><title>{}</title></line>",
                esc(&tip)
            );
        } else {
            let _ = writeln!(
                html,
                "<path class=\"marker {shape}\" d=\"M{:.1} {y0} l5 -6 h-10 z\" fill=\"{color}\" transform=\"translate(0 {})\"><title>{}</title></path>",
                x,
                th / 2.0 + 3.0,
                esc(&tip)
            );
        }
    }
    let _ =
        writeln!(html, "<line x1=\"{left}\" y1=\"{axis_y}\" x2=\"{}\" y2=\"{axis_y}\" stroke=\"#222\"/>", left + tw);
    let step = axis_step(sim.tick);
    let mut t = 0;
    while t <= sim.tick {
        let x = x_of(t);
        let _ = writeln!(
            html,
            "<line x1=\"{x:.1}\" y1=\"{axis_y}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#222\"/><text x=\"{x:.1}\" y=\"{}\" font-size=\"10\" text-anchor=\"middle\">{t}</text><text x=\"{x:.1}\" y=\"{}\" font-size=\"9\" fill=\"#666\" text-anchor=\"middle\">{:.0} s</text>",
            axis_y + 4.0,
            axis_y + 15.0,
            axis_y + 26.0,
            t as f64 * crate::config::TICK_US as f64 / 1e6
        );
        t += step;
    }
    let _ = writeln!(html, "<text x=\"0\" y=\"{}\" font-size=\"10\">ticks</text>", axis_y + 15.0);
    if sim.recorder.is_some() {
        let _ = writeln!(
            html,
            "<line id=\"timecursor\" x1=\"{left}\" y1=\"6\" x2=\"{left}\" y2=\"{axis_y}\" stroke=\"#ee5253\"/>"
        );
    }
    html.push_str("</svg>\n<p class=\"legend\"><span style=\"background:#ee5253\">fault</span><span style=\"background:#10ac84\">repair done</span><span style=\"background:#5f27cd\">lift</span><span style=\"background:#000\">tile error</span></p>\n");
    drop(w);
    html.push_str(&crate::viewer::render(sim));
    html.push_str("</body></html>\n");
    html
}

/// A round tick step for the time axis: about ten labels over the run.
pub(crate) fn axis_step(ticks: u64) -> u64 {
    let raw = (ticks / 10).max(1);
    let mag = 10u64.pow(raw.ilog10());
    [1, 2, 5, 10].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10 * mag)
}

/// The backbone: each segment's tiles drawn on the testbed, coloured by segment, with its peak
/// load, and the gateways' traffic to and from the trunk.
/// (`w` is the world, which the caller holds.)
fn backbone_section(html: &mut String, sim: &Simulation, w: &crate::world::World, summary: &Summary) {
    const COLORS: [&str; 8] = ["#54a0ff", "#ff9f43", "#10ac84", "#ee5253", "#5f27cd", "#feca57", "#01a3a4", "#c8d6e5"];
    let segs: Vec<&crate::segments::SegmentStats> = summary.segments.iter().filter(|s| s.tiles > 0).collect();
    let _ = writeln!(
        html,
        "<h2>Backbone: {} segment{}</h2>",
        segs.len(),
        if segs.len() == 1 { "" } else { "s, joined by gateways on a trunk" }
    );
    let cell = 14.0;
    let (rows, cols) = (w.map.rows as f64, w.map.cols as f64);
    let (width, height) = (cols * cell + 2.0, rows * cell + 2.0);
    let _ = writeln!(
        html,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" role=\"img\" aria-label=\"backbone segments\">"
    );
    for (r, c) in w.map.tiles() {
        let id = w.map.id(r, c);
        let s = sim.backbone().segment_index(id);
        let _ = writeln!(
            html,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\"><title>tile {id} ({r},{c}): segment {s}</title></rect>",
            1.0 + c as f64 * cell,
            1.0 + r as f64 * cell,
            cell - 1.0,
            cell - 1.0,
            COLORS[s % COLORS.len()]
        );
    }
    html.push_str("</svg>\n<table><tr><td>bus</td><td>tiles</td><td>frames</td><td>peak load</td><td>lost</td><td>gateway: to the trunk / from it / longest queue / dropped</td></tr>");
    for (i, s) in summary.segments.iter().enumerate() {
        let gw =
            summary.gateways.get(i).filter(|_| s.tiles > 0).map_or(String::new(), |g| {
                format!("{} / {} / {} / {}", g.to_trunk, g.from_trunk, g.peak_queue, g.dropped)
            });
        let swatch = if s.tiles > 0 { COLORS[i % COLORS.len()] } else { "#fff" };
        let _ = write!(
            html,
            "<tr><td><span style=\"display:inline-block;width:10px;height:10px;background:{swatch}\"></span> {}</td><td>{}</td><td>{}</td><td>{:.1}%</td><td>{}</td><td>{}</td></tr>",
            esc(&s.bus),
            s.tiles,
            s.frames,
            s.peak_load * 100.0,
            s.lost,
            gw
        );
    }
    html.push_str("</table>\n");
}
