//! The can-utils candump log format (bus.md section 4): `(1735270496.916858) can0 123#DEADBEEF`.
//!
//! Frames are written as candump/cansend do: identifiers in 3 hex digits (standard) or 8
//! (extended), uppercase hex data, remote frames as `123#R` or `123#R4`, error frames as the
//! 8-digit `canid_t` with the error flag (`20000004#...`). The parser also accepts lowercase
//! hex, `.` between data bytes (cansend syntax) and a trailing `R`/`T` direction field that
//! newer candump versions write; CAN FD (`##`) is rejected since the buses are classic CAN.

mod io;
mod trace;

use std::fmt;

use thiserror::Error;

pub use io::{CandumpReader, CandumpWriter, parse_log, read_log_file};
pub use trace::{ReplayOptions, TraceRecorder, replay};

use crate::frame::{CAN_ERR_FLAG, CanFrame, CanId, FrameKind, MAX_EXTENDED_ID};

/// A frame string (`123#DEADBEEF`) that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("bad frame '{text}': {reason} (column {column})")]
pub struct FrameSyntaxError {
    /// The frame string as given.
    pub text: String,
    /// 1-based character position of the problem within `text`.
    pub column: usize,
    /// What is wrong.
    pub reason: String,
}

/// A candump log line that does not parse, with its position.
///
/// Displays as `FILE:LINE:COLUMN: REASON`, or `line LINE, column COLUMN: REASON` without a file.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub struct CandumpError {
    /// The file, when known.
    pub file: Option<String>,
    /// 1-based line number.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for CandumpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.file {
            Some(file) => write!(f, "{file}:{}:{}: {}", self.line, self.column, self.reason),
            None => write!(f, "line {}, column {}: {}", self.line, self.column, self.reason),
        }
    }
}

impl CandumpError {
    /// The same error attributed to `file`.
    pub fn in_file(self, file: &str) -> Self {
        CandumpError { file: Some(file.to_string()), ..self }
    }
}

/// One line of a candump log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogEntry {
    /// Timestamp in microseconds (seconds since the epoch, or since the start of a simulated run).
    pub timestamp_us: u64,
    /// Interface name field.
    pub iface: String,
    /// The frame.
    pub frame: CanFrame,
}

/// A frame in candump syntax, e.g. `123#DEADBEEF`, `12345678#01`, `7FF#R4`.
pub fn format_frame(frame: &CanFrame) -> String {
    let mut s = match frame.kind() {
        FrameKind::Error => format!("{:08X}", frame.canid()),
        FrameKind::Data | FrameKind::Remote => frame.id().to_string(),
    };
    s.push('#');
    if frame.is_remote() {
        s.push('R');
        if !frame.is_empty() {
            s.push_str(&frame.len().to_string());
        }
    } else {
        for b in frame.data() {
            s.push_str(&format!("{b:02X}"));
        }
    }
    s
}

/// One log line (without newline): `(SECONDS.MICROS) IFACE FRAME`, exactly six decimals.
pub fn format_line(timestamp_us: u64, iface: &str, frame: &CanFrame) -> String {
    format!("({}.{:06}) {} {}", timestamp_us / 1_000_000, timestamp_us % 1_000_000, iface, format_frame(frame))
}

/// Parses a frame in candump/cansend syntax.
pub fn parse_frame(text: &str) -> Result<CanFrame, FrameSyntaxError> {
    let err = |byte: usize, reason: String| FrameSyntaxError {
        text: text.to_string(),
        column: text.get(..byte).map_or(byte, |p| p.chars().count()) + 1,
        reason,
    };
    let Some(hash) = text.find('#') else {
        return Err(err(text.len(), "missing '#' after the identifier".into()));
    };
    let id_text = &text[..hash];
    if let Some(i) = id_text.find(|c: char| !c.is_ascii_hexdigit()) {
        return Err(err(i, format!("'{}' is not a hex digit", char_at(id_text, i))));
    }
    let value = u32::from_str_radix(id_text, 16).ok();
    let (id, is_error) = match (id_text.len(), value) {
        (3, Some(v)) if v <= 0x7FF => (CanId::Standard(v as u16), false),
        (3, Some(v)) => {
            return Err(err(0, format!("standard id 0x{v:03X} exceeds 0x7FF")));
        }
        (8, Some(v)) if v <= MAX_EXTENDED_ID => (CanId::Extended(v), false),
        (8, Some(v)) if v & !MAX_EXTENDED_ID == CAN_ERR_FLAG => (CanId::Extended(v & MAX_EXTENDED_ID), true),
        (8, Some(v)) => {
            return Err(err(0, format!("extended id 0x{v:08X} exceeds 0x1FFFFFFF")));
        }
        (0, _) => return Err(err(0, "missing identifier before '#'".into())),
        (n, _) => {
            return Err(err(0, format!("identifier has {n} hex digits; expected 3 (standard) or 8 (extended)")));
        }
    };
    let body = &text[hash + 1..];
    let body_at = hash + 1;
    if body.starts_with('#') {
        return Err(err(body_at, "CAN FD frames ('##') are not supported".into()));
    }
    if let Some(rest) = body.strip_prefix(['R', 'r']) {
        if is_error {
            return Err(err(body_at, "an error frame cannot be remote".into()));
        }
        let len = match rest {
            "" => 0,
            d if d.len() == 1 && matches!(d.as_bytes()[0], b'0'..=b'8') => usize::from(d.as_bytes()[0] - b'0'),
            _ => {
                return Err(err(body_at + 1, format!("remote length '{rest}' is not a digit 0-8")));
            }
        };
        return CanFrame::remote(id, len).map_err(|e| err(body_at, e.to_string()));
    }
    let data = parse_data(body).map_err(|(i, reason)| err(body_at + i, reason))?;
    let frame = if is_error { CanFrame::error(id.raw(), &data) } else { CanFrame::new(id, &data) };
    frame.map_err(|e| err(body_at, e.to_string()))
}

