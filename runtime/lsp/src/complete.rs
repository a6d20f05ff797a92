//! Completion: keywords, names in scope, globals, programs, and the bundled libraries' names
//! (with the `include` they need); after `include`, library and file names.

use crate::analysis::{Analysis, Origin, Overlay, analyze};
use crate::hover::program_signature;
use crate::resolve::{DefKind, Index};
use ccl_lang::syntax::lexer::KEYWORDS;
use ccl_runtime::session::SessionOptions;
use lsp_types::{CompletionItem, CompletionItemKind};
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
    for l in libs {
        add(&l.name, l.kind, format!("{}  (include {})", l.detail, l.library), &mut out);
    }
    for k in KEYWORDS {
        add(k, CompletionItemKind::KEYWORD, String::new(), &mut out);
    }
    out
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
