//! HER (DDPG + hindsight replay) on a bounded line walk with an explicit goal: it learns (it
//! beats the same agent with learning switched off within a measured budget), spends exactly
//! the sample cap without a goal, repeats itself bit for bit from a seed, and trains on
//! relabelled rewards that are the goal test of the goal each transition ends up with. A run
//! checkpointed at any sample count and resumed ends as the uninterrupted one, bit for bit, and
//! damaged or foreign checkpoints are typed errors.

mod common;

use common::{Reasons, Segment};
use curio::{
    GoalConditioned, Her, HerConfig, MaxSamples, Outcome, Plan, SimSpec, Simulator, Status, StepRecord, StopReason, replay_records,
};

/// The line walk of `common::Line` between walls at ±3, its goal x > 2.5 as a point of the goal
/// space "x at least g".
impl GoalConditioned for Segment {
    fn goal_dim(&self) -> usize {
        1
    }
    fn achieved_goal(&self, s: &f32, out: &mut [f32]) {
        out[0] = *s;
    }
    fn desired_goal(&self, out: &mut [f32]) {
        out[0] = 2.5f32.next_up();
    }
    fn goal_met(&self, achieved: &[f32], desired: &[f32]) -> bool {
        achieved[0] >= desired[0]
    }
}

/// `common::Reasons` (never a goal, every infeasibility reason) with the goal "x at least 10".
#[derive(Clone)]
struct NoGoal;

impl Simulator for NoGoal {
    type State = f32;
    type MacroAction = f32;
    fn spec(&self) -> SimSpec {
        Reasons.spec()
    }
    fn observe(&self, s: &f32, obs: &mut [f32]) {
        Reasons.observe(s, obs)
    }
    fn decode(&self, state: &Self::State, raw: &[f32]) -> Option<f32> {
        Reasons.decode(state, raw)
    }
    fn expand(&mut self, s: &f32, a: &f32, seed: u64) -> Outcome<f32> {
        Reasons.expand(s, a, seed)
    }
    fn is_goal(&self, s: &f32) -> bool {
        Reasons.is_goal(s)
    }
}

impl GoalConditioned for NoGoal {
    fn goal_dim(&self) -> usize {
        1
    }
    fn achieved_goal(&self, s: &f32, out: &mut [f32]) {
        out[0] = *s;
    }
    fn desired_goal(&self, out: &mut [f32]) {
        out[0] = f32::INFINITY;
    }
    fn goal_met(&self, achieved: &[f32], desired: &[f32]) -> bool {
        achieved[0] >= desired[0]
    }
}

/// A small HER for fast tests: 2 × 64 units, batch 64, 8-step episodes (the goal is at least 6
/// feasible steps away, so an episode that wanders does not reach it by luck), 8 updates each.
fn small() -> HerConfig {
    let mut c = HerConfig::paper();
    c.hidden = vec![64, 64];
    c.batch_size = 64;
    c.episode_len = 8;
    c.updates_per_episode = 8;
    c.buffer_episodes = 500;
    c
}

fn run<S: GoalConditioned>(sim: S, root: S::State, config: HerConfig, seed: u64, cap: u64) -> (Status<S>, u64) {
    let mut h = Her::new(sim, root, config, seed).unwrap();
    let st = h.solve(&MaxSamples(cap), &mut ()).unwrap();
    (st, h.progress().samples)
}

fn steps<S: Simulator>(p: &Plan<S>) -> Vec<(Vec<f32>, u64, Vec<u32>)> {
    p.steps.iter().map(|s| (s.raw_action.clone(), s.seed, s.obs.iter().map(|v| v.to_bits()).collect())).collect()
}

/// Seeds the budget was measured over.
const SEEDS: std::ops::Range<u64> = 0..4;

// Samples to the goal, seeds 0..4, dev profile, when the test was written (deterministic runs,
// so counts, not estimates; `--nocapture` prints them): learning 1,880, 2,136, 2,288, 1,400;
// frozen (no updates) none within 4,000. A frozen run that misses the budget counts as the
// budget, which only flatters it.
const HER_BUDGET: u64 = 4_000;

