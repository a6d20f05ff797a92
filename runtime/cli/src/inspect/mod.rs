//! `ccl sim [ARGS] --inspect R,C@TICK`: run the simulation to a moment, then open the REPL on
//! one tile's own session (its globals, its program's variables and guards), with commands that
//! move the whole testbed in time: `:tick N`, `:back N`, `:until KIND [DETAIL]`, and look
//! around: `:where`, `:tile R,C`, `:events [N]`, `:world` (docs/debugging.md).
//!
//! Going back is a replay, and runs are deterministic, so any earlier moment is reached again
//! exactly. A simulation holds interpreter sessions whose values, closures and native bindings
//! point into one world, which makes cloning it impractical; instead the process itself is the
//! snapshot: every `--checkpoint-every` ticks it forks, and the child (a *checkpoint*) waits,
//! parked, with the whole state as it was. `:back` to tick T wakes the latest checkpoint at or
//! before T: it forks again (so that it stays parked for the next `:back`), and that copy runs
//! to T and carries on reading input, while the process that asked exits. Input is read without
//! buffering, so the copy goes on at the next line. The first process waits for the last one
//! and exits with its status; the checkpoints exit when it does.
//!
//! A what-if (an assignment to a program variable or a global at the prompt, `:step` of the
//! tile alone) marks the run as modified; no checkpoint is taken from a modified run, and `:back`
//! returns to the unmodified run.

use crate::repl::engine::{Config, Extension, Flow, LastRun, Repl};
use crate::repl::format::guard_labels;
use ccl_runtime::session::Echo;
use ccl_runtime::value::{Value, show};
use ccl_sim::cli::SimArgs;
use ccl_sim::engine::{Ending, Simulation};
use ccl_sim::inspect::{InspectSpec, Target, parse_rc};
use ccl_sim::slot::Tile;
use ccl_sim::tile::TileRuntime;
use std::io::{IsTerminal, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

mod checkpoints;
use checkpoints::{CHECKPOINT_STATE, Checkpoints, Unbuffered, Wake};

/// The default distance between checkpoints, in ticks.
pub const DEFAULT_CHECKPOINT_EVERY: u64 = 1000;

/// At most this many checkpoints are parked at once: past it, the spacing doubles and every
/// other checkpoint exits.
const MAX_CHECKPOINTS: usize = 64;

/// Runs `ccl sim ... --inspect SPEC`; returns the exit status.
pub fn run(a: &SimArgs, color: bool) -> i32 {
    let spec = match InspectSpec::parse(a.inspect.as_deref().unwrap_or_default()) {
        Ok(s) => s,
        Err(m) => {
            eprintln!("ccl sim: --inspect: {m}");
            return 65;
        }
    };
    let unwritten: Vec<&str> = [
        (a.events.is_some(), "--events"),
        (a.trace.is_some(), "--trace"),
        (a.report.is_some(), "--report"),
        (a.json, "--json"),
    ]
    .iter()
    .filter_map(|(on, name)| on.then_some(*name))
    .collect();
    if !unwritten.is_empty() {
        eprintln!("ccl sim: note: --inspect writes no outputs ({}); run without it for them", unwritten.join(", "));
    }
    let setup = match ccl_sim::cli::setup(a, color) {
        Ok(s) => s,
        Err(b) => {
            eprint!("{}", b.text);
            return b.code;
        }
    };
    if let Some((r, c)) = spec.rc
        && !setup.map.exists(r, c)
    {
        eprintln!("ccl sim: --inspect: there is no tile ({r},{c})");
        return 65;
    }
    let sim = match Simulation::new(setup) {
        Ok(s) => s,
        Err(e) => {
            match e.rendered {
                Some(r) => eprint!("ccl sim: the tile program cannot start:\n{r}"),
                None => eprintln!("ccl sim: {}", e.diagnostic.message),
            }
            return if e.bad_input { 65 } else { 1 };
        }
    };
    let every = if a.checkpoint_every == 0 { DEFAULT_CHECKPOINT_EVERY } else { a.checkpoint_every };
    let checkpoints = match Checkpoints::new(every) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("ccl sim: --inspect: cannot make the checkpoints' pipes: {e}");
            return 71;
        }
    };
    let mut ins = Inspector { sim, slot: 0, modified: false, ended: None, cps: checkpoints, lent: None };
    let slot = match spec.rc {
        Some((r, c)) => ins.slot_at(r, c).unwrap_or(0),
        None => 0,
    };
    ins.slot = slot;
    let mut notes = Vec::new();
    match spec.at {
        Target::Tick(t) => {
            ins.go_to(t);
        }
        Target::EventLine(n) => {
            // Deterministic: the events of this run are those of the --events file of the same
            // arguments, so line N is the Nth event logged.
            let end = ins.sim.setup().max_ticks;
            let woken = ins.go_until(end, &mut |s| s.event_count() >= n);
            match ins.sim.event_at_line(n) {
                _ if woken => {}
                Some((tile, tick, what)) => {
                    if spec.rc.is_none()
                        && let Some(slot) = tile.and_then(|id| ins.sim.world.lock().slot(id))
                    {
                        ins.slot = slot;
                    }
                    notes.push(format!("event on line {n}: tick {tick}, {}: {what}", tile_name(tile)));
                }
                None => notes.push(format!(
                    "the run logged {} events; there is no line {n}: stopped at its end",
                    ins.sim.event_count()
                )),
            }
        }
    }
    let interactive = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
    if interactive {
        catch_ctrl_c();
    }
    let config = Config {
        include_dirs: Vec::new(),
        max_depth: 20_000,
        out: Box::new(std::io::stdout()),
        err: Box::new(std::io::stderr()),
        color: interactive && crate::term::stderr_color(),
        interrupt: Arc::new(AtomicBool::new(false)),
    };
    let mut repl = Repl::new(config);
    for n in notes {
        repl.out.line(&n);
    }
    ins.lend(&mut repl);
    let here = ins.where_line();
    repl.out.line(&here);
    repl.ext = Some(Box::new(ins));
    if interactive {
        if let Err(e) = crate::repl::interactive_loop(&mut repl) {
            repl.note(&format!("ccl sim: line editing unavailable ({e}); reading plain lines"));
            crate::repl::lines::run(&mut repl, &mut Unbuffered::default());
        }
    } else {
        crate::repl::lines::run(&mut repl, &mut Unbuffered::default());
    }
    repl.out.finish();
    let _ = std::io::stdout().flush();
    // This process may be a copy made by `:back`: the first process exits with its status.
    if let Some(ext) = repl.ext.take() {
        drop(ext);
    }
    CHECKPOINT_STATE.with(|s| s.borrow_mut().take()).map_or(0, |st| st.finish(0))
}

