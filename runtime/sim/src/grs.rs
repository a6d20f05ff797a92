//! Structure files (`.grs`): the Global Reference Structure drawn floor by floor
//! (testbed.md section 2), parsed with a diagnostic (file:line:col) for every error kind.

use crate::geometry::{Elem, ElemKind};
use ccl_lang::diagnostic::{Diagnostic, clip};
use ccl_lang::source::{FileId, Span};
use std::collections::BTreeSet;

/// One floor: a set of lattice elements.
pub type Floor = BTreeSet<Elem>;

/// A parsed structure.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Grs {
    /// The testbed size the drawing is for (rows, cols).
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Floors, bottom first.
    pub floors: Vec<Floor>,
    /// Where each element was drawn (for diagnostics): (element, floor, span).
    pub origins: Vec<(Elem, usize, Span)>,
}

impl Grs {
    /// The span where `e` on `floor` was drawn.
    pub fn origin(&self, floor: usize, e: Elem) -> Option<Span> {
        self.origins.iter().find(|(x, f, _)| *x == e && *f == floor).map(|(_, _, s)| *s)
    }

    /// Total number of elements over all floors.
    pub fn element_count(&self) -> usize {
        self.floors.iter().map(BTreeSet::len).sum()
    }
}

fn err(file: FileId, off: usize, len: usize, msg: impl Into<String>) -> Diagnostic {
    Diagnostic::error(Span::new(file, off, off + len.max(1)), msg)
}