#[test]
fn her_solves_the_line_walk_and_learning_is_what_solves_it() {
    let mut learned = Vec::new();
    let mut frozen = Vec::new();
    for seed in SEEDS {
        let (st, spent) = run(Segment, 0.0, small(), seed, HER_BUDGET);
        let Status::Solved(plan) = st else { panic!("her seed {seed}: not solved within {HER_BUDGET} samples: {st:?}") };
        assert_eq!(plan.samples, spent, "seed {seed}");
        let last = plan.steps.last().expect("the start is not a goal");
        assert!(last.obs[0] > 2.5, "seed {seed}: the plan ends at the goal");
        assert!(plan.steps.len() <= small().episode_len, "seed {seed}: a plan is one episode");
        let records: Vec<StepRecord> = plan.steps.iter().map(StepRecord::of).collect();
        let replayed = replay_records(&mut Segment, 0.0, &records, |_, _| ()).expect("the plan replays");
        assert!(replayed.goal_reached, "seed {seed}");
        learned.push(spent);
        let mut c = small();
        c.updates_per_episode = 0;
        let (st, spent) = run(Segment, 0.0, c, seed, HER_BUDGET);
        frozen.push(if matches!(st, Status::Solved(_)) { spent } else { HER_BUDGET });
    }
    eprintln!("samples to the goal: learned {learned:?}, frozen {frozen:?}");
    let (l, f): (u64, u64) = (learned.iter().sum(), frozen.iter().sum());
    assert!(2 * l < f, "learning should at least halve the samples: learned {learned:?} vs frozen {frozen:?}");
}

#[test]
fn her_spends_exactly_the_sample_cap_without_a_goal() {
    // 1,001 is neither a multiple of the termination check interval nor of an episode.
    let (st, spent) = run(NoGoal, 0.0, small(), 3, 1_001);
    assert!(matches!(st, Status::Exhausted(StopReason::Samples)) && spent == 1_001, "{st:?} after {spent}");
    // A second solve call goes on to the new cap exactly.
    let mut h = Her::new(NoGoal, 0.0, small(), 1).unwrap();
    h.solve(&MaxSamples(37), &mut ()).unwrap();
    assert_eq!(h.progress().samples, 37);
    h.solve(&MaxSamples(100), &mut ()).unwrap();
    let p = h.progress();
    assert_eq!(p.samples, 100);
    assert_eq!(p.feasible + p.infeasible.total(), 100, "every sample is feasible or infeasible for a reason");
    assert_eq!(h.episodes(), 100 / small().episode_len as u64);
}

#[test]
fn same_seed_same_result_bit_for_bit() {
    let run_plan = |seed| {
        let (st, spent) = run(Segment, 0.0, small(), seed, HER_BUDGET);
        let Status::Solved(p) = st else { panic!("seed {seed} unsolved") };
        (steps(&p), spent)
    };
    for seed in [2, 9] {
        assert_eq!(run_plan(seed), run_plan(seed), "seed {seed}");
    }
    assert_ne!(run_plan(2), run_plan(9), "another seed, another search");
    // The networks too, not only the plan.
    let nets = |seed| {
        let mut h = Her::new(NoGoal, 0.0, small(), seed).unwrap();
        h.solve(&MaxSamples(200), &mut ()).unwrap();
        (h.nets().actor.params().iter().map(|v| v.to_bits()).collect::<Vec<_>>(), h.losses().0.to_bits())
    };
    assert_eq!(nets(4), nets(4));
}

#[test]
fn relabelled_rewards_are_the_goal_test_of_the_relabelled_goal() {
    let mut h = Her::new(Segment, -2.0, small(), 5).unwrap();
    assert!(h.relabelled_batch().is_empty(), "nothing to sample before the first episode");
    let st = h.solve(&MaxSamples(80), &mut ()).unwrap();
    assert!(matches!(st, Status::Exhausted(StopReason::Samples)), "ten short episodes from −2 do not reach 2.5: {st:?}");
    let (mut relabelled, mut total, mut met) = (0, 0, 0);
    for _ in 0..20 {
        let rows: Vec<_> = h
            .relabelled_batch()
            .into_iter()
            .map(|r| (r.episode, r.step, r.future, r.goal.to_vec(), r.next_achieved.to_vec(), r.reward, r.done))
            .collect();
        for (episode, step, future, goal, next_achieved, reward, done) in rows {
            total += 1;
            let is_met = Segment.goal_met(&next_achieved, &goal);
            assert_eq!(reward, if is_met { 0.0 } else { -1.0 }, "the reward is the goal test of the goal the row ends up with");
            assert_eq!(done, is_met);
            assert_eq!(Some(&next_achieved[..]), h.stored_achieved_goal(episode, step + 1), "the next state's achieved goal");
            match future {
                Some(f) => {
                    relabelled += 1;
                    assert!(f > step && f <= small().episode_len, "a future step of the same episode");
                    assert_eq!(Some(&goal[..]), h.stored_achieved_goal(episode, f));
                    met += is_met as usize;
                }
                None => assert_eq!(goal, vec![2.5f32.next_up()], "the task's goal"),
            }
        }
    }
    let share = relabelled as f64 / total as f64;
    assert!((share - 0.8).abs() < 0.03, "k = 4 relabels 4 in 5: {share}");
    // The goals the walk reached are met often (the HER signal) but not always (it does not
    // only move forward), while the task's goal is never met here.
    assert!(met > relabelled / 10 && met < relabelled, "{met} of {relabelled} relabelled rows met");
}

