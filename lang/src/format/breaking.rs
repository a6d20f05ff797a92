//! Splitting a printed expression that is too long at the operators of its outermost binary
//! operator chain (`a & b & c` at its `&`s), to continue it on the next lines.

use crate::syntax::lexer::{Token, tokenize};

/// The precedence level of a binary operator's text.
fn level(op: &str) -> Option<u8> {
    Some(match op {
        "&" | "|" | "<>" => 1,
        "<" | "<=" | ">" | ">=" | "=" | "!=" => 2,
        "+" | "-" | "<<" => 3,
        "*" | "/" | "%" | "#" | "@" => 4,
        "^" => 5,
        _ => return None,
    })
}

/// True for tokens that end an operand (so an operator after them is binary, not prefix).
fn ends_operand(t: Token) -> bool {
    use Token::*;
    matches!(t, Ident | Int | Real | Str | True | False | RParen | RBracket | RBrace | End | TypeVar)
}

/// Splits `s`, the printed form of a binary expression whose operator has precedence `lvl`,
/// into its chain: the first operand, then `(operator, operand)` pairs. Joining them with single
/// spaces gives `s` back. Only operators outside brackets, `let` and `if` are split at; with the
/// minimal parentheses of the printer, those of level `lvl` are exactly the chain's.
pub(crate) fn chain(s: &str, lvl: u8) -> (String, Vec<(String, String)>) {
    let toks = tokenize(s);
    let mut depth = 0i32;
    let mut cuts = Vec::new();
    let mut prev: Option<Token> = None;
    for t in &toks {
        let Some(kind) = t.token else {
            return (s.to_string(), Vec::new());
        };
        match kind {
            Token::LParen | Token::LBrace | Token::LBracket | Token::Let | Token::If => depth += 1,
            Token::RParen | Token::RBrace | Token::RBracket | Token::End => depth -= 1,
            Token::Operator
                if depth == 0 && prev.is_some_and(ends_operand) && level(&s[t.range.clone()]) == Some(lvl) =>
            {
                cuts.push(t.range.clone())
            }
            _ => {}
        }
        if !kind.is_comment() {
            prev = Some(kind);
        }
    }
    if cuts.is_empty() {
        return (s.to_string(), Vec::new());
    }
    let mut bounds = vec![0];
    for c in &cuts {
        bounds.push(c.start);
        bounds.push(c.end);
    }
    bounds.push(s.len());
    let pieces: Vec<String> = bounds.chunks(2).map(|b| s[b[0]..b[1]].trim().to_string()).collect();
    let rest = cuts.iter().zip(&pieces[1..]).map(|(c, x)| (s[c.clone()].to_string(), x.clone())).collect();
    (pieces[0].clone(), rest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_outer_chain_is_split() {
        let (first, rest) = chain("a & f(b & c) & -d < e & (x | y) & if p & q then r else s end", 1);
        assert_eq!(first, "a");
        let ops: Vec<&str> = rest.iter().map(|(o, x)| if o == "&" { x.as_str() } else { "?" }).collect();
        assert_eq!(ops, ["f(b & c)", "-d < e", "(x | y)", "if p & q then r else s end"]);
        let (first, rest) = chain("a - -b - c", 3);
        assert_eq!((first.as_str(), rest.len()), ("a", 2));
        assert_eq!(rest[0].1, "-b");
    }
}
