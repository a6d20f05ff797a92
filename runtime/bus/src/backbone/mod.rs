//! Backbone messages between tiles (bus.md section 2).
//!
//! Extended identifier, most significant bits first: priority (3 bits, 0 = most urgent, since
//! the lower id wins arbitration) | message type (8) | source tile (9) | destination tile (9),
//! destination `0x1FF` = broadcast. The payload is up to four `i16` values, each little-endian
//! (the same byte order as the CKBot position frames), packed back to back into 0-8 bytes.

mod node;

use thiserror::Error;

pub use node::BackboneNode;

use crate::filter::CanFilter;
use crate::frame::{CAN_EFF_FLAG, CanFrame, CanId, FrameKind};

/// Destination meaning "every tile".
pub const BROADCAST: u16 = 0x1FF;
/// Largest tile id (0x1FF is reserved for broadcast).
pub const MAX_TILE: u16 = 0x1FE;
/// Largest priority value.
pub const MAX_PRIORITY: u8 = 7;
/// Values a message carries at most.
pub const MAX_VALUES: usize = 4;

const DEST_SHIFT: u32 = 0;
const SOURCE_SHIFT: u32 = 9;
const TYPE_SHIFT: u32 = 18;
const PRIORITY_SHIFT: u32 = 26;
const NINE_BITS: u32 = 0x1FF;

/// Why a backbone message could not be encoded or decoded.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum BackboneError {
    /// Priority above 7.
    #[error("backbone priority {0} out of range 0-7")]
    Priority(u8),
    /// Source tile above 0x1FE.
    #[error("backbone source tile {0} out of range 0-510")]
    Source(u16),
    /// Destination above 0x1FF.
    #[error("backbone destination tile {0} out of range 0-510 (or 511 = broadcast)")]
    Destination(u16),
    /// More than four values.
    #[error("backbone message has {0} values; at most 4 fit in a frame")]
    TooManyValues(usize),
    /// A payload that is not a whole number of 16-bit values.
    #[error("backbone payload of {0} bytes is not a whole number of 16-bit values")]
    OddPayload(usize),
    /// A frame that is not an extended data frame.
    #[error("frame {0} is not a backbone message (expected an extended data frame)")]
    NotBackbone(String),
    /// A tile position outside the testbed.
    #[error("tile ({row}, {col}) gives id {id}, above the largest tile id 510")]
    TileRange {
        /// Row.
        row: u16,
        /// Column.
        col: u16,
        /// The id it would have.
        id: u32,
    },
}

/// The fields of a backbone identifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BackboneId {
    /// 0 (most urgent) to 7.
    pub priority: u8,
    /// Message type, defined by the tile program.
    pub msg_type: u8,
    /// Sending tile.
    pub source: u16,
    /// Receiving tile, or [`BROADCAST`].
    pub dest: u16,
}

impl BackboneId {
    /// Checks every field's range.
    pub fn new(priority: u8, msg_type: u8, source: u16, dest: u16) -> Result<Self, BackboneError> {
        if priority > MAX_PRIORITY {
            return Err(BackboneError::Priority(priority));
        }
        if source > MAX_TILE {
            return Err(BackboneError::Source(source));
        }
        if dest > BROADCAST {
            return Err(BackboneError::Destination(dest));
        }
        Ok(BackboneId { priority, msg_type, source, dest })
    }

    /// The 29-bit identifier.
    pub fn encode(&self) -> u32 {
        (u32::from(self.priority & 7) << PRIORITY_SHIFT)
            | (u32::from(self.msg_type) << TYPE_SHIFT)
            | ((u32::from(self.source) & NINE_BITS) << SOURCE_SHIFT)
            | ((u32::from(self.dest) & NINE_BITS) << DEST_SHIFT)
    }

    /// Splits a 29-bit identifier (higher bits are ignored); a broadcast source is refused.
    pub fn decode(raw: u32) -> Result<Self, BackboneError> {
        // Each field is masked to its width, so the narrowing casts are exact.
        let priority = ((raw >> PRIORITY_SHIFT) & 7) as u8;
        let msg_type = ((raw >> TYPE_SHIFT) & 0xFF) as u8;
        let source = ((raw >> SOURCE_SHIFT) & NINE_BITS) as u16;
        let dest = ((raw >> DEST_SHIFT) & NINE_BITS) as u16;
        BackboneId::new(priority, msg_type, source, dest)
    }

    /// True for a broadcast.
    pub fn is_broadcast(&self) -> bool {
        self.dest == BROADCAST
    }

    /// Whether `tile` should act on this message (addressed to it, or broadcast).
    pub fn is_for(&self, tile: u16) -> bool {
        self.dest == tile || self.is_broadcast()
    }
}

/// A decoded backbone message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BackboneMessage {
    /// The identifier fields.
    pub id: BackboneId,
    /// Up to four values.
    pub values: Vec<i16>,
}

impl BackboneMessage {
    /// A message, checking the number of values.
    pub fn new(id: BackboneId, values: &[i16]) -> Result<Self, BackboneError> {
        if values.len() > MAX_VALUES {
            return Err(BackboneError::TooManyValues(values.len()));
        }
        Ok(BackboneMessage { id, values: values.to_vec() })
    }

    /// The CAN frame carrying this message.
    pub fn to_frame(&self) -> Result<CanFrame, BackboneError> {
        let data = encode_payload(&self.values)?;
        // The identifier has 29 bits and the payload at most 8 bytes, so this cannot fail;
        // mapping the error keeps that reasoning out of the caller's way.
        CanFrame::new(CanId::Extended(self.id.encode()), &data)
            .map_err(|_| BackboneError::TooManyValues(self.values.len()))
    }

