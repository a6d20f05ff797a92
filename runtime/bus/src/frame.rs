//! Classic CAN 2.0 frames: identifiers, data/remote/error frames and the Linux `canid_t` encoding.
//!
//! A [`CanFrame`] is always valid once constructed (identifier in range, at most 8 bytes), so the
//! backends and codecs never need to re-check it.

use std::fmt;

use thiserror::Error;

/// Linux `CAN_EFF_FLAG`: the identifier is a 29-bit extended one.
pub const CAN_EFF_FLAG: u32 = 0x8000_0000;
/// Linux `CAN_RTR_FLAG`: remote transmission request.
pub const CAN_RTR_FLAG: u32 = 0x4000_0000;
/// Linux `CAN_ERR_FLAG`: error message frame (the identifier bits are the error class).
pub const CAN_ERR_FLAG: u32 = 0x2000_0000;
/// Largest standard (11-bit) identifier.
pub const MAX_STANDARD_ID: u16 = 0x7FF;
/// Largest extended (29-bit) identifier.
pub const MAX_EXTENDED_ID: u32 = 0x1FFF_FFFF;
/// Largest classic CAN payload.
pub const MAX_DATA_LEN: usize = 8;

/// Why a frame or identifier could not be built.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum FrameError {
    /// A standard identifier above 0x7FF.
    #[error("standard CAN id 0x{0:X} out of range (max 0x7FF)")]
    StandardIdRange(u32),
    /// An extended identifier above 0x1FFFFFFF.
    #[error("extended CAN id 0x{0:X} out of range (max 0x1FFFFFFF)")]
    ExtendedIdRange(u32),
    /// More than 8 data bytes, or a remote/error length above 8.
    #[error("CAN frame length {0} exceeds 8 bytes")]
    Length(usize),
}

/// A CAN identifier: 11-bit standard or 29-bit extended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CanId {
    /// 11-bit identifier (0..=0x7FF).
    Standard(u16),
    /// 29-bit identifier (0..=0x1FFFFFFF).
    Extended(u32),
}

impl CanId {
    /// A standard identifier, checked to fit 11 bits.
    pub fn standard(id: u16) -> Result<Self, FrameError> {
        if id > MAX_STANDARD_ID {
            return Err(FrameError::StandardIdRange(u32::from(id)));
        }
        Ok(CanId::Standard(id))
    }

    /// An extended identifier, checked to fit 29 bits.
    pub fn extended(id: u32) -> Result<Self, FrameError> {
        if id > MAX_EXTENDED_ID {
            return Err(FrameError::ExtendedIdRange(id));
        }
        Ok(CanId::Extended(id))
    }

    /// The identifier bits without any flag.
    pub fn raw(self) -> u32 {
        match self {
            CanId::Standard(id) => u32::from(id),
            CanId::Extended(id) => id,
        }
    }

    /// True for a 29-bit identifier.
    pub fn is_extended(self) -> bool {
        matches!(self, CanId::Extended(_))
    }

    /// The 11 bits that are arbitrated first: the whole standard id, or the top 11 bits of an
    /// extended one.
    pub fn base(self) -> u16 {
        match self {
            CanId::Standard(id) => id,
            // The shift leaves 11 bits, so the narrowing cannot lose anything.
            CanId::Extended(id) => ((id >> 18) & 0x7FF) as u16,
        }
    }
}

impl fmt::Display for CanId {
    /// candump style: 3 hex digits for standard ids, 8 for extended ones.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CanId::Standard(id) => write!(f, "{id:03X}"),
            CanId::Extended(id) => write!(f, "{id:08X}"),
        }
    }
}

/// What a frame carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameKind {
    /// An ordinary data frame.
    Data,
    /// A remote transmission request: a length but no data.
    Remote,
    /// A Linux error message frame; its identifier is the 29-bit error class.
    Error,
}

/// A classic CAN 2.0 frame (at most 8 data bytes).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct CanFrame {
    id: CanId,
    kind: FrameKind,
    len: u8,
    data: [u8; MAX_DATA_LEN],
}

impl CanFrame {
    /// A data frame with up to 8 bytes.
    pub fn new(id: CanId, data: &[u8]) -> Result<Self, FrameError> {
        Ok(CanFrame { id, kind: FrameKind::Data, len: checked_len(data.len())?, data: pad(data) })
    }

    /// A remote frame requesting `len` bytes (0..=8).
    pub fn remote(id: CanId, len: usize) -> Result<Self, FrameError> {
        Ok(CanFrame { id, kind: FrameKind::Remote, len: checked_len(len)?, data: [0; MAX_DATA_LEN] })
    }

    /// An error message frame with the 29-bit error `class` and up to 8 bytes of detail.
    pub fn error(class: u32, data: &[u8]) -> Result<Self, FrameError> {
        Ok(CanFrame {
            id: CanId::extended(class)?,
            kind: FrameKind::Error,
            len: checked_len(data.len())?,
            data: pad(data),
        })
    }

