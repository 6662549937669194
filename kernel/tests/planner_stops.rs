//! How a search stops: a stop flag inside a batch, composed and closure conditions, wall time
//! over several `solve` calls, and a full tree.

mod common;

use common::{Distance, Ledger, Line, Reasons, Tally, plan_of};
use curio::{
    MaxSamples, MaxWallTime, NoCuriosity, Outcome, Planner, PlannerConfig, RandomPolicy, SimSpec, Simulator, Status, StopFlag, StopReason,
    TerminationExt, from_fn,
};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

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
    fn decode(&self, _state: &Self::State, raw: &[f32]) -> Option<f32> {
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
