//! `ccl campaign gen`: RUNS files for the sweeps people characterise the algorithm with.
//!
//! A sweep first runs the undisturbed simulation (with the sweep's frame loss and seed) to
//! learn how long it is and when each fault could take effect. A removal fires at its tick or
//! as soon after as its cradle holds a resource, a drop as soon as its arm is idle and holding:
//! faults on one target whose ticks fall before the same moment are the same run (the runs are
//! identical until the fault fires), so the sweep keeps one run per moment, written with the
//! tick at which it fires. Restarts and arm faults fire at their tick: one run per tick.

use crate::runs::parse_sim_args;
use ccl_sim::engine::Simulation;
use ccl_sim::geometry::{ArmName, owner, position_elem};
use ccl_sim::world::World;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use std::cell::RefCell;
use std::path::PathBuf;
use std::rc::Rc;

/// What a generated campaign sweeps.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum GenKind {
    /// A removal of every element of the structure, at every TICKS (from its placement to
    /// the lift of its floor).
    Remove,
    /// A restart of every tile at every TICKS.
    Restart,
    /// A drop on every arm at every TICKS (while it holds something).
    Drop,
    /// An arm fault of every arm at every TICKS (for each --duration).
    Arm,
    /// Frame loss alone, at each --loss level and --seeds.
    Loss,
    /// Random combinations of 1 to --max-faults faults with frame loss up to --max-loss.
    Random,
}

/// `ccl campaign gen` options.
#[derive(clap::Args, Debug, Clone)]
pub struct GenArgs {
    /// What to sweep.
    #[arg(value_enum)]
    pub kind: GenKind,
    /// The structure (`.grs`); default: the bundled one.
    #[arg(long, value_name = "FILE")]
    pub structure: Option<PathBuf>,
    /// A rectangular testbed ROWSxCOLS.
    #[arg(long, value_name = "RxC", conflicts_with = "map")]
    pub testbed: Option<String>,
    /// A testbed map.
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// The tile program.
    #[arg(long, value_name = "FILE")]
    pub program: Option<PathBuf>,
    /// Fault ticks: every TICKS ticks over the undisturbed run.
    #[arg(long, value_name = "TICKS", default_value_t = 250)]
    pub every: u64,
    /// Fault ticks only in the N ticks before each lift of the undisturbed run (the floor's
    /// confirmation and lift requests, which frame loss spreads out), every --every ticks.
    #[arg(long, value_name = "N")]
    pub before_lifts: Option<u64>,
    /// Frame-loss levels to cross every fault with (comma-separated rates).
    #[arg(long, value_name = "RATES", value_delimiter = ',', default_value = "0")]
    pub loss: Vec<f64>,
    /// Seeds to cross with, A..B (inclusive) or one number.
    #[arg(long, value_name = "A..B", default_value = "0")]
    pub seeds: String,
    /// Arm-fault durations in ticks (comma-separated).
    #[arg(long, value_name = "TICKS", value_delimiter = ',', default_value = "500")]
    pub duration: Vec<u64>,
    /// `random`: the number of runs.
    #[arg(long, default_value_t = 500)]
    pub count: usize,
    /// `random`: the most faults in one run.
    #[arg(long, default_value_t = 3)]
    pub max_faults: usize,
    /// `random`: the highest frame-loss rate (drawn from 0, 2, 5, 10, 20 and 30%).
    #[arg(long, default_value_t = 0.3)]
    pub max_loss: f64,
    /// Keep N runs of the sweep, chosen at random (seeded by --gen-seed), in their order.
    #[arg(long, value_name = "N")]
    pub sample: Option<usize>,
    /// Seed of the generator's own choices (`random`, `--sample`).
    #[arg(long, default_value_t = 0)]
    pub gen_seed: u64,
    /// More `ccl sim` arguments for every run, e.g. "--arm-motion fixed".
    #[arg(long, value_name = "ARGS", allow_hyphen_values = true)]
    pub sim_args: Option<String>,
    /// Write the RUNS file here instead of stdout.
    #[arg(long, short, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// The frame-loss levels random combinations draw from (up to `--max-loss`): a few levels,
/// so that the results group into readable classes.
pub const LOSS_LEVELS: [f64; 6] = [0.0, 0.02, 0.05, 0.1, 0.2, 0.3];

/// Parses `A..B` or `A` (inclusive).
pub fn parse_seeds(s: &str) -> Result<Vec<u64>, String> {
    let bad = || format!("--seeds '{s}': expected A..B or a number");
    let (a, b) = match s.split_once("..") {
        Some((a, b)) => (a.trim().parse::<u64>().map_err(|_| bad())?, b.trim().parse::<u64>().map_err(|_| bad())?),
        None => {
            let a = s.trim().parse::<u64>().map_err(|_| bad())?;
            (a, a)
        }
    };
    if b < a || b - a > 1_000_000 {
        return Err(format!("--seeds '{s}': need A <= B, at most a million seeds"));
    }
    Ok((a..=b).collect())
}

/// The moments at which a condition held during a run, as [start, end) intervals.
#[derive(Default, Clone)]
struct Moments(Vec<(u64, u64)>);

impl Moments {
    fn record(&mut self, tick: u64, holds: bool) {
        if !holds {
            return;
        }
        match self.0.last_mut() {
            Some(last) if last.1 == tick => last.1 = tick + 1,
            _ => self.0.push((tick, tick + 1)),
        }
    }