/// Hex byte pairs, optionally separated by single dots; errors carry a byte offset.
fn parse_data(body: &str) -> Result<Vec<u8>, (usize, String)> {
    let bytes = body.as_bytes();
    let mut data = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'.' && i > 0 && i + 1 < bytes.len() && bytes[i - 1] != b'.' {
            i += 1;
            continue;
        }
        let hi = hex_value(bytes[i]).ok_or_else(|| (i, bad_char(body, i)))?;
        let Some(&lo_byte) = bytes.get(i + 1) else {
            return Err((i, "data has an odd number of hex digits".into()));
        };
        let lo = hex_value(lo_byte).ok_or_else(|| (i + 1, bad_char(body, i + 1)))?;
        if data.len() == 8 {
            return Err((i, "more than 8 data bytes".into()));
        }
        data.push(hi << 4 | lo);
        i += 2;
    }
    Ok(data)
}

fn hex_value(b: u8) -> Option<u8> {
    (b as char).to_digit(16).map(|d| d as u8)
}

fn char_at(s: &str, byte: usize) -> char {
    s.get(byte..).and_then(|r| r.chars().next()).unwrap_or('?')
}

fn bad_char(s: &str, byte: usize) -> String {
    format!("'{}' is not a hex digit", char_at(s, byte))
}

/// Parses one log line; errors carry a column, the caller adds the line number.
pub fn parse_line(line: &str) -> Result<LogEntry, (usize, String)> {
    let fields = split_fields(line);
    let Some(&(ts_at, ts)) = fields.first() else {
        return Err((1, "empty line".into()));
    };
    let timestamp_us = parse_timestamp(ts).map_err(|(i, r)| (ts_at + i, r))?;
    let Some(&(_, iface)) = fields.get(1) else {
        return Err((line.len() + 1, "missing interface name".into()));
    };
    let Some(&(frame_at, frame_text)) = fields.get(2) else {
        return Err((line.len() + 1, "missing frame".into()));
    };
    let frame = parse_frame(frame_text).map_err(|e| (frame_at + e.column - 1, e.reason))?;
    match fields.get(3) {
        None => {}
        Some(&(_, "R" | "T")) if fields.len() == 4 => {}
        Some(&(at, extra)) => return Err((at, format!("unexpected '{extra}' after the frame"))),
    }
    Ok(LogEntry { timestamp_us, iface: iface.to_string(), frame })
}

