//! Bus URIs and opening the backend they name.
//!
//! | URI | backend |
//! |---|---|
//! | `sim://NAME` | in-process simulated bus `NAME` |
//! | `socketcan://IFACE` | Linux SocketCAN interface |
//! | `cannelloni://HOST:PORT[?bind=HOST:PORT]` | cannelloni over UDP to HOST:PORT; bind defaults to any address, port chosen by the OS |
//! | `cannelloni://?bind=HOST:PORT` | cannelloni over UDP, remote learned from the first datagram |
//! | `cannelloni+tcp://HOST:PORT` | cannelloni over TCP, connecting to HOST:PORT |
//! | `cannelloni+tcp://HOST:PORT?listen` | cannelloni over TCP, listening on HOST:PORT for one peer at a time |

use std::fmt;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, ToSocketAddrs};
use std::str::FromStr;

use crate::bus::CanBus;
use crate::cannelloni::{CANNELLONI_IFACE, CannelloniTcp, CannelloniUdp};
use crate::error::{BusError, Result, io_reason};
use crate::sim::{SimNetwork, validate_bus_name};
use crate::socketcan_bus::SocketCanBus;

/// A parsed bus URI.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BusUri {
    /// `sim://NAME`.
    Sim {
        /// Bus name.
        name: String,
    },
    /// `socketcan://IFACE`.
    SocketCan {
        /// Interface name.
        iface: String,
    },
    /// `cannelloni://[HOST:PORT][?bind=HOST:PORT]`.
    CannelloniUdp {
        /// Where to send (`HOST:PORT`), or learned from the first datagram.
        remote: Option<String>,
        /// Local address to bind (`HOST:PORT`).
        bind: Option<String>,
    },
    /// `cannelloni+tcp://HOST:PORT[?listen]`.
    CannelloniTcp {
        /// Peer to connect to, or local address to listen on.
        addr: String,
        /// Listen instead of connecting.
        listen: bool,
    },
}

impl BusUri {
    /// Parses a URI; errors name the URI and what is wrong with it.
    pub fn parse(uri: &str) -> Result<BusUri> {
        let bad = |reason: String| BusError::BadUri { uri: uri.to_string(), reason };
        let Some((scheme, rest)) = uri.split_once("://") else {
            return Err(bad("expected SCHEME://..., e.g. sim://backbone or socketcan://can0".into()));
        };
        let (target, query) = match rest.split_once('?') {
            Some((t, q)) => (t, Some(q)),
            None => (rest, None),
        };
        let params = parse_query(query).map_err(bad)?;
        let reject_params = |allowed: &[&str]| -> Result<()> {
            match params.iter().find(|(k, _)| !allowed.contains(&k.as_str())) {
                Some((k, _)) => Err(bad(format!("unknown parameter '{k}' for {scheme}://"))),
                None => Ok(()),
            }
        };
        match scheme {
            "sim" => {
                reject_params(&[])?;
                validate_bus_name(target).map_err(bad)?;
                Ok(BusUri::Sim { name: target.to_string() })
            }
            "socketcan" => {
                reject_params(&[])?;
                if target.is_empty() {
                    return Err(bad("missing interface name, e.g. socketcan://can0".into()));
                }
                Ok(BusUri::SocketCan { iface: target.to_string() })
            }
            "cannelloni" => {
                reject_params(&["bind"])?;
                let bind = match params.iter().find(|(k, _)| k == "bind") {
                    Some((_, Some(v))) => Some(check_host_port(v).map_err(bad)?),
                    Some((_, None)) => {
                        return Err(bad("bind needs a value: bind=HOST:PORT".into()));
                    }
                    None => None,
                };
                let remote = if target.is_empty() {
                    if bind.is_none() {
                        return Err(bad("give the remote HOST:PORT, or ?bind=HOST:PORT to learn it".into()));
                    }
                    None
                } else {
                    Some(check_host_port(target).map_err(bad)?)
                };
                Ok(BusUri::CannelloniUdp { remote, bind })
            }
            "cannelloni+tcp" => {
                reject_params(&["listen"])?;
                let listen = match params.iter().find(|(k, _)| k == "listen") {
                    None => false,
                    Some((_, None)) => true,
                    Some((_, Some(v))) if v == "1" || v == "true" => true,
                    Some((_, Some(v))) if v == "0" || v == "false" => false,
                    Some((_, Some(v))) => {
                        return Err(bad(format!("listen={v}: expected listen, listen=1 or listen=0")));
                    }
                };
                Ok(BusUri::CannelloniTcp { addr: check_host_port(target).map_err(bad)?, listen })
            }
            other => {
                Err(bad(format!("unknown scheme '{other}' (expected sim, socketcan, cannelloni or cannelloni+tcp)")))
            }
        }
    }

