//! The REPL's output lines: results of statements, `:env`, `:programs`, `:guards`, `:vars`,
//! and the writer that keeps track of whether the output is at the start of a line.

use ccl_lang::source::SourceMap;
use ccl_lang::types::GlobalKind;
use ccl_runtime::machine::{Machine, Trap, TrapKind};
use ccl_runtime::program::Instantiated;
use ccl_runtime::session::{Echo, Session};
use ccl_runtime::value::{Value, show};
use std::cell::{Cell, RefCell};
use std::io::Write;
use std::rc::Rc;

/// The line a statement's result prints, or `None` when it prints nothing (a unit value, an
/// include).
pub fn echo_line(e: &Echo) -> Option<String> {
    match e {
        Echo::Value { value, .. } if value.is_unit() => None,
        Echo::Value { value, ty } => Some(format!("{} : {ty}", show(value))),
        Echo::Binding { name, ty, value } => Some(format!("{name} : {ty} = {}", show(value))),
        Echo::Function { name, ty } => Some(format!("{name} : {ty}")),
        Echo::Program(name) => Some(format!("program {name}")),
        Echo::Nothing => None,
    }
}

/// One line per global from index `from` on, in definition order: `x : integer = 5` for values,
/// `f : integer -> integer` for functions and natives.
pub fn env_lines(s: &Session, from: usize) -> Vec<String> {
    let globals = s.checker.globals();
    let mut out = Vec::new();
    for (i, g) in globals.iter().enumerate().skip(from) {
        let id = ccl_lang::types::GlobalId(i as u32);
        match &g.kind {
            GlobalKind::External(_) => out.push(format!("{} : {}", g.name, s.external_type(id))),
            GlobalKind::Value => {
                let ty = s.checker.show(g.ty);
                match s.machine.globals.get(i).map(|c| &c.val) {
                    Some(Value::Closure(_)) | None => out.push(format!("{} : {ty}", g.name)),
                    Some(v) => out.push(format!("{} : {ty} = {}", g.name, show(v))),
                }
            }
        }
    }
    out
}

/// The program `:run p(3)` declares to run an instance with arguments (`program
/// __repl_run() := p(3)`): hidden from `:programs`, completion and the names of instances.
pub const SCRATCH_PROGRAM: &str = "__repl_run";

/// An instance's name as the REPL shows it: without the [`SCRATCH_PROGRAM`] it runs in.
pub fn shown_instance(inst: &str) -> &str {
    inst.strip_prefix(SCRATCH_PROGRAM).and_then(|r| r.strip_prefix('/')).unwrap_or(inst)
}

/// One line per declared program, sorted by name: `program p(a, b)`.
pub fn program_lines(s: &Session) -> Vec<String> {
    s.checker
        .program_names()
        .iter()
        .filter(|n| ***n != *SCRATCH_PROGRAM)
        .filter_map(|n| s.checker.lookup_program(n))
        .map(|id| {
            let p = s.checker.program(id);
            let params: Vec<&str> = p.params.iter().map(|n| &*n.text).collect();
            format!("program {}({})", p.name, params.join(", "))
        })
        .collect()
}

/// Source text on one line: runs of white space become one space.
pub fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// `instance: guard` for each guarded command of a run, in step order.
pub fn guard_labels(map: &SourceMap, p: &Instantiated) -> Vec<String> {
    p.commands
        .iter()
        .map(|gc| {
            let inst = p.instances.get(gc.instance).map_or("?", |i| shown_instance(i));
            format!("{inst}: {}", one_line(map.snippet(gc.guard_span)))
        })
        .collect()
}

/// What a trap says, in a few words.
pub fn trap_message(t: &Trap) -> String {
    match &*t.0 {
        TrapKind::Error { message, .. } => message.clone(),
        TrapKind::Exit => "exit() called".into(),
        TrapKind::Interrupt => "interrupted".into(),
    }
}

