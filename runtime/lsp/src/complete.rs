//! Completion: keywords, names in scope, globals, programs, and the bundled libraries' names
//! (a library not included yet: the completion adds its `include`); after `include`, library
//! and `.ccl` file names; after `r.`, the fields of the record `r`.

use crate::analysis::{Analysis, Origin, Overlay, analyze};
use crate::hover::program_signature;
use crate::resolve::{DefKind, Index};
use ccl_lang::syntax::lexer::KEYWORDS;
use ccl_runtime::session::SessionOptions;
use lsp_types::{CompletionItem, CompletionItemKind, Range, TextEdit};
use std::collections::HashSet;
use std::path::Path;

/// A name of a bundled library.
#[derive(Clone, Debug)]
pub struct LibName {
    /// The name.
    pub name: String,
    /// Its type or signature.
    pub detail: String,
    /// The library (`standard`, `math`, ...).
    pub library: String,
    /// What it is.
    pub kind: CompletionItemKind,
}

/// The names the bundled libraries define, with their types.
pub fn library_names() -> Vec<LibName> {
    let libs: Vec<&str> = ccl_runtime::stdlib::FILES.iter().map(|(n, _)| *n).collect();
    let text: String = libs.iter().map(|n| format!("include {n}\n")).collect();
    let a = analyze(None, &text, &SessionOptions::default(), &Overlay::new());
    let idx = Index::build(&a.stmts);
    idx.globals()
        .filter_map(|d| {
            let Some(Origin::Bundled(lib)) = a.origins.get(&d.span.file) else {
                return None;
            };
            let (kind, detail) = describe(&a, d);
            Some(LibName { name: d.name.to_string(), detail, library: lib.trim_end_matches(".ccl").to_string(), kind })
        })
        .collect()
}

fn describe(a: &Analysis, d: &crate::resolve::Def) -> (CompletionItemKind, String) {
    let ty = || {
        let g = a.checker.lookup_global(&d.name)?;
        a.show(a.checker.global(g).ty)
    };
    match &d.kind {
        DefKind::External(sig) => (CompletionItemKind::FUNCTION, sig.clone()),
        DefKind::Program(sig) => {
            (CompletionItemKind::MODULE, program_signature(a, &d.name).unwrap_or_else(|| sig.clone()))
        }
        DefKind::Function => (CompletionItemKind::FUNCTION, ty().unwrap_or_default()),
        DefKind::Global => (CompletionItemKind::VARIABLE, ty().unwrap_or_default()),
        _ => {
            let t = a.type_at(d.span).unwrap_or_default();
            (CompletionItemKind::VARIABLE, t)
        }
    }
}

/// The identifier characters just before `offset`.
pub fn prefix_at(text: &str, offset: usize) -> &str {
    let before = &text[..offset.min(text.len())];
    let start = before
        .char_indices()
        .rev()
        .find(|(_, c)| !(c.is_ascii_alphanumeric() || *c == '_'))
        .map_or(0, |(i, c)| i + c.len_utf8());
    &before[start..]
}

/// Completion items at `offset` of the root document. `dir` is the document's directory.
pub fn complete(a: &Analysis, idx: &Index, offset: usize, libs: &[LibName], dir: Option<&Path>) -> Vec<CompletionItem> {
    let text = a.text();
    let offset = offset.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line = &text[line_start..offset];
    if let Some(rest) = line.trim_start().strip_prefix("include")
        && rest.starts_with([' ', '\t'])
    {
        return include_items(rest.trim_start(), dir);
    }
    let prefix = prefix_at(text, offset);
    if let Some(path) = record_path(text, offset - prefix.len()) {
        return fields_of(a, idx, &path, offset, prefix);
    }
    let mut seen = HashSet::new();
    let mut out = Vec::new();
    let mut add = |label: &str, kind: CompletionItemKind, detail: String, out: &mut Vec<CompletionItem>| {
        if label.starts_with(prefix) && label != prefix && seen.insert(label.to_string()) {
            out.push(CompletionItem {
                label: label.to_string(),
                kind: Some(kind),
                detail: (!detail.is_empty()).then_some(detail),
                ..Default::default()
            });
        }
    };
    for d in idx.locals_at(a.root, offset) {
        let ty = a.type_at(d.span).map(|t| format!("{} : {t}", d.name)).unwrap_or_default();
        add(&d.name, CompletionItemKind::VARIABLE, ty, &mut out);
    }
    for d in idx.globals() {
        let (kind, detail) = describe(a, d);
        add(&d.name, kind, detail, &mut out);
    }
    // A library's name reaches here only when the library is not included (an included one's
    // names are globals, above): choosing it adds the `include`.
    let at = include_position(a);
    for l in libs {
        let n = out.len();
        add(&l.name, l.kind, format!("{}  (adds include {})", l.detail, l.library), &mut out);
        if let Some(item) = out.get_mut(n) {
            item.additional_text_edits = Some(vec![TextEdit {
                range: Range { start: at, end: at },
                new_text: format!("include {}\n", l.library),
            }]);
        }
    }
    for k in KEYWORDS {
        add(k, CompletionItemKind::KEYWORD, String::new(), &mut out);
    }
    out
}

