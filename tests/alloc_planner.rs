//! After warm-up, planner iterations on an analytic sim make zero heap allocations: proved with
//! `curio::alloc_count`'s per-thread counting allocator.
//!
//! Regression: this test once counted globally and failed on a slower CI machine with 4
//! allocations that were libtest's main thread blocking on its result channel, not the planner.

use curio::alloc_count::{CountingAllocator, allocations_during};
use curio::{MaxSamples, NoCuriosity, Planner, PlannerConfig, RandomPolicy, Status};
use curio_sims::analytic::Blocks;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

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
        let mut st = None;
        let allocs = allocations_during(|| st = Some(p.solve(&MaxSamples(warm + 1000 * 128), &mut ())));
        let st = st.expect("solve ran");
        assert!(matches!(st, Ok(Status::Exhausted(_))));
        assert_eq!(p.progress().batches, 1020, "1000 batch iterations ran");
        assert!(p.tree().len() > nodes + 1000, "the tree kept growing");
        assert_eq!(allocs, 0, "heap allocations during 1000 planner iterations");
    }
}
