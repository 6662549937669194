//! After a warm-up query, RRT-Connect queries of the same dimension allocate nothing: the trees,
//! scratch configurations and the output path are reused (checked with a counting allocator).

use curio::motion::{Bounds, Path, RrtConfig, RrtConnect};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Per thread: the test harness's own threads may allocate while the test runs.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn allocs() -> usize {
    ALLOCS.with(|c| c.get())
}

fn count() {
    // `try_with`: the allocator also runs while thread-locals are being torn down.
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn queries_after_warm_up_do_not_allocate() {
    let bounds = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    let cfg = RrtConfig { step: 0.05, resolution: 0.005, max_iterations: 3000, max_nodes: 4000, shortcut_iterations: 30 };
    let mut rrt = RrtConnect::new(2, cfg).unwrap();
    let mut path = Path::new(2);
    let wall = |q: &[f32]| !((0.45..0.55).contains(&q[0]) && q[1] < 0.85);
    let mut valid = wall;
    let mut rng = curio::rng::stream(1, 0);
    rrt.plan(&bounds, &[0.1, 0.1], &[0.9, 0.1], &mut valid, &mut rng, &mut path).unwrap();
    let before = allocs();
    let mut solved = 0;
    for seed in 0..20 {
        let mut rng = curio::rng::stream(seed, 3);
        if rrt.plan(&bounds, &[0.1, 0.1 + 0.01 * seed as f32], &[0.9, 0.1], &mut valid, &mut rng, &mut path).is_ok() {
            solved += 1;
        }
    }
    assert_eq!(allocs(), before, "RRT-Connect allocated after warm-up");
    assert_eq!(solved, 20);
}
