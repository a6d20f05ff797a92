//! CKBot frames on the arm bus: `id = (function << 8) | node_id`, standard identifiers.
//!
//! | function | id | payload |
//! |---|---|---|
//! | set position | `0x100 \| nid` | int16 LE, hundredths of a degree, -9000..9000; 9001 = slack |
//! | position report | `0x200 \| nid` | int16 LE, hundredths of a degree |
//! | heartbeat | `0x700 \| nid` | module type string bytes |

use super::CkbotError;
use super::nodes::{MAX_CENTIDEGREES, SLACK_VALUE};
use crate::frame::{CanFrame, CanId, FrameKind};

/// Function code of a set-position command.
pub const FN_SET_POSITION: u8 = 0x1;
/// Function code of a position report.
pub const FN_POSITION_REPORT: u8 = 0x2;
/// Function code of a heartbeat.
pub const FN_HEARTBEAT: u8 = 0x7;
/// Longest module type string (one frame's payload).
pub const MAX_TYPE_LEN: usize = 8;

/// The standard identifier `(function << 8) | node`; the function is masked to 3 bits.
pub fn can_id(function: u8, node: u8) -> CanId {
    CanId::Standard((u16::from(function & 0x7) << 8) | u16::from(node))
}

/// What a set-position frame asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SetPoint {
    /// Move to this angle, hundredths of a degree (-9000..=9000).
    Position(i16),
    /// Stop holding position.
    Slack,
}

impl SetPoint {
    /// A position in hundredths of a degree, checked against the servo range.
    pub fn centidegrees(value: i16) -> Result<SetPoint, CkbotError> {
        if !(-MAX_CENTIDEGREES..=MAX_CENTIDEGREES).contains(&value) {
            return Err(CkbotError::PositionRange(f64::from(value) / 100.0));
        }
        Ok(SetPoint::Position(value))
    }

    /// A position in degrees (rounded to hundredths), checked against +-90.
    pub fn degrees(deg: f64) -> Result<SetPoint, CkbotError> {
        let c = (deg * 100.0).round();
        if !c.is_finite() || c.abs() > f64::from(MAX_CENTIDEGREES) {
            return Err(CkbotError::PositionRange(deg));
        }
        // Range-checked above.
        Ok(SetPoint::Position(c as i16))
    }

    /// The value on the wire.
    pub fn raw(self) -> i16 {
        match self {
            SetPoint::Position(v) => v,
            SetPoint::Slack => SLACK_VALUE,
        }
    }

    /// Parses the value on the wire.
    pub fn from_raw(v: i16) -> Result<SetPoint, CkbotError> {
        if v == SLACK_VALUE { Ok(SetPoint::Slack) } else { SetPoint::centidegrees(v) }
    }
}

/// The function code and node of a CKBot frame (`None` for extended ids, remote and error
/// frames).
fn function_and_node(frame: &CanFrame) -> Option<(u8, u8)> {
    let CanId::Standard(id) = frame.id() else {
        return None;
    };
    if frame.kind() != FrameKind::Data {
        return None;
    }
    // Both parts are masked to 8 bits.
    Some((((id >> 8) & 0x7) as u8, (id & 0xFF) as u8))
}

/// The node of a heartbeat frame, whose payload is the module type's bytes: what
/// [`CkbotMessage::from_frame`] would decode as a [`CkbotMessage::Heartbeat`], without making
/// the type string (a driver that already holds it compares the bytes).
pub fn heartbeat_node(frame: &CanFrame) -> Option<u8> {
    function_and_node(frame).and_then(|(function, node)| (function == FN_HEARTBEAT).then_some(node))
}

/// A decoded CKBot frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CkbotMessage {
    /// Host to module: go to a set-point.
    SetPosition {
        /// Module.
        node: u8,
        /// Target.
        set_point: SetPoint,
    },
    /// Module to host: current angle.
    PositionReport {
        /// Module.
        node: u8,
        /// Hundredths of a degree.
        centidegrees: i16,
    },
    /// Module to host, about once a second.
    Heartbeat {
        /// Module.
        node: u8,
        /// Module type string.
        module_type: String,
    },
}

