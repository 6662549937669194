//! Checkpoint and resume: a search stopped at any batch boundary (or in the middle of a batch),
//! saved, restored into fresh parts and continued ends exactly as the uninterrupted search does
//! — plan, counters and the whole tree bit for bit — with learned curiosity and policy (Adam
//! moments, normaliser statistics, PPO rollouts), encoded or re-simulated states, and 1 or 2
//! threads; and no byte string makes the loader panic.

use curio::nn::{ActorCriticPolicy, Algo, PolicyConfig, RND_THRESHOLD, WorldConfig, WorldModel};
use curio::{
    CheckpointError, Error, Infeasible, MaxSamples, Outcome, Planner, PlannerConfig, SimSpec, Simulator, StateCodec, StateStorage, Status,
    StopFlag, TerminationExt, from_fn,
};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// A walk in the plane towards the corner (1.2, 1.2); large raw steps are infeasible. `REPLAY`
/// picks how a checkpoint stores its states.
#[derive(Clone)]
struct Walk<const REPLAY: bool>;

impl<const REPLAY: bool> Simulator for Walk<REPLAY> {
    type State = [f32; 2];
    type MacroAction = [f32; 2];
    fn spec(&self) -> SimSpec {
        SimSpec::new(2, 2)
    }
    fn observe(&self, s: &[f32; 2], obs: &mut [f32]) {
        obs.copy_from_slice(s);
    }
    fn decode(&self, _state: &Self::State, raw: &[f32]) -> Option<[f32; 2]> {
        Some([raw[0], raw[1]])
    }
    fn expand(&mut self, s: &[f32; 2], a: &[f32; 2], seed: u64) -> Outcome<[f32; 2]> {
        if a[0].abs() > 1.6 || a[1].abs() > 1.6 {
            return Outcome::Infeasible(Infeasible::Unreachable);
        }
        let jitter = (seed % 5) as f32 * 1e-3;
        Outcome::Child([s[0] + 0.15 * a[0] + jitter, s[1] + 0.15 * a[1]])
    }
    fn is_goal(&self, s: &[f32; 2]) -> bool {
        s[0] > 1.2 && s[1] > 1.2
    }
}

impl<const REPLAY: bool> StateCodec for Walk<REPLAY> {
    fn state_storage(&self) -> StateStorage {
        if REPLAY { StateStorage::Replayed } else { StateStorage::Encoded }
    }
    fn encode_state(&self, s: &[f32; 2], out: &mut Vec<u8>) -> Result<(), CheckpointError> {
        out.extend(s.iter().flat_map(|v| v.to_le_bytes()));
        Ok(())
    }
    fn decode_state(&self, b: &[u8]) -> Result<[f32; 2], CheckpointError> {
        if b.len() != 8 {
            return Err(CheckpointError::Corrupt("walk state".into()));
        }
        Ok([f32::from_le_bytes(b[..4].try_into().unwrap()), f32::from_le_bytes(b[4..].try_into().unwrap())])
    }
}

const SEED: u64 = 11;
const BATCH: usize = 32;

type P<S> = Planner<S, WorldModel, ActorCriticPolicy>;

fn parts() -> (WorldModel, ActorCriticPolicy) {
    let spec = Walk::<false>.spec();
    let mut world = WorldConfig::paper(RND_THRESHOLD);
    world.epochs = 2;
    let mut pc = PolicyConfig::paper(Algo::Ppo);
    // Updates every 3 batches, so checkpoints fall before, between and after PPO updates.
    pc.rollout = 96;
    (WorldModel::rnd(&spec, world, 3).unwrap(), ActorCriticPolicy::new(&spec, pc, 4).unwrap())
}

fn config(threads: usize) -> PlannerConfig {
    PlannerConfig::paper().with_batch_size(BATCH).with_threads(threads).with_node_capacity(4096)
}

fn planner_of<S: StateCodec<State = [f32; 2]>>(sim: S, threads: usize) -> P<S> {
    let (rnd, ppo) = parts();
    Planner::new(sim, rnd, ppo, [0.0, 0.0], config(threads), SEED).unwrap()
}

fn planner<const R: bool>(threads: usize) -> P<Walk<R>> {
    planner_of(Walk::<R>, threads)
}

/// A planner built from fresh parts (what they learned comes from the checkpoint), resumed.
fn resumed_of<S: StateCodec<State = [f32; 2]>>(sim: S, threads: usize, bytes: &[u8]) -> Result<P<S>, Error> {
    let (rnd, ppo) = parts();
    Planner::resume(sim, rnd, ppo, [0.0, 0.0], config(threads), SEED, bytes)
}