fn tile_name(id: Option<u16>) -> String {
    id.map_or("the world".to_string(), |i| format!("tile {i}"))
}

/// The inspector: the simulation, the inspected tile, and the checkpoints.
struct Inspector {
    sim: Simulation,
    /// The inspected tile's slot.
    slot: usize,
    /// A what-if changed the run.
    modified: bool,
    /// How the run ended, once it has (its tick).
    ended: Option<(Ending, u64)>,
    cps: Checkpoints,
    /// The inspected tile's runtime while its session is the REPL's (a stopped placeholder
    /// stands in the simulation meanwhile).
    lent: Option<Box<TileRuntime>>,
}

impl Inspector {
    fn slot_at(&self, r: i32, c: i32) -> Option<usize> {
        self.sim.world.lock().slot_at(r, c)
    }

    fn rc(&self) -> (i32, i32) {
        let w = self.sim.world.lock();
        w.tiles.get(self.slot).map_or((0, 0), |t| (t.r, t.c))
    }

    fn id(&self) -> u16 {
        self.sim.world.lock().tiles.get(self.slot).map_or(0, |t| t.id)
    }

    fn where_line(&self) -> String {
        let (r, c) = self.rc();
        let mut s = format!("tile ({r},{c}) at tick {}", self.sim.tick);
        if self.modified {
            s.push_str(" (modified)");
        }
        if let Some(t) = self.lent.as_ref().and_then(|t| t.stopped.as_ref()) {
            s.push_str(&format!(" (stopped: {})", t.lines().next().unwrap_or("")));
        }
        if let Some((e, t)) = self.ended {
            s.push_str(&format!(" (the run ended {} at tick {t})", ending_name(e)));
        }
        s
    }

