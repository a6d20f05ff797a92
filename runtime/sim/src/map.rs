//! Testbed maps: which tiles exist (`--testbed RxC`, or `--map FILE` drawn with `#` and `.`).

use ccl_lang::diagnostic::{Diagnostic, clip};
use ccl_lang::source::{FileId, Span};

/// The tiles of a testbed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TestbedMap {
    /// Rows (row 0 is the back, row `rows - 1` the front).
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    present: Vec<bool>,
}

impl TestbedMap {
    /// A full `rows x cols` testbed.
    pub fn rect(rows: usize, cols: usize) -> TestbedMap {
        TestbedMap { rows, cols, present: vec![true; rows * cols] }
    }

    /// A map from rows of presence flags (all rows as long as the longest).
    pub fn from_rows(rows: &[Vec<bool>]) -> TestbedMap {
        let cols = rows.iter().map(Vec::len).max().unwrap_or(0);
        let mut present = vec![false; rows.len() * cols];
        for (r, row) in rows.iter().enumerate() {
            for (c, p) in row.iter().enumerate() {
                present[r * cols + c] = *p;
            }
        }
        TestbedMap { rows: rows.len(), cols, present }
    }

    /// Parses `RxC` (e.g. `3x3`).
    pub fn parse_dims(s: &str) -> Result<(usize, usize), String> {
        let (r, c) = s
            .trim()
            .split_once(['x', 'X'])
            .ok_or_else(|| format!("testbed size '{}' is not ROWSxCOLS, e.g. 3x3", clip(s, 20)))?;
        let number = |t: &str, what: &str| -> Result<usize, String> {
            let t = t.trim();
            if !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit()) {
                // Too many digits for a number is too many tiles, not "not a number".
                Ok(t.parse().unwrap_or(usize::MAX))
            } else {
                Err(format!("testbed {what} '{}' is not a number", clip(t, 20)))
            }
        };
        let (r, c) = (number(r, "rows")?, number(c, "columns")?);
        if r == 0 || c == 0 {
            return Err(format!("testbed size {r}x{c} has no tiles"));
        }
        if r.checked_mul(c).is_none_or(|n| n > 511) {
            if r > 511 || c > 511 {
                return Err("testbed size has more than 511 tiles (tile ids are 9 bits)".to_string());
            }
            return Err(format!("testbed size {r}x{c} has more than 511 tiles (tile ids are 9 bits)"));
        }
        Ok((r, c))
    }

    /// Parses a map file: one line per row, `#` a tile, `.` (or space) none, `//`-free; lines
    /// starting with `;` or empty trailing lines are ignored.
    pub fn parse(file: FileId, text: &str) -> Result<TestbedMap, Diagnostic> {
        let mut rows = Vec::new();
        let mut offset = 0usize;
        for line in text.split_inclusive('\n') {
            let body = line.trim_end_matches(['\n', '\r']);
            let start = offset;
            offset += line.len();
            if body.trim_start().starts_with(';') || body.trim_start().starts_with("//") {
                continue;
            }
            let mut row = Vec::new();
            // Trailing places without a tile change nothing.
            let body = body.trim_end_matches(['.', ' ']);
            for (i, ch) in body.char_indices() {
                match ch {
                    '#' => row.push(true),
                    '.' | ' ' => row.push(false),
                    other => {
                        return Err(Diagnostic::error(
                            Span::new(file, start + i, start + i + other.len_utf8()),
                            format!("unknown character {other:?} in a testbed map"),
                        )
                        .with_hint("draw a tile with # and no tile with ."));
                    }
                }
            }
            rows.push(row);
        }
        while rows.last().is_some_and(|r| r.iter().all(|p| !p)) {
            rows.pop();
        }
        // Tile ids are `row * columns + column` in 9 bits: a drawing whose rows by columns
        // exceed 511 places cannot be numbered (and is refused before it is laid out).
        let cols = rows.iter().map(Vec::len).max().unwrap_or(0);
        if rows.len().checked_mul(cols).is_none_or(|n| n > 511) {
            return Err(Diagnostic::error(
                Span::new(file, 0, text.len().min(1)),
                format!("the testbed map spans {} rows and {cols} columns, more than 511 places", rows.len()),
            )
            .with_hint("tile ids are row * columns + column in 9 bits; trim the empty places"));
        }
        let map = TestbedMap::from_rows(&rows);
        if map.rows == 0 || map.present.iter().all(|p| !p) {
            return Err(Diagnostic::error(Span::new(file, 0, text.len().min(1)), "the testbed map has no tiles"));
        }
        if map.present.iter().filter(|p| **p).count() > 511 {
            return Err(Diagnostic::error(Span::new(file, 0, 0), "the testbed map has more than 511 tiles"));
        }
        Ok(map)
    }

    /// True when tile `(r, c)` exists.
    pub fn exists(&self, r: i32, c: i32) -> bool {
        r >= 0
            && c >= 0
            && (r as usize) < self.rows
            && (c as usize) < self.cols
            && self.present[r as usize * self.cols + c as usize]
    }

    /// Tile id `r * C + c`.
    pub fn id(&self, r: i32, c: i32) -> u16 {
        (r as usize * self.cols + c as usize) as u16
    }

    /// All existing tiles in id order.
    pub fn tiles(&self) -> Vec<(i32, i32)> {
        let mut v = Vec::new();
        for r in 0..self.rows as i32 {
            for c in 0..self.cols as i32 {
                if self.exists(r, c) {
                    v.push((r, c));
                }
            }
        }
        v
    }

    /// Number of existing tiles.
    pub fn tile_count(&self) -> usize {
        self.present.iter().filter(|p| **p).count()
    }

    /// The front tile of column `c` (where its feeder is), if the column has tiles.
    pub fn front_of_column(&self, c: i32) -> Option<i32> {
        (0..self.rows as i32).rev().find(|&r| self.exists(r, c))
    }

    /// The back-most tile of column `c`.
    pub fn back_of_column(&self, c: i32) -> Option<i32> {
        (0..self.rows as i32).find(|&r| self.exists(r, c))
    }

    /// Precondition 1: each column is one contiguous run of tiles ending at the front row.
    pub fn check_complete(&self) -> Result<(), String> {
        for c in 0..self.cols as i32 {
            let Some(back) = self.back_of_column(c) else { continue };
            for r in back..self.rows as i32 {
                if !self.exists(r, c) {
                    let front = self.front_of_column(c).unwrap_or(r);
                    return Err(if front < self.rows as i32 - 1 && (r > front) {
                        format!(
                            "column {c} does not reach the entry face (row {}): tile ({r},{c}) is missing",
                            self.rows - 1
                        )
                    } else {
                        format!("the testbed is not complete: tile ({r},{c}) is missing between tiles of column {c}")
                    });
                }
            }
        }
        Ok(())
    }
}
