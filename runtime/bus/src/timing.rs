//! Frame lengths in bits and their duration on the wire (bus.md section 6).
//!
//! Nominal length: a standard frame is `47 + 8n` bits, an extended one `67 + 8n` (SOF to the end
//! of the 3-bit interframe space), where `n` is the number of data bytes on the wire (zero for a
//! remote frame). Stuff bits come on top. The simulated bus uses [`Stuffing::Actual`] by default:
//! it builds the real bit stream (including the CRC-15) and counts the stuff bits the frame
//! would really get. That is exact and still deterministic, unlike a random model, and it never
//! exceeds the spec's worst case `floor((34 + 8n - 1) / 4)` / `floor((54 + 8n - 1) / 4)`.

use crate::frame::{CanFrame, CanId, FrameKind};

/// Default bitrate of every testbed bus (arm buses and the backbone).
pub const DEFAULT_BITRATE: u32 = 1_000_000;

/// Bits after the CRC sequence, never stuffed: CRC delimiter, ACK slot, ACK delimiter, 7-bit
/// end of frame and 3-bit interframe space.
pub const UNSTUFFED_TAIL_BITS: u32 = 13;

/// How stuff bits are counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stuffing {
    /// Count the stuff bits of the actual bit pattern (exact, deterministic).
    #[default]
    Actual,
    /// Assume the worst case of bus.md section 6.
    WorstCase,
    /// Ignore stuffing (the minimum length).
    None,
}

/// Nominal frame length without stuff bits: `47 + 8n` standard, `67 + 8n` extended.
pub fn nominal_bits(frame: &CanFrame) -> u32 {
    let n = payload_bits(frame);
    if is_extended_format(frame) { 67 + n } else { 47 + n }
}

/// The spec's worst-case stuff bits: `floor((34 + 8n - 1) / 4)` or `floor((54 + 8n - 1) / 4)`.
pub fn worst_case_stuff_bits(frame: &CanFrame) -> u32 {
    let n = payload_bits(frame);
    let stuffed = if is_extended_format(frame) { 54 } else { 34 };
    (stuffed + n - 1) / 4
}

/// The stuff bits this exact frame gets on the wire (SOF through CRC sequence).
pub fn actual_stuff_bits(frame: &CanFrame) -> u32 {
    stuffed_region(frame).stuff_bits()
}

/// Total frame length in bits with the chosen stuffing rule.
pub fn frame_bits(frame: &CanFrame, stuffing: Stuffing) -> u32 {
    nominal_bits(frame)
        + match stuffing {
            Stuffing::Actual => actual_stuff_bits(frame),
            Stuffing::WorstCase => worst_case_stuff_bits(frame),
            Stuffing::None => 0,
        }
}

/// A bitrate with a stuffing rule: converts frames to durations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BitTiming {
    bitrate: u32,
    stuffing: Stuffing,
}

impl Default for BitTiming {
    fn default() -> Self {
        BitTiming { bitrate: DEFAULT_BITRATE, stuffing: Stuffing::Actual }
    }
}

impl BitTiming {
    /// A timing at `bitrate` bit/s; `None` for a zero bitrate (or one above 1 Gbit/s, where the
    /// nanosecond arithmetic would be meaningless; CAN stops at 1 Mbit/s anyway).
    pub fn new(bitrate: u32, stuffing: Stuffing) -> Option<Self> {
        if bitrate == 0 || bitrate > 1_000_000_000 {
            return None;
        }
        Some(BitTiming { bitrate, stuffing })
    }

    /// Bits per second.
    pub fn bitrate(&self) -> u32 {
        self.bitrate
    }

    /// The stuffing rule.
    pub fn stuffing(&self) -> Stuffing {
        self.stuffing
    }

    /// Frame length in bits under this timing's stuffing rule.
    pub fn frame_bits(&self, frame: &CanFrame) -> u32 {
        frame_bits(frame, self.stuffing)
    }

    /// Time on the wire in nanoseconds, rounded up so a frame never takes less than its bits.
    pub fn frame_duration_ns(&self, frame: &CanFrame) -> u64 {
        bits_to_ns(u64::from(self.frame_bits(frame)), self.bitrate)
    }

