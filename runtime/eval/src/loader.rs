//! Finding included files: the including file's directory, then `-I` directories, then
//! `CCL_PATH`, then the bundled libraries. A name without an extension also tries `NAME.ccl`;
//! a trailing `;` (a habit from other statements) is ignored.

use ccl_lang::diagnostic::Diagnostic;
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

    /// Reads a root file given on the command line: a file that cannot be opened or read is
    /// a [`Diagnostic::cannot_open`] (exit 66), one that is not UTF-8 or larger than
    /// [`MAX_SOURCE_BYTES`] a load-time error (65).
    /// `-` is standard input (shown as `<stdin>`; its includes are looked for in the current
    /// directory).
    pub fn read_root(&self, path: &Path) -> Result<LoadedSource, Diagnostic> {
        if path == Path::new("-") {
            let text = read_capped(Path::new("/dev/stdin"), MAX_SOURCE_BYTES)?;
            let text = String::from_utf8(text).map_err(|_| Diagnostic::bare("standard input is not UTF-8 text"))?;
            return Ok(LoadedSource { key: "<stdin>".into(), name: "<stdin>".into(), text: text.into() });
        }
        let text = read_capped(path, MAX_SOURCE_BYTES)?;
        let text =
            String::from_utf8(text).map_err(|_| Diagnostic::bare(format!("'{}' is not UTF-8 text", path.display())))?;
        Ok(LoadedSource { key: key_of(path), name: path.display().to_string(), text: text.into() })
    }
}

/// The largest source file read (16 MiB): a larger one is refused before it is parsed.
pub const MAX_SOURCE_BYTES: u64 = 16 << 20;

/// Reads at most `max` bytes of a file (a pipe or `/dev/stdin` too): one that cannot be opened
/// or read is a [`Diagnostic::cannot_open`], one longer than `max` a load-time error saying so.
pub fn read_capped(path: &Path, max: u64) -> Result<Vec<u8>, Diagnostic> {
    use std::io::Read;
    let cannot = |e: std::io::Error| {
        Diagnostic::cannot_open(format!("cannot open input '{}': {}", path.display(), io_reason(&e)))
    };
    let file = std::fs::File::open(path).map_err(cannot)?;
    let mut bytes = Vec::new();
    file.take(max + 1).read_to_end(&mut bytes).map_err(cannot)?;
    if bytes.len() as u64 > max {
        return Err(Diagnostic::bare(format!(
            "'{}' is larger than {} MiB, the most an input may be",
            path.display(),
            max >> 20
        )));
    }
    Ok(bytes)
}

/// The short reason of an IO error, as shown in diagnostics.
pub fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        std::io::ErrorKind::IsADirectory => "is a directory".into(),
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
                    return self.read_root(p).map_err(|d| d.message);
                }
                continue;
            }
            for d in &dirs {
                let full = d.join(p);
                if full.is_file() {
                    return self.read_root(&full).map_err(|d| d.message);
                }
            }
        }
        for c in &candidates {
            if let Some((n, text)) = crate::stdlib::lookup(c, &self.extra) {
                return Ok(LoadedSource {
                    key: bundled_key(n),
                    name: format!("<bundled>/{n}"),
                    text: ccl_lang::source::shared_text(text),
                });
            }
        }
        if let Some(bare) = name.strip_suffix(';') {
            return Err(format!(
                "not found (the file name is everything up to the next white space; did you mean `include {bare}` without the ';'?)"
            ));
        }
        // A typo of a bundled library or of a `.ccl` file next to the including one.
        let mut known: Vec<String> = crate::stdlib::FILES
            .iter()
            .chain(self.extra.iter())
            .map(|(n, _)| n.trim_end_matches(".ccl").to_string())
            .collect();
        if let Some(d) = dirs.first()
            && let Ok(entries) = std::fs::read_dir(d)
        {
            for e in entries.flatten().take(1000) {
                let f = e.file_name().to_string_lossy().into_owned();
                if let Some(stem) = f.strip_suffix(".ccl") {
                    known.push(stem.to_string());
                }
            }
        }
        let bare = name.trim_end_matches(".ccl");
        if let Some(near) = ccl_lang::types::closest(bare, known.iter().map(String::as_str)) {
            return Err(format!("not found; did you mean `include {near}`?"));
        }
        Err("not found".into())
    }
}
