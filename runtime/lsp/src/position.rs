//! Byte offsets and spans to LSP positions, ranges and locations (UTF-16 columns).

use crate::analysis::{Analysis, Origin};
use ccl_lang::source::{SourceFile, Span};
use lsp_types::{Location, Position, Range};
use std::path::PathBuf;

/// The LSP position of a byte offset.
pub fn position(file: &SourceFile, offset: usize) -> Position {
    let (line, col) = file.utf16_position(offset);
    Position { line: line as u32, character: col as u32 }
}

/// The byte offset of an LSP position (clamped to the text).
pub fn offset(file: &SourceFile, pos: Position) -> usize {
    file.offset_of_utf16(pos.line as usize, pos.character as usize).min(file.text.len())
}

/// The LSP range of a span inside `file`.
pub fn range(file: &SourceFile, span: Span) -> Range {
    Range { start: position(file, span.start as usize), end: position(file, span.end as usize) }
}

/// The path of a bundled library inside this source tree, when it is there (a development
/// checkout); the binary's copy has no file of its own.
pub fn bundled_path(name: &str) -> Option<PathBuf> {
    let p = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../stdlib")).join(name);
    p.is_file().then(|| std::fs::canonicalize(&p).unwrap_or(p))
}

/// The file of an origin, if it has one on disk.
pub fn origin_path(o: &Origin) -> Option<PathBuf> {
    match o {
        Origin::Disk(p) => Some(p.clone()),
        Origin::Bundled(n) => bundled_path(n),
        Origin::Unsaved => None,
    }
}

/// Where a span of any loaded file is, as an LSP location. The root document keeps its own URI.
pub fn location(a: &Analysis, root_uri: &lsp_types::Uri, span: Span) -> Option<Location> {
    let file = a.map.try_get(span.file)?;
    let uri = if span.file == a.root {
        root_uri.clone()
    } else {
        crate::uri::from_path(&origin_path(a.origins.get(&span.file)?)?)?
    };
    Some(Location { uri, range: range(file, span) })
}
