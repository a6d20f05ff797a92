//! State that the tiles stepped on different threads reach (`--threads`): the world, each
//! tile's arm bus and backbone node. One lock each; the engine's phases keep the threads off
//! the same state (see `engine::lanes`), so a lock is almost never contended.

use std::ops::{Deref, DerefMut};
use std::sync::{Mutex, MutexGuard};

/// A value behind a lock, shared by the engine and the tiles' bindings.
///
/// Unlike `RefCell`, taking it twice on one thread would wait for ever: a guard must be
/// dropped before anything it calls takes the same value again. Debug builds (the test suite)
/// panic instead, naming the value's type, so that such a mistake fails a test rather than
/// hanging it.
#[derive(Default)]
pub struct Shared<T> {
    value: Mutex<T>,
    /// The thread holding it (debug builds): see [`this_thread`].
    #[cfg(debug_assertions)]
    holder: std::sync::atomic::AtomicUsize,
}

/// What [`Shared::lock`] hands out: the value, until it is dropped.
pub struct Guard<'a, T> {
    guard: MutexGuard<'a, T>,
    #[cfg(debug_assertions)]
    holder: &'a std::sync::atomic::AtomicUsize,
}

/// A number for the calling thread, different from every other live thread's (the address of
/// a thread-local).
#[cfg(debug_assertions)]
fn this_thread() -> usize {
    thread_local! {
        static MARK: u8 = const { 0 };
    }
    MARK.with(|m| std::ptr::from_ref(m) as usize)
}

impl<T> Shared<T> {
    /// Shares `value`.
    pub fn new(value: T) -> Shared<T> {
        Shared {
            value: Mutex::new(value),
            #[cfg(debug_assertions)]
            holder: std::sync::atomic::AtomicUsize::new(0),
        }
    }

    /// The value, for as long as the guard lives. A thread that panicked while holding it
    /// left it as it was: the value is still handed out (a panic is reported on its own).
    #[inline]
    pub fn lock(&self) -> Guard<'_, T> {
        #[cfg(debug_assertions)]
        {
            use std::sync::atomic::Ordering;
            let me = this_thread();
            assert!(
                self.holder.load(Ordering::Relaxed) != me,
                "a Shared<{}> was taken again by the thread that holds it (it would wait for ever)",
                std::any::type_name::<T>()
            );
            let guard = self.value.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            self.holder.store(me, Ordering::Relaxed);
            Guard { guard, holder: &self.holder }
        }
        #[cfg(not(debug_assertions))]
        Guard { guard: self.value.lock().unwrap_or_else(std::sync::PoisonError::into_inner) }
    }

    /// The value, without locking, when nothing else can reach it.
    pub fn get_mut(&mut self) -> &mut T {
        self.value.get_mut().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

impl<T> Deref for Guard<'_, T> {
    type Target = T;

    #[inline]
    fn deref(&self) -> &T {
        &self.guard
    }
}

impl<T> DerefMut for Guard<'_, T> {
    #[inline]
    fn deref_mut(&mut self) -> &mut T {
        &mut self.guard
    }
}

#[cfg(debug_assertions)]
impl<T> Drop for Guard<'_, T> {
    fn drop(&mut self) {
        self.holder.store(0, std::sync::atomic::Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::Shared;

    #[test]
    fn a_guard_gives_the_value_and_a_second_thread_waits_for_it() {
        let s = std::sync::Arc::new(Shared::new(1));
        *s.lock() += 1;
        let g = s.lock();
        let other = s.clone();
        let t = std::thread::spawn(move || *other.lock() * 10);
        assert_eq!(*g, 2);
        drop(g);
        assert_eq!(t.join().ok(), Some(20));
    }

    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "taken again by the thread that holds it")]
    fn taking_it_twice_on_one_thread_panics_in_debug_builds() {
        let s = Shared::new(0);
        let _g = s.lock();
        let _h = s.lock();
    }
}
