//! Counts heap allocations made by one thread, so "nothing on the hot path allocates" is a
//! checked claim rather than a hope: in curio's own tests and in a host stack that links the kernel.
//!
//! Install [`CountingAllocator`] as the binary's global allocator, then wrap the code under test
//! in [`allocations_during`]:
//!
//! ```
//! #[global_allocator]
//! static GLOBAL: curio::alloc_count::CountingAllocator = curio::alloc_count::CountingAllocator;
//!
//! let mut v = Vec::with_capacity(16);
//! let n = curio::alloc_count::allocations_during(|| v.extend_from_slice(&[1, 2, 3]));
//! assert_eq!(n, 0);
//! let n = curio::alloc_count::allocations_during(|| v.extend_from_slice(&[0; 32]));
//! assert_eq!(n, 1, "growing past the capacity reallocates");
//! ```
//!
//! The count is per thread on purpose. A test harness runs other threads (libtest's main thread
//! allocates when it first blocks waiting for results), and a global counter picks those up
//! whenever the scheduler happens to run them inside the measured window: a flaky count that only
//! showed on slower machines. Work the measured code hands to other threads is not counted.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    // `None` while not counting. Const-initialised with no destructor, so touching it from inside
    // the allocator can never allocate or recurse.
    static COUNT: Cell<Option<u64>> = const { Cell::new(None) };
}

fn bump() {
    // `try_with`: the allocator also runs while thread-locals are being torn down.
    let _ = COUNT.try_with(|c| c.set(c.get().map(|n| n + 1)));
}

/// The system allocator, counting `alloc` and `realloc` calls of threads inside
/// [`allocations_during`].
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAllocator;

// SAFETY: every call is forwarded unchanged to the system allocator; the bookkeeping only touches
// a const-initialised thread-local `Cell`, which neither allocates nor unwinds.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: the caller upholds `GlobalAlloc::alloc`'s contract, which is System's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: as for `alloc`.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from System through this allocator with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: as for `dealloc`, and the caller upholds `realloc`'s size contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Runs `f` and returns how many heap allocations (including reallocations) this thread made
/// during it. Always 0 unless [`CountingAllocator`] is the global allocator. Nested calls count
/// into the innermost one only.
pub fn allocations_during(f: impl FnOnce()) -> u64 {
    let outer = COUNT.with(|c| c.replace(Some(0)));
    f();
    COUNT.with(|c| c.replace(outer)).unwrap_or(0)
}
