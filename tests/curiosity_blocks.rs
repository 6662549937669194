//! The paper's headline effect on the analytic block stack: CSP with RND curiosity reaches the
//! goal in fewer samples (median over seeds) than CSP with no curiosity. Both use the uniform
//! random policy, so the only difference is the curiosity module.
//!
//! The default test is the fast version (blocks-4, 6 seeds); the full blocks-5 × 10-seed run is
//! `#[ignore]`d: `cargo test --release -p curio-cli --test curiosity_blocks -- --ignored --nocapture`.

use curio::nn::{RND_THRESHOLD, curiosity_by_name};
use curio::{BatchReport, Curiosity, MaxSamples, Observer, Planner, PlannerConfig, RandomPolicy, Simulator, Status};
use curio_sims::analytic::Blocks;

/// Counts batch steps whose adaptive gate passed on the threshold (not because the buffer was full).
#[derive(Default)]
struct Gate {
    batches: u64,
    passed: u64,
    forced: u64,
    min_novelty: f32,
}

impl<S: Simulator> Observer<S> for Gate {
    fn batch_trained(&mut self, r: &BatchReport) {
        if self.batches == 0 {
            self.min_novelty = f32::INFINITY;
        }
        self.batches += 1;
        self.min_novelty = self.min_novelty.min(r.mean_novelty);
        if r.inserted > 0 {
            if r.mean_novelty <= RND_THRESHOLD {
                self.passed += 1;
            } else {
                self.forced += 1;
            }
        }
    }
}

/// Samples to the first goal (budget + 1 when not solved) and the gate statistics.
fn solve(k: usize, curiosity: Box<dyn Curiosity>, seed: u64, budget: u64) -> (u64, Gate) {
    let sim = Blocks::new(k).expect("k in range");
    let root = sim.start_state(seed);
    let mut planner = Planner::new(sim, curiosity, RandomPolicy::new(), root, PlannerConfig::paper(), seed).expect("planner");
    let mut gate = Gate::default();
    let status = planner.solve(&MaxSamples(budget), &mut gate).expect("solve");
    let n = match status {
        Status::Solved(plan) => plan.samples,
        _ => budget + 1,
    };
    (n, gate)
}

fn median(mut v: Vec<u64>) -> f64 {
    v.sort_unstable();
    let n = v.len();
    if n % 2 == 1 { v[n / 2] as f64 } else { (v[n / 2 - 1] + v[n / 2]) as f64 / 2.0 }
}

fn compare(k: usize, seeds: u64, budget: u64) -> (f64, f64) {
    let spec = Blocks::new(k).unwrap().spec();
    let mut rnd = Vec::new();
    let mut none = Vec::new();
    for seed in 0..seeds {
        let (n_rnd, g) = solve(k, curiosity_by_name("rnd", &spec, curio::Profile::Paper, seed).unwrap(), seed, budget);
        let (n_none, _) = solve(k, curiosity_by_name("none", &spec, curio::Profile::Paper, seed).unwrap(), seed, budget);
        println!(
            "blocks-{k} seed {seed}: rnd {n_rnd} samples (gate passed {} / forced {} of {} batches, min novelty {:.2e}), none {n_none}",
            g.passed, g.forced, g.batches, g.min_novelty
        );
        rnd.push(n_rnd);
        none.push(n_none);
    }
    let (m_rnd, m_none) = (median(rnd), median(none));
    println!("blocks-{k}, {seeds} seeds: median samples rnd {m_rnd}, none {m_none}");
    (m_rnd, m_none)
}

#[test]
fn rnd_beats_no_curiosity_on_blocks_4() {
    let (rnd, none) = compare(4, 6, 40_000);
    assert!(rnd * 1.2 < none, "median samples: rnd {rnd}, none {none}");
}

#[test]
#[ignore = "blocks-5 × 10 seeds takes minutes in the debug profile; run with --release"]
fn rnd_beats_no_curiosity_on_blocks_5() {
    let (rnd, none) = compare(5, 10, 200_000);
    assert!(rnd * 1.2 < none, "median samples: rnd {rnd}, none {none}");
}
