//! After `reserve` and one warm-up round, training, scoring, acting and policy updates allocate
//! nothing (counted per thread by `curio::alloc_count`).

use curio::alloc_count::{CountingAllocator, allocations_during as allocations};
use curio::nn::{curiosity_by_name, policy_by_name};
use curio::rng::{stream, uniform_f32};
use curio::{Feedback, Samples, SimSpec};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

struct Buffer {
    parent: Vec<f32>,
    actions: Vec<f32>,
    child: Vec<f32>,
    feasible: Vec<bool>,
}

impl Buffer {
    fn new(spec: &SimSpec, n: usize, seed: u64) -> Self {
        let mut r = stream(seed, 0);
        let mut v = |k: usize| (0..k).map(|_| uniform_f32(&mut r, -1.0, 1.0)).collect::<Vec<f32>>();
        let parent = v(n * spec.obs_dim);
        let actions = v(n * spec.action_dim);
        let child = v(n * spec.obs_dim);
        Self { parent, actions, child, feasible: (0..n).map(|i| i % 7 != 3).collect() }
    }

    fn samples(&self, spec: &SimSpec, n: usize) -> Samples<'_> {
        Samples {
            obs_dim: spec.obs_dim,
            action_dim: spec.action_dim,
            parent_obs: &self.parent[..n * spec.obs_dim],
            actions: &self.actions[..n * spec.action_dim],
            child_obs: &self.child[..n * spec.obs_dim],
            before_obs: &self.parent[..n * spec.obs_dim],
            feasible: &self.feasible[..n],
        }
    }
}

#[test]
fn no_allocation_after_reserve() {
    // The counter sees this thread's allocations.
    assert_eq!(allocations(|| drop(std::hint::black_box(vec![1u8; 10]))), 1);
    let spec = SimSpec::new(12, 9).with_predict_mask(vec![0, 1, 2, 6, 7, 8]);
    let cap = 1500;
    let buf = Buffer::new(&spec, 2 * cap, 1);
    let mut rng = stream(2, 0);
    let mut novelty = vec![0.0f32; 2 * cap];
    for profile in [curio::Profile::Paper, curio::Profile::Reference] {
        for name in ["rnd", "rnd-mlp", "fd"] {
            let mut c = curiosity_by_name(name, &spec, profile, 3).unwrap();
            c.reserve(&spec, cap);
            // Warm-up, then growing buffers as in the adaptive gate, up to the reserved cap.
            c.train(buf.samples(&spec, 128), &mut rng);
            let n = allocations(|| {
                for len in [128, 256, 1024, 1500] {
                    let s = buf.samples(&spec, len);
                    c.train(s, &mut rng);
                    c.score(s, &mut novelty[..len], &mut rng);
                    c.rescore(s, &mut novelty[..len], &mut rng);
                }
            });
            assert_eq!(n, 0, "{name} ({profile:?}) allocated {n} times");
            // Regression: more rows than reserved regrew the scratch, silently allocating.
            let n = allocations(|| {
                let s = buf.samples(&spec, 2 * cap);
                c.score(s, &mut novelty[..2 * cap], &mut rng);
                c.rescore(s, &mut novelty[..2 * cap], &mut rng);
                c.train(s, &mut rng);
            });
            assert_eq!(n, 0, "{name} ({profile:?}) allocated {n} times past its reservation");
        }
        for name in ["ppo", "a2c"] {
            let mut p = policy_by_name(name, &spec, profile, 4).unwrap();
            let batch = 128;
            p.reserve(&spec, batch);
            let mut actions = vec![0.0f32; batch * spec.action_dim];
            let obs = &buf.parent[..batch * spec.obs_dim];
            let rewards: Vec<f32> = (0..batch).map(|i| (i % 5) as f32 * 0.1).collect();
            let mut round = |p: &mut Box<dyn curio::nn::PolicyNets>, rows: usize, rng: &mut curio::PlanRng| {
                p.act(&obs[..rows * spec.obs_dim], &mut actions[..rows * spec.action_dim], rng);
                let fb = Feedback {
                    obs_dim: spec.obs_dim,
                    rewards: &rewards[..rows],
                    next_obs: &buf.child[..rows * spec.obs_dim],
                    feasible: &buf.feasible[..rows],
                };
                p.feedback(fb, rng);
            };
            // Warm-up past the first update (1024 rows).
            for _ in 0..9 {
                round(&mut p, batch, &mut rng);
            }
            let n = allocations(|| {
                // Uneven batches cross the rollout boundary; batch 1 is the latency path.
                for rows in [1, 100, 128, 77, 128, 128, 128, 128, 128, 128, 128, 128, 1] {
                    round(&mut p, rows, &mut rng);
                }
            });
            assert_eq!(n, 0, "{name} ({profile:?}) allocated {n} times");
        }
    }
}
