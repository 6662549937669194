//! The planner loop on toy simulators: solving, determinism, thread-count independence,
//! resumability, exact sample budgets, stops inside a batch, infeasibility reasons, the policy's
//! feedback protocol, bad configurations and replay divergence.

use curio::{
    BatchReport, Curiosity, Error, Infeasible, InfeasibleCounts, MaxNodes, MaxSamples, MaxWallTime, NoCuriosity, NodeId, Observer, Outcome,
    PlanRng, Planner, PlannerConfig, RandomPolicy, RecordedStep, ReplayError, SampleOutcome, Samples, SimSpec, Simulator, Status, StopFlag,
    StopReason, TerminationExt, from_fn, replay,
};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// A walk on a line: the action moves the point by a decoded step; reaching x > 2.5 is the goal.
/// Steps with |a| > 0.9 are infeasible, to exercise that path.
#[derive(Clone)]
struct Line;

impl Simulator for Line {
    type State = f32;
    type MacroAction = f32;
    fn spec(&self) -> SimSpec {
        SimSpec::new(1, 1)
    }
    fn observe(&self, s: &f32, obs: &mut [f32]) {
        obs[0] = *s;
    }
    fn decode(&self, raw: &[f32]) -> Option<f32> {
        Some(raw[0])
    }
    fn expand(&mut self, s: &f32, a: &f32, seed: u64) -> Outcome<f32> {
        if a.abs() > 0.9 {
            return Outcome::Infeasible(Infeasible::Unreachable);
        }
        // The seed perturbs the step a little, so plans depend on it.
        Outcome::Child(s + a * 0.5 + (seed % 7) as f32 * 1e-3)
    }
    fn is_goal(&self, s: &f32) -> bool {
        *s > 2.5
    }
}

/// Novelty = distance from the origin, so the search is pushed outwards (a stand-in for a
/// learned module that makes selection non-uniform).
struct Distance;
impl Curiosity for Distance {
    fn name(&self) -> &str {
        "distance"
    }
    fn score(&mut self, s: Samples<'_>, out: &mut [f32], _rng: &mut PlanRng) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = s.child(i)[0].abs();
        }
    }
    fn train(&mut self, _s: Samples<'_>, _rng: &mut PlanRng) -> f32 {
        0.0
    }
}

