//! What the test files share: the repository's `.ccl` files.

use std::path::{Path, PathBuf};

/// A `.ccl` file of the repository.
pub struct CclFile {
    /// Its path from the repository's root.
    pub name: String,
    pub text: String,
    /// Whether ccl's own parser (`ccl_lang::syntax::parse_file`, what `ccl check` and `ccl fmt`
    /// parse with) accepts it: the syntax-error fixtures of `tests/` are refused.
    pub valid: bool,
}

/// Every `.ccl` file of the repository (this crate is `editors/tree-sitter-ccl`), in a stable
/// order, skipping build output (`target`, `target-*`), hidden directories (`.git`) and
/// `node_modules`. Fails if the walk finds no `stdlib/standard.ccl`, as the tests would then
/// prove nothing.
pub fn repository_files() -> Vec<CclFile> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        for path in entries.filter_map(Result::ok).map(|e| e.path()) {
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if path.is_dir() {
                if !name.starts_with("target") && !name.starts_with('.') && name != "node_modules" {
                    walk(&path, out);
                }
            } else if path.extension().is_some_and(|e| e == "ccl") {
                out.push(path);
            }
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut paths = Vec::new();
    walk(&root, &mut paths);
    paths.sort();
    let files: Vec<CclFile> = paths
        .into_iter()
        .filter_map(|path| {
            let text = std::fs::read_to_string(&path).ok()?;
            let valid = ccl_lang::syntax::parse_file(ccl_lang::FileId(0), &text).is_ok();
            Some(CclFile { name: path.strip_prefix(&root).unwrap_or(&path).display().to_string(), text, valid })
        })
        .collect();
    assert!(files.iter().any(|f| f.name.ends_with("stdlib/standard.ccl")), "no .ccl files under {}", root.display());
    files
}