/// Whitespace-separated fields with their 1-based starting columns.
fn split_fields(line: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    for (i, c) in line.char_indices() {
        match (c.is_whitespace(), start) {
            (true, Some(s)) => {
                out.push((column(line, s), &line[s..i]));
                start = None;
            }
            (false, None) => start = Some(i),
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((column(line, s), &line[s..]));
    }
    out
}

fn column(line: &str, byte: usize) -> usize {
    line[..byte].chars().count() + 1
}

/// `(SECONDS.MICROS)` with exactly six decimals; errors carry a 0-based offset.
fn parse_timestamp(ts: &str) -> Result<u64, (usize, String)> {
    let inner = ts.strip_prefix('(').ok_or((0, "timestamp must start with '('".to_string()))?;
    let inner = inner.strip_suffix(')').ok_or((ts.len() - 1, "timestamp must end with ')'".to_string()))?;
    let (secs, micros) =
        inner.split_once('.').ok_or((1, "timestamp must be SECONDS.MICROSECONDS with six decimals".to_string()))?;
    if secs.is_empty() || !secs.bytes().all(|b| b.is_ascii_digit()) {
        return Err((1, format!("'{secs}' is not a number of seconds")));
    }
    let frac_at = 2 + secs.len();
    if micros.len() != 6 || !micros.bytes().all(|b| b.is_ascii_digit()) {
        return Err((frac_at, format!("'{micros}' must be exactly six decimal digits")));
    }
    let too_big = || (1, format!("timestamp '{inner}' is too large"));
    let s: u64 = secs.parse().map_err(|_| too_big())?;
    let us: u64 = micros.parse().map_err(|_| too_big())?;
    s.checked_mul(1_000_000).and_then(|v| v.checked_add(us)).ok_or_else(too_big)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn std(id: u16, data: &[u8]) -> CanFrame {
        CanFrame::new(CanId::Standard(id), data).unwrap()
    }

    #[test]
    fn formats_like_candump() {
        assert_eq!(
            format_line(1_735_270_496_916_858, "can0", &std(0x123, &[0xDE, 0xAD, 0xBE, 0xEF])),
            "(1735270496.916858) can0 123#DEADBEEF"
        );
        let ext = CanFrame::new(CanId::Extended(0x1ABCDE), &[1, 2]).unwrap();
        assert_eq!(format_frame(&ext), "001ABCDE#0102");
        let r = CanFrame::remote(CanId::Standard(0x7FF), 4).unwrap();
        assert_eq!(format_frame(&r), "7FF#R4");
        let r0 = CanFrame::remote(CanId::Standard(0x7), 0).unwrap();
        assert_eq!(format_frame(&r0), "007#R");
        assert_eq!(format_frame(&std(0x1, &[])), "001#");
        assert_eq!(format_line(5, "sim", &std(1, &[])), "(0.000005) sim 001#");
        let e = CanFrame::error(0x4, &[0, 8, 0, 0, 0, 0, 0, 0]).unwrap();
        assert_eq!(format_frame(&e), "20000004#0008000000000000");
    }

    #[test]
    fn parses_frames_in_all_syntaxes() {
        assert_eq!(parse_frame("123#DEADBEEF").unwrap(), std(0x123, &[0xDE, 0xAD, 0xBE, 0xEF]));
        assert_eq!(parse_frame("123#de.ad.be.ef").unwrap(), std(0x123, &[0xDE, 0xAD, 0xBE, 0xEF]));
        assert_eq!(parse_frame("7FF#R4").unwrap(), CanFrame::remote(CanId::Standard(0x7FF), 4).unwrap());
        assert_eq!(parse_frame("001ABCDE#0102").unwrap(), CanFrame::new(CanId::Extended(0x1ABCDE), &[1, 2]).unwrap());
        assert!(parse_frame("20000004#0008000000000000").unwrap().is_error());
        assert_eq!(parse_frame("010#").unwrap(), std(0x10, &[]));
    }

    #[test]
    fn bad_frames_name_the_text_and_position() {
        let e = parse_frame("12G#00").unwrap_err();
        assert_eq!(e.column, 3);
        assert_eq!(e.to_string(), "bad frame '12G#00': 'G' is not a hex digit (column 3)");
        for (bad, col, needle) in [
            ("123DEAD", 8, "missing '#'"),
            ("12#00", 1, "2 hex digits"),
            ("800#00", 1, "exceeds 0x7FF"),
            ("123#ABC", 7, "odd number"),
            ("123#0011223344556677889", 21, "more than 8"),
            ("123#R9", 6, "not a digit 0-8"),
            ("123##100", 5, "CAN FD"),
            ("#00", 1, "missing identifier"),
            ("FFFFFFFF#", 1, "exceeds 0x1FFFFFFF"),
            ("123#0..1", 6, "'.'"),
        ] {
            let e = parse_frame(bad).unwrap_err();
            assert!(e.reason.contains(needle), "{bad}: {e}");
            assert_eq!(e.column, col, "{bad}: {e}");
            assert!(!e.to_string().contains('\n'));
        }
    }

    #[test]
    fn parses_log_lines_and_reports_columns() {
        let e = parse_line("(1735270496.916858) can0 123#DEADBEEF").unwrap();
        assert_eq!(e.timestamp_us, 1_735_270_496_916_858);
        assert_eq!(e.iface, "can0");
        assert!(parse_line("(0.000001) vcan0 123#00 R").is_ok());
        assert_eq!(parse_line("(0.01) can0 123#").unwrap_err().0, 4);
        assert_eq!(parse_line("0.000001 can0 123#").unwrap_err().0, 1);
        assert_eq!(parse_line("(0.000001) can0 12X#").unwrap_err().0, 19);
        assert!(parse_line("(0.000001) can0").unwrap_err().1.contains("missing frame"));
        assert!(parse_line("(0.000001) can0 1#1 x").is_err());
        let big = "(99999999999999999999.000000) can0 123#";
        assert!(parse_line(big).unwrap_err().1.contains("too large"));
    }
}
