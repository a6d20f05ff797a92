//! CCL lists: immutable values with copy-on-write storage.
//!
//! A list is a view (`start`, `len`) into a shared buffer, so `tail` is O(1) and never copies.
//! When the buffer is not shared, updates happen in place: `L[i] := v`, and `x @ L` (the buffer
//! keeps free slots at its front for that), and `L # M`. Otherwise the view is copied first:
//! value semantics are preserved (`M := L; M[0] := 9` leaves `L` alone).

use crate::value::Value;
use std::rc::Rc;

/// A list value.
#[derive(Clone)]
pub struct List {
    buf: Rc<Vec<Value>>,
    start: u32,
    len: u32,
}

thread_local! {
    /// Elements copied by copy-on-write (a diagnostic counter).
    pub static COPIES: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
    static EMPTY: Rc<Vec<Value>> = Rc::new(Vec::new());
}

impl Default for List {
    fn default() -> Self {
        List::empty()
    }
}

impl List {
    /// `{ }`.
    pub fn empty() -> List {
        List { buf: EMPTY.with(Rc::clone), start: 0, len: 0 }
    }

    /// A list of these items.
    pub fn from_vec(items: Vec<Value>) -> List {
        let len = items.len() as u32;
        List { buf: Rc::new(items), start: 0, len }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.len as usize
    }

    /// True for `{ }`.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The elements.
    pub fn as_slice(&self) -> &[Value] {
        &self.buf[self.start as usize..(self.start + self.len) as usize]
    }

    /// Iterates over the elements.
    pub fn iter(&self) -> std::slice::Iter<'_, Value> {
        self.as_slice().iter()
    }

    /// True when both are the same elements of one buffer (so they are identical without
    /// looking at the elements).
    #[inline]
    pub fn shares_elements(&self, other: &List) -> bool {
        Rc::ptr_eq(&self.buf, &other.buf) && self.start == other.start && self.len == other.len
    }

    /// Element `i`, if in range.
    pub fn get(&self, i: usize) -> Option<&Value> {
        self.as_slice().get(i)
    }

    /// The first element.
    pub fn head(&self) -> Option<&Value> {
        self.as_slice().first()
    }

    /// All but the first element (O(1), shares the buffer).
    pub fn tail(&self) -> Option<List> {
        if self.len == 0 {
            return None;
        }
        Some(List { buf: self.buf.clone(), start: self.start + 1, len: self.len - 1 })
    }

    /// True when this list is the only user of its buffer, so it may be changed in place.
    fn unique(&mut self) -> Option<&mut Vec<Value>> {
        Rc::get_mut(&mut self.buf)
    }

    /// Makes the storage private to this list; returns it and the view's start in it.
    fn make_private(&mut self) -> (&mut Vec<Value>, usize) {
        if Rc::get_mut(&mut self.buf).is_none() {
            COPIES.with(|c| c.set(c.get() + self.len as u64));
            // Copy only the view, not a larger buffer another list still uses.
            let items = self.as_slice().to_vec();
            self.buf = Rc::new(items);
            self.start = 0;
        }
        let start = self.start as usize;
        (Rc::make_mut(&mut self.buf), start)
    }

    /// Replaces element `i`; false when out of range.
    pub fn set(&mut self, i: usize, v: Value) -> bool {
        if i >= self.len() {
            return false;
        }
        let (buf, start) = self.make_private();
        buf[start + i] = v;
        true
    }

    /// A mutable reference to element `i` (copying the storage first if shared).
    pub fn get_mut(&mut self, i: usize) -> Option<&mut Value> {
        if i >= self.len() {
            return None;
        }
        let (buf, start) = self.make_private();
        buf.get_mut(start + i)
    }

    /// Element `i` for a write in place, only when the storage is not shared (no copy).
    pub fn get_unshared_mut(&mut self, i: usize) -> Option<&mut Value> {
        if i >= self.len() {
            return None;
        }
        let start = self.start as usize;
        self.unique()?.get_mut(start + i)
    }

    /// `x @ self`.
    pub fn cons(mut self, x: Value) -> List {
        if self.start > 0 {
            let s = self.start as usize - 1;
            if let Some(buf) = self.unique() {
                buf[s] = x;
                self.start -= 1;
                self.len += 1;
                return self;
            }
        }
        // Copy with free room at the front so that repeated conses are amortized O(1).
        let n = self.len();
        let room = n.clamp(4, 1 << 20);
        let mut items = Vec::with_capacity(room + n + 1);
        items.resize(room, Value::Unit);
        items.push(x);
        items.extend_from_slice(self.as_slice());
        List { buf: Rc::new(items), start: room as u32, len: n as u32 + 1 }
    }

    /// `self # other`.
    pub fn append(mut self, other: &List) -> List {
        if other.is_empty() {
            return self;
        }
        if self.is_empty() {
            return other.clone();
        }
        let end = (self.start + self.len) as usize;
        if let Some(buf) = self.unique()
            && buf.len() == end
        {
            buf.extend_from_slice(other.as_slice());
            self.len += other.len;
            return self;
        }
        let mut items = Vec::with_capacity(self.len() + other.len());
        items.extend_from_slice(self.as_slice());
        items.extend_from_slice(other.as_slice());
        List::from_vec(items)
    }

    /// Appends one element (in place when unshared).
    pub fn push(mut self, x: Value) -> List {
        let end = (self.start + self.len) as usize;
        if let Some(buf) = self.unique()
            && buf.len() == end
        {
            buf.push(x);
            self.len += 1;
            return self;
        }
        let mut items = Vec::with_capacity(self.len() + 1);
        items.extend_from_slice(self.as_slice());
        items.push(x);
        List::from_vec(items)
    }
}

impl FromIterator<Value> for List {
    fn from_iter<I: IntoIterator<Item = Value>>(iter: I) -> Self {
        List::from_vec(iter.into_iter().collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ints(l: &List) -> Vec<i64> {
        l.iter().map(|v| if let Value::Int(i) = v { *i } else { -1 }).collect()
    }

    #[test]
    fn value_semantics_survive_in_place_updates() {
        let l = List::from_vec(vec![Value::Int(1), Value::Int(2), Value::Int(3)]);
        let mut m = l.clone();
        assert!(m.set(0, Value::Int(9)));
        assert_eq!(ints(&l), [1, 2, 3]);
        assert_eq!(ints(&m), [9, 2, 3]);
        let t = l.tail().unwrap();
        let c = t.clone().cons(Value::Int(7));
        assert_eq!(ints(&c), [7, 2, 3]);
        assert_eq!(ints(&t), [2, 3]);
        assert_eq!(ints(&l), [1, 2, 3]);
    }

    #[test]
    fn repeated_cons_and_append_build_the_right_lists() {
        let mut l = List::empty();
        for i in 0..100 {
            l = l.cons(Value::Int(i));
        }
        assert_eq!(l.len(), 100);
        assert_eq!(ints(&l)[..3], [99, 98, 97]);
        let mut a = List::empty();
        for i in 0..50 {
            a = a.push(Value::Int(i));
        }
        let b = a.clone().append(&l);
        assert_eq!(b.len(), 150);
        assert_eq!(ints(&a).len(), 50);
        assert!(!l.clone().set(100, Value::Unit));
    }

    #[test]
    fn setting_an_element_of_a_tail_view_copies_only_the_view() {
        let l = List::from_vec(vec![Value::Int(1), Value::Int(2), Value::Int(3)]);
        let mut t = l.tail().unwrap();
        drop(l);
        assert!(t.set(1, Value::Int(30)));
        assert_eq!(ints(&t), [2, 30]);
    }
}
