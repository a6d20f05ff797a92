//! The event log: structured events from the world and from tile programs (`event(kind, detail)`),
//! written as JSON lines with `--events FILE`.

use serde::Serialize;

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

/// All events of a run, in order.
#[derive(Clone, Debug, Default)]
pub struct EventLog {
    /// The events.
    pub events: Vec<Event>,
}

impl EventLog {
    /// Appends an event.
    pub fn push(&mut self, tick: u64, tile: Option<u16>, kind: &str, detail: &str) {
        self.events.push(Event { tick, tile, kind: kind.to_string(), detail: detail.to_string() });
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