/// The `:guards` listing: enabled guards first, then disabled ones, then those whose guard
/// failed to evaluate; textual order within each group.
pub fn guard_lines(labels: &[String], values: &[Result<bool, Trap>]) -> Vec<String> {
    let mut on = Vec::new();
    let mut off = Vec::new();
    let mut bad = Vec::new();
    for (label, v) in labels.iter().zip(values) {
        match v {
            Ok(true) => on.push(format!("true  {label}")),
            Ok(false) => off.push(format!("false {label}")),
            Err(t) => bad.push(format!("error {label}  ({})", trap_message(t))),
        }
    }
    on.into_iter().chain(off).chain(bad).collect()
}

/// The `:vars` listing: `instance: x = 3  'x = 2` per variable, in instance order.
pub fn var_lines(p: &Instantiated, m: &Machine) -> Vec<String> {
    p.vars
        .iter()
        .map(|v| match m.cells.get(v.cell as usize) {
            Some(c) => {
                let inst = shown_instance(&v.instance);
                format!("{inst}: {} = {}  '{} = {}", v.name, show(&c.val), v.name, show(&c.prev))
            }
            None => format!("{}: {} (gone)", shown_instance(&v.instance), v.name),
        })
        .collect()
}

/// A writer that remembers whether the last byte written was a newline (or nothing was
/// written yet).
pub struct Tracked<W: Write> {
    inner: W,
    at_line_start: Rc<Cell<bool>>,
}

impl<W: Write> Tracked<W> {
    /// Wraps `inner`; `flag` is true while the output is at the start of a line.
    pub fn new(inner: W, flag: Rc<Cell<bool>>) -> Tracked<W> {
        Tracked { inner, at_line_start: flag }
    }
}

impl<W: Write> Write for Tracked<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        if n > 0 {
            self.at_line_start.set(buf[n - 1] == b'\n');
        }
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// The REPL's standard output (shared with the session's `print`), with line tracking.
#[derive(Clone)]
pub struct Out {
    /// The writer (also the session's output).
    pub w: Rc<RefCell<Box<dyn Write>>>,
    at_line_start: Rc<Cell<bool>>,
}

impl Out {
    /// Wraps a writer.
    pub fn new(inner: Box<dyn Write>) -> Out {
        let flag = Rc::new(Cell::new(true));
        let w: Box<dyn Write> = Box::new(Tracked::new(inner, flag.clone()));
        Out { w: Rc::new(RefCell::new(w)), at_line_start: flag }
    }

    /// Ends a line left open by the program's output (e.g. `print("a")`), so that what comes
    /// next starts on a line of its own; flushes.
    pub fn finish(&self) {
        let mut w = self.w.borrow_mut();
        if !self.at_line_start.get() {
            let _ = w.write_all(b"\n");
        }
        let _ = w.flush();
    }

    /// Writes one line (after finishing an open one).
    pub fn line(&self, s: &str) {
        self.finish();
        let mut w = self.w.borrow_mut();
        let _ = w.write_all(s.as_bytes()).and_then(|_| w.write_all(b"\n")).and_then(|_| w.flush());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Default)]
    struct Buf(Rc<RefCell<Vec<u8>>>);
    impl Write for Buf {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.borrow_mut().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn open_lines_are_finished_before_the_next_line() {
        let b = Buf::default();
        let out = Out::new(Box::new(b.clone()));
        out.finish();
        let _ = out.w.borrow_mut().write_all(b"partial");
        out.line("3 : integer");
        let _ = out.w.borrow_mut().write_all(b"whole\n");
        out.line("x");
        assert_eq!(String::from_utf8_lossy(&b.0.borrow()), "partial\n3 : integer\nwhole\nx\n");
    }

    #[test]
    fn one_line_collapses_white_space() {
        assert_eq!(one_line("x <\n   10 &  y"), "x < 10 & y");
    }
}
