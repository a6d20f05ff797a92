//! Include resolution: splicing included files into the statement list, once each.
//!
//! The search itself (directories, environment, the bundled library) is IO and belongs to the
//! caller's [`SourceLoader`]; this module only drives it and keeps include-once.

use crate::ast::Stmt;
use crate::diagnostic::Diagnostic;
use crate::source::{FileId, SourceMap};
use crate::syntax::parse_file;
use std::collections::HashSet;

/// A file found by a [`SourceLoader`].
#[derive(Clone, Debug)]
pub struct LoadedSource {
    /// A canonical identity (e.g. the canonical path) used for include-once.
    pub key: String,
    /// The name shown in diagnostics.
    pub name: String,
    /// The text (bundled files: shared by every session of the thread, see
    /// [`crate::source::shared_text`]).
    pub text: std::rc::Rc<str>,
}

/// Finds included files. `from` is the key of the including file.
pub trait SourceLoader {
    /// Resolves and reads `name`, or explains why it cannot.
    fn load(&mut self, name: &str, from: &str) -> Result<LoadedSource, String>;
}

/// The include-once state of a session (which files are already in).
#[derive(Clone, Debug, Default)]
pub struct IncludeState {
    seen: HashSet<String>,
}

impl IncludeState {
    /// A state where nothing is included yet.
    pub fn new() -> IncludeState {
        IncludeState::default()
    }

    /// Marks a file (usually the root file) as already included.
    pub fn mark(&mut self, key: &str) {
        self.seen.insert(key.to_string());
    }

    /// True when `key` was already included.
    pub fn contains(&self, key: &str) -> bool {
        self.seen.contains(key)
    }
}

/// Deepest include nesting accepted (include-once already rules out cycles).
const MAX_DEPTH: usize = 64;

/// Parses `file` (whose loader key is `key`) and splices every include: each `Stmt::Include`
/// stays in the list as a marker (with the file it brought in, or `None` when the file was
/// already included) followed by that file's statements.
pub fn parse_with_includes(
    map: &mut SourceMap,
    file: FileId,
    key: &str,
    loader: &mut dyn SourceLoader,
    state: &mut IncludeState,
) -> Result<Vec<Stmt>, Diagnostic> {
    let mut out = Vec::new();
    splice(map, file, key, loader, state, &mut out, 0)?;
    Ok(out)
}

fn splice(
    map: &mut SourceMap,
    file: FileId,
    key: &str,
    loader: &mut dyn SourceLoader,
    state: &mut IncludeState,
    out: &mut Vec<Stmt>,
    depth: usize,
) -> Result<(), Diagnostic> {
    let text = map.get(file).text.clone();
    for stmt in parse_file(file, &text)? {
        let Stmt::Include { name, span, .. } = stmt else {
            out.push(stmt);
            continue;
        };
        if depth >= MAX_DEPTH {
            return Err(Diagnostic::error(span, "includes nested too deeply"));
        }
        let found = loader.load(&name, key).map_err(|why| {
            Diagnostic::error(span, format!("cannot include '{name}': {why}"))
                .with_hint("include looks in the including file's directory, then -I directories, then CCL_PATH, then the bundled library")
        })?;
        if state.seen.contains(&found.key) {
            out.push(Stmt::Include { name, span, file: None });
            continue;
        }
        state.seen.insert(found.key.clone());
        let id = map.add(found.name, found.text);
        out.push(Stmt::Include { name, span, file: Some(id) });
        splice(map, id, &found.key, loader, state, out, depth + 1)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    struct Mem(HashMap<&'static str, &'static str>);

    impl SourceLoader for Mem {
        fn load(&mut self, name: &str, _from: &str) -> Result<LoadedSource, String> {
            let name = name.trim_end_matches(".ccl");
            match self.0.get(name) {
                Some(t) => Ok(LoadedSource { key: name.into(), name: format!("{name}.ccl"), text: (*t).into() }),
                None => Err("no such file".into()),
            }
        }
    }

    #[test]
    fn files_are_included_once_and_spliced_in_place() {
        let mut loader = Mem(HashMap::from([("a", "include b\nx := 1;"), ("b", "y := 2;")]));
        let mut map = SourceMap::new();
        let root = map.add("main.ccl", "include a\ninclude b.ccl\nz := 3;");
        let stmts = parse_with_includes(&mut map, root, "main", &mut loader, &mut IncludeState::new()).unwrap();
        let kinds: Vec<String> = stmts
            .iter()
            .map(|s| match s {
                Stmt::Include { name, file, .. } => format!("include {name} {}", file.is_some()),
                Stmt::Assign(lv, _) => lv.root.text.to_string(),
                _ => "?".into(),
            })
            .collect();
        assert_eq!(kinds, ["include a true", "include b true", "y", "x", "include b.ccl false", "z"]);
    }

    #[test]
    fn a_missing_include_names_the_file_and_the_statement() {
        let mut map = SourceMap::new();
        let root = map.add("main.ccl", "x := 1;\ninclude nothere\n");
        let err = parse_with_includes(&mut map, root, "main", &mut Mem(HashMap::new()), &mut IncludeState::new())
            .unwrap_err();
        assert!(err.message.contains("cannot include 'nothere'"));
        assert_eq!(map.location(err.primary_span().unwrap()), "main.ccl:2:1");
    }
}
