//! The paper's baselines on a bounded line walk: each solves it within a measured budget, spends
//! exactly the sample cap when there is no goal, repeats itself bit for bit from a seed, and
//! reports plans that replay from the start state.

mod common;

use common::{Reasons, Segment};
use curio::nn::world::{RND_THRESHOLD, WorldConfig, WorldModel};
use curio::nn::{ActorCriticPolicy, Algo, PolicyConfig};
use curio::{
    Curiosity, DrlAgent, DrlConfig, MaxSamples, NoCuriosity, Plan, Rrt, RrtConfig, SampleConfiguration, Simulator, Status, StepRecord,
    StopReason, replay_records,
};

/// Seeds the budgets below were measured over.
const SEEDS: std::ops::Range<u64> = 0..5;

fn ppo<S: Simulator>(sim: &S, algo: Algo, seed: u64) -> ActorCriticPolicy {
    ActorCriticPolicy::new(&sim.spec(), PolicyConfig::paper(algo), seed).unwrap()
}

fn rnd<S: Simulator>(sim: &S, seed: u64) -> WorldModel {
    WorldModel::rnd(&sim.spec(), WorldConfig::paper(RND_THRESHOLD), seed).unwrap()
}

fn rrt<S: SampleConfiguration>(sim: S, root: S::State, seed: u64, cap: u64) -> (Status<S>, u64) {
    let mut r = Rrt::new(sim, root, RrtConfig::default(), seed).unwrap();
    let st = r.solve(&MaxSamples(cap), &mut ()).unwrap();
    (st, r.progress().samples)
}

fn drl<S: Simulator, C: Curiosity>(sim: S, root: S::State, curiosity: C, algo: Algo, alpha: f32, seed: u64, cap: u64) -> (Status<S>, u64) {
    let policy = ppo(&sim, algo, seed);
    let mut a = DrlAgent::new(sim, curiosity, policy, root, DrlConfig::with_novelty(alpha), seed).unwrap();
    let st = a.solve(&MaxSamples(cap), &mut ()).unwrap();
    (st, a.progress().samples)
}

/// (raw action, seed, observation) per step: what decides whether two plans are the same.
fn steps<S: Simulator>(p: &Plan<S>) -> Vec<(Vec<f32>, u64, Vec<u32>)> {
    p.steps.iter().map(|s| (s.raw_action.clone(), s.seed, s.obs.iter().map(|v| v.to_bits()).collect())).collect()
}

/// Checks a solved line walk: the plan ends past the goal, replays from 0 as a run file would,
/// and its sample count is what the search spent.
fn solved(st: Status<Segment>, spent: u64, budget: u64, what: &str) -> Plan<Segment> {
    let Status::Solved(plan) = st else { panic!("{what}: not solved within {budget} samples: {st:?}") };
    assert_eq!(plan.samples, spent, "{what}");
    assert!(plan.samples <= budget, "{what}");
    let last = plan.steps.last().expect("the start is not a goal");
    assert!(last.obs[0] > 2.5, "{what}: the plan ends at the goal");
    let records: Vec<StepRecord> = plan.steps.iter().map(StepRecord::of).collect();
    let replayed = replay_records(&mut Segment, 0.0, &records, |_, _| ()).expect("the plan replays");
    assert!(replayed.goal_reached, "{what}");
    plan
}

// Budgets: samples to the goal over seeds 0..10, measured when these tests were written (dev
// profile; the searches are deterministic, so these are the counts, not estimates), then ~3×
// the worst of seeds 0..5 for margin against a change of stream. The three agents agree until
// the policy's first update at 1,024 transitions (same networks, same streams).
// rrt: 50, 65, 73, 84, 82 | 136, 70, 94, 131, 140.
// ppo: 561, 8,420, 6,305, 77, 123 | 26, 176, 455, 356, 1,084.
// a2c: 561, 1,089, 1,488, 77, 123 | 26, 176, 455, 356, 1,117.
// ppo-rnd (α 0.5): 561, 10,199, 2,123, 77, 123 | 26, 176, 455, 356, 1,425.
const RRT_BUDGET: u64 = 500;
const PPO_BUDGET: u64 = 25_000;
const A2C_BUDGET: u64 = 5_000;
const PPO_RND_BUDGET: u64 = 30_000;

#[test]
fn rrt_solves_the_line_walk() {
    for seed in SEEDS {
        let (st, spent) = rrt(Segment, 0.0, seed, RRT_BUDGET);
        solved(st, spent, RRT_BUDGET, &format!("rrt seed {seed}"));
    }
}

#[test]
fn ppo_a2c_and_ppo_rnd_solve_the_line_walk() {
    for seed in SEEDS {
        let (st, spent) = drl(Segment, 0.0, NoCuriosity, Algo::Ppo, 1.0, seed, PPO_BUDGET);
        solved(st, spent, PPO_BUDGET, &format!("ppo seed {seed}"));
        let (st, spent) = drl(Segment, 0.0, NoCuriosity, Algo::A2c, 1.0, seed, A2C_BUDGET);
        solved(st, spent, A2C_BUDGET, &format!("a2c seed {seed}"));
        let (st, spent) = drl(Segment, 0.0, rnd(&Segment, seed), Algo::Ppo, 0.5, seed, PPO_RND_BUDGET);
        solved(st, spent, PPO_RND_BUDGET, &format!("ppo-rnd seed {seed}"));
    }
}

