//! The planner loop on toy simulators: solving, determinism, thread-count independence,
//! resumability, exact sample budgets, infeasible samples, bad configurations, replay
//! divergence and when selection is recomputed.

mod common;

use common::{Distance, Line, plan_of};
use curio::{
    Curiosity, Error, Infeasible, MaxNodes, MaxSamples, NoCuriosity, Outcome, PlanRng, Planner, PlannerConfig, RandomPolicy, RecordedStep,
    ReplayError, Samples, SimSpec, Simulator, Status, StopFlag, StopReason, TerminationExt, replay,
};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

#[test]
fn solves_the_line_and_replays_the_plan() {
    let mut p = Planner::new(Line, NoCuriosity, RandomPolicy, 0.0, PlannerConfig::paper().with_batch_size(16), 3).unwrap();
    let st = p.solve(&MaxSamples(100_000), &mut ()).unwrap();
    let Status::Solved(plan) = st else { panic!("not solved: {st:?}") };
    assert!(plan.steps.len() >= 6, "needs at least 6 steps of 0.45");
    assert!(Line.is_goal(&plan.steps.last().unwrap().state));
    assert!(plan.samples <= p.progress().samples);
    // Every step but the last is a tree node whose parent is the previous step.
    for w in plan.steps.windows(2) {
        if let (Some(a), Some(b)) = (w[0].node, w[1].node) {
            assert_eq!(p.tree().parent(b), Some(a));
        }
    }
    assert!(plan.steps.last().unwrap().node.is_none());
    // The plan replays from the root through `curio::replay`, and each kind of bad record is a
    // typed error naming its step.
    let raws: Vec<Vec<f32>> = plan.steps.iter().map(|s| s.raw_action.clone()).collect();
    type Record = Vec<(Vec<f32>, u64, Option<Vec<f32>>)>;
    let record = |raws: &[Vec<f32>], obs: bool| -> Record {
        raws.iter().zip(&plan.steps).map(|(r, s)| (r.clone(), s.seed, obs.then(|| s.obs.clone()))).collect()
    };
    let run = |rec: &Record| {
        let steps =
            rec.iter().map(|(raw, seed, obs)| RecordedStep { raw_action: raw, seed: *seed, obs: obs.as_deref(), macro_action: None });
        replay(&mut Line, 0.0, steps, |_, _| ())
    };
    let ok = run(&record(&raws, true)).unwrap();
    assert!(ok.goal_reached);
    assert_eq!(ok.steps.iter().map(|s| s.obs.clone()).collect::<Vec<_>>(), plan.steps.iter().map(|s| s.obs.clone()).collect::<Vec<_>>());
    assert!(!run(&record(&raws[..2], true)).unwrap().goal_reached, "a prefix is not a goal");
    let mut bad = raws.clone();
    bad[1] = vec![0.1, 0.2];
    assert_eq!(run(&record(&bad, false)).err(), Some(ReplayError::Dimension { step: 1, expected: 1, got: 2 }));
    bad[1] = vec![f32::NAN];
    assert_eq!(run(&record(&bad, false)).err(), Some(ReplayError::NonFinite { step: 1 }));
    bad[1] = vec![0.95];
    assert_eq!(run(&record(&bad, false)).err(), Some(ReplayError::Infeasible { step: 1, reason: Infeasible::Unreachable }));
    let mut rec = record(&raws, true);
    rec[2].1 += 1;
    assert_eq!(run(&rec).err(), Some(ReplayError::Diverged { step: 2 }), "another seed reaches another state");
}

#[test]
fn same_seed_same_plan_any_thread_count() {
    let run = |threads: usize, seed: u64| {
        let mut p = Planner::new(Line, Distance, RandomPolicy, 0.0, PlannerConfig::paper().with_batch_size(32).with_threads(threads), seed)
            .unwrap();
        let st = p.solve(&MaxSamples(200_000), &mut ()).unwrap();
        (plan_of(&st), p.progress().samples, p.export())
    };
    let a = run(1, 11);
    assert!(!a.0.is_empty());
    assert_eq!(a, run(1, 11));
    assert_eq!(a, run(2, 11));
    assert_eq!(a, run(3, 11));
    assert_ne!(a.0, run(1, 12).0);
}

