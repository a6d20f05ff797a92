//! The memory budget of values: a counting allocator and the per-thread count of live heap
//! bytes it keeps.
//!
//! The `ccl` binary installs [`CountingAlloc`] as its global allocator; a machine then knows how
//! many bytes its steps allocated and not freed ([`crate::machine::Machine::reserve`]), and the
//! places where values grow without bound (list and string concatenation, `makelist`, printing)
//! ask before they allocate. Without the allocator installed (library tests) the count stays 0
//! and only the size of each single request is checked.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    /// Bytes allocated minus bytes freed on this thread (negative when it frees what another
    /// thread allocated).
    static LIVE: Cell<isize> = const { Cell::new(0) };
}

/// The bytes allocated and not yet freed on this thread (0 unless [`CountingAlloc`] is the
/// global allocator).
#[inline]
pub fn live_bytes() -> isize {
    LIVE.try_with(Cell::get).unwrap_or(0)
}

#[inline]
fn count(delta: isize) {
    let _ = LIVE.try_with(|c| c.set(c.get().wrapping_add(delta)));
}

/// The system allocator, counting live bytes per thread for [`live_bytes`].
pub struct CountingAlloc;

// SAFETY: every call is forwarded to `System` unchanged; the count is a thread-local integer
// with no destructor, so touching it never allocates or re-enters the allocator.
unsafe impl GlobalAlloc for CountingAlloc {
    #[inline]
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: forwarded with the caller's layout.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            count(layout.size() as isize);
        }
        p
    }

    #[inline]
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: forwarded with the caller's layout.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            count(layout.size() as isize);
        }
        p
    }

    #[inline]
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System` with `layout` (every allocation goes there).
        unsafe { System.dealloc(ptr, layout) };
        count(-(layout.size() as isize));
    }

    #[inline]
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: forwarded unchanged; `ptr` and `layout` come from an earlier allocation here.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            count(new_size as isize - layout.size() as isize);
        }
        p
    }
}
