//! Checking one document the way `ccl check` does, keeping what the editor features need: the
//! sources, the statements, the checker with the recorded type of every expression, and which
//! file came from which `include`.

use ccl_lang::ast::Stmt;
use ccl_lang::diagnostic::Diagnostic;
use ccl_lang::include::{IncludeState, LoadedSource, SourceLoader, parse_with_includes};
use ccl_lang::source::{FileId, SourceMap, Span};
use ccl_lang::syntax::lexer::{Token, tokenize};
use ccl_lang::types::{Checker, TypeId};
use ccl_runtime::loader::FsLoader;
use ccl_runtime::machine::Limits;
use ccl_runtime::session::{Session, SessionOptions};
use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::rc::Rc;

/// Where a loaded file lives.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// A file on disk (canonical path).
    Disk(PathBuf),
    /// A library bundled into the binary (`standard.ccl`, ...).
    Bundled(String),
    /// The document itself when it has no path (an unsaved, untitled buffer).
    Unsaved,
}

/// One `include` statement of the root document.
#[derive(Clone, Debug)]
pub struct RootInclude {
    /// The whole `include NAME` statement.
    pub span: Span,
    /// The span of `NAME`.
    pub name_span: Span,
    /// Where it led (`None` when it could not be resolved).
    pub target: Option<Origin>,
}

/// Everything known about one checked document.
pub struct Analysis {
    /// Every file loaded: the root (the document) and its includes.
    pub map: SourceMap,
    /// The root file.
    pub root: FileId,
    /// The checker after the last statement.
    pub checker: Checker,
    /// All statements, includes spliced.
    pub stmts: Vec<Stmt>,
    /// The diagnostics `ccl check` would print.
    pub diagnostics: Vec<Diagnostic>,
    /// `(span, type)` of every expression and name of the statements that checked.
    pub records: Vec<(Span, TypeId)>,
    /// Where each loaded file lives.
    pub origins: HashMap<FileId, Origin>,
    /// The root `include` a non-root file came through (directly or not).
    pub via: HashMap<FileId, usize>,
    /// The root document's `include` statements, in order.
    pub includes: Vec<RootInclude>,
    /// The root and every included file parsed.
    pub parsed: bool,
}

/// Open documents by canonical path, so that included files being edited are seen unsaved.
pub type Overlay = HashMap<PathBuf, String>;

/// A loader that uses the open documents' text and remembers which file came from where.
struct Recorder<'a> {
    inner: FsLoader,
    overlay: &'a Overlay,
    root_key: String,
    seen: HashSet<String>,
    next_file: u32,
    root_loads: usize,
    /// `(file id, origin, index of the root include it came through)`.
    files: Vec<(FileId, Origin, usize)>,
    /// Resolution of each root include, in order.
    root_targets: Vec<Option<Origin>>,
}

fn origin_of(key: &str) -> Origin {
    match key.strip_prefix("<bundled>/") {
        Some(n) => Origin::Bundled(n.to_string()),
        None => Origin::Disk(PathBuf::from(key)),
    }
}

impl SourceLoader for Recorder<'_> {
    fn load(&mut self, name: &str, from: &str) -> Result<LoadedSource, String> {
        let is_root = from == self.root_key;
        if is_root {
            self.root_loads += 1;
        }
        let via = self.root_loads.saturating_sub(1);
        let result = self.inner.load(name, from).map(|mut src| {
            if let Some(text) = self.overlay.get(&PathBuf::from(&src.key)) {
                src.text = text.as_str().into();
            }
            src
        });
        if is_root {
            self.root_targets.push(result.as_ref().ok().map(|s| origin_of(&s.key)));
        }
        if let Ok(src) = &result
            && self.seen.insert(src.key.clone())
        {
            self.files.push((FileId(self.next_file), origin_of(&src.key), via));
            self.next_file += 1;
        }
        result
    }
}

