//! The wire protocol between the world (`ccl world`) and a tile process (`ccl tile`): one JSON
//! object per line over TCP.
//!
//! The world runs the physical simulation exactly as `ccl sim` does; a tile process runs only
//! the tile program. Every call of a `tile` binding in the tile process is sent to the world,
//! which runs the binding on the world's side and answers: the same code, in the same order,
//! so a lockstep run is the run `ccl sim` makes, byte for byte.

use ccl_runtime::value::{Record, Value};
use serde::{Deserialize, Serialize};
use std::io::{BufRead, Write};

/// The protocol's version: both sides must speak the same (2: `Ping`/`Pong`, `Refused::taken`).
pub const VERSION: u32 = 2;

/// Longest line either side accepts (a `grs()` answer of a large structure is the longest).
pub const MAX_LINE: usize = 16 << 20;

/// A CCL value as it crosses the wire (the kinds bindings take and return).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WireValue {
    /// `.`
    Unit,
    /// A boolean.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A real (as its bits, so every value, NaN included, crosses unchanged).
    Real(u64),
    /// A string.
    Str(String),
    /// A list.
    List(Vec<WireValue>),
    /// A record: fields in order.
    Record(Vec<(String, WireValue)>),
}

impl WireValue {
    /// Encodes a value; closures cannot cross (no binding takes or returns one).
    pub fn from_value(v: &Value) -> Result<WireValue, String> {
        Ok(match v {
            Value::Unit => WireValue::Unit,
            Value::Bool(b) => WireValue::Bool(*b),
            Value::Int(i) => WireValue::Int(*i),
            Value::Real(r) => WireValue::Real(r.to_bits()),
            Value::Str(s) => WireValue::Str(s.to_string()),
            Value::List(l) => WireValue::List(l.iter().map(WireValue::from_value).collect::<Result<_, _>>()?),
            Value::Record(r) => WireValue::Record(
                r.fields
                    .iter()
                    .zip(&r.values)
                    .map(|(f, v)| Ok((ccl_runtime::symbols::name(*f).to_string(), WireValue::from_value(v)?)))
                    .collect::<Result<_, String>>()?,
            ),
            Value::Closure(_) => return Err("a function cannot be sent to another process".into()),
        })
    }

    /// The value.
    pub fn to_value(&self) -> Value {
        match self {
            WireValue::Unit => Value::Unit,
            WireValue::Bool(b) => Value::Bool(*b),
            WireValue::Int(i) => Value::Int(*i),
            WireValue::Real(bits) => Value::Real(f64::from_bits(*bits)),
            WireValue::Str(s) => Value::str(s.as_str()),
            WireValue::List(items) => Value::list(items.iter().map(WireValue::to_value).collect()),
            WireValue::Record(fields) => {
                let names: Vec<&str> = fields.iter().map(|(n, _)| n.as_str()).collect();
                Value::record_with(&Record::fields_of(&names), fields.iter().map(|(_, v)| v.to_value()).collect())
            }
        }
    }
}

/// How a tile's program or step ended, as the tile process reports it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// It went on.
    Ok,
    /// The program called `exit()`.
    Exited,
    /// A run-time error (or a program that does not load): the rendered diagnostic; `tile`
    /// when only this tile is at fault (a run-time error while loading), the program otherwise.
    Error {
        /// The diagnostic, rendered against the tile's sources.
        rendered: String,
        /// The first line, for one-line reports.
        message: String,
        /// Only this tile stops (the program itself is fine).
        tile: bool,
    },
}

