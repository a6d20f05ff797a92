//! The line editor's helper: highlighting, completion, hints and the "is this input complete?"
//! check, all from the logos token stream.

use super::commands::COMMANDS;
use super::input::{self, Place};
use ccl_lang::syntax::lexer::{KEYWORDS, Token, tokenize};
use rustyline::completion::{Completer, FilenameCompleter, Pair};
use rustyline::highlight::{CmdKind, Highlighter};
use rustyline::hint::Hinter;
use rustyline::validate::Validator;
use rustyline::{Context, Helper};
use std::borrow::Cow;
use std::collections::HashMap;

const RESET: &str = "\x1b[0m";
const KEYWORD: &str = "\x1b[35m";
const TYPE_NAME: &str = "\x1b[36m";
const LITERAL: &str = "\x1b[33m";
const STRING: &str = "\x1b[32m";
const COMMENT: &str = "\x1b[90m";
const OPERATOR: &str = "\x1b[34m";
const BAD: &str = "\x1b[1;31m";
const COMMAND: &str = "\x1b[1m";
const HINT: &str = "\x1b[90m";

/// What the editor knows about the session (refreshed after every input).
pub struct ReplHelper {
    /// Global names.
    pub globals: Vec<String>,
    /// Program names.
    pub programs: Vec<String>,
    /// The fields of the global records, by path (`r`, `r.inner`): offered after `r.`.
    pub fields: HashMap<String, Vec<String>>,
    /// Native modules and their symbols, sorted.
    pub natives: Vec<(String, Vec<String>)>,
    /// Commands a front end adds (see [`super::engine::Extension::commands`]): name, and
    /// whether it takes arguments.
    pub extra_commands: Vec<(String, bool)>,
    /// The earlier lines of the input under way (see [`super::input::Grouper::pending`]):
    /// a continuation line is highlighted as part of it (its closing brace matches).
    pub pending: String,
    files: FilenameCompleter,
}

impl ReplHelper {
    /// A helper; `natives` lists each native module with its symbols.
    pub fn new(natives: Vec<(String, Vec<String>)>) -> ReplHelper {
        ReplHelper {
            globals: Vec::new(),
            programs: Vec::new(),
            fields: HashMap::new(),
            natives,
            extra_commands: Vec::new(),
            pending: String::new(),
            files: FilenameCompleter::new(),
        }
    }

    /// Identifier completions of `prefix`: keywords, globals (the included libraries' names
    /// among them; a library not included offers nothing) and programs.
    fn code_candidates(&self, prefix: &str) -> Vec<String> {
        let mut v: Vec<String> = KEYWORDS
            .iter()
            .map(|k| k.to_string())
            .chain(self.globals.iter().cloned())
            .chain(self.programs.iter().cloned())
            .filter(|n| n.starts_with(prefix))
            .collect();
        v.sort();
        v.dedup();
        v
    }

    /// Completions at `pos` of `line`: the start of the replaced text and the candidates.
    pub fn candidates(&self, line: &str, pos: usize) -> (usize, Vec<Pair>) {
        let pos = input::floor_char_boundary(line, pos);
        let pairs =
            |v: Vec<String>| v.into_iter().map(|s| Pair { display: s.clone(), replacement: s }).collect::<Vec<_>>();
        if input::is_command(line) {
            let lead = line.len() - line.trim_start().len();
            let head = &line[lead..pos.max(lead)];
            let Some(space) = head.find(char::is_whitespace) else {
                let mut v: Vec<Pair> = COMMANDS
                    .iter()
                    .map(|c| (c.name.to_string(), !c.args.is_empty()))
                    .chain(self.extra_commands.iter().cloned())
                    .filter(|(name, _)| name.starts_with(head))
                    .map(|(name, args)| Pair {
                        display: name.clone(),
                        replacement: if args { format!("{name} ") } else { name },
                    })
                    .collect();
                v.sort_by(|a, b| a.display.cmp(&b.display));
                v.dedup_by(|a, b| a.display == b.display);
                return (lead, v);
            };
            let word = super::commands::resolve(&head[..space]).unwrap_or("");
            let (start, arg) = input::ident_before(line, pos);
            let options =
                |opts: &[&str]| pairs(opts.iter().filter(|o| o.starts_with(arg)).map(|o| o.to_string()).collect());
            return match word {
                ":run" if line[lead + space..start.max(lead + space)].trim().is_empty() => {
                    (start, pairs(self.programs.iter().filter(|p| p.starts_with(arg)).cloned().collect()))
                }
                ":trace" => (start, options(&["on", "off"])),
                ":env" => (start, options(&["all"])),
                ":load" => self.files.complete_path(line, pos).unwrap_or((pos, Vec::new())),
                ":type" => self.code_completions(line, pos),
                _ => (pos, Vec::new()),
            };
        }
        self.code_completions(line, pos)
    }