    /// The interface name used in candump logs for this bus.
    pub fn iface_name(&self) -> &str {
        match self {
            BusUri::Sim { name } => name,
            BusUri::SocketCan { iface } => iface,
            BusUri::CannelloniUdp { .. } | BusUri::CannelloniTcp { .. } => CANNELLONI_IFACE,
        }
    }
}

impl FromStr for BusUri {
    type Err = BusError;
    fn from_str(s: &str) -> Result<Self> {
        BusUri::parse(s)
    }
}

impl fmt::Display for BusUri {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BusUri::Sim { name } => write!(f, "sim://{name}"),
            BusUri::SocketCan { iface } => write!(f, "socketcan://{iface}"),
            BusUri::CannelloniUdp { remote, bind } => {
                write!(f, "cannelloni://{}", remote.as_deref().unwrap_or(""))?;
                match bind {
                    Some(b) => write!(f, "?bind={b}"),
                    None => Ok(()),
                }
            }
            BusUri::CannelloniTcp { addr, listen } => {
                write!(f, "cannelloni+tcp://{addr}{}", if *listen { "?listen" } else { "" })
            }
        }
    }
}

fn parse_query(query: Option<&str>) -> std::result::Result<Vec<(String, Option<String>)>, String> {
    let Some(q) = query else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for part in q.split('&') {
        if part.is_empty() {
            return Err("empty parameter in query".to_string());
        }
        let (k, v) = match part.split_once('=') {
            Some((k, v)) => (k, Some(v.to_string())),
            None => (part, None),
        };
        if out.iter().any(|(seen, _)| seen == k) {
            return Err(format!("parameter '{k}' given twice"));
        }
        out.push((k.to_string(), v));
    }
    Ok(out)
}

/// Checks `HOST:PORT` (IPv6 hosts in brackets) and returns it unchanged.
fn check_host_port(s: &str) -> std::result::Result<String, String> {
    let Some((host, port)) = s.rsplit_once(':') else {
        return Err(format!("'{s}' is not HOST:PORT"));
    };
    if host.is_empty() {
        return Err(format!("'{s}' has no host"));
    }
    if host.contains(':') && !(host.starts_with('[') && host.ends_with(']')) {
        return Err(format!("IPv6 host in '{s}' must be in brackets, e.g. [::1]:20000"));
    }
    if host.contains(['/', '?', '#', ' ']) {
        return Err(format!("'{host}' is not a host name"));
    }
    port.parse::<u16>().map_err(|_| format!("port '{port}' is not a number 0-65535"))?;
    Ok(s.to_string())
}

fn resolve(scheme: &'static str, host_port: &str) -> Result<SocketAddr> {
    let fail = |reason: String| BusError::Resolve { scheme, host: host_port.to_string(), reason };
    host_port
        .to_socket_addrs()
        .map_err(|e| fail(io_reason(&e)))?
        .next()
        .ok_or_else(|| fail("no address found".to_string()))
}

/// Opens the bus a URI names; `sim://` buses come from the process-wide [`SimNetwork::global`].
pub fn open_bus(uri: &str) -> Result<Box<dyn CanBus>> {
    open_bus_in(uri, SimNetwork::global())
}

