//! The `:` commands.

use super::engine::{Flow, Repl};
use super::format::{env_lines, guard_lines, program_lines, var_lines};
use ccl_lang::types::GlobalKind;
use std::path::PathBuf;

/// A command: its name, its arguments and what it does (for `:help` and completion).
pub struct CommandInfo {
    /// The name, with the colon.
    pub name: &'static str,
    /// Argument synopsis.
    pub args: &'static str,
    /// One line of help.
    pub help: &'static str,
}

/// Every command, in `:help` order.
pub const COMMANDS: &[CommandInfo] = &[
    CommandInfo { name: ":help", args: "", help: "this list (also :h, :?)" },
    CommandInfo { name: ":type", args: "EXPR", help: "the type of an expression, without evaluating it (also :t)" },
    CommandInfo { name: ":load", args: "FILE", help: "run a file's statements as if typed here" },
    CommandInfo { name: ":reload", args: "", help: "forget everything, then load the loaded files again" },
    CommandInfo { name: ":reset", args: "", help: "forget every definition and loaded file" },
    CommandInfo { name: ":env", args: "[all]", help: "your globals and their types (all: the libraries' too)" },
    CommandInfo { name: ":programs", args: "", help: "the declared programs" },
    CommandInfo { name: ":run", args: "PROG [N]", help: "start PROG (or an instance, p(3)), run N steps (default 1)" },
    CommandInfo { name: ":step", args: "[N]", help: "run one (or N) more steps of the last run" },
    CommandInfo { name: ":guards", args: "", help: "the last run's guards and their values, enabled first" },
    CommandInfo { name: ":vars", args: "", help: "the last run's variables, with their previous (') values" },
    CommandInfo { name: ":trace", args: "on|off", help: "print each guard that fires during :run and :step" },
    CommandInfo { name: ":quit", args: "", help: "leave (also :q, Ctrl-D)" },
];

/// Accepted short forms.
const ALIASES: &[(&str, &str)] =
    &[(":h", ":help"), (":?", ":help"), (":t", ":type"), (":q", ":quit"), (":exit", ":quit")];

/// The full name of a command word, if it is one.
pub fn resolve(word: &str) -> Option<&'static str> {
    if let Some((_, full)) = ALIASES.iter().find(|(a, _)| *a == word) {
        return Some(full);
    }
    COMMANDS.iter().find(|c| c.name == word).map(|c| c.name)
}

/// The help text.
pub fn help_text() -> String {
    let mut s = String::from(
        "Type a statement to run it: an expression, x := e, fun f x . e, external ...,\n\
         program p() := ..., or include NAME (the trailing ; is optional). An input with\n\
         an open bracket, let or if, or a trailing operator continues on the next line.\n\
         standard and math are already included.\n\
         Commands:\n",
    );
    for c in COMMANDS {
        let head = if c.args.is_empty() { c.name.to_string() } else { format!("{} {}", c.name, c.args) };
        s.push_str(&format!("  {head:<18} {}\n", c.help));
    }
    s.push_str("Ctrl-C interrupts a long evaluation or run; Ctrl-D at an empty prompt leaves.");
    s
}