    fn code_completions(&self, line: &str, pos: usize) -> (usize, Vec<Pair>) {
        let pairs =
            |v: Vec<String>| v.into_iter().map(|s| Pair { display: s.clone(), replacement: s }).collect::<Vec<_>>();
        let (start, word) = input::ident_before(line, pos);
        match input::place(line, pos) {
            Place::Nothing => (pos, Vec::new()),
            Place::IncludeName => {
                let (fstart, found) = self.files.complete_path(line, pos).unwrap_or((pos, Vec::new()));
                // Only what can be included: `.ccl` files, and directories that may hold some.
                let mut found: Vec<Pair> = found
                    .into_iter()
                    .filter(|p| p.replacement.ends_with(".ccl") || p.replacement.ends_with(std::path::MAIN_SEPARATOR))
                    .collect();
                let typed = &line[fstart.min(pos)..pos];
                let mut bundled: Vec<Pair> = ccl_runtime::stdlib::FILES
                    .iter()
                    .map(|(n, _)| n.trim_end_matches(".ccl").to_string())
                    .filter(|n| n.starts_with(typed))
                    .map(|n| Pair { display: n.clone(), replacement: n })
                    .collect();
                bundled.append(&mut found);
                (fstart, bundled)
            }
            Place::NativeModule => {
                let v = self
                    .natives
                    .iter()
                    .map(|(m, _)| m.clone())
                    .filter(|m| m.starts_with(word))
                    .map(|m| format!("{m}\""))
                    .collect();
                (start, pairs(v))
            }
            Place::NativeSymbol(module) => {
                let v = self
                    .natives
                    .iter()
                    .filter(|(m, _)| *m == module || !self.natives.iter().any(|(n, _)| *n == module))
                    .flat_map(|(_, syms)| syms.iter())
                    .filter(|s| s.starts_with(word))
                    .map(|s| format!("{s}\""))
                    .collect();
                (start, pairs(v))
            }
            Place::Code => {
                if let Some(path) = record_path(line, start).filter(|_| word.is_empty()) {
                    return (start, pairs(self.fields.get(&path).cloned().unwrap_or_default()));
                }
                if word.is_empty() {
                    // Tab at the start of a line indents.
                    let line_start = line[..pos].rfind('\n').map_or(0, |i| i + 1);
                    if line[line_start..pos].trim().is_empty() {
                        return (pos, vec![Pair { display: "  ".into(), replacement: "  ".into() }]);
                    }
                    return (pos, Vec::new());
                }
                if word.starts_with(|c: char| c.is_ascii_digit()) {
                    return (pos, Vec::new());
                }
                if let Some(path) = record_path(line, start) {
                    let fields = self.fields.get(&path).cloned().unwrap_or_default();
                    return (start, pairs(fields.into_iter().filter(|f| f.starts_with(word)).collect()));
                }
                (start, pairs(self.code_candidates(word)))
            }
        }
    }
}

