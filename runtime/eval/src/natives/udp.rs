//! The `udp` native module: non-blocking datagrams between processes. Values travel in the
//! `tostring` text form and are parsed back on arrival.

use super::{NativeError, NativeModule, args};
use crate::value::{Value, to_compact_string};
use crate::value_text::parse_value;
use std::cell::RefCell;
use std::collections::VecDeque;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, ToSocketAddrs, UdpSocket};
use std::rc::Rc;
use std::time::{SystemTime, UNIX_EPOCH};

struct Server {
    socket: UdpSocket,
    queue: VecDeque<(i64, String, Value)>,
}

struct Client {
    socket: UdpSocket,
    to: SocketAddr,
}

#[derive(Default)]
struct State {
    servers: Vec<Server>,
    clients: Vec<Client>,
}

fn now_ms() -> i64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_millis() as i64)
}

impl Server {
    /// Moves every waiting datagram into the queue.
    fn poll(&mut self) -> Result<(), NativeError> {
        let mut buf = [0u8; 65536];
        loop {
            match self.socket.recv_from(&mut buf) {
                Ok((n, from)) => {
                    let text = String::from_utf8_lossy(&buf[..n]);
                    // A datagram that is not a CCL value is kept as a string.
                    let v = parse_value(&text).unwrap_or_else(|_| Value::str(text.as_ref()));
                    self.queue.push_back((now_ms(), from.to_string(), v));
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(()),
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => continue,
                Err(e) => return Err(NativeError::msg(format!("receive failed: {e}"))),
            }
        }
    }
}

/// The address `udp_new_server` binds: the loopback interface, unless the environment variable
/// `CCL_UDP_BIND` names another (e.g. `0.0.0.0` for every interface).
pub fn server_address() -> IpAddr {
    std::env::var("CCL_UDP_BIND").ok().and_then(|s| s.trim().parse().ok()).unwrap_or(IpAddr::V4(Ipv4Addr::LOCALHOST))
}

/// Builds the `udp` module.
pub fn module() -> NativeModule {
    let state = Rc::new(RefCell::new(State::default()));
    let mut m = NativeModule::new();
    let st = state.clone();
    m.add("udp_new_server", 1, move |a| {
        let port = args::int(a, 0)?;
        let port = u16::try_from(port).map_err(|_| NativeError::msg(format!("port {port} is out of range")))?;
        let socket = UdpSocket::bind((server_address(), port))
            .map_err(|e| NativeError::msg(format!("cannot listen on UDP port {port}: {e}")))?;
        socket.set_nonblocking(true).map_err(|e| NativeError::msg(e.to_string()))?;
        let mut s = st.borrow_mut();
        s.servers.push(Server { socket, queue: VecDeque::new() });
        Ok(Value::Int(s.servers.len() as i64 - 1))
    });
    let st = state.clone();
    m.add("udp_is_ready", 1, move |a| {
        let sid = args::int(a, 0)?;
        let mut s = st.borrow_mut();
        let server = s.servers.get_mut(sid as usize).ok_or_else(|| NativeError::msg(format!("no UDP server {sid}")))?;
        server.poll()?;
        Ok(Value::Bool(!server.queue.is_empty()))
    });
    let st = state.clone();
    m.add("udp_get_data", 1, move |a| {
        let sid = args::int(a, 0)?;
        let mut s = st.borrow_mut();
        let server = s.servers.get_mut(sid as usize).ok_or_else(|| NativeError::msg(format!("no UDP server {sid}")))?;
        server.poll()?;
        let (ts, from, data) = server
            .queue
            .pop_front()
            .ok_or_else(|| NativeError::msg("no datagram is waiting (check udp_is_ready first)"))?;
        Ok(Value::record(&[("timestamp", Value::Int(ts)), ("from", Value::str(from)), ("data", data)]))
    });
    let st = state.clone();
    m.add("udp_new_client", 2, move |a| {
        let host = args::string(a, 0)?;
        let port = args::int(a, 1)?;
        let port = u16::try_from(port).map_err(|_| NativeError::msg(format!("port {port} is out of range")))?;
        let to = (host, port)
            .to_socket_addrs()
            .map_err(|e| NativeError::msg(format!("cannot resolve {host}:{port}: {e}")))?
            .next()
            .ok_or_else(|| NativeError::msg(format!("no address for {host}")))?;
        let bind = if to.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" };
        let socket = UdpSocket::bind(bind).map_err(|e| NativeError::msg(format!("cannot open a UDP socket: {e}")))?;
        let mut s = st.borrow_mut();
        s.clients.push(Client { socket, to });
        Ok(Value::Int(s.clients.len() as i64 - 1))
    });
    m.add("udp_send_data", 2, move |a| {
        let cid = args::int(a, 0)?;
        let s = state.borrow();
        let c = s.clients.get(cid as usize).ok_or_else(|| NativeError::msg(format!("no UDP client {cid}")))?;
        let text = match &a[1] {
            // Strings travel quoted so that they read back as strings.
            Value::Str(_) => crate::value::show_compact(&a[1]),
            v => to_compact_string(v),
        };
        c.socket
            .send_to(text.as_bytes(), c.to)
            .map_err(|e| NativeError::msg(format!("send to {} failed: {e}", c.to)))?;
        Ok(Value::Unit)
    });
    m
}
