//! The `bus` native module of `ccl run --bus URI [--node N]`: backbone messages over any bus
//! (declared for CCL by the bundled `stdlib/bus.ccl`).
//!
//! Messages are backbone frames (`docs/bus.md`): priority [`MESSAGE_PRIORITY`], the program's
//! message type, this process's node id as the source, a destination (or broadcast) and up to
//! four 16-bit values. Without `--bus` every session has the runtime's stub module instead,
//! whose functions fail with "no bus attached: run with --bus URI".

use ccl_bus::backbone::{BROADCAST, BackboneNode, MAX_TILE, MAX_VALUES};
use ccl_bus::{BusError, CanBus, open_bus};
use ccl_runtime::natives::{NativeError, NativeModule, args};
use ccl_runtime::value::Value;
use std::cell::RefCell;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// Priority of every frame a program sends (the same as the simulator's tile messages).
pub const MESSAGE_PRIORITY: u8 = ccl_sim::natives::MESSAGE_PRIORITY;

/// Longest wait `bus_wait` accepts, milliseconds.
pub const MAX_WAIT_MS: i64 = 60_000;

/// A node attached to a bus.
pub type BusNode = BackboneNode<Box<dyn CanBus>>;

/// Why the bus of `ccl run --bus` could not be attached.
#[derive(Debug)]
pub enum AttachError {
    /// A node id outside 0..510 (a usage error).
    Node(i64),
    /// The URI is malformed (a usage error).
    Uri(BusError),
    /// The bus could not be opened (no such interface, port in use, ...).
    Open(BusError),
}

impl AttachError {
    /// The exit status: 64 for a bad URI or node id, 74 (EX_IOERR) when opening failed.
    pub fn exit_code(&self) -> i32 {
        match self {
            AttachError::Node(_) | AttachError::Uri(_) => 64,
            AttachError::Open(_) => 74,
        }
    }
}

impl std::fmt::Display for AttachError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AttachError::Node(n) => write!(f, "--node {n} is not a node id 0..{MAX_TILE}"),
            AttachError::Uri(e) | AttachError::Open(e) => write!(f, "{e}"),
        }
    }
}

/// Opens the bus `uri` and attaches node `node` to it.
pub fn attach(uri: &str, node: i64) -> Result<BusNode, AttachError> {
    let id = u16::try_from(node).ok().filter(|n| *n <= MAX_TILE).ok_or(AttachError::Node(node))?;
    ccl_bus::BusUri::parse(uri).map_err(AttachError::Uri)?;
    let bus = open_bus(uri).map_err(AttachError::Open)?;
    BackboneNode::new(bus, id).map_err(AttachError::Open)
}

/// Argument `i` as a message payload: at most four 16-bit integers.
fn payload(a: &[Value], i: usize) -> Result<Vec<i16>, NativeError> {
    let Some(list) = a.get(i).and_then(Value::as_list) else {
        return Err(NativeError::msg(format!("argument {} (the message data) must be a list of integers", i + 1)));
    };
    if list.len() > MAX_VALUES {
        return Err(NativeError::msg(format!(
            "message data has {} values; at most {MAX_VALUES} fit a frame",
            list.len()
        )));
    }
    list.iter()
        .map(|v| {
            let n = v
                .as_int()
                .ok_or_else(|| NativeError::msg(format!("message data must be integers, not a {}", v.kind())))?;
            i16::try_from(n).map_err(|_| NativeError::msg(format!("message value {n} does not fit 16 bits")))
        })
        .collect()
}

fn message_value(m: &ccl_bus::backbone::BackboneMessage) -> Value {
    Value::record(&[
        ("src", Value::Int(i64::from(m.id.source))),
        ("type", Value::Int(i64::from(m.id.msg_type))),
        ("data", Value::list(m.values.iter().map(|v| Value::Int(i64::from(*v))).collect())),
    ])
}

fn bus_failed(e: BusError) -> NativeError {
    NativeError::msg(format!("bus error: {e}"))
}

