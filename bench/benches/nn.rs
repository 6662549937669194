//! Neural-engine benchmarks at the paper-appendix shapes of `shared/anchors/bench_nn.py`
//! (RND d→64→64→d tanh; PPO actor d→64→64→62, critic d→64→64→1), one thread.
//!
//! Run: `cargo bench -p curio-bench --bench nn -- --warm-up-time 1 --measurement-time 3`

use criterion::{BatchSize, BenchmarkId, Criterion, criterion_group, criterion_main};
use curio::nn::gemm::{self, Backend};
use curio::nn::simd::Level;
use curio::nn::{
    ActorCriticPolicy, Algo, ImageSource, PolicyConfig, RND_THRESHOLD, SE_THRESHOLD, SeConfig, StateEstimation, WorldConfig, WorldModel,
};
use curio::rng::{stream, uniform_f32};
use curio::{Curiosity, Feedback, Policy, Samples, SimSpec};
use std::hint::black_box;

const D: usize = 30;
const A: usize = 62;

fn data(n: usize, seed: u64) -> Vec<f32> {
    let mut r = stream(seed, 0);
    (0..n).map(|_| uniform_f32(&mut r, -1.0, 1.0)).collect()
}

/// The three layer products at the MLP's sizes (the last two: the reference profile's 128-wide
/// layers, and a wide inner dimension where faer takes over), hand kernels (best level, and AVX2
/// for comparison) against faer.
fn bench_gemm(c: &mut Criterion) {
    let mut g = c.benchmark_group("gemm");
    let shapes = [
        (1usize, 64usize, 64usize),
        (4, 64, 64),
        (16, 64, 64),
        (128, 64, 64),
        (128, 30, 64),
        (128, 64, 62),
        (128, 64, 1),
        (128, 128, 128),
        (128, 1024, 64),
    ];
    for &(rows, k, n) in &shapes {
        let a = data(rows * k, 1);
        let b = data(k * n, 2);
        let dy = data(rows * n, 3);
        let mut y = vec![0.0f32; rows * n];
        let mut dw = vec![0.0f32; k * n];
        let mut dx = vec![0.0f32; rows * k];
        let mut pack = vec![0.0f32; gemm::nt_pack_len(k, n)];
        for (name, backend) in [("Hand", Backend::Hand), ("Avx2", Backend::HandAt(Level::Avx2)), ("Faer", Backend::Faer)] {
            let id = format!("{rows}x{k}x{n}/{name}");
            g.bench_function(BenchmarkId::new("forward", &id), |bch| {
                bch.iter(|| gemm::nn(backend, black_box(&mut y), &a, &b, rows, k, n, false))
            });
            g.bench_function(BenchmarkId::new("weight_grad", &id), |bch| {
                bch.iter(|| gemm::tn(backend, black_box(&mut dw), &a, &dy, rows, k, n, false))
            });
            g.bench_function(BenchmarkId::new("input_grad", &id), |bch| {
                bch.iter(|| gemm::nt(backend, black_box(&mut dx), &dy, &b, rows, k, n, &mut pack))
            });
        }
    }
    g.finish();
}

/// The 1024 random feasible samples (obs D, action 9) that the curiosity benches train and score on.
struct Batch {
    parent: Vec<f32>,
    actions: Vec<f32>,
    child: Vec<f32>,
    feasible: Vec<bool>,
}

impl Batch {
    fn new(n: usize) -> Self {
        Batch { parent: data(n * D, 4), actions: data(n * 9, 5), child: data(n * D, 6), feasible: vec![true; n] }
    }

    fn len(&self) -> usize {
        self.feasible.len()
    }

    fn samples(&self) -> Samples<'_> {
        Samples {
            obs_dim: D,
            action_dim: 9,
            parent_obs: &self.parent,
            actions: &self.actions,
            child_obs: &self.child,
            before_obs: &self.parent,
            feasible: &self.feasible,
        }
    }
}

fn rnd_spec() -> SimSpec {
    SimSpec::new(D, 9).with_predict_mask((0..D).collect())
}

fn bench_rnd(c: &mut Criterion) {
    let spec = rnd_spec();
    let batch = Batch::new(1024);
    let (n, samples) = (batch.len(), batch.samples());
    // One pass over 1024 samples in minibatches of 128 = torch's "RND 1024-sample update (8x128)".
    let mut cfg = WorldConfig::paper(RND_THRESHOLD);
    cfg.epochs = 1;
    let mut rnd = WorldModel::rnd(&spec, cfg.clone(), 1).unwrap();
    rnd.reserve(&spec, n);
    let mut rng = stream(7, 0);
    c.bench_function("rnd/update_1024_d30", |b| b.iter(|| rnd.train(black_box(samples), &mut rng)));
    let mut mlp = WorldModel::rnd_mlp(&spec, cfg, 1).unwrap();
    mlp.reserve(&spec, n);
    c.bench_function("rnd_mlp/update_1024_d30", |b| b.iter(|| mlp.train(black_box(samples), &mut rng)));
    let mut nov = vec![0.0f32; n];
    for batch in [1usize, 128, 1024] {
        let s = samples.slice(0..batch);
        c.bench_function(&format!("rnd/score_b{batch}_d30"), |b| b.iter(|| rnd.score(black_box(s), &mut nov[..batch], &mut rng)));
    }
}

