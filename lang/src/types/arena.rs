//! Type terms, unification, generalization and instantiation.
//!
//! Types live in an arena of nodes linked union-find style. Every mutation goes through an undo
//! log so a failed REPL input can be rolled back exactly ([`TypeArena::snapshot`] /
//! [`TypeArena::rollback`]). Generalization uses levels (Rémy): a variable is quantified when its
//! level is [`GENERIC`].
//!
//! Numbers are variables of kind [`VarKind::Num`]: `integer` and `real` unify with each other
//! (the reference says so), and the union is `real`. A numeric variable may be marked
//! `int_only` (operands of `%`, indices, `int` parameters of natives); joining it with `real` is
//! a type error.

use rustc_hash::FxHashMap as HashMap;
use std::rc::Rc;

/// A type in the arena.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TypeId(pub u32);

/// The level of quantified variables.
pub const GENERIC: u32 = u32::MAX;

/// What a type variable may become.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarKind {
    /// Anything; `eq` when it must support `=` (no functions, no records).
    Any {
        /// Must be an equality type.
        eq: bool,
    },
    /// A number: `integer`, or `real` once joined with a real.
    Num {
        /// Joined with a real somewhere.
        real: bool,
        /// Must stay an integer.
        int_only: bool,
    },
    /// The unknown rest of an open record.
    Row,
}

/// An unbound type variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Var {
    /// What it may become.
    pub kind: VarKind,
    /// Binding level; [`GENERIC`] when quantified.
    pub level: u32,
}

/// A node of the arena.
#[derive(Clone, Debug)]
pub enum Node {
    /// An unbound variable.
    Var(Var),
    /// Bound to (unified with) another type.
    Link(TypeId),
    /// `unit`
    Unit,
    /// `boolean`
    Bool,
    /// `string`
    Str,
    /// `T list`
    List(TypeId),
    /// `T -> U`
    Fun(TypeId, TypeId),
    /// A record: fields in written order, and the rest (a row variable, or a link to more
    /// fields) when open. Behind one pointer, so that a node is 16 bytes: the arena holds a node
    /// per type of every subexpression checked, and records are the rare ones.
    Record(Rc<RecordNode>),
}

/// The fields of a record type node.
#[derive(Debug)]
pub struct RecordNode {
    /// The fields in written order.
    pub fields: Box<[(Rc<str>, TypeId)]>,
    /// The rest (a row variable, or a link to more fields) when open.
    pub rest: Option<TypeId>,
}

// What the `Record` indirection buys: a node per type term of every checked subexpression.
const _: () = assert!(std::mem::size_of::<Node>() == 16);

impl Node {
    /// A record node with `fields` and the open rest `rest`.
    pub fn record(fields: Vec<(Rc<str>, TypeId)>, rest: Option<TypeId>) -> Node {
        Node::Record(Rc::new(RecordNode { fields: fields.into_boxed_slice(), rest }))
    }
}

/// Why two types do not unify.
#[derive(Clone, Debug, PartialEq)]
pub enum UnifyError {
    /// Different type constructors (the innermost pair that clashed).
    Mismatch(TypeId, TypeId),
    /// A variable would contain itself.
    Occurs,
    /// A closed record lacks a field the other side needs.
    MissingField(Rc<str>),
    /// A function or a record where `=` needs comparable values.
    NotComparable(TypeId),
    /// A real where an integer is required.
    NotInteger,
}

/// `unit`, shared by every use (see [`TypeArena::new`]).
const UNIT: TypeId = TypeId(0);
/// `boolean`, shared by every use.
const BOOL: TypeId = TypeId(1);
/// `string`, shared by every use.
const STR: TypeId = TypeId(2);

/// The type arena with its undo log.
#[derive(Clone, Debug)]
pub struct TypeArena {
    nodes: Vec<Node>,
    log: Vec<(TypeId, Node)>,
    /// Nodes may not grow past this (see [`TypeArena::limit_growth`]).
    limit: Option<usize>,
    /// A node was refused because of `limit`.
    overflowed: bool,
}

/// A point to roll back to.
#[derive(Clone, Copy, Debug)]
pub struct Snapshot {
    nodes: usize,
    log: usize,
}