impl CkbotMessage {
    /// The frame carrying this message.
    pub fn to_frame(&self) -> Result<CanFrame, CkbotError> {
        let frame = match self {
            CkbotMessage::SetPosition { node, set_point } => {
                CanFrame::new(can_id(FN_SET_POSITION, *node), &set_point.raw().to_le_bytes())
            }
            CkbotMessage::PositionReport { node, centidegrees } => {
                CanFrame::new(can_id(FN_POSITION_REPORT, *node), &centidegrees.to_le_bytes())
            }
            CkbotMessage::Heartbeat { node, module_type } => {
                if module_type.len() > MAX_TYPE_LEN {
                    return Err(CkbotError::ModuleType(module_type.clone()));
                }
                CanFrame::new(can_id(FN_HEARTBEAT, *node), module_type.as_bytes())
            }
        };
        frame.map_err(|e| CkbotError::BadFrame(e.to_string()))
    }

    /// Decodes a frame: `Ok(None)` for frames that are not CKBot traffic (other function codes,
    /// extended ids, remote or error frames); an error for CKBot ids with a bad payload.
    pub fn from_frame(frame: &CanFrame) -> Result<Option<CkbotMessage>, CkbotError> {
        let Some((function, node)) = function_and_node(frame) else {
            return Ok(None);
        };
        let int16 = || -> Result<i16, CkbotError> {
            match frame.data() {
                [lo, hi] => Ok(i16::from_le_bytes([*lo, *hi])),
                _ => Err(CkbotError::BadFrame(format!("{frame}: expected a 2-byte int16 payload"))),
            }
        };
        Ok(Some(match function {
            FN_SET_POSITION => CkbotMessage::SetPosition { node, set_point: SetPoint::from_raw(int16()?)? },
            FN_POSITION_REPORT => CkbotMessage::PositionReport { node, centidegrees: int16()? },
            FN_HEARTBEAT => {
                CkbotMessage::Heartbeat { node, module_type: String::from_utf8_lossy(frame.data()).into_owned() }
            }
            _ => return Ok(None),
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_and_payloads_follow_the_spec() {
        let f = CkbotMessage::SetPosition { node: 0x12, set_point: SetPoint::centidegrees(-4500).unwrap() }
            .to_frame()
            .unwrap();
        assert_eq!(f.id(), CanId::Standard(0x112));
        assert_eq!(f.data(), &(-4500i16).to_le_bytes());
        let slack = CkbotMessage::SetPosition { node: 0x12, set_point: SetPoint::Slack }.to_frame().unwrap();
        assert_eq!(slack.data(), &[0x29, 0x23]); // 9001 little-endian
        let hb = CkbotMessage::Heartbeat { node: 0x40, module_type: "elevator".into() }.to_frame().unwrap();
        assert_eq!(hb.id(), CanId::Standard(0x740));
        assert_eq!(hb.data(), b"elevator");
        for f in [f, slack, hb] {
            let m = CkbotMessage::from_frame(&f).unwrap().unwrap();
            assert_eq!(m.to_frame().unwrap(), f);
        }
    }

    #[test]
    fn ranges_and_bad_payloads_are_errors() {
        assert!(SetPoint::centidegrees(9000).is_ok());
        assert!(SetPoint::centidegrees(9001).is_err());
        assert!(SetPoint::degrees(-90.004).is_ok());
        assert!(SetPoint::degrees(90.01).is_err());
        assert!(SetPoint::degrees(f64::NAN).is_err());
        assert_eq!(SetPoint::degrees(-45.5).unwrap(), SetPoint::Position(-4550));
        let short = CanFrame::new(CanId::Standard(0x215), &[1]).unwrap();
        assert!(CkbotMessage::from_frame(&short).is_err());
        let wild = CanFrame::new(CanId::Standard(0x115), &9500i16.to_le_bytes()).unwrap();
        assert!(CkbotMessage::from_frame(&wild).is_err());
        let other = CanFrame::new(CanId::Standard(0x315), &[]).unwrap();
        assert_eq!(CkbotMessage::from_frame(&other).unwrap(), None);
        let long = CkbotMessage::Heartbeat { node: 1, module_type: "123456789".into() };
        assert!(long.to_frame().is_err());
    }
}