    /// Gives the inspected tile's session and run to the REPL.
    fn lend(&mut self, repl: &mut Repl) {
        if self.lent.is_some() {
            return;
        }
        let Some(tile) = self.sim.tiles.get_mut(self.slot) else { return };
        let Some(placeholder) = TileRuntime::failed("the tile is being inspected".into()) else { return };
        let Tile::Local(mut tr) = std::mem::replace(tile, Tile::Local(Box::new(placeholder))) else { return };
        std::mem::swap(&mut repl.session, &mut tr.session);
        let placeholder_run = match TileRuntime::failed(String::new()) {
            Some(p) => p.run,
            None => return,
        };
        let run = std::mem::replace(&mut tr.run, placeholder_run);
        let labels = guard_labels(&repl.session.map, &run.program);
        repl.prelude_globals = 0;
        repl.run = Some(LastRun { name: "main".into(), run, labels, ended: None });
        self.lent = Some(tr);
    }

    /// Takes the tile's session and run back from the REPL into the simulation.
    fn give_back(&mut self, repl: &mut Repl) {
        let Some(mut tr) = self.lent.take() else { return };
        std::mem::swap(&mut repl.session, &mut tr.session);
        if let Some(lr) = repl.run.take() {
            tr.run = lr.run;
        }
        if let Some(tile) = self.sim.tiles.get_mut(self.slot) {
            *tile = Tile::Local(tr);
        }
        // The REPL may have changed the tile's variables.
        self.sim.wake(self.slot);
    }

    /// Runs forward to `tick` (taking checkpoints on the way); true in a checkpoint woken by
    /// a later `:back`, which went on from there to its own target instead.
    fn go_to(&mut self, tick: u64) -> bool {
        self.go_until(tick, &mut |_| false)
    }

    /// Runs forward until `tick` ticks have run, `stop` holds after a tick, or the run ends;
    /// true in a woken checkpoint (see [`Inspector::go_to`]).
    fn go_until(&mut self, tick: u64, stop: &mut dyn FnMut(&Simulation) -> bool) -> bool {
        let mut never = |_: &Simulation| false;
        let mut woke = self.forward(tick, stop);
        let woken = woke.is_some();
        while let Some(w) = woke {
            self.slot = w.slot;
            woke = self.forward(w.target, &mut never);
        }
        woken
    }

    fn forward(&mut self, target: u64, stop: &mut dyn FnMut(&Simulation) -> bool) -> Option<Wake> {
        INTERRUPTED.store(false, Ordering::SeqCst);
        while self.sim.tick < target && self.ended.is_none() {
            if INTERRUPTED.swap(false, Ordering::SeqCst) {
                eprintln!("interrupted at tick {}", self.sim.tick);
                break;
            }
            if !self.modified
                && self.sim.tick.is_multiple_of(self.cps.every)
                && let Some(w) = self.cps.take(self.sim.tick)
            {
                return Some(w);
            }
            if let Some(e) = self.sim.step() {
                self.ended = Some((e, self.sim.tick));
            }
            if stop(&self.sim) {
                break;
            }
        }
        None
    }

    /// `:back N`: wakes the latest checkpoint at or before the target, which goes on from
    /// there; this process then ends (the first process waits for the last).
    fn back(&mut self, repl: &mut Repl, n: u64) {
        let target = self.sim.tick.saturating_sub(n);
        let _ = std::io::stdout().flush();
        repl.out.finish();
        match self.cps.wake(target, self.slot) {
            Ok(()) => {}
            Err(e) => repl.note(&format!("cannot go back: {e}")),
        }
    }
}

fn ending_name(e: Ending) -> &'static str {
    match e {
        Ending::Complete => "complete",
        Ending::TickLimit => "at its tick limit",
        Ending::Stalled => "stalled",
        Ending::Deadlock => "deadlocked",
        Ending::AllStopped => "with every tile stopped",
        Ending::HardwareFault => "on a hardware fault",
    }
}

/// The inspector's own commands, for `:help`.
const HELP: &[(&str, &str)] = &[
    (":where", "the inspected tile and tick (modified after a what-if)"),
    (":tick [N]", "advance the whole testbed N ticks (default 1)"),
    (":back [N]", "go N ticks back (default 1), replayed from a checkpoint"),
    (":tile R,C", "inspect another tile at the same tick"),
    (":until KIND [DET]", "run to this tile's next KIND event (detail starting DET)"),
    (":events [N]", "this tile's last N events (default 10), with --events lines"),
    (":world", "this tile's arms, cradles and inbox"),
    (":step [N]", "step this tile alone, the world frozen (a what-if)"),
    ("NAME := EXPR", "set a variable of the tile's program (a what-if)"),
];

