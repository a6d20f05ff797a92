//! `ccl check`: parse and type-check without running.

use crate::cli::CheckArgs;
use ccl_lang::diagnostic::Diagnostic;
use ccl_runtime::check::check_file;
use ccl_runtime::session::SessionOptions;

/// Checks each file; prints every diagnostic; exit 0 when all are clean, else 65.
pub fn check(a: &CheckArgs) -> i32 {
    let color = crate::term::stderr_color();
    let mut failed = false;
    for f in &a.files {
        let opts = SessionOptions { include_dirs: a.load.include.clone(), use_ccl_path: true, ..Default::default() };
        let (map, diags): (_, Vec<Diagnostic>) = check_file(f, &opts);
        for d in &diags {
            eprint!("{}", ccl_lang::render(&map, d, ccl_lang::RenderOptions { color }));
        }
        failed |= !diags.is_empty();
    }
    if failed { 65 } else { 0 }
}