/// From the world to a tile process.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "msg")]
pub enum ToTile {
    /// The answer to `Hello`: the tile may start; the seed of the run and whether to colour
    /// diagnostics.
    Welcome {
        /// The tile's id (row * columns + column).
        id: u16,
        /// The run's seed.
        seed: u64,
        /// Colour in rendered diagnostics.
        color: bool,
        /// Each tile's call budget per tick.
        step_calls: u64,
        /// This tile's memory budget.
        memory: usize,
        /// Evaluate every guard every step (for measurements).
        no_guard_cache: bool,
    },
    /// The connection is refused (why).
    Refused {
        /// Why.
        why: String,
        /// The tile has a process that answers: a new one may try again (it joins once the
        /// old one is gone). Otherwise the refusal is final (another program, no such tile).
        #[serde(default)]
        taken: bool,
    },
    /// Is this process still there? Answered with `Pong`. The world asks a tile's process
    /// between steps, when a new process claims the tile.
    Ping,
    /// Load the program and start `main` (also after a restart fault).
    Boot {
        /// The tick (what `now()` answers while loading).
        tick: u64,
    },
    /// Perform one step; `touch` lists the signals the world changed since the last.
    Step {
        /// Signals to raise before the step.
        touch: Vec<u8>,
        /// The tick: `now()`, answered by the tile process itself (it cannot change during a
        /// step).
        tick: u64,
        /// Messages waiting in the tile's inbox: `has_msg()` is answered by the tile process
        /// itself, counting its `recv()`s (no frame arrives during a step).
        inbox: usize,
    },
    /// The answer to a binding call.
    Reply {
        /// The value, or the binding's error.
        result: Result<WireValue, String>,
    },
    /// The run is over: exit.
    Bye,
}

/// From a tile process to the world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "msg")]
pub enum ToWorld {
    /// The first message: who this is and what it runs.
    Hello {
        /// The protocol version.
        version: u32,
        /// Row and column of the tile.
        row: i32,
        /// Column.
        col: i32,
        /// A digest of the tile program's sources (every tile must run the same).
        program: String,
    },
    /// A call of a `tile` binding.
    Call {
        /// The binding.
        name: String,
        /// Its arguments.
        args: Vec<WireValue>,
    },
    /// The program loaded (or not).
    Booted {
        /// How loading ended.
        outcome: Outcome,
    },
    /// The step is done.
    Stepped {
        /// How it ended.
        outcome: Outcome,
    },
    /// The answer to `Ping`.
    Pong,
}

/// Writes one message as a line.
pub fn send<T: Serialize>(w: &mut impl Write, msg: &T) -> std::io::Result<()> {
    let mut line = serde_json::to_string(msg).map_err(std::io::Error::other)?;
    line.push('\n');
    w.write_all(line.as_bytes())?;
    w.flush()
}

/// Reads one message; `Ok(None)` at the end of the stream.
pub fn recv<T: for<'de> Deserialize<'de>>(r: &mut impl BufRead) -> std::io::Result<Option<T>> {
    let mut line = Vec::new();
    let n = std::io::Read::take(&mut *r, MAX_LINE as u64 + 1).read_until(b'\n', &mut line)?;
    if n == 0 {
        return Ok(None);
    }
    if line.len() > MAX_LINE {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, "message too long"));
    }
    serde_json::from_slice(&line)
        .map(Some)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, format!("not a protocol message: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_cross_unchanged() {
        let rec = Value::record(&[("src", Value::Int(3)), ("data", Value::list(vec![Value::Int(-1), Value::Int(7)]))]);
        let v = Value::list(vec![Value::Unit, Value::Bool(true), Value::Real(f64::NAN), Value::str("é"), rec]);
        let w = WireValue::from_value(&v).unwrap();
        let text = serde_json::to_string(&w).unwrap();
        let back: WireValue = serde_json::from_str(&text).unwrap();
        assert_eq!(back, w);
        assert_eq!(ccl_runtime::value::show(&back.to_value()), ccl_runtime::value::show(&v));
    }

    #[test]
    fn messages_are_lines_and_garbage_is_an_error() {
        let mut buf = Vec::new();
        send(&mut buf, &ToTile::Step { touch: vec![0, 2], tick: 7, inbox: 1 }).unwrap();
        send(&mut buf, &ToTile::Bye).unwrap();
        let mut r = std::io::BufReader::new(&buf[..]);
        assert_eq!(recv::<ToTile>(&mut r).unwrap(), Some(ToTile::Step { touch: vec![0, 2], tick: 7, inbox: 1 }));
        assert_eq!(recv::<ToTile>(&mut r).unwrap(), Some(ToTile::Bye));
        assert_eq!(recv::<ToTile>(&mut r).unwrap(), None);
        let mut bad = std::io::BufReader::new(&b"{nonsense\n"[..]);
        assert!(recv::<ToTile>(&mut bad).is_err());
    }

    #[test]
    fn a_refusal_without_taken_is_final() {
        let mut r = std::io::BufReader::new(&br#"{"msg":"refused","why":"no"}"#[..]);
        assert_eq!(recv::<ToTile>(&mut r).unwrap(), Some(ToTile::Refused { why: "no".into(), taken: false }));
    }
}