#[test]
fn bad_configurations_are_typed_errors() {
    let err = |c: HerConfig| Her::new(Segment, 0.0, c, 0).err();
    let mut c = small();
    c.gamma = 1.0;
    assert!(matches!(err(c), Some(curio::Error::InvalidConfig(_))));
    let mut c = small();
    c.episode_len = 0;
    assert!(matches!(err(c), Some(curio::Error::InvalidConfig(_))));
    let mut c = small();
    c.random_eps = 2.0;
    assert!(matches!(err(c), Some(curio::Error::InvalidConfig(_))));
    let mut c = small();
    c.hidden = vec![0];
    assert!(matches!(err(c), Some(curio::Error::InvalidConfig(_))));
    assert!(matches!(Her::new(Segment, f32::NAN, small(), 0).err(), Some(curio::Error::InvalidStart(_))));
}

#[test]
fn a_start_that_is_a_goal_is_the_empty_plan_without_a_sample() {
    let Status::Solved(p) = run(Segment, 3.0, small(), 0, 10).0 else { panic!() };
    assert!(p.steps.is_empty() && p.samples == 0);
}

/// RRT on the same world, for a checkpoint of another search (its states are replayed).
impl curio::StateCodec for Segment {
    fn state_storage(&self) -> curio::StateStorage {
        curio::StateStorage::Replayed
    }
}

/// Everything a run's end is compared by: status and plan (bits), counters, losses, episodes,
/// the actor's parameters.
fn fingerprint<S: GoalConditioned>(h: &Her<S>, status: &Status<S>) -> String {
    let status = match status {
        Status::Solved(plan) => format!("solved at {} by {:?}", plan.samples, steps(plan)),
        other => format!("{other:?}"),
    };
    let p = h.progress();
    let (c, a) = h.losses();
    let actor: Vec<u32> = h.nets().actor.params().iter().map(|v| v.to_bits()).collect();
    format!(
        "{status}; samples {} feasible {} infeasible {:?} batches {}; episodes {}; losses {} {}; actor {actor:?}",
        p.samples,
        p.feasible,
        p.infeasible.to_array(),
        p.batches,
        h.episodes(),
        c.to_bits(),
        a.to_bits()
    )
}

/// A checkpoint's payload with its wall time zeroed: the one field two runs of the same search
/// do not share.
fn without_elapsed(bytes: &[u8]) -> Vec<u8> {
    let mut body = curio::checkpoint::open(bytes).unwrap().to_vec();
    let prefix = |at: usize| u64::from_le_bytes(body[at..at + 8].try_into().unwrap()) as usize;
    // Caller metadata, identity, then samples, feasible, 7 infeasible counts (with their
    // length), batches: the elapsed nanoseconds come next.
    let mut at = 8 + prefix(0);
    at += 8 + prefix(at);
    at += 8 + 8 + 8 + 7 * 8 + 8;
    body[at..at + 8].fill(0);
    body
}

/// Budget of the resume tests: 25 episodes of 8 steps, 200 gradient steps.
const RESUME_BUDGET: u64 = 200;

fn her_of<S: GoalConditioned<State = f32>>(sim: S, config: &HerConfig, seed: u64) -> Her<S> {
    Her::new(sim, 0.0f32, config.clone(), seed).unwrap()
}

