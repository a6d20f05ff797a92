//! The server: open documents, the message loop and request dispatch.

use crate::analysis::{Analysis, Overlay, analyze};
use crate::complete::{LibName, complete, library_names};
use crate::position::{offset, position};
use crate::resolve::Index;
use ccl_runtime::session::SessionOptions;
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, Response};
use lsp_types::notification::{
    DidChangeTextDocument, DidCloseTextDocument, DidOpenTextDocument, DidSaveTextDocument, Notification as _,
    PublishDiagnostics,
};
use lsp_types::request::{
    Completion, DocumentSymbolRequest, Formatting, GotoDefinition, HoverRequest, Request as _,
    SemanticTokensFullRequest,
};
use lsp_types::*;
use std::collections::HashMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::rc::Rc;

/// One open document with its latest analysis.
struct Doc {
    text: String,
    version: i32,
    current: Rc<(Analysis, Index)>,
    /// The latest analysis of a text that parsed (for completion while typing).
    good: Rc<(Analysis, Index)>,
}

/// The server state.
pub struct Server {
    conn: Connection,
    docs: HashMap<Uri, Doc>,
    opts: SessionOptions,
    libs: Option<Vec<LibName>>,
}

/// What the server offers.
pub fn capabilities() -> ServerCapabilities {
    ServerCapabilities {
        text_document_sync: Some(TextDocumentSyncCapability::Options(TextDocumentSyncOptions {
            open_close: Some(true),
            change: Some(TextDocumentSyncKind::FULL),
            save: Some(TextDocumentSyncSaveOptions::Supported(true)),
            ..Default::default()
        })),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        definition_provider: Some(OneOf::Left(true)),
        completion_provider: Some(CompletionOptions::default()),
        document_symbol_provider: Some(OneOf::Left(true)),
        document_formatting_provider: Some(OneOf::Left(true)),
        semantic_tokens_provider: Some(SemanticTokensServerCapabilities::SemanticTokensOptions(
            SemanticTokensOptions {
                legend: crate::semantic::legend(),
                full: Some(SemanticTokensFullOptions::Bool(true)),
                ..Default::default()
            },
        )),
        ..Default::default()
    }
}

/// Include directories from the client's `initializationOptions.includePath`.
fn include_path(init: &serde_json::Value) -> Vec<PathBuf> {
    init.get("initializationOptions")
        .and_then(|o| o.get("includePath"))
        .and_then(|p| p.as_array())
        .map(|a| a.iter().filter_map(|d| d.as_str()).map(PathBuf::from).collect())
        .unwrap_or_default()
}

impl Server {
    /// Does the `initialize` handshake on `conn` and returns the server.
    pub fn initialize(conn: Connection) -> Result<Server, String> {
        let (id, params) = conn.initialize_start().map_err(|e| e.to_string())?;
        let result = serde_json::json!({
            "capabilities": capabilities(),
            "serverInfo": { "name": "ccl", "version": env!("CARGO_PKG_VERSION") },
        });
        conn.initialize_finish(id, result).map_err(|e| e.to_string())?;
        let opts = SessionOptions { include_dirs: include_path(&params), use_ccl_path: true, ..Default::default() };
        Ok(Server { conn, docs: HashMap::new(), opts, libs: None })
    }

    /// Serves until `shutdown` and `exit` (or the client goes away).
    pub fn run(mut self) -> Result<(), String> {
        while let Ok(msg) = self.conn.receiver.recv() {
            match msg {
                Message::Request(req) => {
                    if self.conn.handle_shutdown(&req).map_err(|e| e.to_string())? {
                        return Ok(());
                    }
                    let id = req.id.clone();
                    let resp = catch_unwind(AssertUnwindSafe(|| self.request(req))).unwrap_or_else(|_| {
                        Response::new_err(id, ErrorCode::InternalError as i32, "internal error in ccl lsp".into())
                    });
                    self.send(resp.into());
                }
                Message::Notification(n) => {
                    if n.method == "exit" {
                        return Ok(());
                    }
                    let _ = catch_unwind(AssertUnwindSafe(|| self.notification(n)));
                }
                Message::Response(_) => {}
            }
        }
        Ok(())
    }

