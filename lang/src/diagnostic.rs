//! The one diagnostic type of the whole tool chain, and the one place it is rendered.
//!
//! Every error (lexing, parsing, includes, types, run time, structure files, ...) is a
//! [`Diagnostic`]: a message, labelled spans and an optional hint. [`render`] turns it into text
//! with ariadne; it never does IO itself, so callers decide where the text goes and whether it is
//! coloured.

use crate::source::{FileId, SourceMap, Span};
use ariadne::{Color, Config, IndexType, Label as ALabel, Report, ReportKind};
use std::fmt;

/// How serious a diagnostic is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// Stops the operation.
    Error,
    /// Reported, but the operation goes on.
    Warning,
}

/// What phase produced a diagnostic; decides the process exit status.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Lexing, parsing, includes, types, declarations: exit status 65.
    Load,
    /// An error while the program runs: exit status 70.
    Run,
    /// An input file that cannot be opened or read (missing, unreadable, a directory): exit
    /// status 66.
    Open,
}

/// A labelled source span inside a diagnostic.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    /// Where.
    pub span: Span,
    /// What to say there.
    pub message: String,
    /// The primary label is the one the diagnostic is "at".
    pub primary: bool,
}

/// An error or warning with everything needed to explain it.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// Error or warning.
    pub severity: Severity,
    /// Load-time or run-time.
    pub phase: Phase,
    /// The one-line title.
    pub message: String,
    /// Source excerpts with explanations; the first primary label is the location.
    pub labels: Vec<Label>,
    /// Extra lines shown after the excerpt ("note: ...").
    pub notes: Vec<String>,
    /// A suggestion of what to do ("help: ...").
    pub hint: Option<String>,
}

impl Diagnostic {
    /// A load-time error with a primary label at `span`.
    pub fn error(span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Error,
            phase: Phase::Load,
            message: message.into(),
            labels: vec![Label { span, message: String::new(), primary: true }],
            notes: Vec::new(),
            hint: None,
        }
    }

    /// A load-time error that has no source location (e.g. a missing root file).
    pub fn bare(message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Error,
            phase: Phase::Load,
            message: message.into(),
            labels: Vec::new(),
            notes: Vec::new(),
            hint: None,
        }
    }

    /// An input that cannot be opened or read (exit status 66).
    pub fn cannot_open(message: impl Into<String>) -> Diagnostic {
        Diagnostic { phase: Phase::Open, ..Diagnostic::bare(message) }
    }

    /// Marks the diagnostic as a run-time error.
    pub fn at_run_time(mut self) -> Diagnostic {
        self.phase = Phase::Run;
        self
    }

    /// Sets the message of the primary label.
    pub fn with_primary_message(mut self, message: impl Into<String>) -> Diagnostic {
        if let Some(l) = self.labels.iter_mut().find(|l| l.primary) {
            l.message = message.into();
        }
        self
    }

    /// Adds a secondary label.
    pub fn with_label(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label { span, message: message.into(), primary: false });
        self
    }

    /// Adds a note line.
    pub fn with_note(mut self, note: impl Into<String>) -> Diagnostic {
        self.notes.push(note.into());
        self
    }

    /// Sets the hint.
    pub fn with_hint(mut self, hint: impl Into<String>) -> Diagnostic {
        self.hint = Some(hint.into());
        self
    }

    /// The span the diagnostic is at, if any.
    pub fn primary_span(&self) -> Option<Span> {
        self.labels.iter().find(|l| l.primary).or(self.labels.first()).map(|l| l.span)
    }

    /// The exit status a command-line tool should use for this diagnostic.
    pub fn exit_code(&self) -> i32 {
        match self.phase {
            Phase::Load => 65,
            Phase::Run => 70,
            Phase::Open => 66,
        }
    }
}

impl fmt::Display for Diagnostic {
    /// A compact one-line form without the source excerpt (for logs and tests).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.message)
    }
}

/// Options for [`render`].
#[derive(Clone, Copy, Debug, Default)]
pub struct RenderOptions {
    /// Use ANSI colours.
    pub color: bool,
}

/// Adapter so ariadne can read files from a [`SourceMap`] by id.
struct MapCache<'a> {
    map: &'a SourceMap,
    sources: Vec<Option<ariadne::Source<&'a str>>>,
}

impl<'a> ariadne::Cache<FileId> for MapCache<'a> {
    type Storage = &'a str;

    fn fetch(&mut self, id: &FileId) -> Result<&ariadne::Source<&'a str>, impl fmt::Debug> {
        let i = id.0 as usize;
        if i >= self.sources.len() {
            return Err(format!("unknown file {}", id.0));
        }
        if self.sources[i].is_none() {
            self.sources[i] = Some(ariadne::Source::from(&*self.map.get(*id).text));
        }
        self.sources[i].as_ref().ok_or_else(|| "unreachable".to_string())
    }

    fn display<'b>(&self, id: &'b FileId) -> Option<impl fmt::Display + 'b> {
        self.map.try_get(*id).map(|f| f.name.clone())
    }
}

