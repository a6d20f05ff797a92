//! Finding included files: the including file's directory, then `-I` directories, then
//! `CCL_PATH`, then the bundled libraries. A name without an extension also tries `NAME.ccl`;
//! a trailing `;` (a habit from other statements) is ignored.

use ccl_lang::include::{LoadedSource, SourceLoader};
use std::path::{Path, PathBuf};

/// The file-system loader used by the CLI, the REPL and the simulator.
#[derive(Clone, Debug, Default)]
pub struct FsLoader {
    /// `-I` directories, then `CCL_PATH` entries.
    pub search: Vec<PathBuf>,
    /// Bundled libraries besides the standard ones (name, text).
    pub extra: Vec<(&'static str, &'static str)>,
}

/// The key of a bundled file.
pub fn bundled_key(name: &str) -> String {
    format!("<bundled>/{name}")
}

impl FsLoader {
    /// A loader searching `include_dirs`, then `CCL_PATH` when `use_env` is set.
    pub fn new(include_dirs: &[PathBuf], use_env: bool) -> FsLoader {
        let mut search = include_dirs.to_vec();
        if use_env && let Some(p) = std::env::var_os("CCL_PATH") {
            search.extend(std::env::split_paths(&p).filter(|d| !d.as_os_str().is_empty()));
        }
        FsLoader { search, extra: Vec::new() }
    }

    /// Reads a root file given on the command line.
    pub fn read_root(&self, path: &Path) -> Result<LoadedSource, String> {
        let text = std::fs::read(path).map_err(|e| format!("cannot read '{}': {}", path.display(), io_reason(&e)))?;
        let text = String::from_utf8(text).map_err(|_| format!("'{}' is not UTF-8 text", path.display()))?;
        Ok(LoadedSource { key: key_of(path), name: path.display().to_string(), text })
    }
}

fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}

fn key_of(path: &Path) -> String {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()).display().to_string()
}

impl SourceLoader for FsLoader {
    fn load(&mut self, name: &str, from: &str) -> Result<LoadedSource, String> {
        if name.is_empty() {
            return Err("no file name".into());
        }
        let mut candidates = vec![name.to_string()];
        if Path::new(name).extension().is_none() {
            candidates.push(format!("{name}.ccl"));
        }
        let mut dirs: Vec<PathBuf> = Vec::new();
        if !from.starts_with("<") {
            if let Some(d) = Path::new(from).parent() {
                dirs.push(d.to_path_buf());
            }
        } else if from == "<repl>" || from == "<stdin>" {
            dirs.push(PathBuf::from("."));
        }
        dirs.extend(self.search.iter().cloned());
        for c in &candidates {
            let p = Path::new(c);
            if p.is_absolute() {
                if p.is_file() {
                    return self.read_root(p);
                }
                continue;
            }
            for d in &dirs {
                let full = d.join(p);
                if full.is_file() {
                    return self.read_root(&full);
                }
            }
        }
        for c in &candidates {
            if let Some((n, text)) = crate::stdlib::lookup(c, &self.extra) {
                return Ok(LoadedSource {
                    key: bundled_key(n),
                    name: format!("<bundled>/{n}"),
                    text: text.to_string(),
                });
            }
        }
        if let Some(bare) = name.strip_suffix(';') {
            return Err(format!(
                "not found (the file name is everything up to the next white space; did you mean `include {bare}` without the ';'?)"
            ));
        }
        Err("not found".into())
    }
}
