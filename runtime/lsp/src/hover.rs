//! Hover: the inferred type of the name or expression under the cursor.

use crate::analysis::Analysis;
use crate::position::{origin_path, range};
use crate::resolve::{DefKind, Index};
use ccl_lang::source::Span;
use ccl_lang::syntax::lexer::{Spanned, Token, tokenize};
use lsp_types::{Hover, HoverContents, MarkupContent, MarkupKind};

/// The token of `text` under `offset` (the one it touches on its left when between two).
pub fn token_at(text: &str, offset: usize) -> Option<Spanned> {
    let toks = tokenize(text);
    let inside = toks.iter().find(|t| t.range.start <= offset && offset < t.range.end);
    inside.or_else(|| toks.iter().find(|t| t.range.end == offset)).cloned()
}

/// The hover text at `offset` of the root document.
pub fn hover(a: &Analysis, idx: &Index, offset: usize) -> Option<Hover> {
    let tok = token_at(a.text(), offset)?;
    let kind = tok.token?;
    let span = Span::new(a.root, tok.range.start, tok.range.end);
    if kind.is_comment() || (kind.is_keyword() && !matches!(kind, Token::True | Token::False)) {
        return None;
    }
    let (code, span, note) = if let Some(inc) = a.includes.iter().find(|i| i.name_span == span) {
        let target = inc.target.as_ref().and_then(origin_path).map(|p| p.display().to_string());
        (format!("include {}", a.map.snippet(span)), span, target.or(Some("not found".into())))
    } else if kind == Token::Ident {
        match idx.at(a.root, offset) {
            Some((use_span, def)) => name_hover(a, use_span, def)?,
            None => (format!("{} : {}", a.map.snippet(span), a.type_at(span)?), span, None),
        }
    } else {
        let (s, ty) = a.innermost_at(tok.range.start)?;
        (ty, s, None)
    };
    let mut value = format!("```ccl\n{code}\n```");
    if let Some(n) = note {
        value.push_str(&format!("\n\n{n}"));
    }
    Some(Hover {
        contents: HoverContents::Markup(MarkupContent { kind: MarkupKind::Markdown, value }),
        range: Some(range(a.map.get(a.root), span)),
    })
}

fn name_hover(a: &Analysis, use_span: Span, def: &crate::resolve::Def) -> Option<(String, Span, Option<String>)> {
    let name = &def.name;
    let text = match &def.kind {
        DefKind::Program(sig) => program_signature(a, name).unwrap_or_else(|| sig.clone()),
        DefKind::External(sig) => sig.clone(),
        DefKind::Group(members) => format!("sharing {name} := {members}"),
        _ => {
            let ty = a.type_at(use_span).or_else(|| a.type_at(def.span)).or_else(|| {
                let g = a.checker.lookup_global(name)?;
                a.show(a.checker.global(g).ty)
            });
            match ty {
                Some(t) => format!("{name} : {t}"),
                None => name.to_string(),
            }
        }
    };
    let what = match def.kind {
        DefKind::Global => "global variable",
        DefKind::Function => "function",
        DefKind::External(_) => "native function",
        DefKind::Program(_) => "program",
        DefKind::Param => "program parameter",
        DefKind::Local => "program variable",
        DefKind::Bound => "local name",
        DefKind::Group(_) => "sharing group",
    };
    Some((text, use_span, Some(what.to_string())))
}

/// `program p(a : integer, b : 'a)` from the checker, when the declaration checked.
pub fn program_signature(a: &Analysis, name: &str) -> Option<String> {
    let info = a.checker.program(a.checker.lookup_program(name)?);
    let mut namer = ccl_lang::types::TypeNamer::new();
    let params: Vec<String> = info
        .params
        .iter()
        .zip(&info.param_types)
        .map(|(p, t)| {
            if (t.0 as usize) < a.checker.types.len() {
                format!("{} : {}", p.text, namer.show(&a.checker.types, *t))
            } else {
                p.text.to_string()
            }
        })
        .collect();
    Some(format!("program {}({})", info.name, params.join(", ")))
}