    fn send(&self, m: Message) {
        let _ = self.conn.sender.send(m);
    }

    fn request(&mut self, req: Request) -> Response {
        let id = req.id.clone();
        let result = match req.method.as_str() {
            HoverRequest::METHOD => self.with_params(&req, |s, p: HoverParams| {
                let tp = p.text_document_position_params;
                s.at(&tp.text_document.uri, tp.position, |a, idx, _, off| crate::hover::hover(a, idx, off))
            }),
            GotoDefinition::METHOD => self.with_params(&req, |s, p: GotoDefinitionParams| {
                let tp = p.text_document_position_params;
                let uri = tp.text_document.uri.clone();
                s.at(&uri, tp.position, |a, idx, _, off| crate::goto::definition(a, idx, &uri, off))
                    .map(GotoDefinitionResponse::Scalar)
            }),
            Completion::METHOD => self.with_params(&req, |s, p: CompletionParams| s.completion(p)),
            DocumentSymbolRequest::METHOD => self.with_params(&req, |s, p: DocumentSymbolParams| {
                let doc = s.docs.get(&p.text_document.uri)?;
                let a = if doc.current.0.parsed { &doc.current.0 } else { &doc.good.0 };
                Some(DocumentSymbolResponse::Nested(crate::symbols::symbols(a)))
            }),
            SemanticTokensFullRequest::METHOD => self.with_params(&req, |s, p: SemanticTokensParams| {
                let doc = s.docs.get(&p.text_document.uri)?;
                let (a, idx) = &*doc.current;
                Some(SemanticTokensResult::Tokens(crate::semantic::tokens(a, idx)))
            }),
            Formatting::METHOD => {
                self.with_params(&req, |s, p: DocumentFormattingParams| s.format(&p.text_document.uri))
            }
            _ => {
                return Response::new_err(
                    id,
                    ErrorCode::MethodNotFound as i32,
                    format!("unknown method {}", req.method),
                );
            }
        };
        match result {
            Ok(v) => Response::new_ok(id, v),
            Err(e) => Response::new_err(id, ErrorCode::InvalidParams as i32, e),
        }
    }

    fn with_params<P: serde::de::DeserializeOwned, R: serde::Serialize>(
        &mut self,
        req: &Request,
        f: impl FnOnce(&mut Server, P) -> Option<R>,
    ) -> Result<serde_json::Value, String> {
        let p: P = serde_json::from_value(req.params.clone()).map_err(|e| format!("bad parameters: {e}"))?;
        serde_json::to_value(f(self, p)).map_err(|e| e.to_string())
    }

    /// Runs `f` on the document's analysis at the byte offset of `pos`.
    fn at<R>(
        &self,
        uri: &Uri,
        pos: Position,
        f: impl FnOnce(&Analysis, &Index, &Doc, usize) -> Option<R>,
    ) -> Option<R> {
        let doc = self.docs.get(uri)?;
        let (a, idx) = &*doc.current;
        let off = offset(a.map.get(a.root), pos);
        f(a, idx, doc, off)
    }

