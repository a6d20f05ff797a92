//! The report as a viewer: the state of the testbed sampled during the run (every tile's job,
//! each arm's state and load, the floor being built, every bus's load), and the part of the
//! `--report` page that replays it: a top view of the testbed at any tick (a slider and a play
//! button) and the bus load over time per bus. Everything is inline (SVG and a short script),
//! nothing is fetched.
//!
//! The page opens at the end of the run; `report.html#tick=N` opens it at tick N (the sample
//! at or before N), which is how the tests take screenshots at two positions.

use crate::engine::Simulation;
use crate::geometry::ElemKind;
use std::fmt::Write as _;

/// At most this many samples are kept: past it, the spacing doubles and every other sample
/// goes (a long run still makes a page of a few hundred kilobytes).
const MAX_SAMPLES: usize = 1200;

/// One sample of the run.
#[derive(Clone, Debug)]
struct Sample {
    tick: u64,
    /// The floor being built (index; `floors` once all are lifted).
    floor: usize,
    /// For each element of that floor (in the GRS's order), whether it is placed.
    placed: String,
    /// Each tile's job (as its last `job` event said).
    jobs: Vec<String>,
    /// Two characters per arm of each tile: state (`i`dle, `b`usy, `h`olding, `f`ault) and
    /// what it holds (`-`, `N`ode, `T`russ).
    arms: String,
    /// Busy time of each bus so far, microseconds (backbone first, then the arm buses).
    busy_us: Vec<u64>,
}

/// Samples the run for the viewer.
#[derive(Clone, Debug)]
pub struct Recorder {
    every: u64,
    samples: Vec<Sample>,
    jobs: Vec<String>,
    events_seen: usize,
}

impl Default for Recorder {
    fn default() -> Self {
        Recorder { every: 10, samples: Vec::new(), jobs: Vec::new(), events_seen: 0 }
    }
}

impl Recorder {
    /// Whether the state after `tick` ticks is to be sampled.
    pub fn due(&self, tick: u64) -> bool {
        tick.is_multiple_of(self.every)
    }

    /// Samples the simulation as it is now (after `sim.tick` ticks).
    pub fn sample(&mut self, sim: &Simulation) {
        if self.samples.last().is_some_and(|s| s.tick == sim.tick) {
            return;
        }
        let w = sim.world.lock();
        if self.jobs.len() != w.tiles.len() {
            self.jobs = vec!["-".to_string(); w.tiles.len()];
        }
        for e in &w.events.events[self.events_seen.min(w.events.events.len())..] {
            if e.kind == "job"
                && let Some(slot) = e.tile.and_then(|id| w.slot(id))
            {
                self.jobs[slot] = e.detail.clone();
            }
        }
        self.events_seen = w.events.events.len();
        let placed = match w.grs.floors.get(w.floor) {
            Some(f) => f.iter().map(|e| if w.placed.contains(e) { '1' } else { '0' }).collect(),
            None => String::new(),
        };
        let mut arms = String::with_capacity(w.tiles.len() * 6);
        for t in &w.tiles {
            for a in &t.arms {
                arms.push(match a.state_name() {
                    "busy" => 'b',
                    "holding" => 'h',
                    "fault" => 'f',
                    _ => 'i',
                });
                arms.push(match a.held {
                    Some(crate::geometry::Resource::Node) => 'N',
                    Some(crate::geometry::Resource::Truss) => 'T',
                    None => '-',
                });
            }
        }
        drop(w);
        let mut busy_us = vec![sim.backbone_busy_us()];
        busy_us.extend(sim.arm_bus_busy_us());
        let floor = sim.world.lock().floor;
        self.samples.push(Sample { tick: sim.tick, floor, placed, jobs: self.jobs.clone(), arms, busy_us });
        if self.samples.len() > MAX_SAMPLES {
            self.every = self.every.saturating_mul(2);
            let every = self.every;
            let last = self.samples.len() - 1;
            let mut i = 0;
            self.samples.retain(|s| {
                let keep = s.tick.is_multiple_of(every) || i == last;
                i += 1;
                keep
            });
        }
    }
}