/// Builds the `bus` module over an attached node.
pub fn module(node: BusNode) -> NativeModule {
    let node = Rc::new(RefCell::new(node));
    let mut m = NativeModule::new();
    let n = node.clone();
    m.add("send", 3, move |a| {
        let dst = args::int(a, 0)?;
        let dst = if dst == -1 {
            BROADCAST
        } else {
            u16::try_from(dst)
                .ok()
                .filter(|d| *d <= MAX_TILE)
                .ok_or_else(|| NativeError::msg(format!("destination {dst} is not a node id 0..{MAX_TILE} or -1")))?
        };
        let ty = args::int(a, 1)?;
        let ty = u8::try_from(ty).map_err(|_| NativeError::msg(format!("message type {ty} is not 0..255")))?;
        let data = payload(a, 2)?;
        Ok(Value::Bool(n.borrow_mut().send(dst, ty, MESSAGE_PRIORITY, &data).is_ok()))
    });
    let n = node.clone();
    m.add("has_msg", 0, move |_| n.borrow_mut().has_msg().map(Value::Bool).map_err(bus_failed));
    let n = node.clone();
    m.add("recv", 0, move |_| match n.borrow_mut().recv().map_err(bus_failed)? {
        Some(msg) => Ok(message_value(&msg)),
        None => Err(NativeError::msg("no message is waiting (check has_msg() first)")),
    });
    let n = node.clone();
    m.add("bus_node", 0, move |_| Ok(Value::Int(i64::from(n.borrow().tile()))));
    m.add("bus_wait", 1, move |a| {
        let ms = args::int(a, 0)?;
        if !(0..=MAX_WAIT_MS).contains(&ms) {
            return Err(NativeError::msg(format!("wait of {ms} ms is not 0..{MAX_WAIT_MS}")));
        }
        let until = Instant::now() + Duration::from_millis(ms.unsigned_abs());
        loop {
            if node.borrow_mut().has_msg().map_err(bus_failed)? {
                return Ok(Value::Bool(true));
            }
            let now = Instant::now();
            if now >= until {
                return Ok(Value::Bool(false));
            }
            std::thread::sleep((until - now).min(Duration::from_millis(1)));
        }
    });
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use ccl_runtime::natives::testbed_stub::BUS_SIGNATURES;

    fn shown(r: Result<Value, NativeError>) -> String {
        match r {
            Ok(v) => ccl_runtime::value::show(&v),
            Err(e) => format!("{e:?}"),
        }
    }

    fn attach_error(uri: &str, node: i64) -> AttachError {
        match attach(uri, node) {
            Ok(_) => panic!("{uri} attached"),
            Err(e) => e,
        }
    }

    #[test]
    fn module_matches_the_runtime_stub_table() {
        let m = module(attach("sim://bus-natives-table", 1).unwrap());
        let mut real: Vec<_> = m.functions.iter().map(|(k, d)| (k.clone(), d.min_args, d.max_args)).collect();
        real.sort();
        let mut table: Vec<_> = BUS_SIGNATURES.iter().map(|(k, n)| (k.to_string(), *n, Some(*n))).collect();
        table.sort();
        assert_eq!(real, table);
    }

    #[test]
    fn bad_arguments_are_errors_and_sim_buses_carry_messages() {
        let net = ccl_bus::SimNetwork::global();
        let bus = net.bus("bus-natives-msgs").unwrap();
        let a = module(attach("sim://bus-natives-msgs", 1).unwrap());
        let b = module(attach("sim://bus-natives-msgs", 2).unwrap());
        let call = |m: &NativeModule, f: &str, args: &[Value]| (m.functions[f].func)(args);
        let ints = |xs: &[i64]| Value::list(xs.iter().map(|x| Value::Int(*x)).collect());
        assert_eq!(shown(call(&a, "bus_node", &[])), "1");
        assert_eq!(shown(call(&a, "send", &[Value::Int(2), Value::Int(7), ints(&[1, -2, 3, 4])])), "true");
        bus.run_until_idle();
        assert_eq!(shown(call(&b, "has_msg", &[])), "true");
        assert_eq!(shown(call(&b, "recv", &[])), "[ src := 1, type := 7, data := { 1, -2, 3, 4 } ]");
        assert!(call(&b, "recv", &[]).is_err());
        assert_eq!(shown(call(&b, "bus_wait", &[Value::Int(0)])), "false");
        for bad in [
            vec![Value::Int(2), Value::Int(256), ints(&[])],
            vec![Value::Int(-2), Value::Int(1), ints(&[])],
            vec![Value::Int(511), Value::Int(1), ints(&[])],
            vec![Value::Int(2), Value::Int(1), ints(&[1, 2, 3, 4, 5])],
            vec![Value::Int(2), Value::Int(1), ints(&[40_000])],
            vec![Value::Int(2), Value::Int(1), Value::Int(3)],
        ] {
            assert!(matches!(call(&a, "send", &bad), Err(NativeError::Failed(_))), "{bad:?}");
        }
        assert!(call(&a, "bus_wait", &[Value::Int(-1)]).is_err());
    }

    #[test]
    fn attach_errors_say_what_is_wrong() {
        let e = attach_error("nosuch://x", 0);
        assert_eq!(e.exit_code(), 64);
        assert!(e.to_string().contains("nosuch://x"), "{e}");
        assert_eq!(attach_error("sim://x", 511).exit_code(), 64);
        let e = attach_error("socketcan://nosuchcan0", 0);
        assert_eq!(e.exit_code(), 74);
        assert!(e.to_string().contains("nosuchcan0"), "{e}");
    }
}
