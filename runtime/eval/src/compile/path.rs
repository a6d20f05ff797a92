//! Reads of a part of a variable: `r.f`, `l[i]`, `msg.data[k]`, `st[msg.src]`.
//!
//! Code built from the parts would copy each intermediate value (the record `msg`, then its
//! list `data`: a reference count up and down for each) to keep only one element of it. A
//! [`Path`] instead walks from the variable to the part by reference and copies only what it
//! ends at, which for the tile programs' message and table reads is an integer. A path reads
//! nothing but variables and constants, so it has no effects and needs no mutable machine:
//! its indices may be paths themselves, read in the same order as the code they replace
//! (the list before its index, left to right).

use super::Access;
use super::expr::index;
use crate::machine::{Machine, R, Trap};
use crate::symbols::{self, Sym};
use crate::value::Value;
use ccl_lang::Span;

/// A variable or constant and the parts to take of it, in order.
pub(crate) struct Path {
    root: Access,
    steps: Vec<Step>,
}

/// One part taken.
enum Step {
    /// `.f`; the span is the field name's. The cell remembers where the field was in the last
    /// record read (records of one type made at one literal share their field order), so the
    /// next read usually finds it at the first look.
    Field(Sym, Span, std::cell::Cell<u32>),
    /// `[i]`; the span is the whole indexing expression's.
    Index(Index, Span),
}

/// What a path's index reads.
enum Index {
    Access(Access),
    Path(Box<Path>),
}

impl Path {
    /// `root` followed by nothing yet. A root read for the last time (a movable slot) is
    /// only borrowed here: the part is copied, the variable left as it is.
    pub(crate) fn new(root: Access) -> Path {
        let root = match root {
            Access::SlotMove(s) => Access::Slot(s),
            other => other,
        };
        Path { root, steps: Vec::new() }
    }

    /// This path, then field `f`.
    pub(crate) fn field(mut self, f: Sym, span: Span) -> Path {
        self.steps.push(Step::Field(f, span, std::cell::Cell::new(0)));
        self
    }

    /// This path, then the element at `index` (a variable, a constant or a path).
    pub(crate) fn index(mut self, index: Result<Access, Path>, span: Span) -> Path {
        let index = match index {
            Ok(a) => Index::Access(Path::new(a).root),
            Err(p) => Index::Path(Box::new(p)),
        };
        self.steps.push(Step::Index(index, span));
        self
    }

    /// The part, by reference, or the error the general code would raise.
    #[inline]
    pub(crate) fn get<'a>(&'a self, m: &'a Machine) -> R<&'a Value> {
        let mut v = self.root.get(m);
        for step in &self.steps {
            v = match step {
                Step::Field(f, span, hint) => match v {
                    Value::Record(r) => {
                        let at = hint.get() as usize;
                        if r.fields.get(at) == Some(f)
                            && let Some(x) = r.values.get(at)
                        {
                            x
                        } else {
                            let at = r.index_of(*f);
                            if let Some(i) = at {
                                hint.set(i as u32);
                            }
                            field(v, *f, *span)?
                        }
                    }
                    _ => field(v, *f, *span)?,
                },
                Step::Index(i, span) => {
                    let i = match i {
                        Index::Access(a) => a.get(m),
                        Index::Path(p) => p.get(m)?,
                    };
                    element(v, i, *span)?
                }
            };
        }
        Ok(v)
    }
}

/// Field `f` of record `v`.
#[inline]
pub(crate) fn field(v: &Value, f: Sym, span: Span) -> R<&Value> {
    match v {
        Value::Record(r) => {
            r.get(f).ok_or_else(|| Trap::error(span, format!("record has no field '{}'", symbols::name(f))))
        }
        other => Err(super::expr::confused(span, "a record", other)),
    }
}

/// Element `i` of list `l`.
#[inline]
pub(crate) fn element<'a>(l: &'a Value, i: &Value, span: Span) -> R<&'a Value> {
    let (Value::List(l), Value::Int(i)) = (l, i) else {
        return Err(super::expr::confused(span, "a list and an integer index", l));
    };
    index(l, *i, span)
}
