//! After warm-up, planner iterations on an analytic sim make zero heap allocations: proved with a
//! counting global allocator (this binary holds only this test so nothing else allocates).

use curio::{MaxSamples, NoCuriosity, Planner, PlannerConfig, RandomPolicy, Status};
use curio_sims::analytic::Blocks;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicU64 = AtomicU64::new(0);

// SAFETY: defers every call to the system allocator unchanged; only counts while enabled.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as ours.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as ours.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as ours.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_thousand_planner_iterations_allocate_nothing() {
    // blocks-5 with random search does not finish in this budget (a plan would allocate its
    // path, which is allowed: only the search loop must not).
    for config in [PlannerConfig::paper(), PlannerConfig::reference()] {
        let sim = Blocks::new(5).unwrap();
        let root = sim.start_state(1);
        let mut p = Planner::new(sim, NoCuriosity, RandomPolicy, root, config.with_node_capacity(1 << 16), 9).unwrap();
        let warm = 20 * 128;
        assert!(matches!(p.solve(&MaxSamples(warm), &mut ()).unwrap(), Status::Exhausted(_)));
        let nodes = p.tree().len();
        ALLOCS.store(0, Ordering::Relaxed);
        COUNTING.store(true, Ordering::Relaxed);
        let st = p.solve(&MaxSamples(warm + 1000 * 128), &mut ());
        COUNTING.store(false, Ordering::Relaxed);
        assert!(matches!(st, Ok(Status::Exhausted(_))));
        assert_eq!(p.progress().batches, 1020, "1000 batch iterations ran");
        assert!(p.tree().len() > nodes + 1000, "the tree kept growing");
        assert_eq!(ALLOCS.load(Ordering::Relaxed), 0, "heap allocations during 1000 planner iterations");
    }
}
