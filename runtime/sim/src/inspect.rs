//! What `ccl sim --inspect` needs from a simulation: where to stop (a tick, or an event's line
//! in the `--events` file), running to a tick or to a tile's next event of a kind, and what a
//! tile can see of the world (`:world`, `:events`). The REPL around it is the CLI's.

use crate::engine::{Ending, Simulation};
use crate::geometry::{ArmName, position_elem};
use crate::world::{Action, ArmStatus};

/// Where `--inspect` stops.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// After this many ticks (`R,C@TICK`).
    Tick(u64),
    /// Right after the tick of the event on this line of the `--events` file (1-based;
    /// `R,C@line:N`, or `line:N` for the event's own tile).
    EventLine(usize),
}

/// A parsed `--inspect` argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InspectSpec {
    /// The tile, (row, column); `None` means the tile of the event (`line:N`).
    pub rc: Option<(i32, i32)>,
    /// Where to stop.
    pub at: Target,
}

/// Parses `R,C` (a tile).
pub fn parse_rc(s: &str) -> Result<(i32, i32), String> {
    let (r, c) = s.trim().split_once(',').ok_or_else(|| format!("'{s}' is not a tile R,C"))?;
    let n = |t: &str| t.trim().parse::<i32>().ok().filter(|v| (0..=1024).contains(v));
    match (n(r), n(c)) {
        (Some(r), Some(c)) => Ok((r, c)),
        _ => Err(format!("'{s}' is not a tile R,C (two small non-negative numbers)")),
    }
}

impl InspectSpec {
    /// `R,C@TICK`, `R,C@line:N` or `line:N`.
    pub fn parse(s: &str) -> Result<InspectSpec, String> {
        let usage = "expected R,C@TICK, R,C@line:N or line:N (N: a line of the --events file)";
        let (rc, at) = match s.split_once('@') {
            Some((rc, at)) => (Some(parse_rc(rc).map_err(|m| format!("{m}; {usage}"))?), at),
            None if s.starts_with("line:") => (None, s),
            None => return Err(format!("'{s}': {usage}")),
        };
        let at = if let Some(n) = at.strip_prefix("line:") {
            match n.trim().parse::<usize>() {
                Ok(n) if n >= 1 => Target::EventLine(n),
                _ => return Err(format!("'{at}': the line number must be 1 or more; {usage}")),
            }
        } else {
            match at.trim().parse::<u64>() {
                Ok(t) => Target::Tick(t),
                Err(_) => return Err(format!("'{at}' is not a tick; {usage}")),
            }
        };
        Ok(InspectSpec { rc, at })
    }
}

impl Simulation {
    /// Steps until `tick` ticks have run or the run ends; `Some` with the ending if it did.
    /// `before_tick` is called before each tick with the tick about to run (checkpoints).
    pub fn run_to(&mut self, tick: u64, before_tick: &mut dyn FnMut(&mut Simulation) -> bool) -> Option<Ending> {
        while self.tick < tick {
            if !before_tick(self) {
                return None;
            }
            if let Some(e) = self.step() {
                return Some(e);
            }
        }
        None
    }

    /// The number of events logged so far (the last line of the `--events` file so far).
    pub fn event_count(&self) -> usize {
        self.world.lock().events.events.len()
    }

    /// The tile and tick of the event on `line` of the `--events` file, once it happened.
    pub fn event_at_line(&self, line: usize) -> Option<(Option<u16>, u64, String)> {
        let w = self.world.lock();
        let e = w.events.events.get(line.checked_sub(1)?)?;
        Some((e.tile, e.tick, format!("{} {}", e.kind, e.detail).trim_end().to_string()))
    }