/// Runs to `budget` in one go: the fingerprint and the final checkpoint.
fn uninterrupted<S: GoalConditioned<State = f32>>(sim: S, config: &HerConfig, seed: u64, budget: u64) -> (String, Vec<u8>) {
    let mut h = her_of(sim, config, seed);
    let st = h.solve(&MaxSamples(budget), &mut ()).unwrap();
    (fingerprint(&h, &st), without_elapsed(&h.checkpoint(b"end").unwrap()))
}

/// Runs to each of `stops` in turn, checkpointing and resuming into a fresh agent at each, then
/// to `budget`.
fn stopped_at<S: GoalConditioned<State = f32> + Clone>(
    sim: S,
    config: &HerConfig,
    seed: u64,
    stops: &[u64],
    budget: u64,
) -> (String, Vec<u8>) {
    let mut h = her_of(sim.clone(), config, seed);
    for &stop in stops {
        let st = h.solve(&MaxSamples(stop), &mut ()).unwrap();
        assert!(matches!(st, Status::Exhausted(StopReason::Samples)), "stopped at {stop}: {st:?}");
        assert_eq!(h.progress().samples, stop);
        let bytes = h.checkpoint(b"meta").unwrap();
        assert_eq!(curio::checkpoint::caller_meta(&bytes).unwrap(), b"meta");
        drop(h);
        h = Her::resume(sim.clone(), 0.0, config.clone(), seed, &bytes).unwrap();
        assert_eq!(h.progress().samples, stop, "resumed at {stop}");
        // A checkpoint of the resumed agent is the one it was resumed from.
        assert_eq!(without_elapsed(&h.checkpoint(b"meta").unwrap()), without_elapsed(&bytes), "resumed at {stop}");
    }
    let st = h.solve(&MaxSamples(budget), &mut ()).unwrap();
    (fingerprint(&h, &st), without_elapsed(&h.checkpoint(b"end").unwrap()))
}

#[test]
fn her_resumed_at_any_sample_count_ends_as_the_uninterrupted_run() {
    let want = uninterrupted(NoGoal, &small(), 3, RESUME_BUDGET);
    assert!(want.0.contains("Exhausted") && want.0.contains("episodes 25"), "{}", want.0);
    // The first sample, inside the first episode, right at an episode's end (its training
    // done), after gradient steps mid-episode, and several stops in one run.
    let e = small().episode_len as u64;
    for stops in [&[1][..], &[5], &[e], &[3 * e + 3], &[e * 10], &[2, e, 4 * e + 1, 101, 150]] {
        assert_eq!(stopped_at(NoGoal, &small(), 3, stops, RESUME_BUDGET), want, "stopped at {stops:?}");
    }
}

#[test]
fn her_resumed_after_its_replay_ring_wrapped_ends_as_the_uninterrupted_run() {
    // Three episodes held: the ring is full after 24 samples and overwrites its oldest after.
    let mut c = small();
    c.buffer_episodes = 3;
    let want = uninterrupted(NoGoal, &c, 5, RESUME_BUDGET);
    let e = c.episode_len as u64;
    for stops in [&[2 * e + 1][..], &[3 * e], &[4 * e + 3], &[e, 5 * e + 7, 130]] {
        assert_eq!(stopped_at(NoGoal, &c, 5, stops, RESUME_BUDGET), want, "stopped at {stops:?}");
    }
}

#[test]
fn her_resumed_before_its_goal_finds_the_uninterrupted_plan() {
    let want = uninterrupted(Segment, &small(), 2, HER_BUDGET);
    assert!(want.0.starts_with("solved"), "{}", want.0);
    let solved_at: u64 = want.0.split_whitespace().nth(2).unwrap().parse().unwrap();
    for stops in [&[solved_at / 2][..], &[17, solved_at - 1]] {
        assert_eq!(stopped_at(Segment, &small(), 2, stops, HER_BUDGET), want, "stopped at {stops:?}");
    }
    // A checkpoint taken at the goal (the goal's sample counted, its step not) resumes too.
    let mut h = her_of(Segment, &small(), 2);
    assert!(matches!(h.solve(&MaxSamples(HER_BUDGET), &mut ()).unwrap(), Status::Solved(_)));
    let bytes = h.checkpoint(b"").unwrap();
    let q = Her::resume(Segment, 0.0, small(), 2, &bytes).unwrap();
    assert_eq!(without_elapsed(&q.checkpoint(b"").unwrap()), without_elapsed(&bytes));
}