/// Parses a `.grs` file.
pub fn parse(file: FileId, text: &str) -> Result<Grs, Diagnostic> {
    // Lines with their byte offsets.
    let mut lines: Vec<(usize, &str)> = Vec::new();
    let mut off = 0;
    for l in text.split_inclusive('\n') {
        lines.push((off, l.trim_end_matches(['\n', '\r'])));
        off += l.len();
    }
    let strip_comment = |l: &str| -> String {
        match l.find('#') {
            Some(i) => l[..i].to_string(),
            None => l.to_string(),
        }
    };
    let mut i = 0;
    // Header: comments and blank lines, then `testbed RxC`.
    let (rows, cols) = loop {
        let Some((o, l)) = lines.get(i).copied() else {
            return Err(err(file, text.len().saturating_sub(1), 1, "missing `testbed ROWSxCOLS` line")
                .with_hint("start the file with e.g. `testbed 3x3`"));
        };
        i += 1;
        let body = strip_comment(l);
        let t = body.trim();
        if t.is_empty() {
            continue;
        }
        let Some(size) = t.strip_prefix("testbed") else {
            return Err(err(
                file,
                o + (l.len() - l.trim_start().len()),
                t.len(),
                format!("expected `testbed ROWSxCOLS`, found `{}`", clip(t, 60)),
            ));
        };
        let at = o + l.find(size.trim()).unwrap_or(0);
        match crate::map::TestbedMap::parse_dims(size) {
            Ok(d) => break d,
            Err(m) => return Err(err(file, at, size.trim().len(), m)),
        }
    };
    let height = 2 * rows + 1;
    let width = 4 * cols + 1;
    let mut floors = Vec::new();
    let mut origins = Vec::new();
    while i < lines.len() {
        let (o, l) = lines[i];
        i += 1;
        let body = strip_comment(l);
        let t = body.trim();
        if t.is_empty() {
            continue;
        }
        if t != "floor" {
            return Err(err(
                file,
                o + (l.len() - l.trim_start().len()),
                t.len(),
                format!("expected `floor`, found `{}`", clip(t, 60)),
            )
            .with_hint(format!("each floor starts with a `floor` line followed by {height} drawing lines")));
        }
        let floor_idx = floors.len();
        let mut drawing: Vec<(usize, &str)> = Vec::new();
        while drawing.len() < height {
            let Some(&(o2, l2)) = lines.get(i) else { break };
            if l2.trim_start().starts_with('#') {
                i += 1;
                continue;
            }
            if l2.trim() == "floor" {
                break;
            }
            drawing.push((o2, l2));
            i += 1;
        }
        if drawing.len() < height {
            let at = drawing.last().map_or(o, |(o2, l2)| o2 + l2.len());
            return Err(err(
                file,
                at,
                1,
                format!(
                    "floor {} has {} drawing lines; a {rows}x{cols} testbed needs {height}",
                    floor_idx + 1,
                    drawing.len()
                ),
            ));
        }
        let mut elems = BTreeSet::new();
        for (row, (lo, line)) in drawing.iter().enumerate() {
            let chars: Vec<(usize, char)> = line.char_indices().collect();
            if chars.len() > width {
                let (bi, _) = chars[width];
                return Err(err(
                    file,
                    lo + bi,
                    line.len() - bi,
                    format!(
                        "drawing line is {} characters wide; a testbed with {cols} columns allows {width}",
                        chars.len()
                    ),
                )
                .with_hint("the structure does not fit the testbed"));
            }
            for (col, (bi, ch)) in chars.iter().copied().enumerate() {
                let at = lo + bi;
                let (px, py) = (col % 2 == 0, row % 2 == 0);
                let x = (col / 2) as i32;
                let y = (row / 2) as i32;
                let elem = match (ch, px, py) {
                    (' ' | '.', _, _) => None,
                    ('o' | 'O', true, true) => Some(Elem { kind: ElemKind::Node, x, y }),
                    ('-', false, true) => Some(Elem { kind: ElemKind::HTruss, x, y }),
                    ('|', true, false) => Some(Elem { kind: ElemKind::VTruss, x, y }),
                    ('o' | 'O', _, _) => {
                        return Err(err(
                            file,
                            at,
                            1,
                            "a node must be at a lattice point (even line, even column of the drawing)",
                        ));
                    }
                    ('-', _, _) => {
                        return Err(err(file, at, 1, "a horizontal truss must be between two lattice points of a row"));
                    }
                    ('|', _, _) => {
                        return Err(err(
                            file,
                            at,
                            1,
                            "a vertical truss must be between two lattice points of a column",
                        ));
                    }
                    (other, _, _) => {
                        return Err(err(
                            file,
                            at,
                            other.len_utf8(),
                            format!("unknown character {other:?} in a structure drawing"),
                        )
                        .with_hint("use o for a node, - and | for trusses, . or space for nothing"));
                    }
                };
                if let Some(e) = elem {
                    elems.insert(e);
                    origins.push((e, floor_idx, Span::new(file, at, at + 1)));
                }
            }
        }
        floors.push(elems);
    }
    if floors.is_empty() {
        return Err(
            err(file, text.len().saturating_sub(1), 1, "the structure has no floors").with_hint("add a `floor` block")
        );
    }
    Ok(Grs { rows, cols, floors, origins })
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = "# comment lines start with '#'\ntestbed 2x2            # rows x cols\nfloor\no-o-o-o-o\n|   |   |\no-o-o-o-o\n|       |\no-o-o-o-o\nfloor\no-o-o . .\n|   |\no-o-o . .\n. . . . .\n. . . . .\n";

    #[test]
    fn the_example_of_the_spec_parses() {
        let g = parse(FileId(0), EXAMPLE).unwrap();
        assert_eq!((g.rows, g.cols), (2, 2));
        assert_eq!(g.floors.len(), 2);
        let nodes = g.floors[0].iter().filter(|e| e.kind == ElemKind::Node).count();
        assert_eq!(nodes, 15);
        assert_eq!(g.floors[0].iter().filter(|e| e.kind == ElemKind::VTruss).count(), 5);
        assert_eq!(g.floors[1].len(), 4 + 2 + 4 + 2);
    }

    #[test]
    fn errors_name_line_and_column() {
        let mut map = ccl_lang::SourceMap::new();
        let text = "testbed 1x1\nfloor\no-o-o\n| x |\no-o-o\n";
        let f = map.add("s.grs", text);
        let e = parse(f, text).unwrap_err();
        assert!(e.message.contains("unknown character 'x'"), "{}", e.message);
        assert_eq!(map.location(e.primary_span().unwrap()), "s.grs:4:3");
        let text = "testbed 1x1\nfloor\no-o-o-o\n|   |\no-o-o\n";
        let e = parse(f, text).unwrap_err();
        assert!(e.message.contains("wide"), "{}", e.message);
        assert!(parse(f, "testbed 1x1\nfloor\no\n").unwrap_err().message.contains("drawing lines"));
        assert!(parse(f, "testbad 1x1\n").unwrap_err().message.contains("expected `testbed"));
        assert!(parse(f, "testbed 0x1\n").unwrap_err().message.contains("no tiles"));
        // A product that wraps is still too many tiles.
        assert!(parse(f, "testbed 9223372036854775808x2\n").unwrap_err().message.contains("more than 511"));
        assert!(parse(f, &format!("testbed {}x2\n", "9".repeat(300))).unwrap_err().message.len() < 100);
    }
}
