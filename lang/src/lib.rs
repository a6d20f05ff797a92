//! The CCL front end: lexing, parsing, the AST, Hindley-Milner type inference and diagnostics.
//!
//! This crate does no IO. Callers hand it text (and, for `include`, a [`include::SourceLoader`]
//! that fetches files), and get back trees, types and [`diagnostic::Diagnostic`]s.

pub mod ast;
pub mod diagnostic;
pub mod format;
pub mod include;
pub mod pretty;
pub mod source;
pub mod syntax;
pub mod types;

pub use diagnostic::{Diagnostic, RenderOptions, render};
pub use source::{FileId, SourceMap, Span};
