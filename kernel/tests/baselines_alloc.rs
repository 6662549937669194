//! After warm-up the baselines' per-sample loops make no heap allocation: RRT's nearest-node
//! scan and tree growth, and the DRL agent with PPO and RND (scoring every step, training every
//! batch, PPO updating every rollout), counted by `curio::alloc_count`.

use curio::alloc_count::{CountingAllocator, allocations_during};
use curio::nn::world::{RND_THRESHOLD, WorldConfig, WorldModel};
use curio::nn::{ActorCriticPolicy, Algo, PolicyConfig};
use curio::rng::{PlanRng, uniform_f32};
use curio::{DrlAgent, DrlConfig, MaxSamples, Outcome, Rrt, RrtConfig, SampleConfiguration, SimSpec, Simulator, Status};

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

impl SampleConfiguration for Box4 {
    fn sample_configuration(&self, _reference: &[f32; 4], rng: &mut PlanRng, obs: &mut [f32]) {
        for v in obs.iter_mut() {
            *v = uniform_f32(rng, -3.0, 3.0);
        }
    }
}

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
