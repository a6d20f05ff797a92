//! Interned field names. Records store field symbols (small integers), so a field access is a
//! scan over a few `u32`s instead of string comparisons.

use rustc_hash::FxHashMap as HashMap;
use std::cell::RefCell;
use std::rc::Rc;

/// An interned field name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Sym(pub u32);

#[derive(Default)]
struct Table {
    names: Vec<Rc<str>>,
    index: HashMap<Rc<str>, Sym>,
}

thread_local! {
    static TABLE: RefCell<Table> = RefCell::new(Table::default());
}

/// The symbol for `name`, interning it on first use.
pub fn intern(name: &str) -> Sym {
    TABLE.with(|t| {
        let mut t = t.borrow_mut();
        if let Some(&s) = t.index.get(name) {
            return s;
        }
        let rc: Rc<str> = Rc::from(name);
        let s = Sym(t.names.len() as u32);
        t.names.push(rc.clone());
        t.index.insert(rc, s);
        s
    })
}

/// The name of a symbol.
pub fn name(s: Sym) -> Rc<str> {
    TABLE.with(|t| t.borrow().names.get(s.0 as usize).cloned().unwrap_or_else(|| Rc::from("?")))
}