/// Checks `text`, the document at `path` (if it has one), with the include search of `opts`.
pub fn analyze(path: Option<&std::path::Path>, text: &str, opts: &SessionOptions, overlay: &Overlay) -> Analysis {
    let out: Box<dyn std::io::Write> = Box::new(std::io::sink());
    let mut s = Session::new(opts, Rc::new(RefCell::new(out)), Limits::default());
    s.checker.record = Some(Vec::new());
    let (name, key) = match path {
        Some(p) => {
            let canon = std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
            (p.display().to_string(), canon.display().to_string())
        }
        None => ("<unsaved>".to_string(), "<stdin>".to_string()),
    };
    let mut includes_state = IncludeState::new();
    includes_state.mark(&key);
    let root = s.map.add(name, text);
    let mut rec = Recorder {
        inner: s.loader.clone(),
        overlay,
        root_key: key.clone(),
        seen: HashSet::from([key.clone()]),
        next_file: s.map.len() as u32,
        root_loads: 0,
        files: Vec::new(),
        root_targets: Vec::new(),
    };
    let parsed = parse_with_includes(&mut s.map, root, &key, &mut rec, &mut includes_state);
    let mut origins = HashMap::new();
    origins.insert(root, if path.is_some() { Origin::Disk(PathBuf::from(&key)) } else { Origin::Unsaved });
    let mut via = HashMap::new();
    for (id, origin, v) in &rec.files {
        origins.insert(*id, origin.clone());
        via.insert(*id, *v);
    }
    let includes = root_includes(root, text, &rec.root_targets);
    let mut a = Analysis {
        map: SourceMap::new(),
        root,
        checker: Checker::new(),
        stmts: Vec::new(),
        diagnostics: Vec::new(),
        records: Vec::new(),
        origins,
        via,
        includes,
        parsed: parsed.is_ok(),
    };
    match parsed {
        Ok(stmts) => {
            check_all(&mut s, &stmts, &mut a.diagnostics, &mut a.records);
            a.stmts = stmts;
        }
        Err(d) => a.diagnostics.push(d),
    }
    a.map = std::mem::take(&mut s.map);
    s.checker.record = None;
    a.checker = std::mem::take(&mut s.checker);
    a
}

/// The statement loop of `ccl check` (ccl_runtime::check::check_text), keeping only the type
/// records of statements that checked (a failed statement's types are rolled back).
fn check_all(s: &mut Session, stmts: &[Stmt], diagnostics: &mut Vec<Diagnostic>, records: &mut Vec<(Span, TypeId)>) {
    let mut failed: Vec<Rc<str>> = Vec::new();
    for st in stmts {
        let before = s.checker.record.as_ref().map_or(0, Vec::len);
        match s.check_stmt_only(st) {
            Ok(()) => {
                if let Some(r) = s.checker.record.as_mut() {
                    records.extend(r.drain(before..));
                }
            }
            Err(d) => {
                if let Some(r) = s.checker.record.as_mut() {
                    r.truncate(before);
                }
                let repeats = failed.iter().any(|n| d.message.contains(&format!("'{n}'")));
                if let Some(n) = defined_name(st) {
                    failed.push(n);
                }
                if !repeats {
                    diagnostics.push(d);
                }
            }
        }
    }
}

fn defined_name(st: &Stmt) -> Option<Rc<str>> {
    match st {
        Stmt::Assign(lv, _) if lv.path.is_empty() => Some(lv.root.text.clone()),
        Stmt::Fun(f) => Some(f.name.text.clone()),
        Stmt::External(x) => Some(x.name.text.clone()),
        Stmt::Program(p) => Some(p.name.text.clone()),
        _ => None,
    }
}

/// The `include` statements of the root text, from its tokens (they are there even when the
/// text does not parse).
fn root_includes(root: FileId, text: &str, targets: &[Option<Origin>]) -> Vec<RootInclude> {
    let toks = tokenize(text);
    let mut out = Vec::new();
    for (i, t) in toks.iter().enumerate() {
        if t.token != Some(Token::Include) {
            continue;
        }
        let Some(n) = toks.get(i + 1).filter(|n| n.token == Some(Token::Ident)) else {
            continue;
        };
        out.push(RootInclude {
            span: Span::new(root, t.range.start, n.range.end),
            name_span: Span::new(root, n.range.start, n.range.end),
            target: targets.get(out.len()).cloned().flatten(),
        });
    }
    out
}

impl Analysis {
    /// The text of the root document.
    pub fn text(&self) -> &str {
        &self.map.get(self.root).text
    }

    /// The recorded type at exactly `span`, shown (the last record wins).
    pub fn type_at(&self, span: Span) -> Option<String> {
        let (_, t) = self.records.iter().rev().find(|(s, _)| *s == span)?;
        self.show(*t)
    }

    /// The recorded type at exactly `span` (the last record wins).
    pub fn type_id_at(&self, span: Span) -> Option<TypeId> {
        self.records.iter().rev().find(|(s, _)| *s == span).map(|(_, t)| *t)
    }

    /// The smallest recorded expression of the root file around `offset`, and its type.
    pub fn innermost_at(&self, offset: usize) -> Option<(Span, String)> {
        let (span, t) = self
            .records
            .iter()
            .rev()
            .filter(|(s, _)| s.file == self.root && (s.start as usize) <= offset && offset < s.end as usize)
            .min_by_key(|(s, _)| s.end - s.start)?;
        Some((*span, self.show(*t)?))
    }

    /// A type as text (None for a type that did not survive checking).
    pub fn show(&self, t: TypeId) -> Option<String> {
        ((t.0 as usize) < self.checker.types.len()).then(|| self.checker.show(t))
    }
}
