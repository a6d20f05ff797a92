//! Pure encode/decode of the cannelloni wire format (bus.md section 3), all fields big-endian.
//!
//! Datagram: `version=2, opcode=0 (DATA), seq, count:u16`, then `count` frames; each frame is
//! `can_id:u32` (Linux `canid_t` with flags), `len:u8` (`len | 0x80` plus a flags byte for CAN
//! FD), then `len` data bytes (none for a remote frame). The TCP variant sends the same frames
//! without the header after a `CANNELLONIv1` handshake.

use thiserror::Error;

use crate::frame::{CAN_RTR_FLAG, CanFrame};

/// The only protocol version understood.
pub const VERSION: u8 = 2;
/// Op code of a data datagram.
pub const OP_DATA: u8 = 0;
/// Datagram header length.
pub const HEADER_LEN: usize = 5;
/// Largest datagram payload (Ethernet MTU minus IP and UDP headers).
pub const MAX_DATAGRAM: usize = 1472;
/// The TCP handshake each side sends first.
pub const TCP_HANDSHAKE: &[u8; 12] = b"CANNELLONIv1";

/// The `len` bit marking a CAN FD frame.
const FD_LEN_FLAG: u8 = 0x80;
/// Largest CAN FD payload.
const MAX_FD_LEN: usize = 64;

/// Why (part of) a datagram or stream could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CodecError {
    /// Shorter than the 5-byte header.
    #[error("datagram of {0} bytes is shorter than the 5-byte header")]
    ShortHeader(usize),
    /// A version other than 2.
    #[error("unsupported cannelloni version {0}")]
    Version(u8),
    /// An op code other than DATA.
    #[error("unsupported cannelloni op code {0}")]
    OpCode(u8),
    /// The data ended in the middle of frame number `index` (0-based).
    #[error("truncated at frame {index} of {count}")]
    Truncated {
        /// Frame index.
        index: usize,
        /// Frames announced by the header.
        count: usize,
    },
    /// A frame whose id/length cannot be a classic CAN frame.
    #[error("frame {index}: {reason}")]
    BadFrame {
        /// Frame index.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// A CAN FD frame (skipped: the buses are classic CAN).
    #[error("frame {index} is CAN FD, which is not supported")]
    FdFrame {
        /// Frame index.
        index: usize,
    },
    /// Bytes left over after the announced frames.
    #[error("{0} stray bytes after the last frame")]
    Trailing(usize),
    /// More frames than fit in one datagram.
    #[error("{0} bytes exceed the {MAX_DATAGRAM}-byte datagram limit")]
    TooLarge(usize),
}

/// Appends one frame in the per-frame encoding.
pub fn encode_frame(frame: &CanFrame, out: &mut Vec<u8>) {
    out.extend_from_slice(&frame.canid().to_be_bytes());
    // At most 8, so it fits the byte.
    out.push(frame.len() as u8);
    out.extend_from_slice(frame.data());
}

/// One DATA datagram carrying `frames`.
pub fn encode_datagram(seq: u8, frames: &[CanFrame]) -> Result<Vec<u8>, CodecError> {
    let mut out = Vec::with_capacity(HEADER_LEN + 13 * frames.len());
    out.extend_from_slice(&[VERSION, OP_DATA, seq]);
    let count = u16::try_from(frames.len()).map_err(|_| CodecError::TooLarge(usize::MAX))?;
    out.extend_from_slice(&count.to_be_bytes());
    for f in frames {
        encode_frame(f, &mut out);
    }
    if out.len() > MAX_DATAGRAM {
        return Err(CodecError::TooLarge(out.len()));
    }
    Ok(out)
}

/// Result of decoding one frame from the front of a buffer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FrameDecode {
    /// A frame and the bytes it used.
    Frame(CanFrame, usize),
    /// The buffer ends before the frame does.
    Incomplete,
    /// A well-formed frame that is not usable (CAN FD, or bad id/length); skip `usize` bytes.
    Skip(usize, SkipReason),
}

/// Why a frame was skipped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SkipReason {
    /// CAN FD frame.
    Fd,
    /// Invalid classic frame (the reason).
    Invalid(String),
}