fn js_str(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into()).replace("</", "<\\/")
}

/// The viewer's part of the report page (empty when nothing was recorded).
pub fn render(sim: &Simulation) -> String {
    let Some(rec) = sim.recorder.as_ref() else { return String::new() };
    let mut rec = rec.clone();
    rec.sample(sim);
    let w = sim.world.lock();
    let cell = 80.0;
    let (rows, cols) = (w.map.rows as i32, w.map.cols as i32);
    let (vw, vh) = (2.0 * cols as f64 * cell + 40.0, rows as f64 * cell + 40.0);
    let mut h = String::new();
    h.push_str("<h2>Replay</h2>\n<div id=\"player\"><button id=\"play\" type=\"button\">play</button> <input id=\"slider\" type=\"range\" min=\"0\" step=\"1\" style=\"width:700px\" aria-label=\"tick\"> <span id=\"clock\"></span></div>\n");
    let _ = writeln!(
        h,
        "<svg id=\"view\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{vw}\" height=\"{vh}\" viewBox=\"0 0 {vw} {vh}\" role=\"img\" aria-label=\"top view\">"
    );
    for (slot, t) in w.tiles.iter().enumerate() {
        let (x, y) = (20.0 + 2.0 * t.c as f64 * cell, 20.0 + t.r as f64 * cell);
        let _ = writeln!(
            h,
            "<rect id=\"tile{slot}\" x=\"{x}\" y=\"{y}\" width=\"{}\" height=\"{cell}\" fill=\"#c8d6e5\" stroke=\"#57606f\"/><text x=\"{}\" y=\"{}\" font-size=\"11\" fill=\"#222\">({},{}) <tspan id=\"job{slot}\">-</tspan></text>",
            2.0 * cell,
            x + 4.0,
            y + 12.0,
            t.r,
            t.c
        );
        // Arms A, B, C over the columns of cradles they reach (right, middle, left).
        for (k, dx) in [(0, 1.65), (1, 1.0), (2, 0.35)] {
            let (ax, ay) = (x + dx * cell, y + 0.62 * cell);
            let _ = writeln!(
                h,
                "<circle id=\"arm{slot}_{k}\" cx=\"{ax:.1}\" cy=\"{ay:.1}\" r=\"9\" fill=\"#dfe4ea\" stroke=\"#2f3542\"/><text id=\"held{slot}_{k}\" x=\"{ax:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"middle\" fill=\"#fff\"></text>",
                ay + 3.5
            );
        }
    }
    // The elements of every floor, drawn once; the script shows the floor being built.
    for (f, floor) in w.grs.floors.iter().enumerate() {
        let _ = writeln!(h, "<g id=\"floor{f}\" style=\"display:none\">");
        for (i, e) in floor.iter().enumerate() {
            let (x, y) = (20.0 + e.x as f64 * cell, 20.0 + e.y as f64 * cell);
            let id = format!("e{f}_{i}");
            let _ = match e.kind {
                ElemKind::Node => writeln!(h, "<circle id=\"{id}\" cx=\"{x}\" cy=\"{y}\" r=\"6\" fill=\"#ced6e0\"/>"),
                ElemKind::HTruss => writeln!(
                    h,
                    "<line id=\"{id}\" x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"#ced6e0\" stroke-width=\"5\"/>",
                    x + 7.0,
                    x + cell - 7.0
                ),
                ElemKind::VTruss => writeln!(
                    h,
                    "<line id=\"{id}\" x1=\"{x}\" y1=\"{}\" x2=\"{x}\" y2=\"{}\" stroke=\"#ced6e0\" stroke-width=\"5\"/>",
                    y + 7.0,
                    y + cell - 7.0
                ),
            };
        }
        h.push_str("</g>\n");
    }
    let _ = writeln!(h, "<text id=\"floorlabel\" x=\"20\" y=\"{}\" font-size=\"12\"></text></svg>", vh - 4.0);
    h.push_str("<p class=\"legend\"><span style=\"background:#dfe4ea;color:#222\">arm idle</span><span style=\"background:#2e86de\">busy</span><span style=\"background:#ff9f43\">holding</span><span style=\"background:#ee5253\">fault</span> N node, T truss; placed elements dark, wanted ones grey</p>\n");

    // Bus load over time: one line per bus (its share of busy time in each sample interval).
    let buses: Vec<String> = std::iter::once("backbone".to_string())
        .chain(sim.arm_bus_stats().iter().map(|(id, ..)| format!("arm{id}")))
        .collect();
    let total = sim.tick.max(1) as f64;
    let (left, bw, bh) = (80.0, 900.0, 160.0);
    h.push_str("<h2>Bus load over time</h2>\n");
    let _ = writeln!(
        h,
        "<svg id=\"busload\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" role=\"img\" aria-label=\"bus load\">",
        left + bw + 120.0,
        bh + 40.0
    );
    let palette =
        ["#222f3e", "#2e86de", "#10ac84", "#ee5253", "#ff9f43", "#5f27cd", "#01a3a4", "#f368e0", "#8395a7", "#576574"];
    let peak = (1..rec.samples.len())
        .flat_map(|i| {
            let (a, b) = (&rec.samples[i - 1], &rec.samples[i]);
            let dt = (b.tick - a.tick).max(1) as f64 * crate::config::TICK_US as f64;
            (0..buses.len()).map(move |k| {
                b.busy_us.get(k).copied().unwrap_or(0).saturating_sub(a.busy_us.get(k).copied().unwrap_or(0)) as f64
                    / dt
            })
        })
        .fold(0.0f64, f64::max)
        .max(0.05);
    for (k, name) in buses.iter().enumerate() {
        let mut pts = String::new();
        for i in 1..rec.samples.len() {
            let (a, b) = (&rec.samples[i - 1], &rec.samples[i]);
            let dt = (b.tick - a.tick).max(1) as f64 * crate::config::TICK_US as f64;
            let load = b.busy_us.get(k).copied().unwrap_or(0).saturating_sub(a.busy_us.get(k).copied().unwrap_or(0))
                as f64
                / dt;
            let _ = write!(pts, "{:.1},{:.1} ", left + b.tick as f64 / total * bw, 10.0 + bh - load / peak * bh);
        }
        let color = palette[k % palette.len()];
        let _ = writeln!(
            h,
            "<polyline class=\"bus\" points=\"{pts}\" fill=\"none\" stroke=\"{color}\" stroke-width=\"1.2\"><title>{name}</title></polyline><text x=\"{}\" y=\"{}\" font-size=\"11\" fill=\"{color}\">{name}</text>",
            left + bw + 10.0,
            20.0 + 13.0 * k as f64
        );
    }
    let _ = writeln!(
        h,
        "<line x1=\"{left}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#222\"/><text x=\"0\" y=\"16\" font-size=\"10\">{:.0}% load</text><text x=\"0\" y=\"{}\" font-size=\"10\">0%</text>",
        10.0 + bh,
        left + bw,
        10.0 + bh,
        peak * 100.0,
        10.0 + bh
    );
    let step = crate::report::axis_step(sim.tick);
    let mut t = 0;
    while t <= sim.tick {
        let x = left + t as f64 / total * bw;
        let _ = writeln!(
            h,
            "<text x=\"{x:.1}\" y=\"{}\" font-size=\"10\" text-anchor=\"middle\">{t}</text><text x=\"{x:.1}\" y=\"{}\" font-size=\"9\" fill=\"#666\" text-anchor=\"middle\">{:.0} s</text>",
            bh + 24.0,
            bh + 35.0,
            t as f64 * crate::config::TICK_US as f64 / 1e6
        );
        t += step;
    }
    let _ = writeln!(
        h,
        "<line id=\"buscursor\" x1=\"{left}\" y1=\"10\" x2=\"{left}\" y2=\"{}\" stroke=\"#ee5253\"/></svg>",
        10.0 + bh
    );

    // The data and the script.
    let mut data = String::from("{\"total\":");
    let _ = write!(data, "{},\"floors\":{},\"left\":{left},\"width\":{bw},\"samples\":[", sim.tick, w.grs.floors.len());
    for (i, s) in rec.samples.iter().enumerate() {
        if i > 0 {
            data.push(',');
        }
        let jobs: Vec<String> = s.jobs.iter().map(|j| js_str(j)).collect();
        let _ = write!(data, "[{},{},{},{},[{}]]", s.tick, s.floor, js_str(&s.placed), js_str(&s.arms), jobs.join(","));
    }
    data.push_str("]}");
    h.push_str("<script>\nconst V = ");
    h.push_str(&data);
    h.push_str(";\n");
    h.push_str(SCRIPT);
    h.push_str("</script>\n");
    h
}