/// A record type with its rows flattened.
#[derive(Clone, Debug)]
pub struct FlatRecord {
    /// All known fields, in order.
    pub fields: Vec<(Rc<str>, TypeId)>,
    /// The open tail (an unbound row variable), or `None` when closed.
    pub tail: Option<TypeId>,
}

impl Default for TypeArena {
    fn default() -> TypeArena {
        TypeArena::new()
    }
}

impl TypeArena {
    /// An arena holding only the constant types.
    pub fn new() -> TypeArena {
        // The constant types are made once, below every snapshot, and never change (only
        // variables are ever set): `add` hands them out instead of a node per use.
        let nodes = vec![Node::Unit, Node::Bool, Node::Str];
        TypeArena { nodes, log: Vec::new(), limit: None, overflowed: false }
    }

    /// Number of nodes (for memory statistics).
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when no node exists (never: an arena holds the constant types from the start).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Adds a node.
    pub fn add(&mut self, n: Node) -> TypeId {
        match n {
            Node::Unit => return UNIT,
            Node::Bool => return BOOL,
            Node::Str => return STR,
            _ => {}
        }
        if self.limit.is_some_and(|l| self.nodes.len() >= l) {
            // Past the limit nothing grows: the statement being checked fails (see
            // `limit_growth`) and is rolled back, so what this stands for does not matter.
            self.overflowed = true;
            return UNIT;
        }
        self.nodes.push(n);
        TypeId(self.nodes.len() as u32 - 1)
    }

    /// Lets the arena grow by at most `more` nodes from now on (`None`: no limit) and forgets an
    /// earlier overflow. Types can grow exponentially with the program (`fun d1 x . d0 (d0 x)`
    /// doubles a list type per definition); a statement that needs more is refused.
    pub fn limit_growth(&mut self, more: Option<usize>) {
        self.limit = more.map(|m| self.nodes.len().saturating_add(m));
        self.overflowed = false;
    }

    /// True when a node was refused since the last [`TypeArena::limit_growth`].
    pub fn overflowed(&self) -> bool {
        self.overflowed
    }

    /// A fresh variable of `kind` at `level`.
    pub fn var(&mut self, kind: VarKind, level: u32) -> TypeId {
        self.add(Node::Var(Var { kind, level }))
    }

    /// A fresh `integer` (a numeric variable not yet joined with a real).
    pub fn int(&mut self, level: u32) -> TypeId {
        self.var(VarKind::Num { real: false, int_only: false }, level)
    }

    /// A fresh `real`.
    pub fn real(&mut self, level: u32) -> TypeId {
        self.var(VarKind::Num { real: true, int_only: false }, level)
    }

    fn set(&mut self, id: TypeId, n: Node) {
        let old = std::mem::replace(&mut self.nodes[id.0 as usize], n);
        self.log.push((id, old));
    }

