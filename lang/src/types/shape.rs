//! What a value must look like at run time to have a type: the check applied to values that come
//! from outside the program (a datagram's data, whose type only the program's use decides).

use super::arena::{Node, TypeArena, TypeId, VarKind};
use std::fmt;
use std::rc::Rc;

/// The run-time shape of a (resolved) type.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Anything (a type variable nothing fixed).
    Any,
    /// `unit`
    Unit,
    /// `boolean`
    Bool,
    /// `integer`
    Int,
    /// `real` (an integer value is a real too: the two unify)
    Real,
    /// `string`
    Str,
    /// `T list`
    List(Box<Shape>),
    /// A record with these fields; `open` when it may have more.
    Record(Vec<(Rc<str>, Shape)>, bool),
    /// A function (no value from outside is one).
    Fun,
}

impl TypeArena {
    /// The shape of `t` as far as it is known now.
    pub fn shape(&self, t: TypeId) -> Shape {
        self.shape_at(t, 0)
    }

    fn shape_at(&self, t: TypeId, depth: usize) -> Shape {
        // Types are finite trees (the occurs check); the bound only guards a corrupt arena.
        if depth > 200 {
            return Shape::Any;
        }
        match self.node(t) {
            Node::Var(v) => match v.kind {
                VarKind::Num { real: true, .. } => Shape::Real,
                VarKind::Num { real: false, .. } => Shape::Int,
                VarKind::Any { .. } | VarKind::Row => Shape::Any,
            },
            Node::Link(_) => Shape::Any,
            Node::Unit => Shape::Unit,
            Node::Bool => Shape::Bool,
            Node::Str => Shape::Str,
            Node::List(x) => Shape::List(Box::new(self.shape_at(*x, depth + 1))),
            Node::Fun(..) => Shape::Fun,
            Node::Record(..) => match self.flatten_record(t) {
                Some(r) => Shape::Record(
                    r.fields.iter().map(|(n, ft)| (n.clone(), self.shape_at(*ft, depth + 1))).collect(),
                    r.tail.is_some(),
                ),
                None => Shape::Any,
            },
        }
    }

    /// True when scheme `t` has a quantified variable of any kind (not a number, not a row)
    /// that no type in `params` mentions: its value comes from outside the program.
    pub fn invents_a_type(&self, t: TypeId, params: &[TypeId]) -> bool {
        let mut in_params = Vec::new();
        for p in params {
            self.any_vars(*p, &mut in_params, 0);
        }
        let mut in_result = Vec::new();
        self.any_vars(t, &mut in_result, 0);
        in_result.iter().any(|v| !in_params.contains(v))
    }

    fn any_vars(&self, t: TypeId, out: &mut Vec<TypeId>, depth: usize) {
        if depth > 200 {
            return;
        }
        let t = self.find(t);
        match self.node(t) {
            Node::Var(v) if matches!(v.kind, VarKind::Any { .. }) => out.push(t),
            Node::List(x) => self.any_vars(*x, out, depth + 1),
            Node::Fun(a, b) => {
                let (a, b) = (*a, *b);
                self.any_vars(a, out, depth + 1);
                self.any_vars(b, out, depth + 1);
            }
            Node::Record(..) => {
                if let Some(r) = self.flatten_record(t) {
                    for (_, ft) in r.fields {
                        self.any_vars(ft, out, depth + 1);
                    }
                }
            }
            _ => {}
        }
    }
}

impl fmt::Display for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Shape::Any => write!(f, "'a"),
            Shape::Unit => write!(f, "unit"),
            Shape::Bool => write!(f, "boolean"),
            Shape::Int => write!(f, "integer"),
            Shape::Real => write!(f, "real"),
            Shape::Str => write!(f, "string"),
            Shape::List(x) => write!(f, "{x} list"),
            Shape::Fun => write!(f, "function"),
            Shape::Record(fields, open) => {
                write!(f, "[ ")?;
                for (i, (n, s)) in fields.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    write!(f, "{n} := {s}")?;
                }
                if *open {
                    write!(f, ", ...")?;
                }
                write!(f, " ]")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::arena::GENERIC;

    #[test]
    fn shapes_follow_links_and_number_kinds() {
        let mut a = TypeArena::new();
        let int = a.var(VarKind::Num { real: false, int_only: false }, 1);
        let l = a.add(Node::List(int));
        assert_eq!(a.shape(l), Shape::List(Box::new(Shape::Int)));
        assert_eq!(a.shape(l).to_string(), "integer list");
        let any = a.var(VarKind::Any { eq: false }, 1);
        let s = a.add(Node::Str);
        a.unify(any, s).unwrap();
        assert_eq!(a.shape(any), Shape::Str);
    }

    #[test]
    fn a_result_variable_no_parameter_mentions_is_invented() {
        let mut a = TypeArena::new();
        let v = a.var(VarKind::Any { eq: false }, GENERIC);
        let int = a.var(VarKind::Num { real: false, int_only: true }, GENERIC);
        let rec = a.add(Node::record(vec![(Rc::from("data"), v)], None));
        assert!(a.invents_a_type(rec, &[int]));
        let l = a.add(Node::List(v));
        // `length : 'a list -> int` invents nothing; `id : 'a -> 'a` neither.
        assert!(!a.invents_a_type(int, &[l]));
        assert!(!a.invents_a_type(v, &[v]));
    }
}