    /// Time on the wire in nanoseconds of a frame of `bits` bits (see
    /// [`BitTiming::frame_duration_ns`]).
    pub fn bits_duration_ns(&self, bits: u32) -> u64 {
        bits_to_ns(u64::from(bits), self.bitrate)
    }

    /// Time on the wire in microseconds (fractional at bitrates that do not divide 1 MHz).
    pub fn frame_duration_us(&self, frame: &CanFrame) -> f64 {
        f64::from(self.frame_bits(frame)) * 1e6 / f64::from(self.bitrate)
    }
}

fn bits_to_ns(bits: u64, bitrate: u32) -> u64 {
    let rate = u64::from(bitrate);
    (bits * 1_000_000_000).div_ceil(rate)
}

/// Error frames are not arbitrated frames; they are timed like extended data frames.
fn is_extended_format(frame: &CanFrame) -> bool {
    frame.id().is_extended()
}

fn payload_bits(frame: &CanFrame) -> u32 {
    // At most 8 bytes, so at most 64 bits.
    8 * frame.payload_len() as u32
}

/// The bits from SOF through the CRC sequence, the part that is subject to stuffing: at most
/// 118 bits (extended identifier, 8 data bytes), packed into one integer with the first bit
/// most significant, so timing a frame allocates nothing.
#[derive(Clone, Copy, Default)]
struct BitSeq {
    bits: u128,
    len: u32,
}

impl BitSeq {
    /// Appends the low `width` bits of `value`, most significant first.
    fn push(&mut self, value: u64, width: u32) {
        let mask = if width >= 64 { u64::MAX } else { (1u64 << width) - 1 };
        self.bits = (self.bits << width) | u128::from(value & mask);
        self.len += width;
    }

    fn push_bit(&mut self, bit: bool) {
        self.push(u64::from(bit), 1);
    }

    /// The bits in wire order (the tests compare with the bitwise definitions).
    #[cfg(test)]
    fn iter(self) -> impl Iterator<Item = bool> {
        (0..self.len).rev().map(move |i| (self.bits >> i) & 1 == 1)
    }
}

fn stuffed_region(frame: &CanFrame) -> BitSeq {
    let mut bits = BitSeq::default();
    let rtr = frame.kind() == FrameKind::Remote;
    bits.push_bit(false); // SOF (dominant)
    match frame.id() {
        CanId::Standard(id) => {
            bits.push(u64::from(id), 11);
            bits.push_bit(rtr);
            bits.push_bit(false); // IDE
            bits.push_bit(false); // r0
        }
        CanId::Extended(id) => {
            bits.push(u64::from(id >> 18), 11);
            bits.push_bit(true); // SRR (recessive)
            bits.push_bit(true); // IDE
            bits.push(u64::from(id & 0x3FFFF), 18);
            bits.push_bit(rtr);
            bits.push_bit(false); // r1
            bits.push_bit(false); // r0
        }
    }
    bits.push(frame.len() as u64, 4);
    for b in frame.data() {
        bits.push(u64::from(*b), 8);
    }
    let crc = bits.crc15();
    bits.push(u64::from(crc), 15);
    bits
}

// Timing every frame of a simulation bit by bit was a twentieth of a 10x10 run, so the CRC
// and the stuff-bit count go a byte at a time through tables derived from the bitwise
// definitions below (which stay the reference: the tests compare the two).

/// One CRC-15 step (polynomial 0x4599, MSB first).
fn crc15_step(crc: u16, bit: bool) -> u16 {
    let top = (crc >> 14) & 1 == 1;
    let crc = (crc << 1) & 0x7FFF;
    if bit != top { crc ^ 0x4599 } else { crc }
}

/// The stuffing state after some bits: 0 before any bit, else the last bit and the length
/// of its run (1-4; a run of five is stuffed and restarts).
fn stuff_step(state: u8, bit: bool) -> (u32, u8) {
    let (mut last, mut run) = match state {
        0 => (None, 0),
        s => (Some((s - 1) / 4 == 1), (s - 1) % 4 + 1),
    };
    if Some(bit) == last {
        run += 1;
    } else {
        (last, run) = (Some(bit), 1);
    }
    let mut stuffed = 0;
    if run == 5 {
        (stuffed, last, run) = (1, Some(!bit), 1);
    }
    let b = u8::from(last.unwrap_or(false));
    (stuffed, 1 + b * 4 + (run - 1))
}