/// Where a completion inserts an `include`: after the document's last `include` line, or at
/// its start.
fn include_position(a: &Analysis) -> lsp_types::Position {
    let file = a.map.get(a.root);
    let text = a.text();
    let end = a.includes.iter().map(|i| i.span.end as usize).max();
    let offset = match end {
        Some(e) => text[e.min(text.len())..].find('\n').map_or(text.len(), |i| e + i + 1),
        None => 0,
    };
    crate::position::position(file, offset)
}

/// The record path before the field being typed at `start` (`r.inner.` gives `r.inner`), or
/// `None` when no `.` precedes it.
pub fn record_path(text: &str, start: usize) -> Option<Vec<String>> {
    let mut path = Vec::new();
    let mut at = start;
    while let Some(before) = text.get(..at).and_then(|b| b.strip_suffix('.')) {
        let name = prefix_at(before, before.len());
        if name.is_empty() || name.starts_with(|c: char| c.is_ascii_digit()) {
            return None;
        }
        path.push(name.to_string());
        at = before.len() - name.len();
    }
    path.reverse();
    (!path.is_empty()).then_some(path)
}

/// The fields of the record at `path` (its root a local in scope or a global) that start with
/// `prefix`.
pub fn fields_of(a: &Analysis, idx: &Index, path: &[String], offset: usize, prefix: &str) -> Vec<CompletionItem> {
    let root = &path[0];
    let local =
        idx.locals_at(a.root, offset).into_iter().rev().find(|d| *d.name == **root).and_then(|d| a.type_id_at(d.span));
    let global = || a.checker.lookup_global(root).map(|g| a.checker.global(g).ty);
    let Some(mut t) = local.or_else(global) else {
        return Vec::new();
    };
    for name in &path[1..] {
        let Some(ft) = a.checker.record_fields(t).and_then(|fs| fs.into_iter().find(|(n, _)| **n == **name)) else {
            return Vec::new();
        };
        t = ft.1;
    }
    a.checker
        .record_fields(t)
        .unwrap_or_default()
        .into_iter()
        .filter(|(n, _)| n.starts_with(prefix))
        .map(|(n, ft)| CompletionItem {
            label: n.to_string(),
            kind: Some(CompletionItemKind::FIELD),
            detail: a.show(ft),
            ..Default::default()
        })
        .collect()
}

fn include_items(prefix: &str, dir: Option<&Path>) -> Vec<CompletionItem> {
    let mut names: Vec<String> =
        ccl_runtime::stdlib::FILES.iter().map(|(n, _)| n.trim_end_matches(".ccl").to_string()).collect();
    if let Some(entries) = dir.and_then(|d| std::fs::read_dir(d).ok()) {
        let mut files: Vec<String> = entries
            .flatten()
            .filter_map(|e| e.file_name().into_string().ok())
            .filter(|n| n.ends_with(".ccl"))
            .collect();
        files.sort();
        names.extend(files);
    }
    names
        .into_iter()
        .filter(|n| n.starts_with(prefix))
        .map(|n| CompletionItem { label: n, kind: Some(CompletionItemKind::FILE), ..Default::default() })
        .collect()
}
