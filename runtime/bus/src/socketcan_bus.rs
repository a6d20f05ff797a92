//! Linux SocketCAN backend (real or virtual CAN interfaces) through the `socketcan` crate.

use std::io;
use std::time::Duration;

use socketcan::{CanErrorFrame, CanSocket, EmbeddedFrame, ExtendedId, Frame, Id, Socket, SocketOptions, StandardId};

use crate::bus::{BusStats, CanBus, ReceivedFrame, WallStats, wall_clock_us};
use crate::error::{BusError, Result, io_reason};
use crate::filter::CanFilter;
use crate::frame::{CanFrame, CanId, FrameKind};

/// Longest interface name Linux accepts (IFNAMSIZ minus the terminating NUL).
const MAX_IFACE_LEN: usize = 15;

/// The error classes the socket asks the kernel to report as error frames: all of them
/// (`CAN_ERR_MASK`: lost arbitration, controller problems such as error-passive and bus-off,
/// protocol violations, transceiver faults, missing acknowledgements, restarts). Without an
/// error filter the kernel reports none, and a real bus's errors go unseen.
pub const ERROR_FILTER_MASK: u32 = socketcan::id::ERR_MASK_ALL;

/// A raw CAN socket bound to one interface.
#[derive(Debug)]
pub struct SocketCanBus {
    socket: CanSocket,
    iface: String,
    stats: WallStats,
}

impl SocketCanBus {
    /// Opens `iface` (e.g. `can0`, `vcan0`); a missing interface is a
    /// [`BusError::NoSuchInterface`].
    pub fn open(iface: &str) -> Result<Self> {
        let fail = |op, reason: String| BusError::SocketCan { iface: iface.to_string(), op, reason };
        if iface.is_empty()
            || iface.len() > MAX_IFACE_LEN
            || iface.contains(|c: char| c == '/' || c.is_whitespace() || c == '\0')
        {
            return Err(fail("open", "not a valid interface name (1-15 characters, no '/' or spaces)".to_string()));
        }
        // The name lookup fails only when the interface is absent; doing it first gives that
        // case its own clear error even on kernels without CAN support.
        let addr = socketcan::CanAddr::from_iface(iface)
            .map_err(|_| BusError::NoSuchInterface { iface: iface.to_string() })?;
        let socket = CanSocket::open_addr(&addr).map_err(|e| fail("open", io_reason(&e)))?;
        socket.set_error_filter(ERROR_FILTER_MASK).map_err(|e| fail("set the error filter", io_reason(&e)))?;
        Ok(SocketCanBus { socket, iface: iface.to_string(), stats: WallStats::new() })
    }

    fn err(&mut self, op: &'static str, e: &io::Error) -> BusError {
        self.stats.stats.errors += 1;
        BusError::SocketCan { iface: self.iface.clone(), op, reason: io_reason(e) }
    }
}

/// Converts to the `socketcan` crate's frame type.
pub fn to_socketcan(frame: &CanFrame) -> Option<socketcan::CanFrame> {
    let id: Id = match frame.id() {
        CanId::Standard(id) => StandardId::new(id)?.into(),
        CanId::Extended(id) => ExtendedId::new(id)?.into(),
    };
    match frame.kind() {
        FrameKind::Data => socketcan::CanFrame::new(id, frame.data()),
        FrameKind::Remote => socketcan::CanFrame::new_remote(id, frame.len()),
        FrameKind::Error => {
            CanErrorFrame::new_error(frame.id().raw(), frame.data()).ok().map(socketcan::CanFrame::from)
        }
    }
}

/// Converts from the `socketcan` crate's frame type (via its `canid_t`).
pub fn from_socketcan(frame: &socketcan::CanFrame) -> Option<CanFrame> {
    CanFrame::from_canid(frame.id_word(), frame.dlc(), frame.data()).ok()
}

/// A frame read from the socket, counted (error frames apart) and stamped with the wall clock;
/// one that does not convert is counted as malformed and dropped.
fn accept(stats: &mut WallStats, sc: &socketcan::CanFrame) -> Option<ReceivedFrame> {
    let Some(frame) = from_socketcan(sc) else {
        stats.stats.malformed += 1;
        return None;
    };
    stats.received(&frame);
    Some(ReceivedFrame { timestamp_us: wall_clock_us(), frame })
}