/// A checkpoint of NoGoal's walk mid-episode, after some training.
fn sample_checkpoint() -> &'static [u8] {
    static BYTES: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BYTES.get_or_init(|| {
        let mut h = her_of(NoGoal, &small(), 3);
        h.solve(&MaxSamples(3 * small().episode_len as u64 + 5), &mut ()).unwrap();
        h.checkpoint(b"m").unwrap()
    })
}

fn resumed(bytes: &[u8]) -> Result<Her<NoGoal>, curio::Error> {
    Her::resume(NoGoal, 0.0, small(), 3, bytes)
}

fn is_checkpoint_error(r: Result<Her<NoGoal>, curio::Error>) -> Option<curio::CheckpointError> {
    match r {
        Err(curio::Error::Checkpoint(e)) => Some(e),
        Err(e) => panic!("not a checkpoint error: {e}"),
        Ok(_) => None,
    }
}

#[test]
fn a_damaged_or_foreign_her_checkpoint_is_a_typed_error() {
    use curio::CheckpointError as E;
    let bytes = sample_checkpoint();
    eprintln!("her checkpoint of the test task: {} bytes", bytes.len());
    assert!(resumed(bytes).is_ok());
    for cut in (0..bytes.len()).step_by(97) {
        assert!(is_checkpoint_error(resumed(&bytes[..cut])).is_some(), "cut at {cut}");
    }
    let mut flipped = bytes.to_vec();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    assert_eq!(is_checkpoint_error(resumed(&flipped)), Some(E::Checksum));
    // Another seed, another configuration, another search.
    let e = is_checkpoint_error(Her::resume(NoGoal, 0.0, small(), 4, bytes)).unwrap();
    assert!(matches!(&e, E::Mismatch(m) if m.contains("seed")), "{e}");
    let mut c = small();
    c.batch_size = 32;
    let e = is_checkpoint_error(Her::resume(NoGoal, 0.0, c, 3, bytes)).unwrap();
    assert!(matches!(&e, E::Mismatch(m) if m.contains("config")), "{e}");
    let mut rrt = curio::Rrt::new(Segment, 0.0, curio::RrtConfig::default(), 3).unwrap();
    rrt.solve(&MaxSamples(50), &mut ()).unwrap();
    let e = is_checkpoint_error(resumed(&rrt.checkpoint(b"m").unwrap())).unwrap();
    assert!(matches!(&e, E::Mismatch(m) if m.contains("search")), "{e}");
    // The same search in another world: the episode's replay does not reproduce it.
    let e = Her::resume(Segment, 0.0, small(), 3, bytes).err().unwrap();
    assert!(matches!(e, curio::Error::Checkpoint(E::Diverged { .. })), "{e}");
}

#[test]
fn her_checkpoint_lengths_that_do_not_fit_are_corrupt_not_a_panic() {
    use curio::CheckpointError as E;
    let body = curio::checkpoint::open(sample_checkpoint()).unwrap().to_vec();
    // The last u64 prefix before the plan's observations is the plan's seed count: raising it
    // past the steps, or changing any length prefix, must be refused.
    let mut refused = 0;
    for at in (0..body.len().saturating_sub(8)).step_by(4) {
        let mut b = body.clone();
        let v = u64::from_le_bytes(b[at..at + 8].try_into().unwrap());
        if v == 0 || v > 1 << 20 {
            continue;
        }
        b[at..at + 8].copy_from_slice(&(v + 1).to_le_bytes());
        if let Some(e) = is_checkpoint_error(resumed(&curio::checkpoint::seal(&b))) {
            assert!(matches!(e, E::Corrupt(_) | E::Mismatch(_) | E::Diverged { .. }), "at {at}: {e}");
            refused += 1;
        }
    }
    assert!(refused > 10, "{refused} altered prefixes refused");
}

mod props {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

        #[test]
        fn random_bytes_never_panic_the_her_loader(bytes in proptest::collection::vec(any::<u8>(), 0..256)) {
            prop_assert!(resumed(&bytes).is_err());
        }

        #[test]
        fn altered_her_checkpoints_are_refused_or_resumed_without_a_panic(at in any::<prop::sample::Index>(), v in any::<u8>()) {
            // The checksum recomputed: the parser itself must refuse or accept the byte.
            let mut body = curio::checkpoint::open(sample_checkpoint()).unwrap().to_vec();
            let i = at.index(body.len());
            body[i] = v;
            let _ = resumed(&curio::checkpoint::seal(&body));
        }
    }
}
