//! Checking without running (`ccl check`, the language server): every statement is parsed and
//! type-checked in order; a failing statement is reported and skipped, and later errors that
//! only repeat its failure (uses of a name whose definition failed) are not reported again.

use crate::machine::Limits;
use crate::session::{Session, SessionOptions};
use ccl_lang::ast::Stmt;
use ccl_lang::diagnostic::Diagnostic;
use ccl_lang::include::parse_with_includes;
use ccl_lang::source::SourceMap;
use ccl_lang::types::Checker;
use std::cell::RefCell;
use std::path::Path;
use std::rc::Rc;

/// The result of checking one text: the sources, the checker (for types of names) and the
/// diagnostics.
pub struct Checked {
    /// Every file loaded (the root and its includes).
    pub map: SourceMap,
    /// The checker after the last statement.
    pub checker: Checker,
    /// The parsed statements (with includes spliced).
    pub stmts: Vec<Stmt>,
    /// Errors found.
    pub diagnostics: Vec<Diagnostic>,
}

fn quiet_session(opts: &SessionOptions) -> Session {
    let out: Box<dyn std::io::Write> = Box::new(std::io::sink());
    Session::new(opts, Rc::new(RefCell::new(out)), Limits::default())
}

/// Checks a file on disk.
pub fn check_file(path: &Path, opts: &SessionOptions) -> (SourceMap, Vec<Diagnostic>) {
    let c = check_file_fully(path, opts);
    (c.map, c.diagnostics)
}

/// [`check_file`], keeping the statements and the checker (a one-shot command may leak them
/// instead of freeing a large tree just before it exits).
pub fn check_file_fully(path: &Path, opts: &SessionOptions) -> Checked {
    let s = quiet_session(opts);
    match s.loader.read_root(path) {
        Ok(src) => check_text(&src.name, &src.key, src.text.clone(), opts, false),
        Err(e) => Checked { map: SourceMap::new(), checker: s.checker, stmts: Vec::new(), diagnostics: vec![e] },
    }
}

/// Checks `text` (named `name`, include key `key`). With `record`, the checker records the type
/// of every expression and name (for hover). A text already in an `Rc<str>` is kept, not copied
/// (a large file is then held once).
pub fn check_text(name: &str, key: &str, text: impl Into<Rc<str>>, opts: &SessionOptions, record: bool) -> Checked {
    let mut s = quiet_session(opts);
    if record {
        s.checker.record = Some(Vec::new());
    }
    let mut includes = ccl_lang::include::IncludeState::new();
    includes.mark(key);
    let id = s.map.add(name, text);
    let mut loader = s.loader.clone();
    let stmts = match parse_with_includes(&mut s.map, id, key, &mut loader, &mut includes) {
        Ok(st) => st,
        Err(d) => return Checked { map: s.map, checker: s.checker, stmts: Vec::new(), diagnostics: vec![d] },
    };
    let mut diagnostics = Vec::new();
    let mut failed: Vec<Rc<str>> = Vec::new();
    for st in &stmts {
        if let Err(d) = s.check_stmt_only(st) {
            let repeats = failed.iter().any(|n| d.message.contains(&format!("'{n}'")));
            if let Some(n) = defined_name(st) {
                failed.push(n);
            }
            if !repeats {
                diagnostics.push(d);
            }
        }
    }
    Checked { map: s.map, checker: s.checker, stmts, diagnostics }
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
