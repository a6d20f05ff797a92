//! Source files, spans and line/column lookup.
//!
//! Every AST node carries a [`Span`]: a file id and a byte range. The [`SourceMap`] owns the text
//! of every loaded file so that diagnostics can be rendered long after parsing.

use std::fmt;
use std::rc::Rc;

/// Identifies one loaded source file inside a [`SourceMap`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct FileId(pub u32);

/// A byte range inside one source file.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Span {
    /// The file the range belongs to.
    pub file: FileId,
    /// Byte offset of the first character.
    pub start: u32,
    /// Byte offset one past the last character.
    pub end: u32,
}

impl Span {
    /// A span covering `start..end` of `file`.
    pub fn new(file: FileId, start: usize, end: usize) -> Span {
        Span { file, start: start as u32, end: end as u32 }
    }

    /// The smallest span covering both `self` and `other` (same file assumed).
    pub fn to(self, other: Span) -> Span {
        Span { file: self.file, start: self.start.min(other.start), end: self.end.max(other.end) }
    }

    /// The byte range as `usize`s.
    pub fn range(self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }
}

impl fmt::Debug for Span {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}@{}..{}", self.file.0, self.start, self.end)
    }
}

/// One source file: its display name and text, with a line index for line/column lookup.
#[derive(Debug, Clone)]
pub struct SourceFile {
    /// The name shown in diagnostics (usually the path as given).
    pub name: String,
    /// The full text (shared between the sessions that load the same bundled file, see
    /// [`shared_text`]).
    pub text: Rc<str>,
    line_starts: Vec<u32>,
}

thread_local! {
    /// The texts [`shared_text`] handed out, by content.
    static SHARED_TEXTS: std::cell::RefCell<std::collections::HashSet<Rc<str>>> = Default::default();
}

/// One allocation per distinct text on this thread: for files loaded again and again, such as
/// the tile program that every simulated tile's session loads (400 copies of 75 KB on 20x20).
/// The texts stay for the thread's life, so only a bounded set (bundled files) belongs here.
pub fn shared_text(text: &str) -> Rc<str> {
    SHARED_TEXTS.with(|t| {
        let mut t = t.borrow_mut();
        if let Some(r) = t.get(text) {
            return r.clone();
        }
        let r: Rc<str> = Rc::from(text);
        t.insert(r.clone());
        r
    })
}

impl SourceFile {
    /// Creates a file and indexes its lines.
    pub fn new(name: impl Into<String>, text: impl Into<Rc<str>>) -> SourceFile {
        let text = text.into();
        let mut line_starts = vec![0];
        line_starts.extend(text.match_indices('\n').map(|(i, _)| i as u32 + 1));
        SourceFile { name: name.into(), text, line_starts }
    }

    /// One-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let line = match self.line_starts.binary_search(&(offset as u32)) {
            Ok(i) => i,
            Err(i) => i - 1,
        };
        let start = self.line_starts[line] as usize;
        let col = self.text.get(start..offset).map_or(offset - start, |s| s.chars().count());
        (line + 1, col + 1)
    }

    /// Byte offset of a zero-based line and UTF-16 column (as used by the Language Server Protocol).
    pub fn offset_of_utf16(&self, line: usize, col: usize) -> usize {
        let Some(&start) = self.line_starts.get(line) else { return self.text.len() };
        let mut units = 0;
        for (i, ch) in self.text[start as usize..].char_indices() {
            if units >= col || ch == '\n' {
                return start as usize + i;
            }
            units += ch.len_utf16();
        }
        self.text.len()
    }

    /// Zero-based line and UTF-16 column of a byte offset (for the Language Server Protocol).
    pub fn utf16_position(&self, offset: usize) -> (usize, usize) {
        let (line, _) = self.line_col(offset);
        let start = self.line_starts[line - 1] as usize;
        let offset = offset.min(self.text.len());
        let col = self.text.get(start..offset).map_or(0, |s| s.encode_utf16().count());
        (line - 1, col)
    }

    /// Number of lines.
    pub fn line_count(&self) -> usize {
        self.line_starts.len()
    }
}

/// All files loaded by one compilation session, indexed by [`FileId`].
#[derive(Debug, Clone, Default)]
pub struct SourceMap {
    files: Vec<SourceFile>,
}

impl SourceMap {
    /// An empty map.
    pub fn new() -> SourceMap {
        SourceMap::default()
    }

    /// Adds a file and returns its id.
    pub fn add(&mut self, name: impl Into<String>, text: impl Into<Rc<str>>) -> FileId {
        self.files.push(SourceFile::new(name, text));
        FileId(self.files.len() as u32 - 1)
    }

    /// Adds a file whose text is shared with every other session of this thread that loads
    /// the same text ([`shared_text`]).
    pub fn add_shared(&mut self, name: impl Into<String>, text: &str) -> FileId {
        self.add(name, shared_text(text))
    }

    /// The file with this id. Panics on a foreign id, which is a programming error.
    pub fn get(&self, id: FileId) -> &SourceFile {
        &self.files[id.0 as usize]
    }

    /// The file with this id, if it exists.
    pub fn try_get(&self, id: FileId) -> Option<&SourceFile> {
        self.files.get(id.0 as usize)
    }

    /// The text a span covers (empty if the span is foreign).
    pub fn snippet(&self, span: Span) -> &str {
        self.try_get(span.file).and_then(|f| f.text.get(span.range())).unwrap_or("")
    }

    /// `name:line:col` of a span's start.
    pub fn location(&self, span: Span) -> String {
        match self.try_get(span.file) {
            Some(f) => {
                let (l, c) = f.line_col(span.start as usize);
                format!("{}:{}:{}", f.name, l, c)
            }
            None => "<unknown>".to_string(),
        }
    }

    /// Iterates over all files with their ids.
    pub fn iter(&self) -> impl Iterator<Item = (FileId, &SourceFile)> {
        self.files.iter().enumerate().map(|(i, f)| (FileId(i as u32), f))
    }

    /// Number of files.
    pub fn len(&self) -> usize {
        self.files.len()
    }

    /// True when no file has been added.
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    /// Removes every file added after the first `len` (used to roll back a failed REPL input).
    pub fn truncate(&mut self, len: usize) {
        self.files.truncate(len);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_are_one_based_and_count_characters() {
        let f = SourceFile::new("t", "ab\nçd\n\nx");
        assert_eq!(f.line_col(0), (1, 1));
        assert_eq!(f.line_col(1), (1, 2));
        assert_eq!(f.line_col(3), (2, 1));
        assert_eq!(f.line_col(5), (2, 2)); // after the two-byte 'ç'
        assert_eq!(f.line_col(8), (4, 1));
        assert_eq!(f.line_col(100), (4, 2));
    }

    #[test]
    fn utf16_positions_round_trip() {
        let f = SourceFile::new("t", "a\n😀b\n");
        let off = f.text.find('b').unwrap();
        assert_eq!(f.utf16_position(off), (1, 2));
        assert_eq!(f.offset_of_utf16(1, 2), off);
    }
}