fn bench_ppo(c: &mut Criterion) {
    let spec = SimSpec::new(D, A);
    let obs = data(128 * D, 8);
    let next = data(128 * D, 9);
    let rewards = data(128, 10);
    let feasible = vec![true; 128];
    let mut actions = vec![0.0f32; 128 * A];
    let mut rng = stream(11, 0);
    for algo in [Algo::Ppo, Algo::A2c] {
        let mut p = ActorCriticPolicy::new(&spec, PolicyConfig::paper(algo), 1).unwrap();
        p.reserve(&spec, 128);
        // Eight act(128) + feedback rounds = one rollout of 1024, the eighth runs the update.
        c.bench_function(&format!("{}/rollout_1024_with_update_d30", algo.name()), |b| {
            b.iter(|| {
                for _ in 0..8 {
                    p.act(&obs, &mut actions, &mut rng);
                    p.feedback(Feedback { obs_dim: D, rewards: &rewards, next_obs: &next, feasible: &feasible }, &mut rng);
                }
            })
        });
    }
    // Just the update (1024 samples × 4 epochs of minibatch 128): a policy holding 1023
    // transitions, cloned outside the timing; one act(1) + feedback(1) fills the rollout and runs
    // the update (that row's act is ~2 µs of the figure).
    let mut full = ActorCriticPolicy::new(&spec, PolicyConfig::paper(Algo::Ppo), 1).unwrap();
    full.reserve(&spec, 128);
    for round in 0..8 {
        let rows = if round == 7 { 127 } else { 128 };
        full.act(&obs[..rows * D], &mut actions[..rows * A], &mut rng);
        let fb = Feedback { obs_dim: D, rewards: &rewards[..rows], next_obs: &next[..rows * D], feasible: &feasible[..rows] };
        full.feedback(fb, &mut rng);
    }
    c.bench_function("ppo/update_1024x4_d30", |b| {
        b.iter_batched(
            || full.clone(),
            |mut q| {
                q.act(&obs[..D], &mut actions[..A], &mut rng);
                q.feedback(Feedback { obs_dim: D, rewards: &rewards[..1], next_obs: &next[..D], feasible: &feasible[..1] }, &mut rng);
                assert_eq!(q.stats().updates, 1, "the update ran");
                q
            },
            BatchSize::LargeInput,
        )
    });
    let mut p = ActorCriticPolicy::new(&spec, PolicyConfig::paper(Algo::Ppo), 1).unwrap();
    p.reserve(&spec, 128);
    for batch in [1usize, 128] {
        // act without feedback: the rollout is not advanced, so no update interferes.
        c.bench_function(&format!("ppo/act_b{batch}_d30"), |b| {
            b.iter(|| p.act(black_box(&obs[..batch * D]), &mut actions[..batch * A], &mut rng))
        });
    }
}

/// Frames without a renderer: a fixed pseudo-random 3×84×84 frame per observation's first value
/// bucket, so the SE figures are the network's alone (the renderer has its own bench).
struct Frames(Vec<u8>);

impl ImageSource for Frames {
    fn shape(&self) -> [usize; 3] {
        [3, 84, 84]
    }
    fn render(&mut self, obs: &[f32], frame: &mut [u8]) {
        let shift = ((obs[0] + 1.0) * 97.0) as usize % 1024;
        let n = frame.len();
        frame.copy_from_slice(&self.0[shift..shift + n]);
    }
}

/// SE with the paper's network: one pass over 1024 images in minibatches of 128 (8 Adam steps),
/// and scoring 128 images (torch's figure on this machine: ~20 ms for the 128-image forward).
fn bench_se(c: &mut Criterion) {
    let spec = rnd_spec();
    let batch = Batch::new(1024);
    let (n, samples) = (batch.len(), batch.samples());
    let noise: Vec<u8> = data(3 * 84 * 84 + 1024, 8).iter().map(|v| ((v + 1.0) * 127.5) as u8).collect();
    let mut cfg = SeConfig::paper(SE_THRESHOLD);
    cfg.epochs = 1;
    let mut se = StateEstimation::new(&spec, cfg, Box::new(Frames(noise)), 1).unwrap();
    se.reserve(&spec, n);
    let mut rng = stream(7, 0);
    let mut g = c.benchmark_group("se");
    g.sample_size(10);
    g.bench_function("update_1024", |b| b.iter(|| se.train(black_box(samples), &mut rng)));
    let mut nov = vec![0.0f32; n];
    for batch in [1usize, 128] {
        let s = samples.slice(0..batch);
        g.bench_function(format!("score_b{batch}"), |b| b.iter(|| se.score(black_box(s), &mut nov[..batch], &mut rng)));
    }
    g.finish();
}

criterion_group!(benches, bench_gemm, bench_rnd, bench_ppo, bench_se);
criterion_main!(benches);