/// CRC of eight more bits: `table[(crc >> 7) ^ byte]` (the standard byte-wise form).
fn crc15_table() -> &'static [u16; 256] {
    static TABLE: std::sync::OnceLock<[u16; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [0u16; 256];
        for (i, e) in t.iter_mut().enumerate() {
            let mut r = (i as u16) << 7;
            for _ in 0..8 {
                r = crc15_step(r, false);
            }
            *e = r;
        }
        t
    })
}

/// Stuff bits and state after eight more bits, by state and byte.
fn stuff_table() -> &'static [[(u8, u8); 256]; 9] {
    static TABLE: std::sync::OnceLock<[[(u8, u8); 256]; 9]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [[(0u8, 0u8); 256]; 9];
        for (state, row) in t.iter_mut().enumerate() {
            for (byte, e) in row.iter_mut().enumerate() {
                let (mut n, mut s) = (0, state as u8);
                for i in (0..8).rev() {
                    let (k, next) = stuff_step(s, (byte >> i) & 1 == 1);
                    n += k;
                    s = next;
                }
                *e = (n as u8, s);
            }
        }
        t
    })
}

impl BitSeq {
    /// The `k`-th whole byte from the start.
    fn byte(&self, k: u32) -> u8 {
        ((self.bits >> (self.len - 8 * (k + 1))) & 0xFF) as u8
    }

    /// The bits after the whole bytes, in order.
    fn tail(&self) -> impl Iterator<Item = bool> + '_ {
        (0..self.len % 8).rev().map(move |i| (self.bits >> i) & 1 == 1)
    }

    /// The CAN CRC-15 of the sequence.
    fn crc15(&self) -> u16 {
        let table = crc15_table();
        let mut crc = 0u16;
        for k in 0..self.len / 8 {
            let idx = usize::from(((crc >> 7) as u8) ^ self.byte(k));
            crc = ((crc << 8) & 0x7FFF) ^ table[idx];
        }
        self.tail().fold(crc, crc15_step)
    }

    /// The stuff bits a transmitter inserts into the sequence.
    fn stuff_bits(&self) -> u32 {
        let table = stuff_table();
        let (mut n, mut s) = (0u32, 0u8);
        for k in 0..self.len / 8 {
            let (add, next) = table[usize::from(s)][usize::from(self.byte(k))];
            n += u32::from(add);
            s = next;
        }
        for bit in self.tail() {
            let (add, next) = stuff_step(s, bit);
            n += add;
            s = next;
        }
        n
    }
}

/// CAN's CRC-15 (polynomial 0x4599, initial value 0) over a bit sequence, MSB first.
pub fn crc15(bits: &[bool]) -> u16 {
    crc15_of(bits.iter().copied())
}

fn crc15_of(bits: impl Iterator<Item = bool>) -> u16 {
    bits.fold(0, crc15_step)
}

/// Stuff bits a transmitter inserts into `bits`: after five equal bits in a row it sends one
/// complementary bit, which itself starts the next run.
pub fn count_stuff_bits(bits: &[bool]) -> u32 {
    count_stuff_bits_of(bits.iter().copied())
}

fn count_stuff_bits_of(bits: impl Iterator<Item = bool>) -> u32 {
    let mut stuffed = 0;
    let mut last: Option<bool> = None;
    let mut run = 0;
    for bit in bits {
        if Some(bit) == last {
            run += 1;
        } else {
            last = Some(bit);
            run = 1;
        }
        if run == 5 {
            stuffed += 1;
            last = Some(!bit);
            run = 1;
        }
    }
    stuffed
}

#[cfg(test)]
mod tests {
    use super::*;

    fn push_bits(out: &mut Vec<bool>, value: u64, width: u32) {
        for i in (0..width).rev() {
            out.push((value >> i) & 1 == 1);
        }
    }

