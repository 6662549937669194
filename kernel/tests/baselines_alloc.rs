//! After warm-up the baselines' per-sample loops make no heap allocation: RRT's nearest-node
//! scan and tree growth, and the DRL agent with PPO and RND (scoring every step, training every
//! batch, PPO updating every rollout), counted by `curio::alloc_count`.

use curio::alloc_count::{CountingAllocator, allocations_during};
use curio::nn::world::{RND_THRESHOLD, WorldConfig, WorldModel};
use curio::nn::{ActorCriticPolicy, Algo, PolicyConfig};
use curio::{DrlAgent, DrlConfig, MaxSamples, Rrt, RrtConfig, Simulator, Status};

mod common;

use common::Box4;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn rrt_samples_allocate_nothing() {
    let mut r = Rrt::new(Box4, [0.0; 4], RrtConfig::default(), 5).unwrap();
    r.solve(&MaxSamples(500), &mut ()).unwrap();
    let nodes = r.tree().len();
    let mut st = None;
    let allocs = allocations_during(|| st = Some(r.solve(&MaxSamples(5_000), &mut ())));
    assert!(matches!(st.expect("solve ran"), Ok(Status::Exhausted(_))));
    assert!(r.tree().len() > nodes + 1_000, "the tree grew in the measured window");
    assert_eq!(allocs, 0, "heap allocations during 4,500 RRT samples");
}

#[test]
fn drl_samples_with_ppo_and_rnd_allocate_nothing() {
    let spec = Box4.spec();
    let mut world = WorldConfig::paper(RND_THRESHOLD);
    world.epochs = 2;
    let rnd = WorldModel::rnd(&spec, world, 3).unwrap();
    let ppo = ActorCriticPolicy::new(&spec, PolicyConfig::paper(Algo::Ppo), 4).unwrap();
    let mut a = DrlAgent::new(Box4, rnd, ppo, [0.0; 4], DrlConfig::with_novelty(0.5), 9).unwrap();
    // Warm-up past PPO's first update (1,024 transitions) and RND's first training rounds.
    a.solve(&MaxSamples(1_500), &mut ()).unwrap();
    let updates = a.policy().stats().updates;
    let mut st = None;
    let allocs = allocations_during(|| st = Some(a.solve(&MaxSamples(1_500 + 3_000), &mut ())));
    assert!(matches!(st.expect("solve ran"), Ok(Status::Exhausted(_))));
    assert!(a.policy().stats().updates >= updates + 2, "PPO updated in the measured window");
    assert_eq!(allocs, 0, "heap allocations during 3,000 PPO-RND samples");
}