fn resumed<const R: bool>(threads: usize, bytes: &[u8]) -> Result<P<Walk<R>>, Error> {
    resumed_of(Walk::<R>, threads, bytes)
}

/// Everything a search's end is compared by: status and plan (bits), counters, the whole tree.
fn fingerprint<S: Simulator>(p: &P<S>, status: &Status<S>) -> String {
    let status = match status {
        Status::Solved(plan) => {
            let steps: Vec<_> = plan.steps.iter().map(|s| (s.raw_action.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), s.seed)).collect();
            format!("solved at {} by {steps:?}", plan.samples)
        }
        Status::Exhausted(r) => format!("exhausted {r:?}"),
        Status::Aborted => "aborted".into(),
    };
    let pr = p.progress();
    let novelty: Vec<u32> = p.tree().ids().map(|id| p.tree().novelty(id).unwrap().to_bits()).collect();
    format!(
        "{status}; samples {} feasible {} batches {} nodes {}; novelty {novelty:?}; tree {}",
        pr.samples,
        pr.feasible,
        pr.batches,
        p.tree().len(),
        p.export().to_json()
    )
}

const BUDGET: u64 = 2_000;

fn uninterrupted<const R: bool>() -> String {
    let mut p = planner::<R>(1);
    let st = p.solve(&MaxSamples(BUDGET), &mut ()).unwrap();
    fingerprint(&p, &st)
}

/// Stops at the first batch boundary at or past `at` samples, checkpoints, resumes on
/// `threads` threads and finishes the budget.
fn stop_and_resume<const R: bool>(at: u64, threads: usize) -> String {
    let mut p = planner::<R>(threads);
    let st = p.solve(&MaxSamples(BUDGET).or(from_fn(move |pr: &curio::Progress| pr.samples >= at)), &mut ()).unwrap();
    if let Status::Solved(_) = st {
        return fingerprint(&p, &st);
    }
    let bytes = p.checkpoint(b"meta").unwrap();
    drop(p);
    let mut q = resumed::<R>(threads, &bytes).unwrap();
    assert_eq!(q.progress().samples % BATCH as u64, 0, "stopped at a boundary");
    let st = q.solve(&MaxSamples(BUDGET), &mut ()).unwrap();
    fingerprint(&q, &st)
}

#[test]
fn a_search_resumed_at_any_boundary_ends_as_the_uninterrupted_one() {
    let want = uninterrupted::<false>();
    assert!(want.contains("samples"), "{want}");
    for (at, threads) in [(1, 1), (BATCH as u64 * 3, 1), (BATCH as u64 * 7 + 5, 2), (700, 1)] {
        assert_eq!(stop_and_resume::<false>(at, threads), want, "stopped at {at} samples, resumed on {threads} threads");
    }
}

#[test]
fn re_simulated_states_resume_as_exactly_as_encoded_ones() {
    let want = uninterrupted::<true>();
    for at in [BATCH as u64 * 2, 500] {
        assert_eq!(stop_and_resume::<true>(at, 2), want, "stopped at {at}");
    }
}

/// [`Walk`] that raises a stop flag at its `after`-th expansion: the stop lands inside a batch.
#[derive(Clone)]
struct Tripwire {
    after: u64,
    seen: Arc<AtomicU64>,
    flag: StopFlag,
}

impl Simulator for Tripwire {
    type State = [f32; 2];
    type MacroAction = [f32; 2];
    fn spec(&self) -> SimSpec {
        Walk::<false>.spec()
    }
    fn observe(&self, s: &[f32; 2], obs: &mut [f32]) {
        Walk::<false>.observe(s, obs)
    }
    fn decode(&self, state: &Self::State, raw: &[f32]) -> Option<[f32; 2]> {
        Walk::<false>.decode(state, raw)
    }
    fn expand(&mut self, s: &[f32; 2], a: &[f32; 2], seed: u64) -> Outcome<[f32; 2]> {
        if self.seen.fetch_add(1, Ordering::Relaxed) + 1 == self.after {
            self.flag.0.store(true, Ordering::Relaxed);
        }
        Walk::<false>.expand(s, a, seed)
    }
    fn is_goal(&self, s: &[f32; 2]) -> bool {
        Walk::<false>.is_goal(s)
    }
}