    #[test]
    fn bytewise_crc_and_stuffing_agree_with_the_bitwise_definitions() {
        // Every frame shape: standard and extended ids, 0-8 bytes, pseudo-random contents
        // (runs of equal bits included).
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for n in 0..4000u32 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let len = (n % 9) as usize;
            let data: Vec<u8> = (0..len).map(|i| if n % 5 == 0 { 0 } else { (x >> (i * 8)) as u8 }).collect();
            let id = if n % 2 == 0 {
                CanId::Standard((x as u16) & 0x7FF)
            } else {
                CanId::Extended((x as u32) & 0x1FFF_FFFF)
            };
            let f = CanFrame::new(id, &data).unwrap();
            let seq = stuffed_region(&f);
            let bits: Vec<bool> = seq.iter().collect();
            let body = &bits[..bits.len() - 15];
            assert_eq!(crc15(body), stuffed_region_crc(&seq), "crc of frame {n}");
            assert_eq!(count_stuff_bits(&bits), seq.stuff_bits(), "stuffing of frame {n}");
        }
    }

    /// The CRC field at the end of a stuffed region.
    fn stuffed_region_crc(seq: &BitSeq) -> u16 {
        (seq.bits & 0x7FFF) as u16
    }

    fn bytes_to_bits(bytes: &[u8]) -> Vec<bool> {
        let mut v = Vec::new();
        for b in bytes {
            push_bits(&mut v, u64::from(*b), 8);
        }
        v
    }

    #[test]
    fn crc15_matches_the_catalogue_check_value() {
        // CRC-15/CAN check value for ASCII "123456789".
        assert_eq!(crc15(&bytes_to_bits(b"123456789")), 0x059E);
    }

    #[test]
    fn stuffing_counts_runs_of_five_including_stuff_bits() {
        assert_eq!(count_stuff_bits(&[false; 4]), 0);
        assert_eq!(count_stuff_bits(&[false; 5]), 1);
        // 5 zeros, stuff 1, then 4 more zeros make a run of 4 only: one stuff bit.
        assert_eq!(count_stuff_bits(&[false; 9]), 1);
        // The stuffed 1 begins a run, so 0000 0 [1] 1111 needs a second stuff bit.
        let mut bits = vec![false; 5];
        bits.extend([true; 4]);
        assert_eq!(count_stuff_bits(&bits), 2);
        assert_eq!(count_stuff_bits(&[true, false, true, false, true]), 0);
    }

    #[test]
    fn nominal_lengths_follow_the_spec() {
        let s8 = CanFrame::new(CanId::Standard(0x123), &[0; 8]).unwrap();
        let e8 = CanFrame::new(CanId::Extended(0x123), &[0; 8]).unwrap();
        let r4 = CanFrame::remote(CanId::Standard(0x123), 4).unwrap();
        assert_eq!(nominal_bits(&s8), 111);
        assert_eq!(nominal_bits(&e8), 131);
        assert_eq!(nominal_bits(&r4), 47);
        assert_eq!(worst_case_stuff_bits(&s8), 24);
        assert_eq!(worst_case_stuff_bits(&e8), 29);
        assert_eq!(frame_bits(&s8, Stuffing::WorstCase), 135);
        // The stuffed region plus the tail is the nominal length.
        assert_eq!(stuffed_region(&s8).len + UNSTUFFED_TAIL_BITS, 111);
        assert_eq!(stuffed_region(&e8).len + UNSTUFFED_TAIL_BITS, 131);
    }

    #[test]
    fn all_zero_frame_gets_many_stuff_bits_but_not_more_than_worst_case() {
        let z = CanFrame::new(CanId::Standard(0), &[0; 8]).unwrap();
        let n = actual_stuff_bits(&z);
        assert!(n > 15, "all-zero payload must stuff heavily, got {n}");
        assert!(n <= worst_case_stuff_bits(&z));
    }

    #[test]
    fn durations_at_one_megabit_are_bit_counts_in_microseconds() {
        let t = BitTiming::new(1_000_000, Stuffing::None).unwrap();
        let s8 = CanFrame::new(CanId::Standard(0x55), &[0x55; 8]).unwrap();
        assert_eq!(t.frame_duration_ns(&s8), 111_000);
        let slow = BitTiming::new(250_000, Stuffing::None).unwrap();
        assert_eq!(slow.frame_duration_ns(&s8), 444_000);
        assert!((slow.frame_duration_us(&s8) - 444.0).abs() < 1e-9);
        assert!(BitTiming::new(0, Stuffing::Actual).is_none());
    }
}