impl CanBus for SocketCanBus {
    fn send(&mut self, frame: &CanFrame) -> Result<()> {
        let Some(sc) = to_socketcan(frame) else {
            self.stats.stats.errors += 1;
            return Err(BusError::SocketCan {
                iface: self.iface.clone(),
                op: "send",
                reason: format!("frame {frame} is not representable"),
            });
        };
        match self.socket.write_frame(&sc) {
            Ok(()) => {
                self.stats.sent(frame);
                Ok(())
            }
            Err(e) => Err(self.err("send", &e)),
        }
    }

    fn recv(&mut self, timeout: Option<Duration>) -> Result<Option<ReceivedFrame>> {
        let got = match timeout {
            Some(d) => self.socket.read_frame_timeout(d),
            None => self.socket.read_frame(),
        };
        let sc = match got {
            Ok(f) => f,
            Err(e) if matches!(e.kind(), io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock) => {
                return Ok(None);
            }
            Err(e) => return Err(self.err("receive", &e)),
        };
        Ok(accept(&mut self.stats, &sc))
    }

    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<()> {
        let set = if filters.is_empty() {
            self.socket.set_filter_accept_all()
        } else {
            let list: Vec<socketcan::CanFilter> = filters
                .iter()
                .map(|f| {
                    let (id, mask) = f.to_socketcan();
                    socketcan::CanFilter::new(id, mask)
                })
                .collect();
            self.socket.set_filters(&list)
        };
        set.map_err(|e| self.err("set filters", &e))
    }

    fn stats(&self) -> BusStats {
        self.stats.snapshot()
    }

    fn name(&self) -> &str {
        &self.iface
    }

    fn now_us(&self) -> u64 {
        wall_clock_us()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_interface_is_named() {
        let e = SocketCanBus::open("nosuchcan0").unwrap_err();
        assert_eq!(e.to_string(), "socketcan interface 'nosuchcan0' does not exist");
    }

    #[test]
    fn invalid_names_are_refused_before_any_syscall() {
        let e = SocketCanBus::open("a/b").unwrap_err();
        assert!(e.to_string().starts_with("socketcan interface 'a/b': cannot open"));
        assert!(SocketCanBus::open(&"x".repeat(16)).is_err());
    }

    #[test]
    fn the_error_filter_asks_for_every_error_class() {
        // CAN_ERR_MASK of linux/can.h: every class bit of an error frame's identifier.
        assert_eq!(ERROR_FILTER_MASK, 0x1FFF_FFFF);
        for class in [0x1, 0x2, 0x4, 0x8, 0x10, 0x20, 0x40, 0x80, 0x100, 0x200] {
            assert_eq!(ERROR_FILTER_MASK & class, class);
        }
    }

    #[test]
    fn error_frames_read_from_the_socket_are_counted() {
        let mut stats = WallStats::new();
        // A bus-off report (CAN_ERR_BUSOFF) and a controller problem (CAN_ERR_CRTL, RX
        // error-passive in data[1]) as the kernel delivers them, and one data frame.
        let busoff = CanErrorFrame::new_error(0x40, &[0; 8]).unwrap();
        let passive = CanErrorFrame::new_error(0x4, &[0, 0x10, 0, 0, 0, 0, 0, 0]).unwrap();
        let data = socketcan::CanFrame::new(StandardId::new(0x215).unwrap(), &[1, 2]).unwrap();
        for sc in [socketcan::CanFrame::from(busoff), socketcan::CanFrame::from(passive), data] {
            assert!(accept(&mut stats, &sc).is_some());
        }
        let s = stats.snapshot();
        assert_eq!((s.rx_frames, s.error_frames, s.errors, s.malformed), (3, 2, 0, 0));
        let got = accept(&mut stats, &socketcan::CanFrame::from(busoff)).unwrap();
        assert!(got.frame.is_error());
        assert_eq!(got.frame.canid(), crate::frame::CAN_ERR_FLAG | 0x40);
    }

    #[test]
    fn frames_convert_both_ways() {
        let frames = [
            CanFrame::new(CanId::Standard(0x123), &[1, 2, 3]).unwrap(),
            CanFrame::new(CanId::Extended(0x1ABCDE), &[]).unwrap(),
            CanFrame::remote(CanId::Standard(0x7FF), 4).unwrap(),
            CanFrame::remote(CanId::Extended(0x10), 8).unwrap(),
            CanFrame::error(0x4, &[0, 8, 0, 0, 0, 0, 0, 0]).unwrap(),
        ];
        for f in frames {
            let sc = to_socketcan(&f).unwrap();
            assert_eq!(sc.id_word(), f.canid(), "{f}");
            assert_eq!(from_socketcan(&sc), Some(f), "{f}");
        }
    }
}