impl StateCodec for Tripwire {
    fn state_storage(&self) -> StateStorage {
        StateStorage::Encoded
    }
    fn encode_state(&self, s: &[f32; 2], out: &mut Vec<u8>) -> Result<(), CheckpointError> {
        Walk::<false>.encode_state(s, out)
    }
    fn decode_state(&self, b: &[u8]) -> Result<[f32; 2], CheckpointError> {
        Walk::<false>.decode_state(b)
    }
}

#[test]
fn a_stop_inside_a_batch_checkpoints_the_batch_start() {
    let want = uninterrupted::<false>();
    for (after, threads) in [(BATCH as u64 * 4 + 9, 1), (301, 2)] {
        let flag = StopFlag::new();
        let sim = Tripwire { after, seen: Arc::new(AtomicU64::new(0)), flag: flag.clone() };
        let mut p = planner_of(sim.clone(), threads);
        let st = p.solve(&MaxSamples(BUDGET).or(flag), &mut ()).unwrap();
        if let Status::Solved(_) = st {
            assert_eq!(fingerprint(&p, &st).replace("Tripwire", "Walk"), want);
            continue;
        }
        assert!(matches!(st, Status::Aborted), "{st:?}");
        let cut = !p.progress().samples.is_multiple_of(BATCH as u64);
        // On one thread the flag is seen at the next chunk; helpers may finish the batch first.
        assert!(cut || threads > 1, "the stop cut a batch ({} samples)", p.progress().samples);
        let bytes = p.checkpoint(&[]).unwrap();
        let never = Tripwire { after: 0, seen: Arc::new(AtomicU64::new(0)), flag: StopFlag::new() };
        let mut q = resumed_of(never, threads, &bytes).unwrap();
        let start = (after - 1) / BATCH as u64 * BATCH as u64;
        assert_eq!(q.progress().samples, if cut { start } else { start + BATCH as u64 }, "resumed from the batch start");
        let st = q.solve(&MaxSamples(BUDGET), &mut ()).unwrap();
        assert_eq!(fingerprint(&q, &st), want, "stopped after {after} samples on {threads} threads");
    }
}

#[test]
fn a_checkpoint_of_another_search_or_damaged_bytes_is_a_typed_error() {
    let mut p = planner::<false>(1);
    p.solve(&MaxSamples(BATCH as u64 * 4), &mut ()).unwrap();
    let bytes = p.checkpoint(b"x").unwrap();
    assert_eq!(Planner::<Walk<false>, WorldModel, ActorCriticPolicy>::checkpoint_meta(&bytes).unwrap(), b"x");
    // Another seed.
    let (rnd, ppo) = parts();
    let e = Planner::resume(Walk::<false>, rnd, ppo, [0.0, 0.0], config(1), SEED + 1, &bytes).err().unwrap();
    assert!(matches!(e, Error::Checkpoint(CheckpointError::Mismatch(_))), "{e}");
    assert!(e.to_string().contains("seed"), "{e}");
    // Truncated, flipped, empty.
    for bad in [&bytes[..bytes.len() / 2], &bytes[..10], &[][..]] {
        assert!(matches!(resumed::<false>(1, bad), Err(Error::Checkpoint(_))));
    }
    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    assert!(matches!(resumed::<false>(1, &flipped), Err(Error::Checkpoint(CheckpointError::Checksum))));
}

mod props {
    use super::*;
    use proptest::prelude::*;

    fn sample() -> &'static [u8] {
        static BYTES: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
        BYTES.get_or_init(|| {
            let mut p = planner::<false>(1);
            p.solve(&MaxSamples(BATCH as u64 * 2), &mut ()).unwrap();
            p.checkpoint(b"m").unwrap()
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

        #[test]
        fn random_bytes_never_panic_the_loader(bytes in proptest::collection::vec(any::<u8>(), 0..256)) {
            prop_assert!(resumed::<false>(1, &bytes).is_err());
        }

        #[test]
        fn truncated_or_altered_checkpoints_are_errors(cut in 0usize..4096, at in any::<prop::sample::Index>(), v in any::<u8>()) {
            let good = sample();
            let cut = cut.min(good.len() - 1);
            prop_assert!(resumed::<false>(1, &good[..cut]).is_err());
            // An altered payload byte with the checksum recomputed: the parser itself must
            // refuse or accept it without panicking.
            let mut body = curio::checkpoint::open(good).unwrap().to_vec();
            let i = at.index(body.len());
            body[i] = v;
            let _ = resumed::<false>(1, &curio::checkpoint::seal(&body));
        }
    }
}