    /// Decodes a received frame; anything else on the backbone is an error to count and drop.
    pub fn from_frame(frame: &CanFrame) -> Result<Self, BackboneError> {
        let CanId::Extended(raw) = frame.id() else {
            return Err(BackboneError::NotBackbone(frame.to_string()));
        };
        if frame.kind() != FrameKind::Data {
            return Err(BackboneError::NotBackbone(frame.to_string()));
        }
        Ok(BackboneMessage { id: BackboneId::decode(raw)?, values: decode_payload(frame.data())? })
    }
}

/// Packs up to four values, little-endian, into 0-8 bytes.
pub fn encode_payload(values: &[i16]) -> Result<Vec<u8>, BackboneError> {
    if values.len() > MAX_VALUES {
        return Err(BackboneError::TooManyValues(values.len()));
    }
    Ok(values.iter().flat_map(|v| v.to_le_bytes()).collect())
}

/// Unpacks little-endian values; the length must be even and at most 8.
pub fn decode_payload(data: &[u8]) -> Result<Vec<i16>, BackboneError> {
    if !data.len().is_multiple_of(2) {
        return Err(BackboneError::OddPayload(data.len()));
    }
    if data.len() > 2 * MAX_VALUES {
        return Err(BackboneError::TooManyValues(data.len() / 2));
    }
    Ok(data.chunks_exact(2).map(|c| i16::from_le_bytes([c[0], c[1]])).collect())
}

/// Tile id of row `row`, column `col` on a testbed with `cols` columns: `row * cols + col`.
pub fn tile_id(row: u16, col: u16, cols: u16) -> Result<u16, BackboneError> {
    let id = u32::from(row) * u32::from(cols) + u32::from(col);
    u16::try_from(id).ok().filter(|v| *v <= MAX_TILE).ok_or(BackboneError::TileRange { row, col, id })
}

/// Receive filters passing exactly the messages for `tile`: addressed to it, or broadcast.
pub fn tile_filters(tile: u16) -> [CanFilter; 2] {
    let mask = CAN_EFF_FLAG | NINE_BITS;
    [CanFilter::new(CAN_EFF_FLAG | (u32::from(tile) & NINE_BITS), mask), CanFilter::new(CAN_EFF_FLAG | NINE_BITS, mask)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::passes;

    #[test]
    fn id_fields_sit_where_the_spec_puts_them() {
        let id = BackboneId::new(7, 0xFF, 0, 0).unwrap();
        assert_eq!(id.encode(), 0x1FFC_0000);
        let id = BackboneId::new(0, 0, 0x1FE, 0x1FF).unwrap();
        assert_eq!(id.encode(), 0x0003_FDFF);
        let id = BackboneId::new(3, 0x42, 5, 9).unwrap();
        assert_eq!(id.encode(), (3 << 26) | (0x42 << 18) | (5 << 9) | 9);
        assert_eq!(BackboneId::decode(id.encode()).unwrap(), id);
    }

    #[test]
    fn out_of_range_fields_are_errors() {
        assert_eq!(BackboneId::new(8, 0, 0, 0), Err(BackboneError::Priority(8)));
        assert_eq!(BackboneId::new(0, 0, 0x1FF, 0), Err(BackboneError::Source(0x1FF)));
        assert_eq!(BackboneId::new(0, 0, 0, 0x200), Err(BackboneError::Destination(0x200)));
        assert!(BackboneId::decode(0x1FF << 9).is_err());
        let id = BackboneId::new(0, 1, 2, 3).unwrap();
        assert_eq!(BackboneMessage::new(id, &[1, 2, 3, 4, 5]), Err(BackboneError::TooManyValues(5)));
        assert_eq!(tile_id(2, 3, 4), Ok(11));
        assert!(tile_id(100, 0, 10).is_err());
    }

    #[test]
    fn messages_round_trip_through_frames() {
        let id = BackboneId::new(2, 0x10, 4, BROADCAST).unwrap();
        let m = BackboneMessage::new(id, &[-1, 0, 300, i16::MIN]).unwrap();
        let f = m.to_frame().unwrap();
        assert_eq!(f.data(), &[0xFF, 0xFF, 0, 0, 0x2C, 0x01, 0x00, 0x80]);
        assert_eq!(BackboneMessage::from_frame(&f).unwrap(), m);
        let empty = BackboneMessage::new(id, &[]).unwrap();
        assert_eq!(BackboneMessage::from_frame(&empty.to_frame().unwrap()).unwrap(), empty);
    }

    #[test]
    fn undecodable_frames_are_errors_not_panics() {
        let std = CanFrame::new(CanId::Standard(0x100), &[1, 2]).unwrap();
        assert!(matches!(BackboneMessage::from_frame(&std), Err(BackboneError::NotBackbone(_))));
        let odd = CanFrame::new(CanId::Extended(1), &[1, 2, 3]).unwrap();
        assert_eq!(BackboneMessage::from_frame(&odd), Err(BackboneError::OddPayload(3)));
        let rtr = CanFrame::remote(CanId::Extended(1), 2).unwrap();
        assert!(BackboneMessage::from_frame(&rtr).is_err());
    }

    #[test]
    fn tile_filters_pass_own_and_broadcast_only() {
        let filters = tile_filters(5);
        let frame =
            |dest| BackboneMessage::new(BackboneId::new(1, 1, 2, dest).unwrap(), &[7]).unwrap().to_frame().unwrap();
        assert!(passes(&filters, &frame(5)));
        assert!(passes(&filters, &frame(BROADCAST)));
        assert!(!passes(&filters, &frame(6)));
        let std = CanFrame::new(CanId::Standard(5), &[]).unwrap();
        assert!(!passes(&filters, &std));
    }
}