    /// Builds a frame from a Linux `canid_t` (with flag bits), a length and the payload bytes.
    ///
    /// For a remote frame `data` is ignored. Without the extended flag the identifier must fit
    /// 11 bits: the kernel never produces anything else, so larger values mean corruption.
    pub fn from_canid(can_id: u32, len: usize, data: &[u8]) -> Result<Self, FrameError> {
        let bits = can_id & MAX_EXTENDED_ID;
        if can_id & CAN_ERR_FLAG != 0 {
            let take = data.get(..len).ok_or(FrameError::Length(len))?;
            return CanFrame::error(bits, take);
        }
        let id = if can_id & CAN_EFF_FLAG != 0 {
            CanId::Extended(bits)
        } else {
            let std = u16::try_from(bits).map_err(|_| FrameError::StandardIdRange(bits))?;
            CanId::standard(std)?
        };
        if can_id & CAN_RTR_FLAG != 0 {
            CanFrame::remote(id, len)
        } else {
            let take = data.get(..len).ok_or(FrameError::Length(len))?;
            CanFrame::new(id, take)
        }
    }

    /// The Linux `canid_t`: identifier bits plus the EFF/RTR/ERR flags.
    ///
    /// Error frames carry only `CAN_ERR_FLAG`, never `CAN_EFF_FLAG`, as the kernel sends them.
    pub fn canid(&self) -> u32 {
        match self.kind {
            FrameKind::Error => CAN_ERR_FLAG | self.id.raw(),
            FrameKind::Data | FrameKind::Remote => {
                let mut v = self.id.raw();
                if self.id.is_extended() {
                    v |= CAN_EFF_FLAG;
                }
                if self.kind == FrameKind::Remote {
                    v |= CAN_RTR_FLAG;
                }
                v
            }
        }
    }

    /// The identifier (for an error frame, its error class as an extended id).
    pub fn id(&self) -> CanId {
        self.id
    }

    /// Data, remote or error.
    pub fn kind(&self) -> FrameKind {
        self.kind
    }

    /// True for a remote transmission request.
    pub fn is_remote(&self) -> bool {
        self.kind == FrameKind::Remote
    }

    /// True for an error message frame.
    pub fn is_error(&self) -> bool {
        self.kind == FrameKind::Error
    }

    /// The DLC: number of data bytes, or the requested length of a remote frame.
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// True when the frame has a zero length.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The payload; always empty for a remote frame.
    pub fn data(&self) -> &[u8] {
        match self.kind {
            FrameKind::Remote => &[],
            FrameKind::Data | FrameKind::Error => &self.data[..self.len()],
        }
    }

    /// Number of payload bytes actually on the wire (zero for remote frames).
    pub fn payload_len(&self) -> usize {
        self.data().len()
    }
}

impl fmt::Debug for CanFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "CanFrame({})", crate::candump::format_frame(self))
    }
}

impl fmt::Display for CanFrame {
    /// candump frame syntax, e.g. `123#DEADBEEF`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&crate::candump::format_frame(self))
    }
}

fn checked_len(len: usize) -> Result<u8, FrameError> {
    if len > MAX_DATA_LEN {
        return Err(FrameError::Length(len));
    }
    // Checked above: at most 8.
    Ok(len as u8)
}

fn pad(data: &[u8]) -> [u8; MAX_DATA_LEN] {
    let mut out = [0; MAX_DATA_LEN];
    for (o, b) in out.iter_mut().zip(data) {
        *o = *b;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_id_range_is_checked() {
        assert!(CanId::standard(0x7FF).is_ok());
        assert_eq!(CanId::standard(0x800), Err(FrameError::StandardIdRange(0x800)));
        assert!(CanId::extended(0x1FFF_FFFF).is_ok());
        assert!(CanId::extended(0x2000_0000).is_err());
    }

    #[test]
    fn data_length_is_checked() {
        let id = CanId::Standard(1);
        assert!(CanFrame::new(id, &[0; 8]).is_ok());
        assert_eq!(CanFrame::new(id, &[0; 9]), Err(FrameError::Length(9)));
        assert_eq!(CanFrame::remote(id, 9), Err(FrameError::Length(9)));
    }

    #[test]
    fn canid_flags_round_trip() {
        let ext = CanFrame::new(CanId::Extended(0x1ABCDE), &[1, 2]).unwrap();
        assert_eq!(ext.canid(), 0x801A_BCDE);
        let rtr = CanFrame::remote(CanId::Standard(0x7FF), 4).unwrap();
        assert_eq!(rtr.canid(), 0x4000_07FF);
        let err = CanFrame::error(0x4, &[0, 4, 0, 0, 0, 0, 0, 0]).unwrap();
        assert_eq!(err.canid(), 0x2000_0004);
        for f in [ext, rtr, err] {
            let back = CanFrame::from_canid(f.canid(), f.len(), f.data()).unwrap();
            assert_eq!(back, f);
        }
    }

    #[test]
    fn from_canid_rejects_wide_standard_ids_and_short_data() {
        assert_eq!(CanFrame::from_canid(0x800, 0, &[]), Err(FrameError::StandardIdRange(0x800)));
        assert_eq!(CanFrame::from_canid(0x123, 4, &[1, 2]), Err(FrameError::Length(4)));
    }

    #[test]
    fn remote_frames_have_no_payload() {
        let f = CanFrame::remote(CanId::Standard(0x10), 4).unwrap();
        assert_eq!(f.len(), 4);
        assert!(f.data().is_empty());
        assert_eq!(f.payload_len(), 0);
    }

    #[test]
    fn base_id_of_extended_is_top_eleven_bits() {
        assert_eq!(CanId::Extended(0x0400_0000).base(), 0x100);
        assert_eq!(CanId::Standard(0x123).base(), 0x123);
    }
}