/// Draws a sample: tile colours by job, arms, the floor being built, the clock and cursors.
const SCRIPT: &str = r##"const JOB = {"B":"#2e86de","P":"#a4b0be","FC":"#10ac84","R":"#ee5253","EP":"#ff9f43","CF":"#1dd1a1","C*":"#222f3e"};
const ARM = {"i":"#dfe4ea","b":"#2e86de","h":"#ff9f43","f":"#ee5253"};
const slider = document.getElementById("slider");
slider.max = V.samples.length - 1;
function show(i) {
  const s = V.samples[i];
  const [tick, floor, placed, arms, jobs] = s;
  jobs.forEach((j, slot) => {
    const r = document.getElementById("tile" + slot);
    r.setAttribute("fill", (JOB[j] || "#c8d6e5") + "55");
    document.getElementById("job" + slot).textContent = j;
    for (let k = 0; k < 3; k++) {
      const c = arms[slot * 6 + 2 * k], held = arms[slot * 6 + 2 * k + 1];
      document.getElementById("arm" + slot + "_" + k).setAttribute("fill", ARM[c] || "#dfe4ea");
      document.getElementById("held" + slot + "_" + k).textContent = held === "-" ? "" : held;
    }
  });
  let n = 0;
  for (let f = 0; f < V.floors; f++) {
    const g = document.getElementById("floor" + f);
    g.style.display = f === floor ? "" : "none";
    if (f !== floor) continue;
    for (let e = 0; e < placed.length; e++) {
      const on = placed[e] === "1";
      if (on) n++;
      const el = document.getElementById("e" + f + "_" + e);
      el.setAttribute(el.tagName === "circle" ? "fill" : "stroke", on ? "#2f3542" : "#ced6e0");
    }
  }
  const view = document.getElementById("view");
  view.dataset.tick = tick;
  view.dataset.placed = n;
  view.dataset.floor = floor;
  document.getElementById("floorlabel").textContent = floor < V.floors
    ? "floor " + (floor + 1) + " of " + V.floors + ": " + n + " of " + placed.length + " placed" + (floor > 0 ? " (" + floor + " lifted)" : "")
    : "every floor lifted";
  document.getElementById("clock").textContent = "tick " + tick + " (" + (tick / 100).toFixed(2) + " s) of " + V.total;
  const x = V.left + tick / Math.max(V.total, 1) * V.width;
  for (const id of ["buscursor", "timecursor"]) {
    const c = document.getElementById(id);
    if (c) { c.setAttribute("x1", x); c.setAttribute("x2", x); }
  }
}
function at(tick) {
  let i = 0;
  while (i + 1 < V.samples.length && V.samples[i + 1][0] <= tick) i++;
  return i;
}
slider.addEventListener("input", () => show(+slider.value));
let timer = null;
document.getElementById("play").addEventListener("click", (ev) => {
  if (timer) { clearInterval(timer); timer = null; ev.target.textContent = "play"; return; }
  if (+slider.value >= V.samples.length - 1) slider.value = 0;
  ev.target.textContent = "pause";
  timer = setInterval(() => {
    if (+slider.value >= V.samples.length - 1) { clearInterval(timer); timer = null; ev.target.textContent = "play"; return; }
    slider.value = +slider.value + 1;
    show(+slider.value);
  }, 40);
});
const m = /tick=(\d+)/.exec(location.hash);
slider.value = m ? at(+m[1]) : V.samples.length - 1;
show(+slider.value);
"##;
