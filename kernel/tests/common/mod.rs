//! Toy simulators, curiosity modules, policies and observers shared by the planner tests.
#![allow(dead_code)] // each test binary uses its own subset

use curio::{
    BatchReport, Curiosity, Infeasible, NodeId, Observer, Outcome, PlanRng, RandomPolicy, SampleConfiguration, SampleOutcome, Samples,
    SimSpec, Simulator, Status,
};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// A walk on a line: the action moves the point by a decoded step; reaching x > 2.5 is the goal.
/// Steps with |a| > 0.9 are infeasible, to exercise that path.
#[derive(Clone)]
pub struct Line;

impl Simulator for Line {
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

impl SampleConfiguration for Reasons {
    fn sample_configuration(&self, _reference: &f32, rng: &mut PlanRng, obs: &mut [f32]) {
        obs[0] = curio::rng::uniform_f32(rng, -1.0, 1.0);
    }
}

/// Novelty = distance from the origin, so the search is pushed outwards (a stand-in for a
/// learned module that makes selection non-uniform).
pub struct Distance;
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

pub fn plan_of<S: Simulator<MacroAction = f32>>(st: &Status<S>) -> Vec<(Vec<f32>, u64, Vec<f32>)> {
    match st {
        Status::Solved(p) => p.steps.iter().map(|s| (s.raw_action.clone(), s.seed, s.obs.clone())).collect(),
        _ => Vec::new(),
    }
}

/// A line walk whose failures have three reasons: |a| in (0.8, 0.9] does not decode, a > 0.9 is
/// unreachable, a < -0.9 has no path.
#[derive(Clone)]
pub struct Reasons;

impl Simulator for Reasons {
    type State = f32;
    type MacroAction = f32;
    fn spec(&self) -> SimSpec {
        SimSpec::new(1, 1)
    }
    fn observe(&self, s: &f32, obs: &mut [f32]) {
        obs[0] = *s;
    }
    fn decode(&self, _state: &Self::State, raw: &[f32]) -> Option<f32> {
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
pub struct Tally {
    pub outcomes: Vec<(NodeId, SampleOutcome)>,
    pub batches: Vec<BatchReport>,
}

impl<S: Simulator> Observer<S> for Tally {
    fn sample_expanded(&mut self, parent: NodeId, outcome: SampleOutcome) {
        self.outcomes.push((parent, outcome));
    }
    fn batch_trained(&mut self, report: &BatchReport) {
        self.batches.push(*report);
    }
}

/// Counts what the planner tells a policy: rows acted on, rows fed back, the last rewards.
#[derive(Clone, Default)]
pub struct Ledger {
    pub acted: Arc<AtomicU64>,
    pub answered: Arc<AtomicU64>,
    pub last_rewards: Arc<std::sync::Mutex<Vec<f32>>>,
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

/// A point in a box pushed by the action; pushes off the box's edge are infeasible. No goal.
#[derive(Clone)]
pub struct Box4;

impl Simulator for Box4 {
    type State = [f32; 4];
    type MacroAction = [f32; 2];
    fn spec(&self) -> SimSpec {
        SimSpec::new(4, 2).with_predict_mask(vec![0, 1])
    }
    fn observe(&self, s: &[f32; 4], obs: &mut [f32]) {
        obs.copy_from_slice(s);
    }
    fn decode(&self, _state: &Self::State, raw: &[f32]) -> Option<[f32; 2]> {
        Some([raw[0], raw[1]])
    }
    fn expand(&mut self, s: &[f32; 4], a: &[f32; 2], seed: u64) -> Outcome<[f32; 4]> {
        let (x, y) = (s[0] + a[0] * 0.3, s[1] + a[1] * 0.3);
        if x.abs() > 3.0 || y.abs() > 3.0 {
            return Outcome::Infeasible(Infeasible::OutOfWorld);
        }
        Outcome::Child([x, y, a[0], (seed % 13) as f32 * 0.01])
    }
    fn is_goal(&self, _s: &[f32; 4]) -> bool {
        false
    }
}

impl SampleConfiguration for Box4 {
    fn sample_configuration(&self, _reference: &[f32; 4], rng: &mut PlanRng, obs: &mut [f32]) {
        for v in obs.iter_mut() {
            *v = curio::rng::uniform_f32(rng, -3.0, 3.0);
        }
    }
}

/// [`Line`] between walls at ±3 (a step past one stops at it): a policy that drifts away from
/// the goal cannot run off, and a random configuration is uniform over the walk.
#[derive(Clone)]
pub struct Segment;

impl Simulator for Segment {
    type State = f32;
    type MacroAction = f32;
    fn spec(&self) -> SimSpec {
        Line.spec()
    }
    fn observe(&self, s: &f32, obs: &mut [f32]) {
        Line.observe(s, obs)
    }
    fn decode(&self, state: &Self::State, raw: &[f32]) -> Option<f32> {
        Line.decode(state, raw)
    }
    fn expand(&mut self, s: &f32, a: &f32, seed: u64) -> Outcome<f32> {
        match Line.expand(s, a, seed) {
            Outcome::Child(x) => Outcome::Child(x.clamp(-3.0, 3.0)),
            infeasible => infeasible,
        }
    }
    fn is_goal(&self, s: &f32) -> bool {
        Line.is_goal(s)
    }
}

impl SampleConfiguration for Segment {
    fn sample_configuration(&self, _reference: &f32, rng: &mut PlanRng, obs: &mut [f32]) {
        obs[0] = curio::rng::uniform_f32(rng, -3.0, 3.0);
    }
}