fn plan_of<S: Simulator<MacroAction = f32>>(st: &Status<S>) -> Vec<(Vec<f32>, u64, Vec<f32>)> {
    match st {
        Status::Solved(p) => p.steps.iter().map(|s| (s.raw_action.clone(), s.seed, s.obs.clone())).collect(),
        _ => Vec::new(),
    }
}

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
        let steps = rec.iter().map(|(raw, seed, obs)| RecordedStep { raw_action: raw, seed: *seed, obs: obs.as_deref() });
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
        fn decode(&self, raw: &[f32]) -> Option<f32> {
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
        fn decode(&self, raw: &[f32]) -> Option<f32> {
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

/// A line walk whose failures have three reasons: |a| in (0.8, 0.9] does not decode, a > 0.9 is
/// unreachable, a < -0.9 has no path.
#[derive(Clone)]
struct Reasons;

impl Simulator for Reasons {
    type State = f32;
    type MacroAction = f32;
    fn spec(&self) -> SimSpec {
        SimSpec::new(1, 1)
    }
    fn observe(&self, s: &f32, obs: &mut [f32]) {
        obs[0] = *s;
    }
    fn decode(&self, raw: &[f32]) -> Option<f32> {
        (!(raw[0].abs() > 0.8 && raw[0].abs() <= 0.9)).then_some(raw[0])
    }
    fn expand(&mut self, s: &f32, a: &f32, _seed: u64) -> Outcome<f32> {
        match *a {
            a if a > 0.9 => Outcome::Infeasible(Infeasible::Unreachable),
            a if a < -0.9 => Outcome::Infeasible(Infeasible::NoPath),
            a => Outcome::Child(s + a * 0.1),
        }
    }
    fn is_goal(&self, _s: &f32) -> bool {
        false
    }
}

/// Tallies what the observer hooks report.
#[derive(Default)]
struct Tally {
    outcomes: Vec<(NodeId, SampleOutcome)>,
    batches: Vec<BatchReport>,
}

impl<S: Simulator> Observer<S> for Tally {
    fn sample_expanded(&mut self, parent: NodeId, outcome: SampleOutcome) {
        self.outcomes.push((parent, outcome));
    }
    fn batch_trained(&mut self, report: &BatchReport) {
        self.batches.push(*report);
    }
}

#[test]
fn infeasible_samples_are_counted_per_reason_and_observed_per_sample() {
    let mut p = Planner::new(Reasons, NoCuriosity, RandomPolicy, 0.0, PlannerConfig::paper().with_batch_size(32), 4).unwrap();
    let mut tally = Tally::default();
    p.solve(&MaxSamples(32 * 20), &mut tally).unwrap();
    let pr = p.progress();
    let inf = pr.infeasible;
    assert_eq!(pr.samples, 640);
    assert_eq!(pr.feasible + inf.total(), pr.samples, "every sample is feasible or has a reason");
    for why in [Infeasible::BadAction, Infeasible::Unreachable, Infeasible::NoPath] {
        assert!(inf.get(why) > 0, "{why:?} never counted");
    }
    assert_eq!(inf.get(Infeasible::PhysicsBlowUp) + inf.get(Infeasible::NotTouching), 0);
    // The observer saw every counted sample once, from a node of the tree, with its reason.
    assert_eq!(tally.outcomes.len() as u64, pr.samples);
    let mut seen = InfeasibleCounts::default();
    for &(parent, outcome) in &tally.outcomes {
        assert!(parent.index() < p.tree().len());
        match outcome {
            SampleOutcome::Infeasible(why) => seen.add(why),
            SampleOutcome::Feasible => {}
            SampleOutcome::Goal => panic!("no goal in this world"),
        }
    }
    assert_eq!(seen, inf);
    // Per-batch counts add up to the search's.
    let mut summed = InfeasibleCounts::default();
    for b in &tally.batches {
        for (why, n) in b.infeasible.iter() {
            for _ in 0..n {
                summed.add(why);
            }
        }
    }
    assert_eq!(summed, inf);
    let json = serde_json::to_value(pr).unwrap();
    assert_eq!(json["infeasible"]["no_path"], serde_json::json!(inf.get(Infeasible::NoPath)));
}

/// Counts what the planner tells a policy: rows acted on, rows fed back, the last rewards.
#[derive(Clone, Default)]
struct Ledger {
    acted: Arc<AtomicU64>,
    answered: Arc<AtomicU64>,
    last_rewards: Arc<std::sync::Mutex<Vec<f32>>>,
}

impl curio::Policy for Ledger {
    fn name(&self) -> &str {
        "ledger"
    }
    fn act(&mut self, o: &[f32], a: &mut [f32], r: &mut PlanRng) {
        RandomPolicy.act(o, a, r);
        self.acted.fetch_add(a.len() as u64, Ordering::Relaxed);
    }
    fn feedback(&mut self, f: curio::Feedback<'_>, _r: &mut PlanRng) {
        assert_eq!(f.rewards.len(), f.feasible.len());
        self.answered.fetch_add(f.rewards.len() as u64, Ordering::Relaxed);
        *self.last_rewards.lock().unwrap() = f.rewards.to_vec();
    }
}

#[test]
fn regression_policy_gets_no_feedback_for_the_solving_batch() {
    // The batch that reached the goal returned before the policy heard of it: its `act` went
    // unanswered and the environment reward's goal bonus was never paid.
    for config in [PlannerConfig::paper().with_batch_size(16), PlannerConfig::reference().with_batch_size(16)] {
        let policy = Ledger::default();
        let mut p = Planner::new(Line, NoCuriosity, policy.clone(), 0.0, config.clone(), 3).unwrap();
        let st = p.solve(&MaxSamples(100_000), &mut ()).unwrap();
        assert!(st.is_solved(), "{:?}: {st:?}", config.profile);
        let acted = policy.acted.load(Ordering::Relaxed);
        assert!(acted > 16);
        assert_eq!(policy.answered.load(Ordering::Relaxed), acted, "every act is answered ({:?})", config.profile);
        if let curio::RewardKind::Environment { step, goal } = config.reward {
            let last = policy.last_rewards.lock().unwrap().clone();
            assert!(last.contains(&goal), "the goal row earns the goal reward: {last:?}");
            assert!(last.iter().all(|&r| r == goal || r == step));
        }
    }
}

#[test]
fn regression_start_already_a_goal_is_solved_not_invalid() {
    // `Error::InvalidStart` said a start in the goal set was an error; `solve` returned the empty
    // plan. The empty plan is the answer: the docs now say so and this pins it.
    let policy = Ledger::default();
    let mut p = Planner::new(Line, NoCuriosity, policy.clone(), 3.0, PlannerConfig::paper(), 1).unwrap();
    let Status::Solved(plan) = p.solve(&MaxSamples(1000), &mut ()).unwrap() else { panic!("not solved") };
    assert!(plan.steps.is_empty());
    assert_eq!((plan.samples, p.progress().samples), (0, 0));
    assert_eq!(plan.start_obs, vec![3.0]);
    assert_eq!(policy.acted.load(Ordering::Relaxed), 0);
}

/// A line walk that raises a stop flag during its `at`-th expansion (counted over every clone).
#[derive(Clone)]
struct RaiseAt {
    at: u64,
    count: Arc<AtomicU64>,
    flag: StopFlag,
}

impl Simulator for RaiseAt {
    type State = f32;
    type MacroAction = f32;
    fn spec(&self) -> SimSpec {
        SimSpec::new(1, 1)
    }
    fn observe(&self, s: &f32, obs: &mut [f32]) {
        obs[0] = *s;
    }
    fn decode(&self, raw: &[f32]) -> Option<f32> {
        Some(raw[0])
    }
    fn expand(&mut self, s: &f32, a: &f32, _seed: u64) -> Outcome<f32> {
        let k = self.count.fetch_add(1, Ordering::Relaxed) + 1;
        if k == self.at {
            self.flag.raise();
        } else if k > self.at {
            // Slow samples after the stop, so another worker does not finish the batch before the
            // planner's thread sees the flag (it may still; the test accepts both endings).
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        Outcome::Child(s + a * 0.01)
    }
    fn is_goal(&self, _s: &f32) -> bool {
        false
    }
}

#[test]
fn a_stop_flag_interrupts_a_batch_and_discards_it() {
    for threads in [1, 2] {
        let flag = StopFlag::new();
        let sim = RaiseAt { at: 10, count: Arc::default(), flag: flag.clone() };
        let policy = Ledger::default();
        let config = PlannerConfig::paper().with_batch_size(128).with_threads(threads);
        let mut p = Planner::new(sim, Distance, policy.clone(), 0.0, config, 6).unwrap();
        let mut tally = Tally::default();
        let st = p.solve(&MaxSamples(10_000).or(flag.clone()), &mut tally).unwrap();
        assert!(matches!(st, Status::Aborted), "{st:?}");
        let pr = p.progress();
        assert_eq!(tally.outcomes.len() as u64, pr.samples, "the counted samples are observed");
        assert_eq!(policy.acted.load(Ordering::Relaxed), 128);
        if threads == 1 {
            assert_eq!(pr.samples, 12, "one thread stops at the chunk boundary after the flag");
        }
        if pr.samples < 128 {
            // Interrupted: the prefix is counted, and nothing learns from it.
            assert_eq!(pr.batches, 0);
            assert!(tally.batches.is_empty(), "the batch was not trained on");
            assert_eq!(p.tree().len(), 1);
            assert_eq!(policy.answered.load(Ordering::Relaxed), 0, "the interrupted act gets no feedback");
        } else {
            // The other worker finished the batch before the flag was seen: it is a whole batch.
            assert_eq!(pr.batches, 1);
            assert_eq!(policy.answered.load(Ordering::Relaxed), 128);
        }
    }
}

#[test]
fn an_uninterrupted_run_is_unchanged_by_a_condition_that_never_fires() {
    let run = |threads: usize, with_condition: bool| {
        let config = PlannerConfig::paper().with_batch_size(32).with_threads(threads);
        let mut p = Planner::new(Line, Distance, RandomPolicy, 0.0, config, 11).unwrap();
        let st = if with_condition {
            p.solve(&MaxSamples(200_000).or(from_fn(|pr| pr.nodes > 1_000_000)).or(StopFlag::new()), &mut ()).unwrap()
        } else {
            p.solve(&MaxSamples(200_000), &mut ()).unwrap()
        };
        (plan_of(&st), p.progress().samples, p.export())
    };
    let a = run(1, false);
    assert!(!a.0.is_empty());
    assert_eq!(a, run(1, true));
    assert_eq!(a, run(2, true));
}

#[test]
fn a_closure_stops_the_search_with_its_own_reason() {
    let mut p = Planner::new(Reasons, NoCuriosity, RandomPolicy, 0.0, PlannerConfig::paper().with_batch_size(32), 4).unwrap();
    let st = p.solve(&MaxSamples(100_000).or(from_fn(|pr| pr.feasible >= 100)), &mut ()).unwrap();
    assert!(matches!(st, Status::Exhausted(StopReason::Condition)), "{st:?}");
    assert!(p.progress().feasible >= 100 && p.progress().feasible < 100 + 32);
}

#[test]
fn max_wall_time_counts_over_every_solve_call() {
    // The budget is the planning time summed over calls, like the sample budget: a second call
    // given exactly the time the first one spent has none left and runs no sample.
    let mut p = Planner::new(Reasons, NoCuriosity, RandomPolicy, 0.0, PlannerConfig::paper().with_batch_size(32), 4).unwrap();
    p.solve(&MaxSamples(320), &mut ()).unwrap();
    let spent = p.progress().elapsed;
    assert!(spent > std::time::Duration::ZERO);
    let st = p.solve(&MaxWallTime(spent), &mut ()).unwrap();
    assert!(matches!(st, Status::Exhausted(StopReason::WallTime)), "{st:?}");
    assert_eq!(p.progress().samples, 320);
    assert!(p.progress().elapsed >= spent);
}

#[test]
fn regression_a_full_tree_stops_the_search_instead_of_regrowing() {
    // The tree regrew past `node_capacity`, an allocation on the search path nothing reported.
    let config = PlannerConfig::paper().with_batch_size(32).with_node_capacity(20);
    let mut p = Planner::new(Reasons, NoCuriosity, RandomPolicy, 0.0, config, 4).unwrap();
    let st = p.solve(&MaxSamples(1_000_000), &mut ()).unwrap();
    assert!(matches!(st, Status::Exhausted(StopReason::TreeFull)), "{st:?}");
    assert_eq!((p.tree().len(), p.tree().capacity()), (20, 20));
    let samples = p.progress().samples;
    assert!(matches!(p.solve(&MaxSamples(1_000_000), &mut ()).unwrap(), Status::Exhausted(StopReason::TreeFull)));
    assert_eq!(p.progress().samples, samples, "a full tree runs no further sample");
}

#[test]
fn regression_a_foreign_node_id_is_none_not_a_panic() {
    // Tree accessors indexed their columns with whatever id they were given: an id from a bigger
    // tree (or a made-up one) panicked inside the library.
    let mut big = Planner::new(Line, NoCuriosity, RandomPolicy, 0.0, PlannerConfig::paper().with_batch_size(16), 3).unwrap();
    big.solve(&MaxSamples(2000), &mut ()).unwrap();
    let small = Planner::new(Line, NoCuriosity, RandomPolicy, 0.0, PlannerConfig::paper(), 3).unwrap();
    let foreign = big.tree().ids().last().unwrap();
    let t = small.tree();
    assert!(foreign.index() >= t.len() && !t.contains(foreign));
    assert_eq!(
        (t.parent(foreign), t.depth(foreign), t.novelty(foreign), t.seed(foreign), t.batch(foreign)),
        (None, None, None, None, None)
    );
    assert!(t.obs(foreign).is_none() && t.action(foreign).is_none() && t.state(foreign).is_none() && t.path(foreign).is_none());
    assert!(!t.is_live(foreign));
    assert_eq!(t.probability(foreign), 0.0);
    let made_up = NodeId(u32::MAX);
    assert!(matches!(t.path_into(made_up, &mut Vec::new()), Err(Error::NoSuchNode { id: u32::MAX, nodes: 1 })));
    let mut tree = t.clone();
    assert!(matches!(tree.set_novelty(made_up, 1.0), Err(Error::NoSuchNode { .. })));
    assert!(matches!(tree.prune(made_up), Err(Error::NoSuchNode { .. })));
    assert!(matches!(tree.push(made_up, 1.0, &[1.0], &[0.5], 0, 0.0, 1), Err(Error::NoSuchNode { .. })));
    assert_eq!(t.state(NodeId::ROOT), Some(&0.0));
    assert_eq!(t.root_state(), &0.0);
}