    /// Whether an event logged from index `from` on belongs to tile `id`, has `kind` and a
    /// detail starting with `detail`; the first such (line, tick, kind and detail).
    pub fn find_event(&self, from: usize, id: u16, kind: &str, detail: &str) -> Option<(usize, u64, String)> {
        let w = self.world.lock();
        w.events.events.iter().enumerate().skip(from).find_map(|(i, e)| {
            (e.tile == Some(id) && e.kind == kind && e.detail.starts_with(detail))
                .then(|| (i + 1, e.tick, format!("{} {}", e.kind, e.detail).trim_end().to_string()))
        })
    }

    /// The last `n` events of tile `id`, one line each: `line L  tick T  KIND DETAIL`.
    pub fn tile_events(&self, id: u16, n: usize) -> Vec<String> {
        let w = self.world.lock();
        let mine: Vec<_> = w.events.events.iter().enumerate().filter(|(_, e)| e.tile == Some(id)).collect();
        mine[mine.len().saturating_sub(n)..]
            .iter()
            .map(|(i, e)| {
                format!("line {:<5} tick {:<7} {} {}", i + 1, e.tick, e.kind, e.detail).trim_end().to_string()
            })
            .collect()
    }

    /// What tile `slot` can see (`:world`): its arms (state, what each holds, the action in
    /// progress), its cradles (filled, and wanted on the floor being built) and its inbox.
    pub fn world_lines(&self, slot: usize) -> Vec<String> {
        let w = self.world.lock();
        let Some(t) = w.tiles.get(slot) else { return vec![format!("no tile in slot {slot}")] };
        let mut out = Vec::new();
        let rc_of = |s: usize| w.tiles.get(s).map_or("?".to_string(), |t| format!("({},{})", t.r, t.c));
        for (i, arm) in t.arms.iter().enumerate() {
            let holds = arm.held.map_or("nothing".to_string(), |r| format!("a {}", r.name()));
            let doing = match &arm.status {
                ArmStatus::Idle => String::new(),
                ArmStatus::Fault { until } => format!(", faulted until tick {until}"),
                ArmStatus::Busy { until, action } => {
                    let what = match action {
                        Action::Take(r) => format!("taking a {} from the feeder", r.name()),
                        Action::PassOut { to } => format!("passing to {}", rc_of(*to)),
                        Action::PassIn { from } => format!("receiving from {}", rc_of(*from)),
                        Action::PutBack => "putting back into the feeder".to_string(),
                        Action::Place { pos, elem } => format!("placing {elem} into cradle {pos}"),
                    };
                    format!(", {what} until tick {until}")
                }
            };
            out.push(format!("arm {}: {}, holds {holds}{doing}", ArmName::ALL[i].name(), arm.state_name()));
        }
        let filled: Vec<String> = (1..=13u8).filter(|&p| w.sense(slot, p)).map(|p| p.to_string()).collect();
        let wanted: Vec<String> = match w.grs.floors.get(w.floor) {
            Some(f) => (1..=13u8)
                .filter(|&p| position_elem(t.r, t.c, p).is_some_and(|e| f.contains(&e)))
                .map(|p| p.to_string())
                .collect(),
            None => Vec::new(),
        };
        let list = |v: &[String]| if v.is_empty() { "none".to_string() } else { v.join(" ") };
        let floor = if w.floor < w.grs.floors.len() {
            format!("floor {} of {} wants {}", w.floor + 1, w.grs.floors.len(), list(&wanted))
        } else {
            "every floor lifted".to_string()
        };
        out.push(format!("cradles filled: {} ({floor})", list(&filled)));
        if let Some(f) = t.lift_request {
            out.push(format!("lift requested for floor {}", f + 1));
        }
        if !t.last_error.is_empty() {
            out.push(format!("last refusal: {}", t.last_error));
        }
        drop(w);
        let inbox = self.inbox_lines(slot);
        if inbox.is_empty() {
            out.push("inbox: empty".to_string());
        } else {
            out.push(format!("inbox: {} message{}", inbox.len(), if inbox.len() == 1 { "" } else { "s" }));
            out.extend(inbox.into_iter().map(|m| format!("  {m}")));
        }
        out
    }
}