/// Renders a diagnostic as text: a title line, `file:line:col`, the labelled source excerpt,
/// notes and the hint. Deterministic for given inputs; never does IO.
pub fn render(map: &SourceMap, diag: &Diagnostic, opts: RenderOptions) -> String {
    let kind = match diag.severity {
        Severity::Error => ReportKind::Error,
        Severity::Warning => ReportKind::Warning,
    };
    // Spans from hand-written parsers may cut a character; ariadne needs whole characters.
    let diag = &snapped(map, diag);
    let valid = |s: &Span| map.try_get(s.file).is_some_and(|f| s.start <= s.end && s.end as usize <= f.text.len());
    if diag.labels.iter().filter(|l| valid(&l.span)).any(|l| long_line(map, l.span)) {
        return render_clipped(map, diag, valid);
    }
    let Some(primary) = diag.primary_span().filter(valid) else {
        let mut out = format!("{}: {}\n", kind_word(diag.severity), diag.message);
        for n in &diag.notes {
            out.push_str(&format!("  note: {n}\n"));
        }
        if let Some(h) = &diag.hint {
            out.push_str(&format!("  help: {h}\n"));
        }
        return out;
    };
    // Character offsets, not bytes: with byte offsets, ariadne 0.6 finds the line of a label
    // in a second file by the label's character offset taken as a byte offset (write.rs), so a
    // file with non-ASCII text before the label got the wrong line or a panic.
    let config = Config::default().with_color(opts.color).with_index_type(IndexType::Char).with_compact(false);
    let chars = |s: &Span| char_range(map, s);
    let mut report =
        Report::build(kind, (primary.file, chars(&primary))).with_config(config).with_message(&diag.message);
    for (i, l) in diag.labels.iter().filter(|l| valid(&l.span)).enumerate() {
        // ariadne only draws labels that have a message.
        let text = if l.message.is_empty() && l.primary { "here" } else { l.message.as_str() };
        let mut label = ALabel::new((l.span.file, chars(&l.span))).with_order(i as i32);
        if !text.is_empty() {
            label = label.with_message(text);
        }
        if opts.color {
            label = label.with_color(if l.primary { Color::Red } else { Color::Blue });
        }
        report = report.with_label(label);
    }
    for n in &diag.notes {
        report = report.with_note(n);
    }
    if let Some(h) = &diag.hint {
        report = report.with_help(h);
    }
    let mut cache = MapCache { map, sources: vec![None; map.len()] };
    let mut buf = Vec::new();
    if report.finish().write(&mut cache, &mut buf).is_err() {
        return format!("{}: {} at {}\n", kind_word(diag.severity), diag.message, map.location(primary));
    }
    String::from_utf8_lossy(&buf).into_owned()
}

/// A valid, snapped span of `map` as a range of character offsets into its file.
fn char_range(map: &SourceMap, s: &Span) -> std::ops::Range<usize> {
    let text = &map.get(s.file).text;
    let start = text[..s.start as usize].chars().count();
    start..start + text[s.start as usize..s.end as usize].chars().count()
}

/// The longest source line a diagnostic shows in full; a longer one is shown as a window of
/// [`WINDOW`] characters around the label (a 50 MB line is not echoed back).
pub const MAX_ECHOED_LINE: usize = 240;

/// Characters of a long line shown around a label.
const WINDOW: usize = 100;

/// The diagnostic with every span moved out to whole characters of its file.
fn snapped(map: &SourceMap, diag: &Diagnostic) -> Diagnostic {
    let mut d = diag.clone();
    for l in &mut d.labels {
        if let Some(f) = map.try_get(l.span.file) {
            let t: &str = &f.text;
            let mut start = (l.span.start as usize).min(t.len());
            while !t.is_char_boundary(start) {
                start -= 1;
            }
            let mut end = (l.span.end as usize).clamp(start, t.len());
            while !t.is_char_boundary(end) {
                end += 1;
            }
            l.span = Span::new(l.span.file, start, end);
        }
    }
    d
}

/// The line around a span's start, as a byte range of its file's text.
fn line_around(text: &str, at: usize) -> std::ops::Range<usize> {
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let end = text[at..].find('\n').map_or(text.len(), |i| at + i);
    start..end
}

/// True when the line a span starts on is too long to echo in full.
fn long_line(map: &SourceMap, span: Span) -> bool {
    map.try_get(span.file).is_some_and(|f| line_around(&f.text, span.start as usize).len() > MAX_ECHOED_LINE)
}

/// Shortens text quoted back in a message (a 300-digit number, a pasted line) to at most `max`
/// characters, saying how long it was.
pub fn clip(text: &str, max: usize) -> String {
    let n = text.chars().count();
    if n <= max {
        return text.to_string();
    }
    let head: String = text.chars().take(max).collect();
    format!("{head}... ({n} characters)")
}

