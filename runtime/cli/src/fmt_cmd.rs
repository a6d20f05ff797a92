//! `ccl fmt [--check] [FILE...]`: formats files in place (only those that change, atomically),
//! or stdin to stdout; `--check` lists the files that would change and exits 1.
//!
//! Exit status: 0 done (or, with `--check`, nothing would change), 1 some file would change
//! (`--check`), 65 a file has a syntax error or cannot be read (it is left untouched), 74 a
//! file could not be written.

use crate::cli::FmtArgs;
use ccl_lang::format::format_source;
use ccl_lang::{RenderOptions, SourceMap, render};
use std::io::{Read, Write};
use std::path::Path;

/// What happened to one input.
enum Outcome {
    Unchanged,
    Changed,
    Failed(i32),
}

/// Formats files (or stdin); returns the exit status.
pub fn run(a: &FmtArgs) -> i32 {
    if a.files.is_empty() {
        return run_stdin(a.check);
    }
    let mut status = 0;
    for f in &a.files {
        let code = match format_file(f, a.check) {
            Outcome::Unchanged => 0,
            Outcome::Changed if a.check => {
                println!("{}", f.display());
                1
            }
            Outcome::Changed => 0,
            Outcome::Failed(code) => code,
        };
        status = status.max(code);
    }
    status
}

fn run_stdin(check: bool) -> i32 {
    let mut bytes = Vec::new();
    let limit = ccl_runtime::loader::MAX_SOURCE_BYTES;
    if let Err(e) = std::io::stdin().take(limit + 1).read_to_end(&mut bytes) {
        eprintln!("ccl fmt: cannot read stdin: {e}");
        return 74;
    }
    if bytes.len() as u64 > limit {
        eprintln!("ccl fmt: stdin is larger than {} MiB, the most an input may be", limit >> 20);
        return 65;
    }
    let Ok(text) = String::from_utf8(bytes) else {
        eprintln!("ccl fmt: stdin is not UTF-8 text");
        return 65;
    };
    match format_text("<stdin>", &text) {
        Err(code) => code,
        Ok(out) if check => {
            if out == text {
                0
            } else {
                println!("<stdin>");
                1
            }
        }
        Ok(out) => {
            let mut stdout = std::io::stdout().lock();
            match stdout.write_all(out.as_bytes()).and_then(|_| stdout.flush()) {
                Ok(()) => 0,
                Err(e) => {
                    eprintln!("ccl fmt: cannot write stdout: {e}");
                    74
                }
            }
        }
    }
}

/// Formats `text`, or prints the syntax error (named `name`) and returns the exit status.
fn format_text(name: &str, text: &str) -> Result<String, i32> {
    format_source(text).map_err(|d| {
        let mut map = SourceMap::new();
        map.add(name, text); // FileId(0), which the diagnostic's spans refer to
        let color = crate::term::stderr_color();
        eprint!("{}", render(&map, &d, RenderOptions { color }));
        65
    })
}

fn format_file(path: &Path, check: bool) -> Outcome {
    let text =
        match ccl_runtime::loader::read_capped(path, ccl_runtime::loader::MAX_SOURCE_BYTES).map(String::from_utf8) {
            Ok(Ok(t)) => t,
            Ok(Err(_)) => {
                eprintln!("ccl fmt: '{}' is not UTF-8 text", path.display());
                return Outcome::Failed(65);
            }
            Err(d) => {
                eprintln!("ccl fmt: {}", d.message);
                return Outcome::Failed(d.exit_code());
            }
        };
    let out = match format_text(&path.display().to_string(), &text) {
        Ok(out) => out,
        Err(code) => return Outcome::Failed(code),
    };
    if out == text {
        return Outcome::Unchanged;
    }
    if check {
        return Outcome::Changed;
    }
    match write_atomically(path, &out) {
        Ok(()) => Outcome::Changed,
        Err(e) => {
            eprintln!("ccl fmt: cannot write '{}': {e}", path.display());
            Outcome::Failed(74)
        }
    }
}

/// Replaces the file's contents through a temporary file in the same directory and a rename,
/// keeping its permissions; a failure leaves the original as it was.
fn write_atomically(path: &Path, text: &str) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.ccl-fmt-{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        if let Ok(meta) = std::fs::metadata(path) {
            std::fs::set_permissions(&tmp, meta.permissions())?;
        }
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