#[test]
fn every_baseline_spends_exactly_the_sample_cap_without_a_goal() {
    // 1,001 is neither a multiple of the termination check interval nor of a batch.
    let cap = 1_001;
    let exhausted = |st: &Status<Reasons>| matches!(st, Status::Exhausted(StopReason::Samples));
    let (st, spent) = rrt(Reasons, 0.0, 3, cap);
    assert!(exhausted(&st) && spent == cap, "rrt: {st:?} after {spent}");
    let (st, spent) = drl(Reasons, 0.0, NoCuriosity, Algo::Ppo, 1.0, 3, cap);
    assert!(exhausted(&st) && spent == cap, "ppo: {st:?} after {spent}");
    let (st, spent) = drl(Reasons, 0.0, NoCuriosity, Algo::A2c, 1.0, 3, cap);
    assert!(exhausted(&st) && spent == cap, "a2c: {st:?} after {spent}");
    let (st, spent) = drl(Reasons, 0.0, rnd(&Reasons, 3), Algo::Ppo, 0.5, 3, cap);
    assert!(exhausted(&st) && spent == cap, "ppo-rnd: {st:?} after {spent}");
}

#[test]
fn a_search_resumed_by_a_second_solve_call_spends_the_same_samples() {
    let mut r = Rrt::new(Reasons, 0.0, RrtConfig::default(), 1).unwrap();
    r.solve(&MaxSamples(37), &mut ()).unwrap();
    assert_eq!(r.progress().samples, 37);
    r.solve(&MaxSamples(100), &mut ()).unwrap();
    assert_eq!(r.progress().samples, 100);
    let p = r.progress();
    assert_eq!(p.feasible + p.infeasible.total(), 100, "every sample is feasible or infeasible for a reason");
    assert_eq!(r.tree().len() as u64, 1 + p.feasible, "every feasible child joins the tree");
}

#[test]
fn same_seed_same_result_bit_for_bit() {
    for seed in [2, 9] {
        let a = rrt(Segment, 0.0, seed, RRT_BUDGET);
        let b = rrt(Segment, 0.0, seed, RRT_BUDGET);
        let (Status::Solved(pa), Status::Solved(pb)) = (&a.0, &b.0) else { panic!("rrt seed {seed} unsolved") };
        assert_eq!((steps(pa), a.1), (steps(pb), b.1), "rrt seed {seed}");
        for (algo, alpha) in [(Algo::Ppo, 1.0), (Algo::A2c, 1.0), (Algo::Ppo, 0.5)] {
            let run = || drl(Segment, 0.0, rnd(&Segment, seed), algo, alpha, seed, PPO_RND_BUDGET);
            let (a, b) = (run(), run());
            let (Status::Solved(pa), Status::Solved(pb)) = (&a.0, &b.0) else { panic!("{algo:?} α {alpha} seed {seed} unsolved") };
            assert_eq!((steps(pa), a.1), (steps(pb), b.1), "{algo:?} α {alpha} seed {seed}");
        }
    }
    let (Status::Solved(a), Status::Solved(b)) = (rrt(Segment, 0.0, 2, RRT_BUDGET).0, rrt(Segment, 0.0, 9, RRT_BUDGET).0) else { panic!() };
    assert_ne!(steps(&a), steps(&b), "another seed, another search");
}

#[test]
fn a_reset_after_every_step_keeps_the_agent_at_the_start() {
    // The line's goal is at least six steps away; an agent sent back to 0 after every step
    // never gets there, and every episode is one step long.
    let mut config = DrlConfig::vanilla();
    config.reset_probability = 1.0;
    let mut a = DrlAgent::new(Segment, NoCuriosity, ppo(&Segment, Algo::Ppo, 0), 0.0, config, 0).unwrap();
    let st = a.solve(&MaxSamples(2_000), &mut ()).unwrap();
    assert!(matches!(st, Status::Exhausted(StopReason::Samples)), "{st:?}");
    assert_eq!(a.resets(), 2_000);
    let mut vanilla = DrlAgent::new(Segment, NoCuriosity, ppo(&Segment, Algo::Ppo, 0), 0.0, DrlConfig::vanilla(), 0).unwrap();
    vanilla.solve(&MaxSamples(2_000), &mut ()).unwrap();
    assert!(vanilla.resets() < 5, "p = 1e-4 resets about once in 10,000 steps: {}", vanilla.resets());
}

#[test]
fn bad_configurations_are_typed_errors() {
    let mut config = DrlConfig::with_novelty(1.5);
    let err = |c: DrlConfig| DrlAgent::new(Segment, NoCuriosity, ppo(&Segment, Algo::Ppo, 0), 0.0, c, 0).err();
    assert!(matches!(err(config), Some(curio::Error::InvalidConfig(_))));
    config = DrlConfig::vanilla();
    config.extrinsic = curio::RewardKind::Novelty;
    assert!(matches!(err(config), Some(curio::Error::InvalidConfig(_))));
    config = DrlConfig::vanilla();
    config.batch_size = 0;
    assert!(matches!(err(config), Some(curio::Error::InvalidConfig(_))));
    assert!(matches!(Rrt::new(Segment, f32::NAN, RrtConfig::default(), 0).err(), Some(curio::Error::InvalidStart(_))));
}

#[test]
fn a_start_that_is_a_goal_is_the_empty_plan_without_a_sample() {
    let Status::Solved(p) = rrt(Segment, 3.0, 0, 10).0 else { panic!() };
    assert!(p.steps.is_empty() && p.samples == 0);
    let Status::Solved(p) = drl(Segment, 3.0, NoCuriosity, Algo::Ppo, 1.0, 0, 10).0 else { panic!() };
    assert!(p.steps.is_empty() && p.samples == 0);
}
