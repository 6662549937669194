//! After warm-up, the planner's search loop makes no heap allocation with the learned parts too:
//! RND curiosity and a PPO policy, counted by `curio::alloc_count` (the workspace's
//! `tests/alloc_planner.rs` covers no curiosity with random actions on the analytic blocks).

use curio::alloc_count::{CountingAllocator, allocations_during};
use curio::nn::policy_by_name;
use curio::nn::world::{RND_THRESHOLD, WorldConfig, WorldModel};
use curio::{MaxSamples, Planner, PlannerConfig, Simulator, Status};

mod common;

use common::Box4;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn planner_iterations_with_rnd_and_ppo_allocate_nothing() {
    for mut config in [PlannerConfig::paper(), PlannerConfig::reference()] {
        // A short schedule and a small buffer, so the gate passes (insertion, full rescoring)
        // several times inside the measured window and the test stays quick.
        config.buffer_cap = 512;
        let mut world =
            if config.profile == curio::Profile::Paper { WorldConfig::paper(RND_THRESHOLD) } else { WorldConfig::reference(RND_THRESHOLD) };
        world.epochs = 2;
        let spec = Box4.spec();
        let rnd = WorldModel::rnd(&spec, world, 3).unwrap();
        let ppo = policy_by_name("ppo", &spec, config.profile, 4).unwrap();
        let mut p = Planner::new(Box4, rnd, ppo, [0.0; 4], config.clone(), 9).unwrap();
        // Warm-up past PPO's first update (1024 rows) and the first gate passes.
        let warm = 12 * 128;
        assert!(matches!(p.solve(&MaxSamples(warm), &mut ()).unwrap(), Status::Exhausted(_)));
        let (nodes, batches) = (p.tree().len(), p.progress().batches);
        let mut st = None;
        let allocs = allocations_during(|| st = Some(p.solve(&MaxSamples(warm + 30 * 128), &mut ())));
        assert!(matches!(st.expect("solve ran"), Ok(Status::Exhausted(_))));
        assert_eq!(p.progress().batches, batches + 30);
        assert!(p.tree().len() > nodes, "the gate passed and the tree grew in the measured window");
        assert_eq!(allocs, 0, "{:?}: heap allocations during 30 planner iterations with RND and PPO", config.profile);
    }
}

#[test]
fn expansion_threads_allocate_per_solve_not_per_batch() {
    // Worker threads were spawned for every batch, so a search on several threads allocated on
    // every batch; they now live for one `solve` call. What starting them costs is the same for
    // a call of one batch and a call of thirty.
    let config = PlannerConfig::paper().with_threads(2);
    let spec = Box4.spec();
    let mut world = WorldConfig::paper(RND_THRESHOLD);
    world.epochs = 2;
    let rnd = WorldModel::rnd(&spec, world, 3).unwrap();
    let ppo = policy_by_name("ppo", &spec, curio::Profile::Paper, 4).unwrap();
    let mut p = Planner::new(Box4, rnd, ppo, [0.0; 4], config, 9).unwrap();
    p.solve(&MaxSamples(12 * 128), &mut ()).unwrap();
    let mut per_call = Vec::new();
    for batches in [1, 30, 1] {
        let until = p.progress().samples + batches * 128;
        per_call.push(allocations_during(|| drop(p.solve(&MaxSamples(until), &mut ()))));
        assert_eq!(p.progress().samples, until);
    }
    assert_eq!(per_call[0], per_call[1], "allocations of a 1-batch and a 30-batch solve call: {per_call:?}");
    assert_eq!(per_call[1], per_call[2], "{per_call:?}");
}