/// Decodes one frame from the front of `buf`.
pub fn decode_frame(buf: &[u8]) -> FrameDecode {
    let (Some(id_bytes), Some(&len_byte)) = (buf.get(..4), buf.get(4)) else {
        return FrameDecode::Incomplete;
    };
    let mut word = [0u8; 4];
    word.copy_from_slice(id_bytes);
    let can_id = u32::from_be_bytes(word);
    if len_byte & FD_LEN_FLAG != 0 {
        let len = usize::from(len_byte & !FD_LEN_FLAG);
        let total = 6 + len;
        if buf.len() < total {
            return FrameDecode::Incomplete;
        }
        if len > MAX_FD_LEN {
            return FrameDecode::Skip(total, SkipReason::Invalid(format!("FD length {len}")));
        }
        return FrameDecode::Skip(total, SkipReason::Fd);
    }
    let len = usize::from(len_byte);
    let remote = can_id & CAN_RTR_FLAG != 0;
    let data_len = if remote { 0 } else { len };
    let total = 5 + data_len;
    let Some(data) = buf.get(5..total) else {
        return FrameDecode::Incomplete;
    };
    match CanFrame::from_canid(can_id, len, data) {
        Ok(f) => FrameDecode::Frame(f, total),
        Err(e) => FrameDecode::Skip(total, SkipReason::Invalid(e.to_string())),
    }
}

/// What a datagram decoded to: the frames that could be read, and the first problem, if any.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Decoded {
    /// The sequence number (`None` when the header itself was bad).
    pub seq: Option<u8>,
    /// Frames decoded, in order.
    pub frames: Vec<CanFrame>,
    /// The first problem; the datagram counts as malformed when set.
    pub error: Option<CodecError>,
}

