//! Document symbols: the programs, functions, natives and globals the document defines.

use crate::analysis::Analysis;
use crate::position::range;
use crate::resolve::external_signature;
use ccl_lang::ast::{ExprKind, Name, Stmt};
use ccl_lang::source::Span;
use lsp_types::{DocumentSymbol, SymbolKind};
use std::collections::HashSet;

/// The symbols of the root document, in order.
pub fn symbols(a: &Analysis) -> Vec<DocumentSymbol> {
    let file = a.map.get(a.root);
    let mut seen = HashSet::new();
    let mut out = Vec::new();
    let mut add =
        |name: &Name, whole: Span, kind: SymbolKind, detail: Option<String>, out: &mut Vec<DocumentSymbol>| {
            if kind != SymbolKind::MODULE && !seen.insert(name.text.clone()) {
                return;
            }
            #[allow(deprecated)]
            out.push(DocumentSymbol {
                name: name.text.to_string(),
                detail,
                kind,
                tags: None,
                deprecated: None,
                range: range(file, whole.to(name.span)),
                selection_range: range(file, name.span),
                children: None,
            });
        };
    for s in a.stmts.iter().filter(|s| s.span().file == a.root) {
        match s {
            Stmt::Program(p) => {
                let params: Vec<&str> = p.params.iter().map(Name::as_str).collect();
                add(&p.name, p.span, SymbolKind::MODULE, Some(format!("program({})", params.join(", "))), &mut out);
            }
            Stmt::Fun(f) => add(&f.name, f.span, SymbolKind::FUNCTION, Some("fun".into()), &mut out),
            Stmt::External(x) => add(&x.name, x.span, SymbolKind::FUNCTION, Some(external_signature(x)), &mut out),
            Stmt::SharingGroup(g) => add(&g.name, g.span, SymbolKind::STRUCT, Some("sharing group".into()), &mut out),
            Stmt::Assign(lv, e) if lv.path.is_empty() => {
                let kind =
                    if matches!(e.kind, ExprKind::Lambda(..)) { SymbolKind::FUNCTION } else { SymbolKind::VARIABLE };
                add(&lv.root, lv.span.to(e.span), kind, None, &mut out);
            }
            _ => {}
        }
    }
    out
}