impl Extension for Inspector {
    fn command(&mut self, repl: &mut Repl, line: &str) -> Option<Flow> {
        let (word, rest) = match line.find(char::is_whitespace) {
            Some(i) => (&line[..i], line[i..].trim()),
            None => (line, ""),
        };
        let count = |rest: &str| -> Option<u64> { if rest.is_empty() { Some(1) } else { rest.parse().ok() } };
        match word {
            ":where" => repl.out.line(&self.where_line()),
            ":tick" => {
                let Some(n) = count(rest) else {
                    repl.note("usage: :tick [N]");
                    return Some(Flow::Continue);
                };
                self.give_back(repl);
                let target = self.sim.tick.saturating_add(n);
                let _ = self.go_to(target);
                self.lend(repl);
                repl.out.line(&self.where_line());
            }
            ":back" => {
                let Some(n) = count(rest) else {
                    repl.note("usage: :back [N]");
                    return Some(Flow::Continue);
                };
                self.back(repl, n);
            }
            ":tile" => match parse_rc(rest) {
                Ok((r, c)) => match self.slot_at(r, c) {
                    Some(slot) => {
                        self.give_back(repl);
                        self.slot = slot;
                        self.lend(repl);
                        repl.out.line(&self.where_line());
                    }
                    None => repl.note(&format!("there is no tile ({r},{c})")),
                },
                Err(m) => repl.note(&format!("usage: :tile R,C ({m})")),
            },
            ":until" => {
                let mut parts = rest.splitn(2, char::is_whitespace);
                let kind = parts.next().unwrap_or("").to_string();
                let detail = parts.next().unwrap_or("").trim().to_string();
                if kind.is_empty() {
                    repl.note("usage: :until KIND [DETAIL] (e.g. :until place, :until job EP)");
                    return Some(Flow::Continue);
                }
                let from = self.sim.event_count();
                let id = self.id();
                self.give_back(repl);
                let end = self.sim.setup().max_ticks;
                let woken = self.go_until(end, &mut |s| s.find_event(from, id, &kind, &detail).is_some());
                self.lend(repl);
                match self.sim.find_event(from, id, &kind, &detail) {
                    _ if woken => {}
                    Some((line, tick, what)) => repl.out.line(&format!("line {line}: tick {tick}: {what}")),
                    None => repl.out.line(&format!("no '{kind} {detail}' event of this tile before the run ended")),
                }
                repl.out.line(&self.where_line());
            }
            ":events" => {
                let n = if rest.is_empty() { Some(10) } else { rest.parse().ok() };
                let Some(n) = n else {
                    repl.note("usage: :events [N]");
                    return Some(Flow::Continue);
                };
                let lines = self.sim.tile_events(self.id(), n);
                if lines.is_empty() {
                    repl.out.line("(no events of this tile yet)");
                }
                for l in lines {
                    repl.out.line(&l);
                }
            }
            ":world" => {
                for l in self.sim.world_lines(self.slot) {
                    repl.out.line(&l);
                }
            }
            ":step" => {
                // The tile alone, the world frozen: the run is no longer the recorded one.
                self.modified = true;
                return None;
            }
            ":run" | ":reset" | ":reload" => {
                repl.note(&format!("{word} is not available while inspecting a tile (it would replace its session)"));
            }
            ":load" => {
                self.modified = true;
                return None;
            }
            _ => return None,
        }
        Some(Flow::Continue)
    }

    fn statement(&mut self, repl: &mut Repl, text: &str) -> Option<Flow> {
        if let Some((name, expr)) = var_assignment(text)
            && let Some(lr) = &repl.run
        {
            let cells: Vec<(String, u32)> = lr
                .run
                .program
                .vars
                .iter()
                .filter(|v| &*v.name == name || format!("{}.{}", v.instance, v.name) == name)
                .map(|v| (format!("{}: {}", v.instance, v.name), v.cell))
                .collect();
            let mut distinct: Vec<u32> = cells.iter().map(|c| c.1).collect();
            distinct.sort_unstable();
            distinct.dedup();
            if distinct.len() > 1 {
                let names: Vec<&str> = cells.iter().map(|c| c.0.as_str()).collect();
                repl.note(&format!(
                    "{name} is a variable of several instances ({}); write INSTANCE.{name} := ...",
                    names.join(", ")
                ));
                return Some(Flow::Continue);
            }
            if let Some(&cell) = distinct.first() {
                self.set_var(repl, name, cell, expr);
                return Some(Flow::Continue);
            }
        }
        // Globals of the tile's session change with definitions and assignments.
        if is_definition(text) {
            self.modified = true;
        }
        None
    }

