//! State that the tiles stepped on different threads reach (`--threads`): the world, each
//! tile's arm bus and backbone node. One lock each; the engine's phases keep the threads off
//! the same state (see `engine::shards`), so a lock is almost never contended.

use std::sync::{Mutex, MutexGuard};

/// A value behind a lock, shared by the engine and the tiles' bindings.
///
/// Unlike `RefCell`, taking it twice on one thread waits for ever: a guard must be dropped
/// before anything it calls takes the same value again.
#[derive(Default)]
pub struct Shared<T>(Mutex<T>);

impl<T> Shared<T> {
    /// Shares `value`.
    pub fn new(value: T) -> Shared<T> {
        Shared(Mutex::new(value))
    }

    /// The value, for as long as the guard lives. A thread that panicked while holding it
    /// left it as it was: the value is still handed out (a panic is reported on its own).
    #[inline]
    pub fn lock(&self) -> MutexGuard<'_, T> {
        self.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The value, without locking, when nothing else can reach it.
    pub fn get_mut(&mut self) -> &mut T {
        self.0.get_mut().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}