#[test]
fn sample_budget_is_exact_and_solve_resumes() {
    // An unreachable goal: the search can only run out.
    #[derive(Clone)]
    struct Never;
    impl Simulator for Never {
        type State = f32;
        type MacroAction = f32;
        fn spec(&self) -> SimSpec {
            SimSpec::new(1, 1)
        }
        fn observe(&self, s: &f32, o: &mut [f32]) {
            o[0] = *s;
        }
        fn decode(&self, _state: &Self::State, raw: &[f32]) -> Option<f32> {
            Some(raw[0])
        }
        fn expand(&mut self, s: &f32, a: &f32, _seed: u64) -> Outcome<f32> {
            Outcome::Child(s + a)
        }
        fn is_goal(&self, _s: &f32) -> bool {
            false
        }
    }
    let mut p = Planner::new(Never, NoCuriosity, RandomPolicy, 0.0, PlannerConfig::reference(), 1).unwrap();
    let st = p.solve(&MaxSamples(1000), &mut ()).unwrap();
    assert!(matches!(st, Status::Exhausted(StopReason::Samples)));
    assert_eq!(p.progress().samples, 1000);
    let nodes = p.tree().len();
    assert!(nodes > 1);
    let st = p.solve(&MaxSamples(1500), &mut ()).unwrap();
    assert!(matches!(st, Status::Exhausted(StopReason::Samples)));
    assert_eq!(p.progress().samples, 1500);
    assert!(p.tree().len() > nodes);
    let st = p.solve(&MaxSamples(u64::MAX).or(MaxNodes(nodes + 20)), &mut ()).unwrap();
    assert!(matches!(st, Status::Exhausted(StopReason::Nodes)));
    let flag = StopFlag::new();
    flag.raise();
    assert!(matches!(p.solve(&MaxSamples(u64::MAX).or(flag), &mut ()).unwrap(), Status::Aborted));
}

#[test]
fn infeasible_samples_count_and_score_zero_in_the_paper_profile() {
    struct Record(Arc<AtomicU64>);
    impl curio::Policy for Record {
        fn name(&self) -> &str {
            "record"
        }
        fn act(&mut self, _o: &[f32], a: &mut [f32], _r: &mut PlanRng) {
            a.fill(0.95); // always infeasible for Line
        }
        fn feedback(&mut self, f: curio::Feedback<'_>, _r: &mut PlanRng) {
            assert!(f.rewards.iter().all(|&r| r == 0.0));
            assert!(f.feasible.iter().all(|&x| !x));
            self.0.fetch_add(f.rewards.len() as u64, Ordering::Relaxed);
        }
    }
    let seen = Arc::new(AtomicU64::new(0));
    let mut p = Planner::new(Line, Distance, Record(seen.clone()), 0.0, PlannerConfig::paper(), 5).unwrap();
    let st = p.solve(&MaxSamples(500), &mut ()).unwrap();
    assert!(matches!(st, Status::Exhausted(_)));
    assert_eq!(p.progress().samples, 500);
    assert_eq!(p.progress().feasible, 0);
    assert_eq!(seen.load(Ordering::Relaxed), 500);
    assert_eq!(p.tree().len(), 1, "infeasible children never join the tree");
}

#[test]
fn bad_configurations_are_errors() {
    let mk = |c: PlannerConfig| Planner::new(Line, NoCuriosity, RandomPolicy, 0.0, c, 0).err();
    assert!(matches!(mk(PlannerConfig::paper().with_batch_size(0)), Some(Error::InvalidConfig(_))));
    assert!(matches!(mk(PlannerConfig::paper().with_threads(0)), Some(Error::InvalidConfig(_))));
    let mut c = PlannerConfig::paper();
    c.selection.temperature = 0.0;
    assert!(matches!(mk(c), Some(Error::InvalidConfig(_))));
    let mut c = PlannerConfig::paper();
    c.insertion = curio::planner::Insertion::TopFraction(1.5);
    assert!(matches!(mk(c), Some(Error::InvalidConfig(_))));
    assert!(matches!(
        Planner::new(Line, NoCuriosity, RandomPolicy, f32::NAN, PlannerConfig::paper(), 0).err(),
        Some(Error::InvalidStart(_))
    ));
}

#[test]
fn regression_nondeterministic_simulator_is_reported_not_returned() {
    /// Expansion depends on how often it ran before: the replay of a plan cannot match.
    #[derive(Clone)]
    struct Drifting(u64);
    impl Simulator for Drifting {
        type State = f32;
        type MacroAction = f32;
        fn spec(&self) -> SimSpec {
            SimSpec::new(1, 1)
        }
        fn observe(&self, s: &f32, o: &mut [f32]) {
            o[0] = *s;
        }
        fn decode(&self, _state: &Self::State, raw: &[f32]) -> Option<f32> {
            Some(raw[0])
        }
        fn expand(&mut self, s: &f32, a: &f32, _seed: u64) -> Outcome<f32> {
            self.0 += 1;
            Outcome::Child(s + a.abs() + self.0 as f32 * 1e-4)
        }
        fn is_goal(&self, s: &f32) -> bool {
            *s > 1.5
        }
    }
    let mut p = Planner::new(Drifting(0), NoCuriosity, RandomPolicy, 0.0, PlannerConfig::paper(), 2).unwrap();
    assert!(matches!(p.solve(&MaxSamples(100_000), &mut ()), Err(Error::ReplayDiverged { .. })));
}