/// The rendering used when a label sits on a very long line: `file:line:col`, then a window of
/// the line around each label with a caret under it, instead of ariadne's whole-line excerpt.
fn render_clipped(map: &SourceMap, diag: &Diagnostic, valid: impl Fn(&Span) -> bool) -> String {
    let mut out = format!("{}: {}\n", kind_word(diag.severity), diag.message);
    for l in diag.labels.iter().filter(|l| valid(&l.span)) {
        let Some(f) = map.try_get(l.span.file) else { continue };
        let (start, end) = (l.span.start as usize, l.span.end as usize);
        let line = line_around(&f.text, start);
        let before: Vec<(usize, char)> = f.text[line.start..start].char_indices().collect();
        let from = before.len().saturating_sub(WINDOW / 2);
        let from = before.get(from).map_or(start, |(i, _)| line.start + i);
        let shown: String = f.text[from..line.end].chars().take(WINDOW).collect();
        let lead = if from > line.start { "..." } else { "" };
        let tail = if from + shown.len() < line.end { "..." } else { "" };
        let caret_at = lead.len() + f.text[from..start].chars().count();
        let width = f.text[start..end.min(line.end).max(start)].chars().count().clamp(1, WINDOW);
        let width = width.min((lead.len() + shown.chars().count() + 1).saturating_sub(caret_at).max(1));
        out.push_str(&format!("   ╭─[ {} ]\n", map.location(l.span)));
        out.push_str(&format!("   │ {lead}{shown}{tail}\n"));
        let text = if l.message.is_empty() && l.primary { "here" } else { l.message.as_str() };
        out.push_str(&format!("   │ {}{} {}\n", " ".repeat(caret_at), "^".repeat(width), text));
    }
    for n in &diag.notes {
        out.push_str(&format!("  note: {n}\n"));
    }
    if let Some(h) = &diag.hint {
        out.push_str(&format!("  help: {h}\n"));
    }
    out
}

fn kind_word(s: Severity) -> &'static str {
    match s {
        Severity::Error => "Error",
        Severity::Warning => "Warning",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rendering_names_file_line_and_column_and_shows_labels() {
        let mut map = SourceMap::new();
        let f = map.add("prog.ccl", "x := 1;\ny := x + \"a\";\n");
        let d = Diagnostic::error(Span::new(f, 13, 20), "could not add")
            .with_primary_message("this has type string")
            .with_hint("convert with tostring");
        let text = render(&map, &d, RenderOptions::default());
        assert!(text.contains("could not add"), "{text}");
        assert!(text.contains("prog.ccl:2:6"), "{text}");
        assert!(text.contains("this has type string"), "{text}");
        assert!(text.contains("convert with tostring"), "{text}");
        assert!(!text.contains('\u{1b}'), "no colour unless asked: {text}");
    }

    #[test]
    fn spans_that_cut_a_character_are_widened_to_it() {
        let mut map = SourceMap::new();
        let f = map.add("s.grs", "# \u{e9}");
        for (a, b) in [(2, 3), (3, 4), (3, 3), (4, 9), (9, 2)] {
            let text = render(&map, &Diagnostic::error(Span::new(f, a, b), "bad"), RenderOptions::default());
            assert!(text.contains("bad"), "{text}");
        }
        let f = map.add("m", "\u{3000};c");
        let text = render(&map, &Diagnostic::error(Span::new(f, 1, 2), "bad"), RenderOptions::default());
        assert!(text.contains("m:1:1"), "{text}");
    }

    /// A label in a second file with non-ASCII text before it (found by the `run` fuzz target:
    /// ariadne's byte mode located it by its character offset and panicked).
    #[test]
    fn a_label_in_a_second_file_after_non_ascii_text_is_located_by_its_line() {
        let mut map = SourceMap::new();
        let lib = map.add("lib.ccl", "f := 1;\n");
        let user = map.add("user.ccl", format!("// {}\nx := 1;\ny := f;\n", "\u{fffd}".repeat(50)));
        let call = 3 + 150 + 1 + 8;
        let d =
            Diagnostic::error(Span::new(lib, 0, 1), "bad").with_label(Span::new(user, call, call + 6), "called here");
        let text = render(&map, &d, RenderOptions::default());
        assert!(text.contains("lib.ccl:1:1") && text.contains("user.ccl:3:1"), "{text}");
        assert!(text.contains("y := f;") && text.contains("called here"), "{text}");
    }

    #[test]
    fn a_very_long_line_is_shown_as_a_window() {
        let mut map = SourceMap::new();
        let line = format!("{}x{}", "a".repeat(1_000_000), "b".repeat(1_000_000));
        let f = map.add("big.ccl", format!("ok\n{line}\n"));
        let at = 3 + 1_000_000;
        let text = render(&map, &Diagnostic::error(Span::new(f, at, at + 1), "bad x"), RenderOptions::default());
        assert!(text.len() < 1000, "{}", text.len());
        assert!(text.contains("big.ccl:2:1000001"), "{text}");
        assert!(text.contains("...") && text.contains('x') && text.contains('^'), "{text}");
        assert_eq!(clip(&"9".repeat(300), 20), format!("{}... (300 characters)", "9".repeat(20)));
        assert_eq!(clip("12", 20), "12");
    }

    #[test]
    fn a_diagnostic_without_location_renders_as_one_line() {
        let map = SourceMap::new();
        let text = render(&map, &Diagnostic::bare("cannot read 'x.ccl'"), RenderOptions::default());
        assert_eq!(text, "Error: cannot read 'x.ccl'\n");
    }
}