    fn completion(&mut self, p: CompletionParams) -> Option<CompletionResponse> {
        if self.libs.is_none() {
            self.libs = Some(library_names());
        }
        let tp = p.text_document_position;
        let doc = self.docs.get(&tp.text_document.uri)?;
        let dir = crate::uri::to_path(&tp.text_document.uri).and_then(|p| p.parent().map(PathBuf::from));
        let (a, idx) = &*doc.current;
        let off = offset(a.map.get(a.root), tp.position);
        let libs = self.libs.as_deref().unwrap_or(&[]);
        let mut items = complete(a, idx, off, libs, dir.as_deref());
        let prefix = crate::complete::prefix_at(a.text(), off);
        if !a.parsed
            && doc.good.0.parsed
            && let Some(path) = crate::complete::record_path(a.text(), off - prefix.len())
        {
            // `r.` does not parse: the fields come from the types of the last version that did.
            let (g, gidx) = &*doc.good;
            return Some(CompletionResponse::Array(crate::complete::fields_of(g, gidx, &path, off, prefix)));
        }
        if !a.parsed && doc.good.0.parsed {
            // The text does not parse right now: offer the names of the last version that did.
            let (g, gidx) = &*doc.good;
            let known: std::collections::HashSet<String> = items.iter().map(|i| i.label.clone()).collect();
            let prefix = crate::complete::prefix_at(a.text(), off);
            let mut more = complete(g, gidx, usize::MAX, libs, dir.as_deref());
            more.retain(|i| !known.contains(&i.label) && i.label.starts_with(prefix));
            items.extend(more);
        }
        Some(CompletionResponse::Array(items))
    }

    fn format(&self, uri: &Uri) -> Option<Vec<TextEdit>> {
        let doc = self.docs.get(uri)?;
        let out = ccl_lang::format::format_source(&doc.text).ok()?;
        if out == doc.text {
            return Some(Vec::new());
        }
        let file = ccl_lang::source::SourceFile::new("", doc.text.clone());
        let end = position(&file, doc.text.len());
        Some(vec![TextEdit { range: Range { start: Position::default(), end }, new_text: out }])
    }

    fn notification(&mut self, n: Notification) {
        match n.method.as_str() {
            DidOpenTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<DidOpenTextDocumentParams>(n.params) {
                    let d = p.text_document;
                    self.update(d.uri, d.text, d.version);
                }
            }
            DidChangeTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<DidChangeTextDocumentParams>(n.params)
                    && let Some(change) = p.content_changes.into_iter().last()
                {
                    self.update(p.text_document.uri, change.text, p.text_document.version);
                }
            }
            DidSaveTextDocument::METHOD => {
                // Files that include the saved one may see it differently now.
                let uris: Vec<Uri> = self.docs.keys().cloned().collect();
                for uri in uris {
                    if let Some(d) = self.docs.get(&uri) {
                        let (text, version) = (d.text.clone(), d.version);
                        self.update(uri, text, version);
                    }
                }
            }
            DidCloseTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<DidCloseTextDocumentParams>(n.params) {
                    self.docs.remove(&p.text_document.uri);
                    self.publish(&p.text_document.uri, Vec::new(), None);
                }
            }
            _ => {}
        }
    }

    /// Analyses a document's new text and publishes its diagnostics.
    fn update(&mut self, uri: Uri, text: String, version: i32) {
        let path = crate::uri::to_path(&uri);
        let overlay: Overlay = self
            .docs
            .iter()
            .filter(|(u, _)| **u != uri)
            .filter_map(|(u, d)| {
                let p = crate::uri::to_path(u)?;
                Some((std::fs::canonicalize(&p).unwrap_or(p), d.text.clone()))
            })
            .collect();
        let a = analyze(path.as_deref(), &text, &self.opts, &overlay);
        let idx = Index::build(&a.stmts);
        let diagnostics = crate::diagnostics::to_lsp(&a, &uri);
        let current = Rc::new((a, idx));
        let good = match self.docs.get(&uri) {
            Some(old) if !current.0.parsed => old.good.clone(),
            _ => current.clone(),
        };
        self.docs.insert(uri.clone(), Doc { text, version, current, good });
        self.publish(&uri, diagnostics, Some(version));
    }

    fn publish(&self, uri: &Uri, diagnostics: Vec<lsp_types::Diagnostic>, version: Option<i32>) {
        let params = PublishDiagnosticsParams { uri: uri.clone(), diagnostics, version };
        self.send(Notification::new(PublishDiagnostics::METHOD.into(), params).into());
    }
}