/// The record path before a field being typed: `r.in` with the word starting at `start` gives
/// `r`, `r.a.b` gives `r.a`; `None` when no `.` precedes the word (or what precedes is not a
/// chain of names).
fn record_path(line: &str, start: usize) -> Option<String> {
    let before = line.get(..start)?.strip_suffix('.')?;
    let (mut at, _) = input::ident_before(before, before.len());
    let mut path = vec![before.get(at..)?.to_string()];
    while let Some(b) = before.get(..at).and_then(|b| b.strip_suffix('.')) {
        let (s, w) = input::ident_before(b, b.len());
        if w.is_empty() {
            return None;
        }
        path.push(w.to_string());
        at = s;
    }
    let root = path.last()?;
    if root.is_empty() || root.starts_with(|c: char| c.is_ascii_digit()) {
        return None;
    }
    path.reverse();
    Some(path.join("."))
}

impl Completer for ReplHelper {
    type Candidate = Pair;

    fn complete(&self, line: &str, pos: usize, _ctx: &Context<'_>) -> rustyline::Result<(usize, Vec<Pair>)> {
        Ok(self.candidates(line, pos))
    }
}

impl Hinter for ReplHelper {
    type Hint = String;

    /// The rest of the only completion of the word before the cursor (at the end of the input),
    /// shown dimmed; the right arrow accepts it.
    fn hint(&self, line: &str, pos: usize, _ctx: &Context<'_>) -> Option<String> {
        if pos != line.len() || line.is_empty() {
            return None;
        }
        let (start, cands) = self.candidates(line, pos);
        let typed = line.get(start..pos)?;
        if cands.len() != 1 || typed.chars().count() < 2 {
            return None;
        }
        let full = cands[0].replacement.trim_end();
        let rest = full.strip_prefix(typed)?;
        if rest.is_empty() || rest.ends_with('"') { None } else { Some(rest.to_string()) }
    }
}

/// Every line is accepted as it is: the REPL groups lines into inputs itself (see
/// [`super::input::Grouper`]) and shows a continuation prompt.
impl Validator for ReplHelper {}

impl Highlighter for ReplHelper {
    fn highlight<'l>(&self, line: &'l str, _pos: usize) -> Cow<'l, str> {
        if self.pending.is_empty() {
            Cow::Owned(highlight_with(line, &self.extra_commands))
        } else {
            Cow::Owned(highlight_continued(&self.pending, line))
        }
    }

    fn highlight_hint<'h>(&self, hint: &'h str) -> Cow<'h, str> {
        Cow::Owned(format!("{HINT}{hint}{RESET}"))
    }

    fn highlight_char(&self, _line: &str, _pos: usize, kind: CmdKind) -> bool {
        // Any edit can change how the rest of the input lexes: redraw it all.
        kind != CmdKind::MoveCursor
    }
}

impl Helper for ReplHelper {}

/// The input with ANSI colours: keywords, type names, literals, strings, comments and
/// operators; unmatched brackets, unknown characters and unterminated strings or comments in
/// bold red. A `:` command's name is bold (and the expression of `:type` is highlighted).
pub fn highlight(line: &str) -> String {
    highlight_with(line, &[])
}

/// [`highlight`], with the commands a front end adds known too.
pub fn highlight_with(line: &str, extra: &[(String, bool)]) -> String {
    if input::is_command(line) {
        let lead = line.len() - line.trim_start().len();
        let end = line[lead..].find(char::is_whitespace).map_or(line.len(), |i| lead + i);
        let word = &line[lead..end];
        let rest = &line[end..];
        let rest =
            if super::commands::resolve(word) == Some(":type") { highlight_code(rest) } else { rest.to_string() };
        let known = super::commands::resolve(word).is_some() || extra.iter().any(|(n, _)| n == word);
        let style = if known { COMMAND } else { BAD };
        return format!("{}{style}{word}{RESET}{rest}", &line[..lead]);
    }
    highlight_code(line)
}

/// A continuation line, highlighted as the end of `earlier` + `line` (so that a `}` closing a
/// brace of an earlier line is not marked, and a comment or string begun earlier goes on).
pub fn highlight_continued(earlier: &str, line: &str) -> String {
    let all = format!("{earlier}{line}");
    highlight_from(&all, earlier.len())
}

fn highlight_code(line: &str) -> String {
    highlight_from(line, 0)
}

