//! What the planner reports about a search: infeasibility per reason and per sample, expansion
//! counts per node, the policy's act-then-feedback protocol, a start that is already a goal,
//! and node ids from another tree.

mod common;

use common::{Ledger, Line, Reasons, Tally};
use curio::{
    Error, Infeasible, InfeasibleCounts, MaxSamples, NoCuriosity, NodeId, Planner, PlannerConfig, RandomPolicy, SampleOutcome, Status,
};
use std::sync::atomic::Ordering;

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

#[test]
fn every_expansion_is_counted_on_the_node_it_left() {
    for threads in [1, 2] {
        let config = PlannerConfig::paper().with_batch_size(32).with_threads(threads);
        let mut p = Planner::new(Reasons, NoCuriosity, RandomPolicy, 0.0, config, 4).unwrap();
        let mut tally = Tally::default();
        p.solve(&MaxSamples(32 * 20), &mut tally).unwrap();
        let t = p.tree();
        let mut want = vec![(0u32, 0u32); t.len()];
        for &(parent, outcome) in &tally.outcomes {
            want[parent.index()].0 += 1;
            want[parent.index()].1 += matches!(outcome, SampleOutcome::Feasible) as u32;
        }
        let got: Vec<(u32, u32)> = t.ids().map(|id| t.expansions(id).map(|e| (e.tried, e.feasible)).unwrap()).collect();
        assert_eq!(got, want);
        let (tried, feasible) = got.iter().fold((0u64, 0u64), |(a, b), &(t, f)| (a + t as u64, b + f as u64));
        assert_eq!((tried, feasible), (p.progress().samples, p.progress().feasible));
        // The export carries the counts, and a tree rebuilt from it selects as the original does.
        let data = p.export();
        let rebuilt = data.to_tree().unwrap();
        for id in t.ids() {
            assert_eq!(rebuilt.expansions(id), t.expansions(id));
            assert!((rebuilt.probability(id) - t.probability(id)).abs() < 1e-12);
        }
    }
}
