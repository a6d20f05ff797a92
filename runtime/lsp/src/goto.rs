//! Go to definition: globals, functions, natives, programs, program parameters and locals,
//! lambda and let names, and include targets, across included files.

use crate::analysis::Analysis;
use crate::hover::token_at;
use crate::position::{location, origin_path};
use crate::resolve::Index;
use ccl_lang::source::Span;
use ccl_lang::syntax::lexer::Token;
use lsp_types::{Location, Position, Range, Uri};

/// The definition of what is at `offset` of the root document.
pub fn definition(a: &Analysis, idx: &Index, uri: &Uri, offset: usize) -> Option<Location> {
    let tok = token_at(a.text(), offset)?;
    let span = Span::new(a.root, tok.range.start, tok.range.end);
    let include = a
        .includes
        .iter()
        .find(|i| i.name_span == span || (tok.token == Some(Token::Include) && i.span.start == span.start));
    if let Some(inc) = include {
        let path = origin_path(inc.target.as_ref()?)?;
        let start = Position { line: 0, character: 0 };
        return Some(Location { uri: crate::uri::from_path(&path)?, range: Range { start, end: start } });
    }
    if tok.token != Some(Token::Ident) {
        return None;
    }
    let (_, def) = idx.at(a.root, offset)?;
    location(a, uri, def.span)
}