    /// The first moment at or after `t` at which the condition held.
    fn first_from(&self, t: u64) -> Option<u64> {
        let i = self.0.partition_point(|iv| iv.1 <= t);
        self.0.get(i).map(|iv| iv.0.max(t))
    }
}

/// What the undisturbed run of a sweep tells the generator.
struct Baseline {
    ticks: u64,
    complete: bool,
    /// (tile (r,c), cradle position) of every owned element, with the moments it could be
    /// removed.
    removable: Vec<((i32, i32), u8, Moments)>,
    /// (tile, arm) with the moments it could drop what it holds.
    droppable: Vec<((i32, i32), ArmName, Moments)>,
    tiles: Vec<(i32, i32)>,
    /// The ticks at which the elevators started to lift.
    lifts: Vec<u64>,
}

/// What the probe records in every tick of the undisturbed run: for each target (by slot), the
/// moments at which its fault would take effect.
#[derive(Default)]
struct Recorder {
    removable: Vec<(usize, u8, Moments)>,
    droppable: Vec<(usize, ArmName, Moments)>,
}

fn baseline(args: &[String]) -> Result<Baseline, String> {
    let sim_args = parse_sim_args(args)?;
    let setup = ccl_sim::cli::setup(&sim_args, false).map_err(|b| b.text.trim_end().to_string())?;
    let map = setup.map.clone();
    let grs = setup.grs.clone();
    let tiles = map.tiles();
    let mut rec = Recorder::default();
    for (slot, &(r, c)) in tiles.iter().enumerate() {
        for pos in 1..=13u8 {
            let Some(e) = position_elem(r, c, pos) else { continue };
            if owner(e, &map) == Some((r, c)) && grs.floors.iter().any(|f| f.contains(&e)) {
                rec.removable.push((slot, pos, Moments::default()));
            }
        }
        for arm in ArmName::ALL {
            rec.droppable.push((slot, arm, Moments::default()));
        }
    }
    let mut sim = Simulation::new(setup).map_err(|e| e.rendered.unwrap_or(e.diagnostic.message))?;
    let rec = Rc::new(RefCell::new(rec));
    let r2 = rec.clone();
    sim.probe = Some(Box::new(move |w: &World, tick: u64| {
        let mut g = r2.borrow_mut();
        for (slot, pos, m) in g.removable.iter_mut() {
            m.record(tick, w.removable(*slot, *pos));
        }
        for (slot, arm, m) in g.droppable.iter_mut() {
            m.record(tick, w.droppable(*slot, *arm));
        }
    }));
    let ending = sim.run(&mut |_| {});
    let complete = ending == ccl_sim::engine::Ending::Complete;
    sim.probe = None;
    let lifts = sim.world.lock().events.events.iter().filter(|e| e.kind == "lift").map(|e| e.tick).collect();
    let rec = Rc::try_unwrap(rec).map(RefCell::into_inner).unwrap_or_default();
    Ok(Baseline {
        ticks: sim.tick,
        complete,
        removable: rec.removable.into_iter().map(|(s, p, m)| (tiles[s], p, m)).collect(),
        droppable: rec.droppable.into_iter().map(|(s, a, m)| (tiles[s], a, m)).collect(),
        tiles,
        lifts,
    })
}

fn base_args(g: &GenArgs) -> Result<Vec<String>, String> {
    let mut v = Vec::new();
    let mut path = |flag: &str, p: &Option<PathBuf>| {
        if let Some(p) = p {
            v.push(flag.to_string());
            v.push(p.display().to_string());
        }
    };
    path("--structure", &g.structure);
    path("--map", &g.map);
    path("--program", &g.program);
    if let Some(t) = &g.testbed {
        v.push("--testbed".into());
        v.push(t.clone());
    }
    if let Some(extra) = &g.sim_args {
        v.extend(shlex::split(extra).ok_or_else(|| format!("--sim-args '{extra}': unbalanced quotes"))?);
    }
    Ok(v)
}

fn with(base: &[String], faults: &[String], loss: f64, seed: u64) -> Vec<String> {
    let mut v = base.to_vec();
    for f in faults {
        v.push("--fault".into());
        v.push(f.clone());
    }
    if loss > 0.0 {
        v.push("--fault".into());
        v.push(format!("frame-loss:{loss}"));
    }
    if seed != 0 {
        v.push("--seed".into());
        v.push(seed.to_string());
    }
    v
}

fn rc(t: (i32, i32)) -> String {
    format!("{},{}", t.0, t.1)
}

/// A generated RUNS file: its header comments and its runs.
pub struct Generated {
    /// `#` lines describing the sweep.
    pub header: Vec<String>,
    /// One argument list per run.
    pub runs: Vec<Vec<String>>,
}

impl Generated {
    /// The RUNS file text.
    pub fn text(&self) -> String {
        let mut s = String::new();
        for h in &self.header {
            s.push_str("# ");
            s.push_str(h);
            s.push('\n');
        }
        for r in &self.runs {
            let q: Vec<String> = r.iter().map(|a| crate::runs::quote(a)).collect();
            s.push_str(&q.join(" "));
            s.push('\n');
        }
        s
    }
}

/// Generates the runs of a sweep.
pub fn generate(g: &GenArgs) -> Result<Generated, String> {
    if g.every == 0 {
        return Err("--every must be at least 1".into());
    }
    if let Some(l) = g.loss.iter().find(|l| !(0.0..=1.0).contains(*l)) {
        return Err(format!("--loss {l}: a rate is between 0 and 1"));
    }
    let seeds = parse_seeds(&g.seeds)?;
    let base = base_args(g)?;
    let kind = format!("{:?}", g.kind).to_lowercase();
    let mut header = vec![format!(
        "ccl campaign gen {kind}: every run is `{}` with the faults below",
        crate::runs::command_line(&base)
    )];
    let mut runs = Vec::new();
    if g.kind == GenKind::Random {
        let b = baseline(&base)?;
        header.push(format!("undisturbed run: {} ticks{}", b.ticks, if b.complete { "" } else { " (NOT complete)" }));
        let mut rng = Pcg64::seed_from_u64(g.gen_seed);
        for _ in 0..g.count {
            let k = rng.random_range(1..=g.max_faults.max(1));
            let levels: Vec<f64> = LOSS_LEVELS.iter().copied().filter(|l| *l <= g.max_loss).collect();
            let loss = if levels.is_empty() { 0.0 } else { levels[rng.random_range(0..levels.len())] };
            let seed = rng.random_range(1..=65535u64);
            let faults: Vec<String> = (0..k).map(|_| random_fault(&mut rng, &b, &g.duration)).collect();
            runs.push(with(&base, &faults, loss, seed));
        }
    } else {
        for &loss in &g.loss {
            for &seed in &seeds {
                if g.kind == GenKind::Loss {
                    runs.push(with(&base, &[], loss, seed));
                    continue;
                }
                let b = baseline(&with(&base, &[], loss, seed))?;
                let lifts = match g.before_lifts {
                    Some(n) => {
                        let at: Vec<String> = b.lifts.iter().map(u64::to_string).collect();
                        format!("; faults in the {n} ticks before its lifts at {}", at.join(", "))
                    }
                    None => String::new(),
                };
                header.push(format!(
                    "loss {loss}, seed {seed}: undisturbed run {} ticks{}{lifts}",
                    b.ticks,
                    if b.complete { "" } else { " (NOT complete)" }
                ));
                for f in sweep(g, &b) {
                    runs.push(with(&base, &[f], loss, seed));
                }
            }
        }
    }
    if let Some(n) = g.sample
        && n < runs.len()
    {
        let mut rng = Pcg64::seed_from_u64(g.gen_seed ^ 0x5A5A);
        let mut keep: Vec<usize> = (0..runs.len()).collect();
        // A partial Fisher-Yates shuffle picks n distinct runs; they are kept in their order.
        for i in 0..n {
            let j = rng.random_range(i..keep.len());
            keep.swap(i, j);
        }
        let mut keep = keep[..n].to_vec();
        keep.sort_unstable();
        header.push(format!("a sample of {n} of the sweep's {} runs (--gen-seed {})", runs.len(), g.gen_seed));
        runs = keep.into_iter().map(|i| runs[i].clone()).collect();
    }
    header.push(format!("{} runs", runs.len()));
    Ok(Generated { header, runs })
}

/// The single faults of a sweep over one undisturbed run.
fn sweep(g: &GenArgs, b: &Baseline) -> Vec<String> {
    // With --before-lifts, a fault tick (for a removal or a drop: the moment it takes effect)
    // must lie in one of the windows.
    let in_window = |t: u64| g.before_lifts.is_none_or(|n| b.lifts.iter().any(|l| t <= *l && t + n >= *l));
    let ticks: Vec<u64> = match g.before_lifts {
        None => (0..).map(|k| k * g.every).take_while(|t| *t < b.ticks).collect(),
        Some(n) => {
            let mut v: Vec<u64> =
                b.lifts.iter().flat_map(|l| (l.saturating_sub(n)..=*l).step_by(g.every as usize)).collect();
            v.dedup();
            v
        }
    };
    let mut out = Vec::new();
    match g.kind {
        GenKind::Restart => {
            for t in ticks.iter().filter(|t| **t > 0) {
                for tile in &b.tiles {
                    out.push(format!("restart:{t}:{}", rc(*tile)));
                }
            }
        }
        GenKind::Arm => {
            for t in ticks.iter().filter(|t| **t > 0) {
                for tile in &b.tiles {
                    for arm in ArmName::ALL {
                        for d in &g.duration {
                            out.push(format!("arm:{t}:{}:{}:{d}", rc(*tile), arm.name()));
                        }
                    }
                }
            }
        }
        GenKind::Remove => {
            for (tile, pos, m) in &b.removable {
                let mut last = None;
                for t in &ticks {
                    if let Some(f) = m.first_from(*t)
                        && last != Some(f)
                        && in_window(f)
                    {
                        last = Some(f);
                        out.push(format!("remove:{f}:{}:{pos}", rc(*tile)));
                    }
                }
            }
        }
        GenKind::Drop => {
            for (tile, arm, m) in &b.droppable {
                let mut last = None;
                for t in &ticks {
                    if let Some(f) = m.first_from(*t)
                        && last != Some(f)
                        && in_window(f)
                    {
                        last = Some(f);
                        out.push(format!("drop:{f}:{}:{}", rc(*tile), arm.name()));
                    }
                }
            }
        }
        GenKind::Loss | GenKind::Random => {}
    }
    out
}

fn random_fault(rng: &mut Pcg64, b: &Baseline, durations: &[u64]) -> String {
    let t = rng.random_range(1..b.ticks.max(2));
    let tile = b.tiles[rng.random_range(0..b.tiles.len())];
    let arm = ArmName::ALL[rng.random_range(0..3)];
    match rng.random_range(0..4) {
        0 if !b.removable.is_empty() => {
            let (tile, pos, _) = &b.removable[rng.random_range(0..b.removable.len())];
            format!("remove:{t}:{}:{pos}", rc(*tile))
        }
        1 => format!("restart:{t}:{}", rc(tile)),
        2 => format!("drop:{t}:{}:{}", rc(tile), arm.name()),
        _ => {
            let d = if durations.len() > 1 {
                durations[rng.random_range(0..durations.len())]
            } else {
                rng.random_range(100..=2000u64)
            };
            format!("arm:{t}:{}:{}:{d}", rc(tile), arm.name())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_find_the_first_tick_a_condition_holds() {
        let mut m = Moments::default();
        for t in [3, 4, 5, 9, 10] {
            m.record(t, true);
        }
        m.record(6, false);
        assert_eq!(m.0, vec![(3, 6), (9, 11)]);
        assert_eq!(m.first_from(0), Some(3));
        assert_eq!(m.first_from(4), Some(4));
        assert_eq!(m.first_from(6), Some(9));
        assert_eq!(m.first_from(11), None);
    }

    #[test]
    fn seeds_parse() {
        assert_eq!(parse_seeds("3"), Ok(vec![3]));
        assert_eq!(parse_seeds("1..3"), Ok(vec![1, 2, 3]));
        assert!(parse_seeds("3..1").is_err());
        assert!(parse_seeds("x").is_err());
    }
}
