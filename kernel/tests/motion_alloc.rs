//! After a warm-up query, RRT-Connect queries of the same dimension allocate nothing: the trees,
//! scratch configurations and the output path are reused (checked with a counting allocator).

use curio::alloc_count::{CountingAllocator, allocations_during};
use curio::motion::{Bounds, Path, RrtConfig, RrtConnect};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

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
    let mut solved = 0;
    let n = allocations_during(|| {
        for seed in 0..20 {
            let mut rng = curio::rng::stream(seed, 3);
            if rrt.plan(&bounds, &[0.1, 0.1 + 0.01 * seed as f32], &[0.9, 0.1], &mut valid, &mut rng, &mut path).is_ok() {
                solved += 1;
            }
        }
    });
    assert_eq!(n, 0, "RRT-Connect allocated after warm-up");
    assert_eq!(solved, 20);
}