    fn commands(&self) -> Vec<(String, bool)> {
        HELP.iter()
            .filter(|(c, _)| c.starts_with(':'))
            .map(|(c, _)| {
                let name = c.split_whitespace().next().unwrap_or(c);
                (name.to_string(), name != *c)
            })
            .collect()
    }

    fn help(&self) -> Vec<String> {
        let mut v = vec!["Inspecting a tile of the simulation (expressions run in the tile's session):".to_string()];
        for (c, h) in HELP {
            v.push(format!("  {c:<18} {h}"));
        }
        v
    }
}

impl Inspector {
    /// `NAME := EXPR` on a program variable: evaluates EXPR in the tile's session and writes
    /// the cell when the value has the variable's kind.
    fn set_var(&mut self, repl: &mut Repl, name: &str, cell: u32, expr: &str) {
        let src = ccl_lang::include::LoadedSource { key: "<repl>".into(), name: "<repl>".into(), text: expr.into() };
        let stmts = match repl.session.parse_input(src) {
            Ok((_, s)) => s,
            Err(d) => {
                repl.report(&d);
                return;
            }
        };
        let [stmt] = stmts.as_slice() else {
            repl.note("usage: NAME := EXPR (one expression)");
            return;
        };
        let value = match repl.session.exec(stmt) {
            Ok(Echo::Value { value, .. }) => value,
            Ok(_) => {
                repl.note("usage: NAME := EXPR (an expression)");
                return;
            }
            Err(ccl_runtime::session::Stop::Error(d)) => {
                repl.report(&d);
                return;
            }
            Err(_) => return,
        };
        let Some(old) = repl.session.machine.cells.get(cell as usize).map(|c| c.val.clone()) else { return };
        if !same_kind(&old, &value) {
            repl.note(&format!("{name} holds {}; {} is not of its type", show(&old), show(&value)));
            return;
        }
        let value = match (&old, value) {
            (Value::Real(_), Value::Int(i)) => Value::Real(i as f64),
            (_, v) => v,
        };
        let shown = show(&value);
        repl.session.machine.write_cell(cell, value);
        self.modified = true;
        repl.out.line(&format!("{name} = {shown}  (modified)"));
    }
}

/// A statement that defines or assigns globals of the tile's session (its state).
fn is_definition(text: &str) -> bool {
    let t = text.trim_start();
    text.contains(":=") || ["fun ", "external ", "program ", "include "].iter().any(|k| t.starts_with(k))
}

/// `NAME := EXPR` (NAME possibly `instance.name`), when the input is one.
fn var_assignment(text: &str) -> Option<(&str, &str)> {
    let (lhs, rhs) = text.split_once(":=")?;
    let lhs = lhs.trim();
    let ok = !lhs.is_empty()
        && lhs.chars().all(|c| c.is_alphanumeric() || "_./#".contains(c))
        && lhs.chars().next().is_some_and(|c| c.is_alphabetic() || c == '_');
    ok.then(|| (lhs, rhs.trim().trim_end_matches(';').trim_end()))
}

/// Whether `new` may replace `old` in a typed variable: the same kind of value (an integer
/// where a real is, too).
fn same_kind(old: &Value, new: &Value) -> bool {
    std::mem::discriminant(old) == std::mem::discriminant(new) || matches!((old, new), (Value::Real(_), Value::Int(_)))
}

/// Set by Ctrl-C on a terminal: a long `:tick` or `:until` stops at the next tick.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_sigint(_: std::ffi::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Ctrl-C interrupts the run instead of ending the session (a flag, so that it works in every
/// copy of the process: the handler is inherited, no thread is needed).
fn catch_ctrl_c() {
    use nix::sys::signal::{SaFlags, SigAction, SigHandler, SigSet, Signal, sigaction};
    let action = SigAction::new(SigHandler::Handler(on_sigint), SaFlags::SA_RESTART, SigSet::empty());
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        let _ = sigaction(Signal::SIGINT, &action);
    }
}
