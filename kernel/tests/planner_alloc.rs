//! After warm-up, the planner's search loop makes no heap allocation with the learned parts too:
//! RND curiosity and a PPO policy, counted by `curio::alloc_count` (the workspace's
//! `tests/alloc_planner.rs` covers no curiosity with random actions on the analytic blocks).

use curio::alloc_count::{CountingAllocator, allocations_during};
use curio::nn::policy_by_name;
use curio::nn::world::{RND_THRESHOLD, WorldConfig, WorldModel};
use curio::{MaxSamples, Outcome, Planner, PlannerConfig, SimSpec, Simulator, Status};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// A point in a box pushed by the action; pushes off the box's edge are infeasible. No goal.
#[derive(Clone)]
struct Box4;

impl Simulator for Box4 {
    type State = [f32; 4];
    type MacroAction = [f32; 2];
    fn spec(&self) -> SimSpec {
        SimSpec::new(4, 2).with_predict_mask(vec![0, 1])
    }
    fn observe(&self, s: &[f32; 4], obs: &mut [f32]) {
        obs.copy_from_slice(s);
    }
    fn decode(&self, raw: &[f32]) -> Option<[f32; 2]> {
        Some([raw[0], raw[1]])
    }
    fn expand(&mut self, s: &[f32; 4], a: &[f32; 2], seed: u64) -> Outcome<[f32; 4]> {
        let (x, y) = (s[0] + a[0] * 0.3, s[1] + a[1] * 0.3);
        if x.abs() > 3.0 || y.abs() > 3.0 {
            return Outcome::Infeasible(curio::Infeasible::OutOfWorld);
        }
        Outcome::Child([x, y, a[0], (seed % 13) as f32 * 0.01])
    }
    fn is_goal(&self, _s: &[f32; 4]) -> bool {
        false
    }
}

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
