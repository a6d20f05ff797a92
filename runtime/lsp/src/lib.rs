//! The CCL language server (`ccl lsp`): diagnostics as `ccl check` gives them, hover with
//! inferred types, go to definition across includes, completion, document symbols and
//! formatting with `ccl fmt`'s layout, over the Language Server Protocol.
//!
//! [`serve_stdio`] is what `ccl lsp` runs; [`serve`] runs the same server over any
//! [`lsp_server::Connection`] (tests use an in-memory one).

pub mod analysis;
pub mod complete;
pub mod diagnostics;
pub mod goto;
pub mod hover;
pub mod position;
pub mod resolve;
pub mod semantic;
pub mod server;
pub mod symbols;
pub mod transport;
pub mod uri;

pub use lsp_server::Connection;

/// Serves one client over `conn`: the `initialize` handshake, then requests until `shutdown`
/// and `exit` (or until the client goes away).
pub fn serve(conn: Connection) -> Result<(), String> {
    server::Server::initialize(conn)?.run()
}

/// Serves the Language Server Protocol over stdin and stdout; returns the exit status (0; 65 on
/// a frame that cannot be read; 74 when stdin fails; see [`transport::serve_stdio`]).
pub fn serve_stdio() -> i32 {
    transport::serve_stdio(serve)
}
