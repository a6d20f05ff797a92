//! pest's parse errors as diagnostics: the position of the offending token and the rules
//! pest expected, named as a user would say them ("an expression", "';'").

use crate::diagnostic::Diagnostic;
use crate::source::{FileId, Span};
use crate::syntax::lexer;
use crate::syntax::pest_tree::Rule;

fn rule_name(r: &Rule) -> String {
    use Rule::*;
    match r {
        EOI => "end of input",
        semi => "';'",
        ident => "a name",
        expr | app | expr_only => "an expression",
        int | real | string | true_lit | false_lit => "a literal",
        command => "a command",
        stmt => "a statement",
        type_expr | type_app => "a type",
        file_name => "a file name",
        assign_op => "':='",
        colon => "':'",
        infix => "an operator",
        op_and | op_or | op_concat | op_merge | op_le | op_lt | op_ge | op_gt | op_eq | op_ne | op_add | op_sub
        | op_mul | op_div | op_rem | op_append | op_cons | op_pow => "an operator",
        op_not | op_neg | op_prev | op_head | op_tail | lambda_head => "a prefix operator",
        field => "'.field'",
        index => "'[index]'",
        call => "a call",
        args => "arguments",
        paren => "'('",
        list => "'{'",
        record => "'['",
        let_expr => "'let'",
        binding => "a binding 'name := value'",
        if_expr => "'if'",
        kw_in => "'in'",
        kw_then => "'then'",
        kw_else => "'else'",
        kw_end => "'end'",
        sharing | kw_sharing => "'sharing'",
        plus_tail => "'+'",
        pstat | stat | guard_body | needs => "a program statement",
        include => "'include'",
        program_decl => "a program declaration",
        fun_decl => "a function declaration",
        external_decl => "an external declaration",
        prog | atomic | instance | compose => "a program",
        other => return format!("{other:?}"),
    }
    .to_string()
}

pub(crate) fn pest_error(file: FileId, text: &str, e: pest::error::Error<Rule>) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    let (start, end) = match e.location {
        InputLocation::Pos(p) => (p, p),
        InputLocation::Span((s, e)) => (s, e),
    };
    // Point at the offending token rather than an empty position.
    let end = if end > start {
        end
    } else {
        let rest = &text[start.min(text.len())..];
        let len = lexer::tokenize(rest).first().map_or(0, |t| if t.range.start == 0 { t.range.end } else { 0 });
        start + len.max(usize::from(start < text.len()).min(rest.chars().next().map_or(0, char::len_utf8)))
    };
    let found = if start >= text.len() { "end of input".to_string() } else { format!("'{}'", &text[start..end]) };
    let message = match &e.variant {
        ErrorVariant::ParsingError { positives, .. } => {
            let mut names: Vec<String> = positives.iter().map(rule_name).collect();
            names.sort();
            names.dedup();
            let expected = match names.len() {
                0 => String::new(),
                1 => names[0].clone(),
                _ => {
                    let last = names.pop().unwrap_or_default();
                    format!("{} or {}", names.join(", "), last)
                }
            };
            if expected.is_empty() {
                format!("syntax error: unexpected {found}")
            } else {
                format!("syntax error: expected {expected}, found {found}")
            }
        }
        // The call budget ran out (see `pest_tree::CALLS_PER_BYTE`): pest's position then says
        // nothing, but an unclosed bracket, the usual cause, can still be named.
        ErrorVariant::CustomError { message } if message == "call limit reached" => {
            let d = Diagnostic::error(
                Span::new(file, start, end),
                "syntax error: this text can be read in too many ways to say where it goes wrong",
            )
            .with_primary_message("the parser gave up here")
            .with_hint("check the brackets and the ';' before this point");
            return crate::syntax::hints::unclosed_anywhere(file, text).unwrap_or(d);
        }
        ErrorVariant::CustomError { message } => format!("syntax error: {message}"),
    };
    let d = Diagnostic::error(Span::new(file, start, end), message).with_primary_message("here");
    crate::syntax::hints::refine(file, text, start, d)
}
