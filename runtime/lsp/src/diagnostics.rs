//! `ccl check` diagnostics as LSP diagnostics of the root document.
//!
//! A diagnostic inside an included file is shown on the root's `include` statement that brought
//! the file in, with the real place as related information.

use crate::analysis::Analysis;
use crate::position::{location, range};
use ccl_lang::diagnostic::{Diagnostic, Severity};
use lsp_types::{DiagnosticRelatedInformation, DiagnosticSeverity, Range, Uri};

/// The LSP diagnostics of the root document.
pub fn to_lsp(a: &Analysis, uri: &Uri) -> Vec<lsp_types::Diagnostic> {
    a.diagnostics.iter().map(|d| convert(a, uri, d)).collect()
}

fn convert(a: &Analysis, uri: &Uri, d: &Diagnostic) -> lsp_types::Diagnostic {
    let root = a.map.get(a.root);
    let mut message = d.message.clone();
    let mut at = Range::default();
    if let Some(span) = d.primary_span().filter(|s| a.map.try_get(s.file).is_some()) {
        if span.file == a.root {
            at = range(root, span);
        } else {
            if let Some(inc) = a.via.get(&span.file).and_then(|i| a.includes.get(*i)) {
                at = range(root, inc.span);
            }
            message = format!("{} (in {})", message, a.map.location(span));
        }
    }
    for n in &d.notes {
        message.push_str(&format!("\nnote: {n}"));
    }
    if let Some(h) = &d.hint {
        message.push_str(&format!("\nhelp: {h}"));
    }
    let related: Vec<DiagnosticRelatedInformation> = d
        .labels
        .iter()
        .filter(|l| !(l.primary && l.span.file == a.root) && a.map.try_get(l.span.file).is_some())
        .filter_map(|l| {
            let msg = if l.message.is_empty() { d.message.clone() } else { l.message.clone() };
            Some(DiagnosticRelatedInformation { location: location(a, uri, l.span)?, message: msg })
        })
        .collect();
    lsp_types::Diagnostic {
        range: at,
        severity: Some(match d.severity {
            Severity::Error => DiagnosticSeverity::ERROR,
            Severity::Warning => DiagnosticSeverity::WARNING,
        }),
        source: Some("ccl".into()),
        message,
        related_information: (!related.is_empty()).then_some(related),
        ..Default::default()
    }
}
