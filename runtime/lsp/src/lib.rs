//! The CCL language server.

/// Serves the Language Server Protocol over stdio; returns the exit status.
pub fn serve_stdio() -> i32 {
    eprintln!("ccl lsp: not built yet");
    1
}