/// Decodes a datagram. Bad headers yield no frames; a truncated frame ends decoding but keeps
/// the frames before it; unusable frames (CAN FD, bad ids) are skipped and reported.
pub fn decode_datagram(buf: &[u8]) -> Decoded {
    let fail = |e| Decoded { error: Some(e), ..Decoded::default() };
    if buf.len() < HEADER_LEN {
        return fail(CodecError::ShortHeader(buf.len()));
    }
    if buf[0] != VERSION {
        return fail(CodecError::Version(buf[0]));
    }
    if buf[1] != OP_DATA {
        return fail(CodecError::OpCode(buf[1]));
    }
    let count = usize::from(u16::from_be_bytes([buf[3], buf[4]]));
    let mut out = Decoded { seq: Some(buf[2]), ..Decoded::default() };
    let mut at = HEADER_LEN;
    for index in 0..count {
        match decode_frame(&buf[at..]) {
            FrameDecode::Frame(f, used) => {
                out.frames.push(f);
                at += used;
            }
            FrameDecode::Incomplete => {
                out.error = Some(CodecError::Truncated { index, count });
                return out;
            }
            FrameDecode::Skip(used, reason) => {
                at += used;
                out.error.get_or_insert(match reason {
                    SkipReason::Fd => CodecError::FdFrame { index },
                    SkipReason::Invalid(reason) => CodecError::BadFrame { index, reason },
                });
            }
        }
    }
    if at < buf.len() {
        out.error.get_or_insert(CodecError::Trailing(buf.len() - at));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::CanId;

    fn vector1() -> (Vec<u8>, CanFrame) {
        let bytes = vec![0x02, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x01, 0x23, 0x04, 0xDE, 0xAD, 0xBE, 0xEF];
        let f = CanFrame::new(CanId::Standard(0x123), &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap();
        (bytes, f)
    }

    fn vector2() -> (Vec<u8>, Vec<CanFrame>) {
        let bytes =
            vec![0x02, 0x00, 0x07, 0x00, 0x02, 0x80, 0x1A, 0xBC, 0xDE, 0x02, 0x01, 0x02, 0x40, 0x00, 0x07, 0xFF, 0x04];
        let frames = vec![
            CanFrame::new(CanId::Extended(0x1ABCDE), &[1, 2]).unwrap(),
            CanFrame::remote(CanId::Standard(0x7FF), 4).unwrap(),
        ];
        (bytes, frames)
    }

    #[test]
    fn spec_vector_one_encodes_and_decodes_byte_for_byte() {
        let (bytes, f) = vector1();
        assert_eq!(encode_datagram(0, &[f]).unwrap(), bytes);
        let d = decode_datagram(&bytes);
        assert_eq!(d.seq, Some(0));
        assert_eq!(d.frames, vec![f]);
        assert_eq!(d.error, None);
    }

    #[test]
    fn spec_vector_two_encodes_and_decodes_byte_for_byte() {
        let (bytes, frames) = vector2();
        assert_eq!(encode_datagram(7, &frames).unwrap(), bytes);
        let d = decode_datagram(&bytes);
        assert_eq!(d.seq, Some(7));
        assert_eq!(d.frames, frames);
        assert_eq!(d.error, None);
    }

    #[test]
    fn bad_headers_yield_no_frames() {
        let (mut bytes, _) = vector1();
        assert_eq!(decode_datagram(&bytes[..4]).error, Some(CodecError::ShortHeader(4)));
        bytes[0] = 1;
        let d = decode_datagram(&bytes);
        assert_eq!((d.frames.len(), d.error), (0, Some(CodecError::Version(1))));
        bytes[0] = 2;
        bytes[1] = 1; // ACK
        let d = decode_datagram(&bytes);
        assert_eq!((d.frames.len(), d.error), (0, Some(CodecError::OpCode(1))));
        assert_eq!(decode_datagram(&[]).error, Some(CodecError::ShortHeader(0)));
    }

    #[test]
    fn truncation_keeps_the_frames_before_it() {
        let (bytes, frames) = vector2();
        for cut in 12..bytes.len() {
            let d = decode_datagram(&bytes[..cut]);
            assert_eq!(d.frames, frames[..1], "cut at {cut}");
            assert_eq!(d.error, Some(CodecError::Truncated { index: 1, count: 2 }));
        }
        for cut in HEADER_LEN..12 {
            let d = decode_datagram(&bytes[..cut]);
            assert!(d.frames.is_empty(), "cut at {cut}");
            assert_eq!(d.error, Some(CodecError::Truncated { index: 0, count: 2 }));
        }
    }

    #[test]
    fn bad_and_fd_frames_are_skipped_and_reported() {
        // count 3: FD frame (len 0x82 + flags + 2 bytes), standard id with bit 11 set, then OK.
        let mut bytes = vec![0x02, 0x00, 0x09, 0x00, 0x03];
        bytes.extend([0, 0, 1, 0x23, 0x82, 0x00, 0xAA, 0xBB]);
        bytes.extend([0, 0, 0x08, 0x00, 0x00]);
        bytes.extend([0, 0, 0, 0x10, 0x01, 0x55]);
        let d = decode_datagram(&bytes);
        assert_eq!(d.frames, vec![CanFrame::new(CanId::Standard(0x10), &[0x55]).unwrap()]);
        assert_eq!(d.error, Some(CodecError::FdFrame { index: 0 }));
        // A length above 8 is a bad frame, skipped by its declared length.
        let bytes = [2, 0, 0, 0, 1, 0, 0, 0, 1, 9, 0, 0, 0, 0, 0, 0, 0, 0, 0];
        assert!(matches!(decode_datagram(&bytes).error, Some(CodecError::BadFrame { index: 0, .. })));
    }

    #[test]
    fn trailing_bytes_are_reported_but_frames_kept() {
        let (mut bytes, f) = vector1();
        bytes.push(0xFF);
        let d = decode_datagram(&bytes);
        assert_eq!(d.frames, vec![f]);
        assert_eq!(d.error, Some(CodecError::Trailing(1)));
    }

    #[test]
    fn oversized_datagrams_are_refused() {
        let f = CanFrame::new(CanId::Extended(1), &[0; 8]).unwrap();
        assert!(encode_datagram(0, &vec![f; 112]).is_ok());
        assert!(matches!(encode_datagram(0, &vec![f; 113]), Err(CodecError::TooLarge(_))));
    }

    proptest::proptest! {
        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..64)) {
            let d = decode_datagram(&bytes);
            proptest::prop_assert!(d.frames.len() <= bytes.len() / 5);
            let _ = decode_frame(&bytes);
        }

        #[test]
        fn random_frames_round_trip(
            seq in proptest::prelude::any::<u8>(),
            raw in proptest::collection::vec(
                (0u32..=0x1FFF_FFFF, proptest::prelude::any::<bool>(), proptest::prelude::any::<bool>(),
                 proptest::collection::vec(proptest::prelude::any::<u8>(), 0..=8)),
                0..20,
            ),
        ) {
            let frames: Vec<CanFrame> = raw
                .into_iter()
                .map(|(id, ext, remote, data)| {
                    let id = if ext { CanId::Extended(id) } else { CanId::Standard((id & 0x7FF) as u16) };
                    if remote {
                        CanFrame::remote(id, data.len()).unwrap()
                    } else {
                        CanFrame::new(id, &data).unwrap()
                    }
                })
                .collect();
            let bytes = encode_datagram(seq, &frames).unwrap();
            let d = decode_datagram(&bytes);
            proptest::prop_assert_eq!(d.seq, Some(seq));
            proptest::prop_assert_eq!(d.error, None);
            proptest::prop_assert_eq!(d.frames, frames);
        }
    }
}
