//! Commands: assignments (whole variables and element/field paths) and expression commands.

use super::{Compiler, Eval, Exec, Unit};
use crate::machine::{Machine, Trap};
use crate::symbols::{self, Sym};
use crate::value::Value;
use ccl_lang::Span;
use ccl_lang::ast::*;
use ccl_lang::types::GlobalKind;
use smallvec::SmallVec;
use std::rc::Rc;

/// Where an assignment writes.
#[derive(Clone, Copy)]
enum Target {
    Cell(u32),
    Global(u32),
}

enum Step {
    Index(Eval, Span),
    Field(Sym, Span),
}

/// Compiles a command of a program or a top-level assignment/expression.
pub fn compile_command(mut c: Compiler<'_>, cmd: &Command) -> Unit<Exec> {
    let code = c.command(cmd);
    Unit { code, frame: c.frame_size() }
}

/// Compiles a command for the scheduler's command cache: an assignment to a program variable
/// comes with the cells it may read (its target included), anything else with `None` (it is
/// always run).
pub fn compile_cached_command(c: Compiler<'_>, cmd: &Command) -> (Unit<Exec>, Option<Vec<u32>>) {
    let target = match cmd {
        Command::Assign(lv, _) => match c.target(&lv.root) {
            Some(Target::Cell(t)) => Some(t),
            _ => None,
        },
        Command::Expr(_) => None,
    };
    match target {
        Some(t) => {
            let (unit, reads) = c.collect_reads(vec![t], |c| c.command(cmd));
            (unit, Some(reads))
        }
        None => (compile_command(c, cmd), None),
    }
}

impl Compiler<'_> {
    fn target(&self, name: &Name) -> Option<Target> {
        if let Some(c) = self.prog.and_then(|p| p.lookup(&name.text)) {
            return Some(Target::Cell(c));
        }
        match self.env.checker.lookup_global(&name.text) {
            Some(id) if matches!(self.env.checker.global(id).kind, GlobalKind::Value) => Some(Target::Global(id.0)),
            _ => None,
        }
    }

    /// Compiles one command.
    pub fn command(&mut self, cmd: &Command) -> Exec {
        match cmd {
            Command::Expr(e) => {
                let code = self.expr(e);
                Box::new(move |m| code(m).map(|_| ()))
            }
            Command::Assign(lv, e) => self.assign(lv, e),
        }
    }

    fn assign(&mut self, lv: &LValue, e: &Expr) -> Exec {
        let Some(target) = self.target(&lv.root) else {
            let span = lv.root.span;
            let name = lv.root.text.clone();
            return Box::new(move |_| Err(Trap::error(span, format!("internal error: cannot assign '{name}'"))));
        };
        let rhs = self.expr(e);
        if lv.path.is_empty() {
            // Arithmetic writes its result without building it in memory first (see
            // compile/num.rs); anything else the fast path cannot do goes the general way.
            let fast = self.assigned_fast(e);
            return match (target, fast) {
                (Target::Cell(c), Some(fast)) => super::num::assign_num(c, fast, rhs),
                (Target::Cell(c), None) => Box::new(move |m| {
                    let v = rhs(m)?;
                    m.write_cell(c, v);
                    Ok(())
                }),
                (Target::Global(g), _) => Box::new(move |m| {
                    let v = rhs(m)?;
                    m.write_global(g, v);
                    Ok(())
                }),
            };
        }
        let steps: Vec<Step> = lv
            .path
            .iter()
            .map(|a| match a {
                Accessor::Index(i) => Step::Index(self.expr(i), i.span),
                Accessor::Field(f) => Step::Field(symbols::intern(&f.text), f.span),
            })
            .collect();
        let fast = self.num_code_if_arithmetic(e);
        Box::new(move |m| {
            // Left to right: the indices, then the value.
            let mut idx: SmallVec<[i64; 4]> = SmallVec::new();
            for s in &steps {
                if let Step::Index(code, span) = s {
                    match code(m)? {
                        Value::Int(i) => idx.push(i),
                        other => {
                            return Err(Trap::error(*span, format!("internal error: index is a {}", other.kind())));
                        }
                    }
                }
            }
            let v = match fast.as_ref().and_then(|f| f(m)) {
                Some(n) => n.value(),
                None => rhs(m)?,
            };
            let root = root_mut(m, target);
            if set_path(root, &steps, &idx, v)? {
                // The guard cache sees element and field writes that change something.
                match target {
                    Target::Cell(c) => m.deps.touch(c),
                    Target::Global(_) => m.globals_changed(),
                }
            }
            Ok(())
        })
    }
}

fn root_mut(m: &mut Machine, t: Target) -> &mut Value {
    match t {
        Target::Cell(c) => &mut m.cells[c as usize].val,
        Target::Global(g) => &mut m.globals[g as usize].val,
    }
}

/// Writes `v` at the path below `root` (element and field assignments do not shift `'`), and
/// says whether that changed the value.
fn set_path(root: &mut Value, steps: &[Step], idx: &[i64], v: Value) -> Result<bool, Trap> {
    let mut cur = root;
    let mut k = 0;
    for s in steps {
        cur = match s {
            Step::Index(_, span) => {
                let i = idx[k];
                k += 1;
                match cur {
                    Value::List(l) => {
                        let len = l.len();
                        if i < 0 || i as usize >= len {
                            return Err(Trap::error(
                                *span,
                                format!("index {i} out of range for a list of length {len}"),
                            ));
                        }
                        match l.get_mut(i as usize) {
                            Some(x) => x,
                            None => return Err(Trap::error(*span, "index out of range")),
                        }
                    }
                    other => return Err(Trap::error(*span, format!("internal error: indexing a {}", other.kind()))),
                }
            }
            Step::Field(f, span) => match cur {
                Value::Record(r) => {
                    let Some(i) = r.index_of(*f) else {
                        return Err(Trap::error(*span, format!("record has no field '{}'", symbols::name(*f))));
                    };
                    &mut Rc::make_mut(r).values[i]
                }
                other => return Err(Trap::error(*span, format!("internal error: field of a {}", other.kind()))),
            },
        };
    }
    let changed = !crate::value::identical(cur, &v);
    *cur = v;
    Ok(changed)
}
