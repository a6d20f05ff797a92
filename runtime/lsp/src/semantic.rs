//! Semantic tokens (`textDocument/semanticTokens/full`): colour for editors that have no CCL
//! grammar of their own (Helix, Neovim), from the logos token stream and the name resolution:
//! keywords, types, numbers, strings, comments, operators, and each name by what it names
//! (function, program, parameter, variable, field, include target).

use crate::analysis::Analysis;
use crate::position::position;
use crate::resolve::{DefKind, Index};
use ccl_lang::syntax::lexer::{Token, tokenize};
use lsp_types::{SemanticToken, SemanticTokenType, SemanticTokens, SemanticTokensLegend};

/// The token types, in the order of their indices in the legend.
const TYPES: &[SemanticTokenType] = &[
    SemanticTokenType::KEYWORD,
    SemanticTokenType::TYPE,
    SemanticTokenType::NUMBER,
    SemanticTokenType::STRING,
    SemanticTokenType::COMMENT,
    SemanticTokenType::OPERATOR,
    SemanticTokenType::FUNCTION,
    SemanticTokenType::NAMESPACE,
    SemanticTokenType::PARAMETER,
    SemanticTokenType::VARIABLE,
    SemanticTokenType::PROPERTY,
];

/// The legend the server announces.
pub fn legend() -> SemanticTokensLegend {
    SemanticTokensLegend { token_types: TYPES.to_vec(), token_modifiers: Vec::new() }
}

fn index_of(t: &SemanticTokenType) -> u32 {
    TYPES.iter().position(|x| x == t).unwrap_or(0) as u32
}

/// The semantic tokens of the root document.
pub fn tokens(a: &Analysis, idx: &Index) -> SemanticTokens {
    let text = a.text();
    let file = a.map.get(a.root);
    let toks = tokenize(text);
    let mut spans: Vec<(usize, usize, u32)> = Vec::new();
    for (i, t) in toks.iter().enumerate() {
        let Some(kind) = t.token else { continue };
        let prev = i.checked_sub(1).and_then(|j| toks[j].token);
        let ty = match kind {
            Token::LineComment | Token::BlockComment => SemanticTokenType::COMMENT,
            Token::Str => SemanticTokenType::STRING,
            Token::Int | Token::Real => SemanticTokenType::NUMBER,
            Token::TypeName | Token::TypeVar => SemanticTokenType::TYPE,
            Token::Ident if prev == Some(Token::Include) => SemanticTokenType::NAMESPACE,
            Token::Ident if prev == Some(Token::Dot) => SemanticTokenType::PROPERTY,
            Token::Ident => match idx.at(a.root, t.range.start).map(|(_, d)| &d.kind) {
                Some(DefKind::Function | DefKind::External(_)) => SemanticTokenType::FUNCTION,
                Some(DefKind::Program(_)) => SemanticTokenType::NAMESPACE,
                Some(DefKind::Param | DefKind::Bound) => SemanticTokenType::PARAMETER,
                _ => SemanticTokenType::VARIABLE,
            },
            k if k.is_keyword() => SemanticTokenType::KEYWORD,
            Token::Operator | Token::Assign | Token::Arrow | Token::Backslash | Token::Prime => {
                SemanticTokenType::OPERATOR
            }
            _ => continue,
        };
        spans.push((t.range.start, t.range.end.min(text.len()), index_of(&ty)));
    }
    // Tokens may not span lines: a block comment or a string over several lines is one token a
    // line.
    let mut data = Vec::with_capacity(spans.len());
    let (mut line, mut col) = (0u32, 0u32);
    for (start, end, ty) in spans {
        let mut from = start;
        while from < end {
            let to = text[from..end].find('\n').map_or(end, |i| from + i);
            if to > from {
                let p = position(file, from);
                let length = text[from..to].encode_utf16().count() as u32;
                let delta_line = p.line - line;
                let delta_start = if delta_line == 0 { p.character - col } else { p.character };
                data.push(SemanticToken { delta_line, delta_start, length, token_type: ty, token_modifiers_bitset: 0 });
                (line, col) = (p.line, p.character);
            }
            from = to + 1;
        }
    }
    SemanticTokens { result_id: None, data }
}