#[test]
fn regression_selection_is_recomputed_when_the_gate_passes_with_nothing_inserted() {
    // A node whose every expansion fails inserts nothing. Selection was recomputed only on
    // insertion, so once such a node held the selection it kept it forever, however much the
    // curiosity module learned meanwhile (three-stack runs stuck for 16,000 samples).
    struct Drift(u32);
    impl Curiosity for Drift {
        fn name(&self) -> &str {
            "drift"
        }
        fn score(&mut self, s: Samples<'_>, out: &mut [f32], _rng: &mut PlanRng) {
            for (i, o) in out.iter_mut().enumerate() {
                *o = self.0 as f32 * 10.0 + s.child(i)[0].abs();
            }
        }
        fn train(&mut self, _s: Samples<'_>, _rng: &mut PlanRng) -> f32 {
            self.0 += 1;
            0.0
        }
    }
    /// Feasible actions for the first batch, then only infeasible ones.
    struct FailAfterFirstBatch(u32);
    impl curio::Policy for FailAfterFirstBatch {
        fn name(&self) -> &str {
            "fail"
        }
        fn act(&mut self, _o: &[f32], a: &mut [f32], r: &mut PlanRng) {
            self.0 += a.len() as u32;
            for v in a.iter_mut() {
                *v = if self.0 <= 128 { curio::rng::uniform_f32(r, -0.5, 0.5) } else { 0.95 };
            }
        }
        fn feedback(&mut self, _f: curio::Feedback<'_>, _r: &mut PlanRng) {}
    }
    let config = PlannerConfig::paper();
    let mut p = Planner::new(Line, Drift(0), FailAfterFirstBatch(0), 0.0, config, 3).unwrap();
    p.solve(&MaxSamples(128 * 5), &mut ()).unwrap();
    assert_eq!(p.progress().batches, 5);
    assert!(p.tree().len() > 1, "the first batch inserts");
    // Batches 2..5 inserted nothing, yet the tree carries the module's latest scores.
    for i in 0..p.tree().len() {
        let id = curio::NodeId(i as u32);
        let want = 5.0 * 10.0 + p.tree().obs(id).unwrap()[0].abs();
        assert_eq!(p.tree().novelty(id), Some(want), "node {i} keeps a stale novelty");
    }
}

/// A walk outwards from 0 that dies past x = 1: every expansion of a state beyond it fails.
#[derive(Clone)]
struct Cliff;

impl Simulator for Cliff {
    type State = f32;
    type MacroAction = f32;
    fn spec(&self) -> SimSpec {
        SimSpec::new(1, 1)
    }
    fn observe(&self, s: &f32, obs: &mut [f32]) {
        obs[0] = *s;
    }
    fn decode(&self, _state: &Self::State, raw: &[f32]) -> Option<f32> {
        Some(raw[0])
    }
    fn expand(&mut self, s: &f32, a: &f32, _seed: u64) -> Outcome<f32> {
        if *s > 1.0 { Outcome::Infeasible(Infeasible::Unreachable) } else { Outcome::Child(s + 0.2 * a.abs()) }
    }
    fn is_goal(&self, _s: &f32) -> bool {
        false
    }
}

#[test]
fn nodes_whose_expansions_fail_fade_from_a_selection_by_feasibility() {
    // Distance makes the dead states past the cliff the most novel, and it never learns them:
    // only the expansion counts can move the selection off a dead node. Without them a dead
    // node keeps its weight however often it fails, and fewer samples reach living nodes.
    let run = |by_feasibility: bool| {
        let mut config = PlannerConfig::paper().with_batch_size(64);
        config.selection.by_feasibility = by_feasibility;
        let mut p = Planner::new(Cliff, Distance, RandomPolicy, 0.0, config, 9).unwrap();
        p.solve(&MaxSamples(64 * 60), &mut ()).unwrap();
        let t = p.tree();
        let dead = t.ids().filter(|&id| t.obs(id).unwrap()[0] > 1.0);
        let most_tried = dead.map(|id| t.expansions(id).unwrap().tried).max().expect("the cliff was reached");
        let pr = p.progress();
        (most_tried, (pr.samples - pr.feasible) as f64 / pr.samples as f64)
    };
    let (plain, weighted) = (run(false), run(true));
    assert!(weighted.0 * 2 < plain.0, "a dead node drawn {} times by feasibility against {} without", weighted.0, plain.0);
    assert!(weighted.1 < plain.1, "infeasible share {} by feasibility against {} without", weighted.1, plain.1);
}

/// A line walk with a settle phase: a step lands 0.25 short of where it was placed, and the
/// state remembers where that was.
#[derive(Clone)]
struct Settling;

impl Simulator for Settling {
    type State = (f32, f32); // (settled, placed)
    type MacroAction = f32;
    fn spec(&self) -> SimSpec {
        SimSpec::new(1, 1)
    }
    fn observe(&self, s: &(f32, f32), obs: &mut [f32]) {
        obs[0] = s.0;
    }
    fn observe_before_settle(&self, s: &(f32, f32), obs: &mut [f32]) -> bool {
        obs[0] = s.1;
        true
    }
    fn decode(&self, _state: &Self::State, raw: &[f32]) -> Option<f32> {
        Some(raw[0])
    }
    fn expand(&mut self, s: &(f32, f32), a: &f32, _seed: u64) -> Outcome<(f32, f32)> {
        if a.abs() > 0.9 {
            return Outcome::Infeasible(Infeasible::Unreachable);
        }
        let placed = s.0 + a;
        Outcome::Child((placed - 0.25, placed))
    }
    fn is_goal(&self, s: &(f32, f32)) -> bool {
        s.0 > 50.0
    }
}

/// Checks every row it is handed: the before row is the placed position (child + 0.25) for a
/// feasible sample and the parent for an infeasible one, in training, scoring and rescoring.
struct CheckBefore {
    rows: Arc<AtomicU64>,
    settles: bool,
}

impl CheckBefore {
    fn check(&self, s: &Samples<'_>) {
        for i in 0..s.len() {
            let want = if !s.feasible[i] {
                s.parent(i)[0]
            } else if self.settles {
                s.child(i)[0] + 0.25
            } else {
                s.parent(i)[0]
            };
            assert!((s.before(i)[0] - want).abs() < 1e-5, "row {i}: before {} want {want}", s.before(i)[0]);
        }
        self.rows.fetch_add(s.len() as u64, Ordering::Relaxed);
    }
}

impl Curiosity for CheckBefore {
    fn name(&self) -> &str {
        "check-before"
    }
    fn score(&mut self, s: Samples<'_>, out: &mut [f32], _rng: &mut PlanRng) {
        self.check(&s);
        for (i, o) in out.iter_mut().enumerate() {
            *o = s.child(i)[0].abs();
        }
    }
    fn rescore(&mut self, s: Samples<'_>, out: &mut [f32], rng: &mut PlanRng) {
        // The root's before row is its own observation; every other node's is where it was placed.
        for i in 0..s.len() {
            let (child, before) = (s.child(i)[0], s.before(i)[0]);
            let root = child == 0.0 && before == 0.0;
            let settles = (before - child - 0.25).abs() < 1e-5;
            assert!(!self.settles || root || settles, "node row {i}: before {before}, obs {child}");
            assert!(self.settles || before == s.parent(i)[0], "node row {i}: before {before} is not the parent's");
        }
        self.rows.fetch_add(s.len() as u64, Ordering::Relaxed);
        let _ = rng;
        for (i, o) in out.iter_mut().enumerate() {
            *o = s.child(i)[0].abs();
        }
    }
    fn train(&mut self, s: Samples<'_>, _rng: &mut PlanRng) -> f32 {
        self.check(&s);
        0.0
    }
}

/// Alternates feasible steps and infeasible ones.
struct Zigzag;
impl curio::Policy for Zigzag {
    fn name(&self) -> &str {
        "zigzag"
    }
    fn act(&mut self, _o: &[f32], a: &mut [f32], r: &mut PlanRng) {
        a[0] = if curio::rng::unit_f32(r) < 0.3 { 0.95 } else { curio::rng::uniform_f32(r, -0.5, 0.8) };
    }
}

#[test]
fn curiosity_sees_each_child_before_it_settled_or_the_parent_where_nothing_settles() {
    let rows = Arc::new(AtomicU64::new(0));
    let config = PlannerConfig::paper();
    let check = CheckBefore { rows: rows.clone(), settles: true };
    let mut p = Planner::new(Settling, check, Zigzag, (0.0, 0.0), config.clone(), 3).unwrap();
    p.solve(&MaxSamples(2_000), &mut ()).unwrap();
    assert!(p.tree().len() > 1, "nothing was inserted, so rescoring was not checked");
    let settling_rows = rows.swap(0, Ordering::Relaxed);
    assert!(settling_rows > 2_000, "{settling_rows} rows checked");

    // The same walk without the hook: the parent stands in (what FD then learns from).
    let check = CheckBefore { rows: rows.clone(), settles: false };
    let mut p = Planner::new(Line, check, Zigzag, 0.0, config, 3).unwrap();
    p.solve(&MaxSamples(2_000), &mut ()).unwrap();
    assert!(p.tree().len() > 1);
    assert!(rows.load(Ordering::Relaxed) > 2_000);
}
