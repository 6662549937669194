//! Kernel benchmarks: tree insert and sample at 10^3 … 10^6 nodes, one planner batch on
//! blocks-5 (per-sample kernel overhead), and bytes per tree node.
//!
//! Run: `cargo bench -p curio-bench --bench kernel`

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use curio::rng::stream;
use curio::{MaxSamples, NoCuriosity, NodeId, Planner, PlannerConfig, RandomPolicy, Selection, Tree};
use curio_sims::analytic::Blocks;
use std::hint::black_box;

const OBS: [f32; 30] = [0.5; 30];
const ACT: [f32; 9] = [0.1; 9];

fn tree_of(n: usize) -> Tree<()> {
    let mut t = Tree::new((), &OBS, ACT.len(), Selection::PAPER, n).unwrap();
    for i in 1..n {
        let parent = NodeId(((i as u64 * 2654435761) % i as u64) as u32);
        t.push(parent, (), &OBS, &ACT, i as u64, (i % 97) as f32 * 0.01, 0).unwrap();
    }
    t.refresh_selection();
    t
}

fn tree(c: &mut Criterion) {
    let mut g = c.benchmark_group("tree");
    for &n in &[1_000usize, 10_000, 100_000, 1_000_000] {
        let base = tree_of(n);
        g.bench_with_input(BenchmarkId::new("sample", n), &base, |b, t| {
            let mut rng = stream(1, 0);
            b.iter(|| black_box(t.sample(&mut rng)))
        });
        g.bench_with_input(BenchmarkId::new("insert", n), &n, |b, &n| {
            // Insert into a tree that already holds n nodes, with room reserved so only the
            // insertion itself (rows, sum-tree update) is measured.
            let mut t = tree_of(n);
            t.reserve(4 << 20);
            let mut k = 0u64;
            b.iter(|| {
                k += 1;
                black_box(t.push(NodeId((k % n as u64) as u32), (), &OBS, &ACT, k, (k % 89) as f32 * 0.01, 1).unwrap())
            })
        });
    }
    g.finish();
}

fn planner_batch(c: &mut Criterion) {
    let mut g = c.benchmark_group("planner");
    g.throughput(Throughput::Elements(128));
    for (name, config) in [("paper", PlannerConfig::paper()), ("reference", PlannerConfig::reference())] {
        g.bench_function(BenchmarkId::new("blocks-5-batch128", name), |b| {
            let sim = Blocks::new(5).unwrap();
            let root = sim.start_state(1);
            let mut p = Planner::new(sim, NoCuriosity, RandomPolicy, root, config.clone().with_node_capacity(1 << 22), 3).unwrap();
            p.solve(&MaxSamples(128 * 50), &mut ()).unwrap();
            b.iter(|| {
                let next = p.progress().samples + 128;
                black_box(p.solve(&MaxSamples(next), &mut ()).unwrap().is_solved())
            })
        });
    }
    g.finish();
}

fn report_bytes_per_node() {
    let sim = Blocks::new(5).unwrap();
    let root = sim.start_state(1);
    // The tree no longer grows past its capacity: reserve about what a million samples insert.
    let mut p = Planner::new(sim, NoCuriosity, RandomPolicy, root, PlannerConfig::paper().with_node_capacity(1 << 17), 3).unwrap();
    p.solve(&MaxSamples(1_000_000), &mut ()).unwrap();
    let t = p.tree();
    println!(
        "bytes per tree node, blocks-5 ({} nodes, obs 30, action 9, state {} B inline): {:.0}",
        t.len(),
        std::mem::size_of::<curio_sims::analytic::BlocksState>(),
        t.bytes_per_node()
    );
}

fn benches(c: &mut Criterion) {
    report_bytes_per_node();
    tree(c);
    planner_batch(c);
}

criterion_group!(kernel, benches);
criterion_main!(kernel);