/// Runs one command line (starting with `:`).
pub fn run(r: &mut Repl, line: &str) -> Flow {
    let line = line.trim();
    let (word, rest) = match line.find(char::is_whitespace) {
        Some(i) => (&line[..i], line[i..].trim()),
        None => (line, ""),
    };
    let Some(cmd) = resolve(word) else {
        r.note(&format!("unknown command {word}; :help lists the commands"));
        return Flow::Continue;
    };
    let usage = |r: &mut Repl| {
        if let Some(c) = COMMANDS.iter().find(|c| c.name == cmd) {
            r.note(format!("usage: {} {}", c.name, c.args).trim_end());
        }
    };
    let takes_args = COMMANDS.iter().any(|c| c.name == cmd && !c.args.is_empty());
    if !takes_args && !rest.is_empty() && cmd != ":help" {
        usage(r);
        return Flow::Continue;
    }
    match cmd {
        ":help" => {
            for l in help_text().lines() {
                r.out.line(l);
            }
            for l in r.ext.as_ref().map(|e| e.help()).unwrap_or_default() {
                r.out.line(&l);
            }
        }
        ":quit" => return Flow::Quit,
        ":type" => {
            let expr = rest.trim().trim_end_matches(';').trim_end();
            if expr.is_empty() {
                usage(r);
            } else {
                show_type(r, expr);
            }
        }
        ":load" => {
            let file = unquote(rest);
            if file.is_empty() {
                usage(r);
            } else {
                return r.load_file(&PathBuf::from(file));
            }
        }
        ":reload" => {
            r.reset(false);
            r.out.line("session reset");
            for f in r.files.clone() {
                if r.load_file(&f) == Flow::Quit {
                    return Flow::Quit;
                }
            }
        }
        ":reset" => {
            r.reset(true);
            r.out.line("session reset");
        }
        ":env" => {
            let from = match rest {
                "" => r.prelude_globals,
                "all" => 0,
                _ => {
                    usage(r);
                    return Flow::Continue;
                }
            };
            let lines = env_lines(&r.session, from);
            if lines.is_empty() {
                r.out.line("(no definitions yet; :env all also lists the standard library)");
            }
            for l in lines {
                r.out.line(&l);
            }
        }
        ":programs" => {
            let lines = program_lines(&r.session);
            if lines.is_empty() {
                r.out.line("(no programs declared)");
            }
            for l in lines {
                r.out.line(&l);
            }
        }
        ":run" => {
            let Some((target, n)) = run_args(rest) else {
                usage(r);
                return Flow::Continue;
            };
            if is_identifier(target) {
                r.start_run(target, n);
            } else if target.contains('(') {
                r.start_instance(target, n);
            } else {
                usage(r);
            }
        }
        ":step" => {
            let mut parts = rest.split_whitespace();
            let (n, None) = (parts.next(), parts.next()) else {
                usage(r);
                return Flow::Continue;
            };
            let Some(n) = count(n) else {
                usage(r);
                return Flow::Continue;
            };
            r.steps(n);
        }
        ":guards" => {
            let Some(lr) = &r.run else {
                r.note("no program is running; start one with :run PROG");
                return Flow::Continue;
            };
            let values = lr.run.guard_values(&mut r.session.machine);
            let lines = guard_lines(&lr.labels, &values);
            r.session.machine.limits.interrupt.store(false, std::sync::atomic::Ordering::SeqCst);
            if lines.is_empty() {
                r.out.line("(no guarded commands)");
            }
            for l in lines {
                r.out.line(&l);
            }
        }
        ":vars" => {
            let Some(lr) = &r.run else {
                r.note("no program is running; start one with :run PROG");
                return Flow::Continue;
            };
            let lines = var_lines(&lr.run.program, &r.session.machine);
            if lines.is_empty() {
                r.out.line("(no variables)");
            }
            for l in lines {
                r.out.line(&l);
            }
        }
        ":trace" => match rest {
            "on" => {
                r.trace = true;
                r.out.line("trace on");
            }
            "off" => {
                r.trace = false;
                r.out.line("trace off");
            }
            "" => {
                let s = if r.trace { "trace is on" } else { "trace is off" };
                r.out.line(s);
            }
            _ => usage(r),
        },
        _ => r.note(&format!("{cmd} is not available")),
    }
    Flow::Continue
}

/// The arguments of `:run`: what to run (a program's name, or an instance such as `p(3)` or
/// `p(1) + q(2) sharing x`) and the step count, a trailing number (1 when there is none).
fn run_args(rest: &str) -> Option<(&str, u64)> {
    let rest = rest.trim();
    if rest.is_empty() {
        return None;
    }
    if let Some((head, last)) = rest.rsplit_once(char::is_whitespace)
        && !last.is_empty()
        && last.bytes().all(|b| b.is_ascii_digit())
    {
        let head = head.trim_end();
        return if head.is_empty() { None } else { Some((head, last.parse().ok()?)) };
    }
    Some((rest, 1))
}

/// True for a plain name (`main`), as opposed to an instance expression (`p(3)`).
fn is_identifier(s: &str) -> bool {
    s.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// A step count: absent means 1.
fn count(s: Option<&str>) -> Option<u64> {
    match s {
        None => Some(1),
        Some(t) => t.parse().ok(),
    }
}

/// A file name, without surrounding quotes.
fn unquote(s: &str) -> &str {
    let s = s.trim();
    for q in ['"', '\''] {
        if let Some(inner) = s.strip_prefix(q).and_then(|t| t.strip_suffix(q)) {
            return inner;
        }
    }
    s
}

/// `:type EXPR`: `EXPR : TYPE`; a native's declared signature for the name of an external.
fn show_type(r: &mut Repl, expr: &str) {
    if let Some(id) = r.session.checker.lookup_global(expr)
        && matches!(r.session.checker.global(id).kind, GlobalKind::External(_))
    {
        let t = r.session.external_type(id);
        r.out.line(&format!("{expr} : {t}"));
        return;
    }
    match r.session.type_of(expr) {
        Ok(t) => r.out.line(&format!("{} : {t}", super::format::one_line(expr))),
        Err(d) => r.report(&d),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn run_takes_a_program_or_an_instance_and_a_count() {
        use super::run_args;
        assert_eq!(run_args("main"), Some(("main", 1)));
        assert_eq!(run_args("main 5"), Some(("main", 5)));
        assert_eq!(run_args("p(3)"), Some(("p(3)", 1)));
        assert_eq!(run_args(" p(3)  10 "), Some(("p(3)", 10)));
        assert_eq!(run_args("p(1) + q(f 2) sharing x"), Some(("p(1) + q(f 2) sharing x", 1)));
        assert_eq!(run_args(""), None);
        assert_eq!(run_args("main 99999999999999999999999"), None);
        assert!(super::is_identifier("main_2") && !super::is_identifier("p(3)") && !super::is_identifier("2"));
    }

    #[test]
    fn help_fits_80_columns() {
        for l in super::help_text().lines() {
            assert!(l.chars().count() <= 80, "{} columns: {l}", l.chars().count());
        }
    }
}
