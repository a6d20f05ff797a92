//! Printing types: `integer`, `real list`, `('a -> 'b) -> 'a list -> 'b list`,
//! `[ x := integer, ... ]`. Variables are named `'a`, `'b`, ... in order of appearance; one
//! [`TypeNamer`] keeps names consistent across several types of one message.

use super::arena::{Node, TypeArena, TypeId, Var, VarKind};
use rustc_hash::FxHashMap as HashMap;

/// Names type variables consistently across the types of one message.
#[derive(Default, Debug)]
pub struct TypeNamer {
    names: HashMap<TypeId, String>,
}

impl TypeNamer {
    /// A namer with no names given yet.
    pub fn new() -> TypeNamer {
        TypeNamer::default()
    }

    fn name_of(&mut self, id: TypeId) -> String {
        let n = self.names.len();
        self.names.entry(id).or_insert_with(|| var_name(n)).clone()
    }

    /// Renders `t`.
    pub fn show(&mut self, arena: &TypeArena, t: TypeId) -> String {
        let mut s = String::new();
        self.go(arena, t, Ctx::Top, &mut s);
        if s.len() > MAX_SHOWN {
            // (Types are ASCII.)
            let n = s.len();
            s.truncate(MAX_SHOWN);
            s.push_str(&format!("... ({n} characters)"));
        }
        s
    }

    fn go(&mut self, a: &TypeArena, t: TypeId, ctx: Ctx, out: &mut String) {
        let t = a.find(t);
        match a.node(t) {
            Node::Var(Var { kind: VarKind::Num { real, .. }, .. }) => {
                out.push_str(if *real { "real" } else { "integer" })
            }
            Node::Var(_) => {
                let n = self.name_of(t);
                out.push_str(&n)
            }
            Node::Link(_) => out.push('?'),
            Node::Unit => out.push_str("unit"),
            Node::Bool => out.push_str("boolean"),
            Node::Str => out.push_str("string"),
            Node::List(x) => {
                self.go(a, *x, Ctx::ListArg, out);
                out.push_str(" list");
            }
            Node::Fun(x, y) => {
                let paren = ctx != Ctx::Top;
                if paren {
                    out.push('(');
                }
                self.go(a, *x, Ctx::FunArg, out);
                out.push_str(" -> ");
                self.go(a, *y, Ctx::Top, out);
                if paren {
                    out.push(')');
                }
            }
            Node::Record(..) => {
                let Some(flat) = a.flatten_record(t) else {
                    out.push_str("[ ? ]");
                    return;
                };
                if flat.fields.is_empty() {
                    out.push_str(if flat.tail.is_some() { "[ ... ]" } else { "[ ]" });
                    return;
                }
                out.push_str("[ ");
                for (i, (n, f)) in flat.fields.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    out.push_str(n);
                    out.push_str(" := ");
                    self.go(a, *f, Ctx::Top, out);
                }
                if flat.tail.is_some() {
                    out.push_str(", ...");
                }
                out.push_str(" ]");
            }
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Ctx {
    Top,
    FunArg,
    ListArg,
}

fn var_name(n: usize) -> String {
    let letter = (b'a' + (n % 26) as u8) as char;
    if n < 26 { format!("'{letter}") } else { format!("'{letter}{}", n / 26) }
}

/// The longest type shown in a message; a longer one is cut (types can grow exponentially).
pub const MAX_SHOWN: usize = 300;

/// Renders one type on its own.
pub fn show_type(arena: &TypeArena, t: TypeId) -> String {
    TypeNamer::new().show(arena, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrows_and_lists_are_parenthesised_only_where_needed() {
        let mut a = TypeArena::new();
        let x = a.var(VarKind::Any { eq: false }, 1);
        let y = a.var(VarKind::Any { eq: false }, 1);
        let f = a.add(Node::Fun(x, y));
        let lx = a.add(Node::List(x));
        let ly = a.add(Node::List(y));
        let rest = a.add(Node::Fun(lx, ly));
        let map = a.add(Node::Fun(f, rest));
        assert_eq!(show_type(&a, map), "('a -> 'b) -> 'a list -> 'b list");
        let i = a.int(1);
        let ii = a.add(Node::Fun(i, i));
        let l = a.add(Node::List(ii));
        assert_eq!(show_type(&a, l), "(integer -> integer) list");
        let ll = a.add(Node::List(lx));
        assert_eq!(show_type(&a, ll), "'a list list");
    }
}