/// Opens the bus a URI names, resolving `sim://NAME` in `network` (a simulator's own world).
pub fn open_bus_in(uri: &str, network: &SimNetwork) -> Result<Box<dyn CanBus>> {
    Ok(match BusUri::parse(uri)? {
        BusUri::Sim { name } => Box::new(network.bus(&name)?.endpoint()),
        BusUri::SocketCan { iface } => Box::new(SocketCanBus::open(&iface)?),
        BusUri::CannelloniUdp { remote, bind } => {
            let remote = remote.map(|r| resolve("cannelloni", &r)).transpose()?;
            let bind = match bind {
                Some(b) => resolve("cannelloni", &b)?,
                None => {
                    let any = match remote {
                        Some(SocketAddr::V6(_)) => IpAddr::V6(Ipv6Addr::UNSPECIFIED),
                        _ => IpAddr::V4(Ipv4Addr::UNSPECIFIED),
                    };
                    SocketAddr::new(any, 0)
                }
            };
            Box::new(CannelloniUdp::open(remote, bind)?)
        }
        BusUri::CannelloniTcp { addr, listen } => {
            let addr = resolve("cannelloni+tcp", &addr)?;
            if listen { Box::new(CannelloniTcp::listen(addr)?) } else { Box::new(CannelloniTcp::connect(addr)?) }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_form() {
        assert_eq!(BusUri::parse("sim://backbone").unwrap(), BusUri::Sim { name: "backbone".into() });
        assert_eq!(BusUri::parse("socketcan://vcan0").unwrap().iface_name(), "vcan0");
        assert_eq!(
            BusUri::parse("cannelloni://127.0.0.1:20000?bind=127.0.0.1:20001").unwrap(),
            BusUri::CannelloniUdp { remote: Some("127.0.0.1:20000".into()), bind: Some("127.0.0.1:20001".into()) }
        );
        assert_eq!(
            BusUri::parse("cannelloni://?bind=[::1]:0").unwrap(),
            BusUri::CannelloniUdp { remote: None, bind: Some("[::1]:0".into()) }
        );
        assert_eq!(
            BusUri::parse("cannelloni+tcp://localhost:9000?listen").unwrap(),
            BusUri::CannelloniTcp { addr: "localhost:9000".into(), listen: true }
        );
        for s in [
            "sim://a",
            "socketcan://can0",
            "cannelloni://h:1?bind=h:2",
            "cannelloni+tcp://h:1?listen",
            "cannelloni+tcp://h:1",
        ] {
            assert_eq!(BusUri::parse(s).unwrap().to_string(), s);
        }
    }

    #[test]
    fn bad_uris_give_one_line_errors_naming_the_uri() {
        for (uri, needle) in [
            ("can0", "expected SCHEME://"),
            ("foo://x", "unknown scheme 'foo'"),
            ("sim://", "bus name is empty"),
            ("sim://a b", "contains ' '"),
            ("sim://a?x=1", "unknown parameter 'x'"),
            ("socketcan://", "missing interface"),
            ("cannelloni://127.0.0.1", "not HOST:PORT"),
            ("cannelloni://127.0.0.1:99999", "port '99999'"),
            ("cannelloni://", "give the remote"),
            ("cannelloni://h:1?bind", "bind needs a value"),
            ("cannelloni://h:1?bind=a:1&bind=a:2", "given twice"),
            ("cannelloni://::1:5", "brackets"),
            ("cannelloni+tcp://h:1?listen=maybe", "listen=maybe"),
            ("cannelloni+tcp://:1", "no host"),
        ] {
            let e = BusUri::parse(uri).unwrap_err().to_string();
            assert!(e.starts_with(&format!("bad bus URI '{uri}': ")), "{e}");
            assert!(e.contains(needle), "{uri}: {e}");
            assert!(!e.contains('\n'));
        }
    }

    #[test]
    fn opening_reports_the_failing_thing() {
        let e = open_bus("socketcan://nosuchcan0").err().unwrap();
        assert_eq!(e.to_string(), "socketcan interface 'nosuchcan0' does not exist");
    }

    #[test]
    fn bind_in_use_is_reported_with_the_address() {
        let taken = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = taken.local_addr().unwrap();
        let e = open_bus(&format!("cannelloni://127.0.0.1:9?bind={addr}")).err().unwrap();
        assert_eq!(e.to_string(), format!("cannelloni: cannot bind {addr}: address in use"));
    }
}
