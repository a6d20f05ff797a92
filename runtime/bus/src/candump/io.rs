//! Reading and writing candump log files.

use std::io::{self, BufRead, Read, Write};

use super::{CandumpError, LogEntry, format_line, parse_line};
use crate::error::{BusError, io_reason};
use crate::frame::CanFrame;

/// Writes candump log lines to any `Write`.
#[derive(Debug)]
pub struct CandumpWriter<W: Write> {
    out: W,
}

impl<W: Write> CandumpWriter<W> {
    /// A writer appending to `out`.
    pub fn new(out: W) -> Self {
        CandumpWriter { out }
    }

    /// Writes one line for `frame` seen on `iface` at `timestamp_us`.
    pub fn write_frame(&mut self, timestamp_us: u64, iface: &str, frame: &CanFrame) -> io::Result<()> {
        writeln!(self.out, "{}", format_line(timestamp_us, iface, frame))
    }

    /// Writes one parsed entry back out.
    pub fn write_entry(&mut self, entry: &LogEntry) -> io::Result<()> {
        self.write_frame(entry.timestamp_us, &entry.iface, &entry.frame)
    }

    /// Flushes the underlying writer.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// The underlying writer.
    pub fn get_mut(&mut self) -> &mut W {
        &mut self.out
    }

    /// Unwraps the writer.
    pub fn into_inner(self) -> W {
        self.out
    }
}

/// The longest log line read (a candump line is under 100 bytes).
pub const MAX_LINE_BYTES: u64 = 4096;

/// The most lines a log may have (a day of a busy bus).
pub const MAX_LOG_LINES: usize = 50_000_000;

/// Reads log entries line by line; blank lines are skipped. A line longer than
/// [`MAX_LINE_BYTES`] (or one that never ends, like `/dev/zero`) is an error.
#[derive(Debug)]
pub struct CandumpReader<R: BufRead> {
    input: R,
    line: usize,
    failed: bool,
}

impl<R: BufRead> CandumpReader<R> {
    /// A reader over `input`.
    pub fn new(input: R) -> Self {
        CandumpReader { input, line: 0, failed: false }
    }
}

impl<R: BufRead> Iterator for CandumpReader<R> {
    type Item = Result<LogEntry, CandumpError>;

    /// Stops after the first error: a read error or a bad line makes the rest suspect.
    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        loop {
            let mut buf = String::new();
            self.line += 1;
            let err = |column, reason| CandumpError { file: None, line: self.line, column, reason };
            if self.line > MAX_LOG_LINES {
                self.failed = true;
                return Some(Err(err(1, format!("the log has more than {MAX_LOG_LINES} lines"))));
            }
            match self.input.by_ref().take(MAX_LINE_BYTES + 1).read_line(&mut buf) {
                Ok(0) => return None,
                Ok(n) if n as u64 > MAX_LINE_BYTES => {
                    self.failed = true;
                    return Some(Err(err(1, format!("the line is longer than {MAX_LINE_BYTES} bytes"))));
                }
                Ok(_) => {}
                Err(e) => {
                    self.failed = true;
                    return Some(Err(err(1, format!("cannot read: {}", io_reason(&e)))));
                }
            }
            let text = buf.trim_end_matches(['\n', '\r']);
            if text.trim().is_empty() {
                continue;
            }
            let result = parse_line(text).map_err(|(column, reason)| err(column, reason));
            self.failed = result.is_err();
            return Some(result);
        }
    }
}

/// Parses a whole log held in memory.
pub fn parse_log(text: &str) -> Result<Vec<LogEntry>, CandumpError> {
    CandumpReader::new(text.as_bytes()).collect()
}

/// Reads and parses a log file; errors name the file (and line and column).
pub fn read_log_file(path: &std::path::Path) -> Result<Vec<LogEntry>, BusError> {
    let shown = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|e| BusError::File {
        op: "open",
        path: shown.clone(),
        reason: io_reason(&e),
    })?;
    CandumpReader::new(io::BufReader::new(file))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| BusError::Log(e.in_file(&shown)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::CanId;

    #[test]
    fn writer_and_reader_round_trip_with_line_numbers_on_error() {
        let mut w = CandumpWriter::new(Vec::new());
        let f = CanFrame::new(CanId::Standard(0x42), &[1, 2, 3]).unwrap();
        w.write_frame(1_500_000, "arm0", &f).unwrap();
        w.write_frame(2_000_001, "arm0", &f).unwrap();
        let text = String::from_utf8(w.into_inner()).unwrap();
        assert_eq!(text, "(1.500000) arm0 042#010203\n(2.000001) arm0 042#010203\n");
        let entries = parse_log(&text).unwrap();
        assert_eq!(entries.len(), 2);
        assert_eq!(entries[1].timestamp_us, 2_000_001);
        assert_eq!(entries[1].frame, f);

        let bad = format!("{text}\n(3.000000) arm0 042#0102X3\n");
        let e = parse_log(&bad).unwrap_err();
        assert_eq!((e.line, e.column), (4, 25));
        assert_eq!(e.to_string(), "line 4, column 25: 'X' is not a hex digit");
        assert_eq!(e.in_file("t.log").to_string(), "t.log:4:25: 'X' is not a hex digit");
    }

    #[test]
    fn missing_file_is_named() {
        let e = read_log_file(std::path::Path::new("/nonexistent/x.log")).unwrap_err();
        assert_eq!(e.to_string(), "cannot open '/nonexistent/x.log': not found");
    }
}