    /// Records the current state.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot { nodes: self.nodes.len(), log: self.log.len() }
    }

    /// Undoes every change made since `s`.
    pub fn rollback(&mut self, s: Snapshot) {
        while self.log.len() > s.log {
            if let Some((id, old)) = self.log.pop()
                && (id.0 as usize) < self.nodes.len()
            {
                self.nodes[id.0 as usize] = old;
            }
        }
        self.nodes.truncate(s.nodes);
    }

    /// Forgets the undo history (after a statement succeeded, to keep memory flat).
    pub fn commit(&mut self) {
        self.log.clear();
    }

    /// Follows links to the representative.
    pub fn find(&self, mut id: TypeId) -> TypeId {
        while let Node::Link(next) = self.nodes[id.0 as usize] {
            id = next;
        }
        id
    }

    /// The representative node.
    pub fn node(&self, id: TypeId) -> &Node {
        &self.nodes[self.find(id).0 as usize]
    }

    /// The variable at `id`, if unbound.
    pub fn as_var(&self, id: TypeId) -> Option<Var> {
        match self.node(id) {
            Node::Var(v) => Some(*v),
            _ => None,
        }
    }

    /// True when `id` is (so far) a number type.
    pub fn is_num(&self, id: TypeId) -> bool {
        matches!(self.as_var(id), Some(Var { kind: VarKind::Num { .. }, .. }))
    }

    /// Flattens a record type's rows.
    pub fn flatten_record(&self, id: TypeId) -> Option<FlatRecord> {
        let mut fields = Vec::new();
        let mut cur = self.find(id);
        loop {
            match &self.nodes[cur.0 as usize] {
                Node::Record(r) => {
                    fields.extend(r.fields.iter().cloned());
                    match &r.rest {
                        Some(r) => cur = self.find(*r),
                        None => return Some(FlatRecord { fields, tail: None }),
                    }
                }
                Node::Var(Var { kind: VarKind::Row, .. }) if !fields.is_empty() || cur != self.find(id) => {
                    return Some(FlatRecord { fields, tail: Some(cur) });
                }
                _ => return None,
            }
        }
    }

    /// Makes `a` and `b` the same type.
    pub fn unify(&mut self, a: TypeId, b: TypeId) -> Result<(), UnifyError> {
        let a = self.find(a);
        let b = self.find(b);
        if a == b {
            return Ok(());
        }
        let na = self.nodes[a.0 as usize].clone();
        let nb = self.nodes[b.0 as usize].clone();
        match (na, nb) {
            (Node::Var(va), Node::Var(vb)) => self.unify_vars(a, va, b, vb),
            (Node::Var(va), _) => self.bind(a, va, b),
            (_, Node::Var(vb)) => self.bind(b, vb, a),
            (Node::Unit, Node::Unit) | (Node::Bool, Node::Bool) | (Node::Str, Node::Str) => Ok(()),
            (Node::List(x), Node::List(y)) => self.unify(x, y),
            (Node::Fun(x1, y1), Node::Fun(x2, y2)) => {
                self.unify(x1, x2)?;
                self.unify(y1, y2)
            }
            (Node::Record(..), Node::Record(..)) => self.unify_records(a, b),
            _ => Err(UnifyError::Mismatch(a, b)),
        }
    }

    fn unify_vars(&mut self, a: TypeId, va: Var, b: TypeId, vb: Var) -> Result<(), UnifyError> {
        use VarKind::*;
        let level = va.level.min(vb.level);
        let kind = match (va.kind, vb.kind) {
            (Any { eq: e1 }, Any { eq: e2 }) => Any { eq: e1 || e2 },
            (Any { .. }, k @ Num { .. }) | (k @ Num { .. }, Any { .. }) => k,
            (Num { real: r1, int_only: i1 }, Num { real: r2, int_only: i2 }) => {
                let (real, int_only) = (r1 || r2, i1 || i2);
                if real && int_only {
                    return Err(UnifyError::NotInteger);
                }
                Num { real, int_only }
            }
            (Row, Row) => Row,
            _ => return Err(UnifyError::Mismatch(a, b)),
        };
        // The younger variable links to the older one: a variable unified again and again
        // with fresh ones (a global assigned statement after statement, a long sum) keeps one
        // representative, instead of growing a chain that every `find` walks.
        let (old, young) = if a.0 < b.0 { (a, b) } else { (b, a) };
        self.set(old, Node::Var(Var { kind, level }));
        self.set(young, Node::Link(old));
        Ok(())
    }

    /// Binds variable `v` (at `id`) to the non-variable type `t`.
    fn bind(&mut self, id: TypeId, v: Var, t: TypeId) -> Result<(), UnifyError> {
        match v.kind {
            VarKind::Num { .. } => return Err(UnifyError::Mismatch(id, t)),
            VarKind::Row => return Err(UnifyError::Mismatch(id, t)),
            VarKind::Any { eq } => {
                self.occurs_adjust(id, v.level, t)?;
                if eq {
                    self.require_eq(t)?;
                }
            }
        }
        self.set(id, Node::Link(t));
        Ok(())
    }

    /// Fails if `var` occurs in `t`; lowers the levels inside `t` to `level`.
    fn occurs_adjust(&mut self, var: TypeId, level: u32, t: TypeId) -> Result<(), UnifyError> {
        let t = self.find(t);
        if t == var {
            return Err(UnifyError::Occurs);
        }
        match self.nodes[t.0 as usize].clone() {
            Node::Var(v) => {
                if v.level > level && v.level != GENERIC {
                    self.set(t, Node::Var(Var { level, ..v }));
                }
                Ok(())
            }
            Node::Link(_) | Node::Unit | Node::Bool | Node::Str => Ok(()),
            Node::List(x) => self.occurs_adjust(var, level, x),
            Node::Fun(x, y) => {
                self.occurs_adjust(var, level, x)?;
                self.occurs_adjust(var, level, y)
            }
            Node::Record(r) => {
                for (_, f) in r.fields.iter() {
                    self.occurs_adjust(var, level, *f)?;
                }
                match r.rest {
                    Some(r) => self.occurs_adjust(var, level, r),
                    None => Ok(()),
                }
            }
        }
    }

    /// Requires `t` to support `=`: no functions or records anywhere in it.
    pub fn require_eq(&mut self, t: TypeId) -> Result<(), UnifyError> {
        let t = self.find(t);
        match self.nodes[t.0 as usize].clone() {
            Node::Var(Var { kind: VarKind::Any { eq: false }, level }) => {
                self.set(t, Node::Var(Var { kind: VarKind::Any { eq: true }, level }));
                Ok(())
            }
            Node::Var(_) | Node::Unit | Node::Bool | Node::Str | Node::Link(_) => Ok(()),
            Node::List(x) => self.require_eq(x),
            Node::Fun(..) | Node::Record(..) => Err(UnifyError::NotComparable(t)),
        }
    }

    /// Requires `t` to be a number; an unbound variable becomes an `integer`.
    pub fn require_num(&mut self, t: TypeId) -> Result<(), UnifyError> {
        let t = self.find(t);
        match self.nodes[t.0 as usize].clone() {
            Node::Var(Var { kind: VarKind::Any { .. }, level }) => {
                self.set(t, Node::Var(Var { kind: VarKind::Num { real: false, int_only: false }, level }));
                Ok(())
            }
            Node::Var(Var { kind: VarKind::Num { .. }, .. }) => Ok(()),
            _ => {
                let n = self.int(0);
                Err(UnifyError::Mismatch(t, n))
            }
        }
    }

    /// Requires `t` to be an integer (and to stay one).
    pub fn require_int(&mut self, t: TypeId) -> Result<(), UnifyError> {
        self.require_num(t)?;
        let t = self.find(t);
        if let Node::Var(Var { kind: VarKind::Num { real, .. }, level }) = self.nodes[t.0 as usize] {
            if real {
                return Err(UnifyError::NotInteger);
            }
            self.set(t, Node::Var(Var { kind: VarKind::Num { real: false, int_only: true }, level }));
        }
        Ok(())
    }

    fn unify_records(&mut self, a: TypeId, b: TypeId) -> Result<(), UnifyError> {
        let (Some(ra), Some(rb)) = (self.flatten_record(a), self.flatten_record(b)) else {
            return Err(UnifyError::Mismatch(a, b));
        };
        for (name, ta) in &ra.fields {
            if let Some((_, tb)) = rb.fields.iter().find(|(n, _)| n == name) {
                self.unify(*ta, *tb)?;
            }
        }
        let only_a: Vec<_> =
            ra.fields.iter().filter(|(n, _)| !rb.fields.iter().any(|(m, _)| m == n)).cloned().collect();
        let only_b: Vec<_> =
            rb.fields.iter().filter(|(n, _)| !ra.fields.iter().any(|(m, _)| m == n)).cloned().collect();
        match (ra.tail, rb.tail) {
            (None, None) => match (only_a.first(), only_b.first()) {
                (Some((n, _)), _) | (None, Some((n, _))) => Err(UnifyError::MissingField(n.clone())),
                (None, None) => Ok(()),
            },
            (Some(ta), None) => {
                if let Some((n, _)) = only_a.first() {
                    return Err(UnifyError::MissingField(n.clone()));
                }
                self.bind_row(ta, only_b, None)
            }
            (None, Some(tb)) => {
                if let Some((n, _)) = only_b.first() {
                    return Err(UnifyError::MissingField(n.clone()));
                }
                self.bind_row(tb, only_a, None)
            }
            (Some(ta), Some(tb)) => {
                let ta = self.find(ta);
                let tb = self.find(tb);
                if ta == tb {
                    return if only_a.is_empty() && only_b.is_empty() { Ok(()) } else { Err(UnifyError::Occurs) };
                }
                let la = self.as_var(ta).map_or(0, |v| v.level);
                let lb = self.as_var(tb).map_or(0, |v| v.level);
                let rest = self.var(VarKind::Row, la.min(lb));
                self.bind_row(ta, only_b, Some(rest))?;
                self.bind_row(tb, only_a, Some(rest))
            }
        }
    }

    fn bind_row(
        &mut self,
        row: TypeId,
        fields: Vec<(Rc<str>, TypeId)>,
        rest: Option<TypeId>,
    ) -> Result<(), UnifyError> {
        let row = self.find(row);
        let level = self.as_var(row).map_or(0, |v| v.level);
        let target = if fields.is_empty() {
            match rest {
                Some(r) => r,
                None => self.add(Node::record(Vec::new(), None)),
            }
        } else {
            self.add(Node::record(fields, rest))
        };
        self.occurs_adjust(row, level, target)?;
        self.set(row, Node::Link(target));
        Ok(())
    }

    /// Marks every variable of `t` above `level` as quantified. With `only_num`, only numeric
    /// variables are quantified (used for non-function globals: see the checker).
    pub fn generalize(&mut self, t: TypeId, level: u32, only_num: bool) {
        let t = self.find(t);
        match self.nodes[t.0 as usize].clone() {
            Node::Var(v) => {
                let num = matches!(v.kind, VarKind::Num { .. });
                if v.level != GENERIC && (only_num && num || !only_num && v.level > level) {
                    self.set(t, Node::Var(Var { level: GENERIC, ..v }));
                }
            }
            Node::Link(_) | Node::Unit | Node::Bool | Node::Str => {}
            Node::List(x) => self.generalize(x, level, only_num),
            Node::Fun(x, y) => {
                self.generalize(x, level, only_num);
                self.generalize(y, level, only_num);
            }
            Node::Record(rec) => {
                for (_, f) in rec.fields.iter() {
                    self.generalize(*f, level, only_num);
                }
                if let Some(r) = rec.rest {
                    self.generalize(r, level, only_num);
                }
            }
        }
    }

    /// A copy of `t` with fresh variables (at `level`) for the quantified ones.
    pub fn instantiate(&mut self, t: TypeId, level: u32) -> TypeId {
        // Most types instantiated (locals, monomorphic globals) quantify nothing: they are their
        // own instance, found without building a memo of every node.
        if !self.is_polymorphic(t) {
            return self.find(t);
        }
        let mut memo = HashMap::default();
        self.instantiate_with(t, level, &mut memo)
    }

    /// Like [`Self::instantiate`], sharing the fresh variables with earlier calls using `memo`
    /// (to instantiate several types of one scheme together).
    pub fn instantiate_with(&mut self, t: TypeId, level: u32, memo: &mut HashMap<TypeId, TypeId>) -> TypeId {
        let t = self.find(t);
        if let Some(&c) = memo.get(&t) {
            return c;
        }
        let copy = match self.nodes[t.0 as usize].clone() {
            Node::Var(v) if v.level == GENERIC => self.var(v.kind, level),
            Node::Var(_) | Node::Unit | Node::Bool | Node::Str | Node::Link(_) => t,
            Node::List(x) => {
                let x2 = self.instantiate_with(x, level, memo);
                if x2 == self.find(x) { t } else { self.add(Node::List(x2)) }
            }
            Node::Fun(x, y) => {
                let x2 = self.instantiate_with(x, level, memo);
                let y2 = self.instantiate_with(y, level, memo);
                if x2 == self.find(x) && y2 == self.find(y) { t } else { self.add(Node::Fun(x2, y2)) }
            }
            Node::Record(rec) => {
                let mut changed = false;
                let mut nf = Vec::with_capacity(rec.fields.len());
                for (n, f) in rec.fields.iter() {
                    let f2 = self.instantiate_with(*f, level, memo);
                    changed |= f2 != self.find(*f);
                    nf.push((n.clone(), f2));
                }
                let r2 = rec.rest.map(|r| {
                    let r2 = self.instantiate_with(r, level, memo);
                    changed |= r2 != self.find(r);
                    r2
                });
                if changed { self.add(Node::record(nf, r2)) } else { t }
            }
        };
        memo.insert(t, copy);
        copy
    }

    /// True when `t` contains a quantified variable.
    pub fn is_polymorphic(&self, t: TypeId) -> bool {
        let t = self.find(t);
        match &self.nodes[t.0 as usize] {
            Node::Var(v) => v.level == GENERIC,
            Node::Link(_) | Node::Unit | Node::Bool | Node::Str => false,
            Node::List(x) => self.is_polymorphic(*x),
            Node::Fun(x, y) => self.is_polymorphic(*x) || self.is_polymorphic(*y),
            Node::Record(r) => {
                r.fields.iter().any(|(_, f)| self.is_polymorphic(*f)) || r.rest.is_some_and(|r| self.is_polymorphic(r))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_and_real_unify_to_real() {
        let mut a = TypeArena::new();
        let i = a.int(1);
        let r = a.real(1);
        a.unify(i, r).unwrap();
        assert_eq!(a.as_var(i).unwrap().kind, VarKind::Num { real: true, int_only: false });
    }

    #[test]
    fn int_only_refuses_real() {
        let mut a = TypeArena::new();
        let i = a.int(1);
        a.require_int(i).unwrap();
        let r = a.real(1);
        assert_eq!(a.unify(i, r), Err(UnifyError::NotInteger));
    }

    #[test]
    fn occurs_check() {
        let mut a = TypeArena::new();
        let v = a.var(VarKind::Any { eq: false }, 1);
        let l = a.add(Node::List(v));
        assert_eq!(a.unify(v, l), Err(UnifyError::Occurs));
    }

    #[test]
    fn rollback_restores_bindings() {
        let mut a = TypeArena::new();
        let v = a.var(VarKind::Any { eq: false }, 1);
        let s = a.snapshot();
        let b = a.add(Node::Bool);
        a.unify(v, b).unwrap();
        assert!(matches!(a.node(v), Node::Bool));
        a.rollback(s);
        assert!(a.as_var(v).is_some());
    }

    #[test]
    fn open_records_gain_fields_and_closed_ones_do_not() {
        let mut a = TypeArena::new();
        let i = a.int(1);
        let closed = a.add(Node::record(vec![(Rc::from("x"), i), (Rc::from("y"), i)], None));
        let row = a.var(VarKind::Row, 1);
        let j = a.var(VarKind::Any { eq: false }, 1);
        let open = a.add(Node::record(vec![(Rc::from("y"), j)], Some(row)));
        a.unify(open, closed).unwrap();
        let flat = a.flatten_record(open).unwrap();
        assert_eq!(flat.fields.iter().map(|(n, _)| &**n).collect::<Vec<_>>(), vec!["y", "x"]);
        assert!(flat.tail.is_none());
        let z = a.add(Node::record(vec![(Rc::from("z"), i)], None));
        assert_eq!(a.unify(z, closed), Err(UnifyError::MissingField(Rc::from("z"))));
    }

    #[test]
    fn equality_types_refuse_functions() {
        let mut a = TypeArena::new();
        let v = a.var(VarKind::Any { eq: true }, 1);
        let i = a.int(1);
        let f = a.add(Node::Fun(i, i));
        assert!(matches!(a.unify(v, f), Err(UnifyError::NotComparable(_))));
    }

    #[test]
    fn instantiation_copies_only_quantified_variables() {
        let mut a = TypeArena::new();
        let v = a.var(VarKind::Any { eq: false }, 1);
        let f = a.add(Node::Fun(v, v));
        a.generalize(f, 0, false);
        let g = a.instantiate(f, 1);
        let Node::Fun(x, y) = a.node(g).clone() else { panic!("not a function") };
        assert_eq!(a.find(x), a.find(y));
        assert_ne!(a.find(x), a.find(v));
    }
}
