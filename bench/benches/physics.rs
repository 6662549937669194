//! Physics benchmarks: samples per second on three-stack and five-stack under the reference
//! profile (the released settle rule: 5-step chunks at 240 Hz until the state moves < 1e-4) and
//! the default paper profile (rest rule at 60 Hz).
//!
//! - `physics/sample`: one expansion (decode a uniform random raw action, restore the parent,
//!   teleport, settle, snapshot) on one thread.
//! - `physics/planner`: the whole planner loop (CSP-No-Curiosity, uniform actions) on 1 and 2
//!   threads, 1024 samples per iteration, with the goal test switched off so every iteration
//!   searches the same amount; this is the figure the 2-thread speed-up is judged on.
//! - `physics/snapshot`: snapshot and restore costs.
//!
//! Run: `cargo bench -p curio-bench --bench physics` (short check:
//! `cargo bench -p curio-bench --bench physics -- --warm-up-time 1 --measurement-time 3`).
//! Each configuration's mean settle steps per sample are printed once to stderr.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use curio::{MaxNodes, MaxSamples, NoCuriosity, Outcome, Planner, PlannerConfig, RandomPolicy, SimSpec, Simulator, Status, TerminationExt};
use curio_rapier::{RapierSim, build};
use curio_sims::{MacroAction, ManipState, Physics, Profile, TaskOptions};
use std::hint::black_box;
use std::time::Duration;

type State = ManipState<curio_rapier::Snapshot>;

/// Parents: the start state and a few feasible children, so samples see realistic worlds.
fn workload(task: &str, profile: Profile) -> (RapierSim, Vec<State>, Vec<MacroAction>) {
    let mut sim = build(task, &TaskOptions::profile(profile)).expect("catalogue task");
    let root = sim.start_state(1).expect("start state");
    let mut rng = curio::rng::stream(42, 0);
    let dim = sim.spec().action_dim;
    let mut actions = Vec::with_capacity(1024);
    for _ in 0..1024 {
        let raw: Vec<f32> = (0..dim).map(|_| curio::rng::uniform_f32(&mut rng, -1.0, 1.0)).collect();
        actions.push(sim.decode(&root, &raw).expect("finite raw action"));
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
        for (label, profile) in [("reference", Profile::Reference), ("paper", Profile::Paper)] {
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
        }
    }
    g.finish();
}

/// A task whose goal never holds, so a planner run always spends its whole sample budget.
#[derive(Clone)]
struct NeverGoal(RapierSim);

impl Simulator for NeverGoal {
    type State = State;
    type MacroAction = MacroAction;
    fn spec(&self) -> SimSpec {
        self.0.spec()
    }
    fn observe(&self, s: &State, obs: &mut [f32]) {
        self.0.observe(s, obs)
    }
    fn decode(&self, state: &Self::State, raw: &[f32]) -> Option<MacroAction> {
        self.0.decode(state, raw)
    }
    fn expand(&mut self, s: &State, a: &MacroAction, seed: u64) -> Outcome<State> {
        self.0.expand(s, a, seed)
    }
    fn is_goal(&self, _: &State) -> bool {
        false
    }
}

fn planner(c: &mut Criterion) {
    const SAMPLES: u64 = 1024;
    let mut g = c.benchmark_group("physics/planner");
    g.sample_size(10);
    g.throughput(Throughput::Elements(SAMPLES));
    for task in ["three-stack", "five-stack"] {
        for (label, profile, config) in
            [("reference", Profile::Reference, PlannerConfig::reference()), ("paper", Profile::Paper, PlannerConfig::paper())]
        {
            let mut sim = build(task, &TaskOptions::profile(profile)).expect("catalogue task");
            let root = sim.start_state(1).expect("start state");
            if task == "five-stack" {
                report_node_bytes(task, label, &sim, &root, &config);
            }
            for threads in [1, 2] {
                let config = config.clone().with_threads(threads);
                g.bench_function(BenchmarkId::new(format!("{threads}-threads"), format!("{task}/{label}")), |b| {
                    b.iter(|| {
                        let sim = NeverGoal(sim.clone());
                        let mut p = Planner::new(sim, NoCuriosity, RandomPolicy, root.clone(), config.clone(), 7).expect("planner");
                        let status = p.solve(&MaxSamples(SAMPLES), &mut ()).expect("no replay");
                        assert!(matches!(status, Status::Exhausted(_)));
                        black_box(p.progress().nodes)
                    })
                });
            }
        }
    }
    g.finish();
}

/// Prints the search tree's memory per node beyond the snapshots (DESIGN.md's target: ≤ 512
/// bytes on five-stack): the tree's own arrays (which hold each state's inline part) plus the
/// heap block of each state's observation; the rapier snapshot behind its `Arc` is excluded.
fn report_node_bytes(task: &str, label: &str, sim: &RapierSim, root: &State, config: &PlannerConfig) {
    // Filled to just under the reserved capacity, so reserved-but-unused rows do not count.
    let config = config.clone().with_node_capacity(1024);
    let mut p = Planner::new(NeverGoal(sim.clone()), NoCuriosity, RandomPolicy, root.clone(), config, 3).expect("planner");
    p.solve(&MaxNodes(1000).or(MaxSamples(200_000)), &mut ()).expect("no replay");
    let obs_block = 2 * std::mem::size_of::<usize>() + 4 * p.spec().obs_dim;
    eprintln!(
        "{task}/{label}: tree bytes per node beyond the snapshot {:.0} ({} nodes; tree arrays {:.0}, observation block {obs_block})",
        p.tree().bytes_per_node() + obs_block as f64,
        p.tree().len(),
        p.tree().bytes_per_node()
    );
}

fn snapshots(c: &mut Criterion) {
    let mut g = c.benchmark_group("physics/snapshot");
    for task in ["three-stack", "five-stack"] {
        let (mut sim, parents, _) = workload(task, Profile::Paper);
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
    targets = samples, planner, snapshots
}
criterion_main!(benches);
