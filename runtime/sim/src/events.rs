//! The event log: structured events from the world and from tile programs (`event(kind, detail)`),
//! written as JSON lines with `--events FILE`.

use serde::Serialize;
use std::io::Write as _;

/// One event.
#[derive(Clone, Debug, Serialize, PartialEq, Eq)]
pub struct Event {
    /// Tick of the event.
    pub tick: u64,
    /// The tile, if the event belongs to one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tile: Option<u16>,
    /// What happened.
    pub kind: String,
    /// Details.
    pub detail: String,
}

/// All events of a run, in order. They are kept (the report and the diagnosis read them; they
/// grow with the work done, a few per placement, not with the ticks), and with a sink
/// ([`EventLog::stream_to`], `--events FILE`) each is also written as it happens.
#[derive(Default)]
pub struct EventLog {
    /// The events.
    pub events: Vec<Event>,
    sink: Option<Box<dyn std::io::Write + Send>>,
    error: Option<std::io::Error>,
    /// While the tiles of a tick step on several threads: each tile's events, by tile id, until
    /// [`EventLog::unstage`] appends them in tile order, the order one thread logs them in.
    staged: Vec<Vec<Event>>,
    /// The ids whose lists in `staged` are not empty (a tick's few, not every tile's).
    holding: Vec<usize>,
    staging: bool,
}

impl std::fmt::Debug for EventLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EventLog").field("events", &self.events.len()).field("streaming", &self.sink.is_some()).finish()
    }
}

impl EventLog {
    /// Appends an event.
    pub fn push(&mut self, tick: u64, tile: Option<u16>, kind: &str, detail: &str) {
        let e = Event { tick, tile, kind: kind.to_string(), detail: detail.to_string() };
        if let (true, Some(id)) = (self.staging, tile) {
            let id = usize::from(id);
            if self.staged.len() <= id {
                self.staged.resize_with(id + 1, Vec::new);
            }
            if self.staged[id].is_empty() {
                self.holding.push(id);
            }
            self.staged[id].push(e);
            return;
        }
        self.log(e);
    }

    fn log(&mut self, e: Event) {
        if let Some(s) = self.sink.as_mut()
            && self.error.is_none()
            && let Err(err) = writeln!(s, "{}", serde_json::to_string(&e).unwrap_or_default())
        {
            self.error = Some(err);
        }
        self.events.push(e);
    }

    /// From now on, holds each tile's events apart until [`EventLog::unstage`]; `ids` is one
    /// more than the highest tile id (the lists are made here, not by whichever thread logs
    /// first).
    pub fn stage(&mut self, ids: usize) {
        if self.staged.len() < ids {
            self.staged.resize_with(ids, Vec::new);
        }
        self.staging = true;
    }

    /// Logs the events held since [`EventLog::stage`], tile by tile in id order, and logs
    /// every event as it comes again.
    pub fn unstage(&mut self) {
        self.staging = false;
        // (The lists stay for the next tick: no allocation per tick.)
        let mut staged = std::mem::take(&mut self.staged);
        let mut holding = std::mem::take(&mut self.holding);
        holding.sort_unstable();
        for &id in &holding {
            for e in staged[id].drain(..) {
                self.log(e);
            }
        }
        holding.clear();
        self.staged = staged;
        self.holding = holding;
    }

    /// Writes every event, the ones so far and each one pushed from now on, to `sink` as a JSON
    /// line (the `--events` file).
    pub fn stream_to(&mut self, mut sink: Box<dyn std::io::Write + Send>) {
        let so_far = self.to_json_lines();
        if let Err(e) = sink.write_all(so_far.as_bytes()) {
            self.error = Some(e);
        }
        self.sink = Some(sink);
    }

    /// Flushes the sink; the first error writing it, if any.
    pub fn finish(&mut self) -> Result<(), std::io::Error> {
        if let Some(s) = self.sink.as_mut()
            && let Err(e) = s.flush()
            && self.error.is_none()
        {
            self.error = Some(e);
        }
        self.error.take().map_or(Ok(()), Err)
    }

    /// The log as JSON lines.
    pub fn to_json_lines(&self) -> String {
        let mut s = String::new();
        for e in &self.events {
            s.push_str(&serde_json::to_string(e).unwrap_or_default());
            s.push('\n');
        }
        s
    }
}
