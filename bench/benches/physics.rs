//! Physics benchmarks: samples per second of a planner sample (decode a uniform random raw
//! action, restore the parent, teleport, settle, snapshot) on three-stack and five-stack under
//! the reference profile (the released settle rule: 5-step chunks at 240 Hz until the state
//! moves < 1e-4) and the default paper profile (rest rule at 60 Hz), on one thread and on two
//! worlds on two threads; plus snapshot and restore costs.
//!
//! Run: `cargo bench -p curio-bench --bench physics` (short check:
//! `cargo bench -p curio-bench --bench physics -- --warm-up-time 1 --measurement-time 3`).
//! Each configuration's mean settle steps per sample are printed once to stderr.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use curio::{Outcome, Simulator};
use curio_rapier::{RapierSim, build};
use curio_sims::{MacroAction, ManipState, Physics, TaskOptions, TaskProfile};
use std::hint::black_box;
use std::time::{Duration, Instant};

type State = ManipState<curio_rapier::Snapshot>;

/// Parents: the start state and a few feasible children, so samples see realistic worlds.
fn workload(task: &str, profile: TaskProfile) -> (RapierSim, Vec<State>, Vec<MacroAction>) {
    let mut sim = build(task, &TaskOptions::profile(profile)).expect("catalogue task");
    let root = sim.start_state(1).expect("start state");
    let mut rng = curio::rng::stream(42, 0);
    let dim = sim.spec().action_dim;
    let mut actions = Vec::with_capacity(1024);
    for _ in 0..1024 {
        let raw: Vec<f32> = (0..dim).map(|_| curio::rng::uniform_f32(&mut rng, -1.0, 1.0)).collect();
        actions.push(sim.decode(&raw).expect("finite raw action"));
    }
    let mut parents = vec![root.clone()];
    for a in &actions[..3] {
        if let Outcome::Child(c) = sim.expand(parents.last().expect("root"), a, 0) {
            parents.push(c);
        }
    }
    (sim, parents, actions)
}

fn sample(sim: &mut RapierSim, parents: &[State], actions: &[MacroAction], i: usize) -> u32 {
    match sim.expand(&parents[i % parents.len()], &actions[i % actions.len()], i as u64) {
        Outcome::Child(c) => c.settle_steps(),
        Outcome::Infeasible(_) => 0,
    }
}

fn samples(c: &mut Criterion) {
    let mut g = c.benchmark_group("physics/sample");
    g.throughput(Throughput::Elements(1));
    for task in ["three-stack", "five-stack"] {
        for (label, profile) in [("reference", TaskProfile::Reference), ("paper", TaskProfile::Paper)] {
            let (mut sim, parents, actions) = workload(task, profile);
            let steps: u64 = (0..256).map(|i| sample(&mut sim, &parents, &actions, i) as u64).sum();
            eprintln!("{task}/{label}: mean settle steps per sample {:.1}", steps as f64 / 256.0);
            let id = format!("{task}/{label}");
            g.bench_function(BenchmarkId::new("1-thread", &id), |b| {
                let mut i = 0;
                b.iter(|| {
                    i += 1;
                    black_box(sample(&mut sim, &parents, &actions, i))
                })
            });
            // Two independent worlds (the planner's one-clone-per-worker), each doing the same
            // number of samples; throughput counts both.
            g.throughput(Throughput::Elements(2));
            g.bench_function(BenchmarkId::new("2-threads", &id), |b| {
                let mut worlds = [sim.clone(), sim.clone()];
                b.iter_custom(|iters| {
                    let start = Instant::now();
                    std::thread::scope(|scope| {
                        for (w, world) in worlds.iter_mut().enumerate() {
                            let (parents, actions) = (&parents, &actions);
                            scope.spawn(move || {
                                for i in 0..iters as usize {
                                    black_box(sample(world, parents, actions, 2 * i + w));
                                }
                            });
                        }
                    });
                    start.elapsed()
                })
            });
            g.throughput(Throughput::Elements(1));
        }
    }
    g.finish();
}

fn snapshots(c: &mut Criterion) {
    let mut g = c.benchmark_group("physics/snapshot");
    for task in ["three-stack", "five-stack"] {
        let (mut sim, parents, _) = workload(task, TaskProfile::Paper);
        sim.load(parents.last().expect("parent"));
        let mut world = sim.world().clone();
        let snap = world.snapshot();
        g.bench_function(BenchmarkId::new("snapshot", task), |b| b.iter(|| black_box(world.snapshot())));
        g.bench_function(BenchmarkId::new("restore", task), |b| b.iter(|| world.restore(black_box(&snap))));
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    targets = samples, snapshots
}
criterion_main!(benches);
