//! `ccl check`: parse and type-check without running.

use crate::cli::CheckArgs;
use ccl_lang::diagnostic::Diagnostic;
use ccl_runtime::check::check_file_fully;
use ccl_runtime::session::SessionOptions;

/// Checks each file; prints every diagnostic; exit 0 when all are clean, else 65 (66 when a
/// file cannot be opened).
pub fn check(a: &CheckArgs) -> i32 {
    let color = crate::term::stderr_color();
    let mut status = 0;
    for f in &a.files {
        let opts = SessionOptions { include_dirs: a.load.include.clone(), use_ccl_path: true, ..Default::default() };
        let checked = check_file_fully(f, &opts);
        let diags: &[Diagnostic] = &checked.diagnostics;
        for d in diags {
            eprint!("{}", ccl_lang::render(&checked.map, d, ccl_lang::RenderOptions { color }));
        }
        status = diags.iter().map(Diagnostic::exit_code).fold(status, i32::max);
        // The process ends soon: returning the tree's many small blocks to the allocator one
        // by one would take a tenth of the check of a large file, for nothing.
        std::mem::forget(checked);
    }
    status
}