/// The highlighting of `text[from..]`, with the tokens (and bracket matching) of all `text`.
fn highlight_from(text: &str, from: usize) -> String {
    let line = text;
    let toks = tokenize(line);
    // Bracket matching: a closer without its opener, and an opener never closed, are bad.
    let mut bad = vec![false; toks.len()];
    let mut open: Vec<(usize, Token)> = Vec::new();
    for (i, t) in toks.iter().enumerate() {
        match t.token {
            Some(k @ (Token::LParen | Token::LBrace | Token::LBracket)) => open.push((i, k)),
            Some(k @ (Token::RParen | Token::RBrace | Token::RBracket)) => {
                let want = match k {
                    Token::RParen => Token::LParen,
                    Token::RBrace => Token::LBrace,
                    _ => Token::LBracket,
                };
                match open.last() {
                    Some((_, o)) if *o == want => {
                        open.pop();
                    }
                    _ => bad[i] = true,
                }
            }
            _ => {}
        }
    }
    for (i, _) in open {
        bad[i] = true;
    }
    let mut s = String::with_capacity(line.len() * 2);
    let mut at = from.min(line.len());
    for (i, t) in toks.iter().enumerate() {
        let (a, b) = (t.range.start.min(line.len()), t.range.end.min(line.len()));
        if b <= at {
            continue;
        }
        // A token begun on an earlier line: its part on this one.
        let a = a.max(at);
        s.push_str(&line[at..a]);
        let text = &line[a..b];
        let style = if bad[i] {
            Some(BAD)
        } else {
            match t.token {
                None | Some(Token::UnterminatedStr | Token::UnterminatedComment) => Some(BAD),
                Some(Token::LineComment | Token::BlockComment) => Some(COMMENT),
                Some(Token::Str) => Some(STRING),
                Some(Token::Int | Token::Real | Token::True | Token::False) => Some(LITERAL),
                Some(Token::TypeName | Token::TypeVar) => Some(TYPE_NAME),
                Some(Token::Ident) if i > 0 && toks[i - 1].token == Some(Token::Include) => Some(STRING),
                Some(k) if k.is_keyword() => Some(KEYWORD),
                Some(
                    Token::Operator | Token::Assign | Token::Arrow | Token::Backslash | Token::Prime | Token::Ellipsis,
                ) => Some(OPERATOR),
                _ => None,
            }
        };
        match style {
            Some(st) => {
                s.push_str(st);
                s.push_str(text);
                s.push_str(RESET);
            }
            None => s.push_str(text),
        }
        at = b;
    }
    s.push_str(&line[at.min(line.len())..]);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn helper() -> ReplHelper {
        let mut h = ReplHelper::new(vec![
            ("math".into(), vec!["sin".into(), "sqrt".into()]),
            ("std".into(), vec!["print".into()]),
        ]);
        h.globals = vec!["map".into(), "makelist".into(), "sq".into(), "length".into()];
        h.programs = vec!["main".into(), "counter".into()];
        h
    }

    fn names(v: (usize, Vec<Pair>)) -> (usize, Vec<String>) {
        (v.0, v.1.into_iter().map(|p| p.replacement).collect())
    }

    #[test]
    fn completes_keywords_globals_programs_and_commands() {
        let h = helper();
        assert_eq!(names(h.candidates("x := ma", 7)), (5, vec!["main".into(), "makelist".into(), "map".into()]));
        assert_eq!(names(h.candidates("le", 2)), (0, vec!["length".into(), "let".into()]));
        assert_eq!(names(h.candidates(":ru", 3)), (0, vec![":run ".into()]));
        assert_eq!(names(h.candidates(":run co", 7)), (5, vec!["counter".into()]));
        assert_eq!(names(h.candidates(":trace o", 8)), (7, vec!["on".into(), "off".into()]));
        assert_eq!(names(h.candidates("include ma", 10)).1[0], "math");
        assert_eq!(
            names(h.candidates("external real s ( real ) \"math\" \"s", 34)),
            (33, vec!["sin\"".into(), "sqrt\"".into()])
        );
        assert_eq!(names(h.candidates("print(\"ma", 9)).1, Vec::<String>::new());
        assert_eq!(names(h.candidates("{\n", 2)).1, vec!["  ".to_string()]);
    }

    #[test]
    fn record_fields_after_a_dot() {
        let mut h = helper();
        h.fields.insert("r".into(), vec!["size".into(), "inner".into(), "sum".into()]);
        h.fields.insert("r.inner".into(), vec!["depth".into()]);
        assert_eq!(names(h.candidates("x := r.s", 8)), (7, vec!["size".into(), "sum".into()]));
        assert_eq!(names(h.candidates("r.", 2)), (2, vec!["size".into(), "inner".into(), "sum".into()]));
        assert_eq!(names(h.candidates("f(r.inner.d", 11)), (10, vec!["depth".into()]));
        // Not a record: nothing, rather than every name.
        assert_eq!(names(h.candidates("q.s", 3)).1, Vec::<String>::new());
        assert_eq!(names(h.candidates("1.5", 3)).1, Vec::<String>::new());
        assert_eq!(record_path("a .b", 3), None);
    }

    #[test]
    fn after_include_only_libraries_and_ccl_files() {
        let dir = std::env::temp_dir().join(format!("ccl-include-completion-{}", std::process::id()));
        let _ = std::fs::create_dir_all(dir.join("sub"));
        std::fs::write(dir.join("lib_a.ccl"), "").unwrap();
        std::fs::write(dir.join("lib_notes.txt"), "").unwrap();
        let h = helper();
        let line = format!("include {}/lib", dir.display());
        let got = names(h.candidates(&line, line.len())).1;
        let _ = std::fs::remove_dir_all(&dir);
        assert!(got.iter().any(|n| n.ends_with("lib_a.ccl")), "{got:?}");
        assert!(!got.iter().any(|n| n.ends_with(".txt")), "{got:?}");
        let got = names(h.candidates("include ud", 10)).1;
        assert_eq!(got, vec!["udp".to_string()]);
    }

    #[test]
    fn highlighting_marks_unmatched_brackets() {
        let s = highlight("{ 1, 2 ]");
        assert!(s.starts_with(&format!("{BAD}{{{RESET}")), "{s:?}");
        assert!(s.ends_with(&format!("{BAD}]{RESET}")), "{s:?}");
        let s = highlight("let x := 1 in x end");
        assert!(s.contains(&format!("{KEYWORD}let{RESET}")), "{s:?}");
        assert!(s.contains(&format!("{LITERAL}1{RESET}")), "{s:?}");
        // Highlighting never changes the text.
        let strip = |s: &str| {
            let mut o = String::new();
            let mut it = s.chars();
            while let Some(c) = it.next() {
                if c == '\x1b' {
                    for d in it.by_ref() {
                        if d == 'm' {
                            break;
                        }
                    }
                } else {
                    o.push(c);
                }
            }
            o
        };
        for t in ["x := \"a\\\"b\" // c", ":type map", "$ é ( ]", "include ../x-y.ccl", "/* open"] {
            assert_eq!(strip(&highlight(t)), t);
        }
    }

    #[test]
    fn continuation_lines_are_highlighted_with_the_earlier_lines() {
        let s = highlight_continued("program p() := {\n", "  x := 1 }");
        assert!(s.ends_with(" }"), "{s:?}");
        assert!(!s.contains(BAD), "{s:?}");
        assert!(s.starts_with("  x "), "{s:?}");
        let s = highlight_continued("x := /* a\n", "b */ 1");
        assert!(s.starts_with(&format!("{COMMENT}b */{RESET}")), "{s:?}");
        assert_eq!(highlight_continued("{\n", "]"), format!("{BAD}]{RESET}"));
    }

    #[test]
    fn hints_show_the_rest_of_the_only_completion() {
        let h = helper();
        let hist = rustyline::history::DefaultHistory::new();
        let ctx = Context::new(&hist);
        assert_eq!(h.hint("makel", 5, &ctx), Some("ist".into()));
        assert_eq!(h.hint(":prog", 5, &ctx), Some("rams".into()));
        assert_eq!(h.hint("ma", 2, &ctx), None);
    }
}
