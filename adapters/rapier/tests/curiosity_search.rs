//! The mechanisms that make curiosity search efficient on a physical task, pinned on three- and
//! five-stack (paper profile, teleporting, RND): the adaptive gate opens early on its threshold,
//! the inserted children are the most novel of their buffer, a stack is novel to a module that
//! has only seen scattered blocks, and how the input clip hides a tower taller than any seen;
//! forward dynamics learns from the state before settling and so opens its gate too.
//! Samples-to-goal itself is a distribution over seeds and is measured with `curio sweep`
//! (docs/search-efficiency.md), not asserted here.

use curio::nn::{DynamicsInput, FD_THRESHOLD, RND_THRESHOLD, WorldConfig, WorldModel};
use curio::{
    BatchReport, Curiosity, MaxSamples, NodeId, Observer, Outcome, Planner, PlannerConfig, RandomPolicy, Samples, Simulator, Tree,
};
use curio_rapier::RapierSim;
use curio_sims::MacroAction;
use curio_sims::{Pose, Profile, TaskOptions};
use glam::Vec3;
use std::sync::{Arc, Mutex};

fn three_stack() -> RapierSim {
    curio_rapier::build("three-stack", &TaskOptions::profile(Profile::Paper)).unwrap()
}

/// The real RND module, recording the novelty it gave the last candidate buffer.
struct Recording {
    rnd: WorldModel,
    last: Arc<Mutex<Vec<f32>>>,
}

impl Curiosity for Recording {
    fn name(&self) -> &str {
        "rnd"
    }
    fn reserve(&mut self, spec: &curio::SimSpec, max_batch: usize) {
        self.rnd.reserve(spec, max_batch)
    }
    fn score(&mut self, s: Samples<'_>, out: &mut [f32], rng: &mut curio::PlanRng) {
        self.rnd.score(s, out, rng);
        *self.last.lock().unwrap() = out.to_vec();
    }
    fn rescore(&mut self, s: Samples<'_>, out: &mut [f32], rng: &mut curio::PlanRng) {
        self.rnd.rescore(s, out, rng)
    }
    fn train(&mut self, s: Samples<'_>, rng: &mut curio::PlanRng) -> f32 {
        self.rnd.train(s, rng)
    }
    fn loss_threshold(&self) -> f32 {
        self.rnd.loss_threshold()
    }
}

/// Per batch: the report, the novelty of the nodes added and of the whole buffer they came from.
#[derive(Default)]
struct Watch {
    last: Arc<Mutex<Vec<f32>>>,
    added: Vec<f32>,
    batches: Vec<(BatchReport, Vec<f32>, Vec<f32>)>,
}

impl<S: Simulator> Observer<S> for Watch {
    fn node_added(&mut self, tree: &Tree<S::State>, id: NodeId) {
        self.added.push(tree.novelty(id).unwrap_or(f32::NAN));
    }
    fn batch_trained(&mut self, r: &BatchReport) {
        let buffer = self.last.lock().unwrap().clone();
        self.batches.push((*r, std::mem::take(&mut self.added), buffer));
    }
}

fn run(seed: u64, batches: u64) -> Watch {
    let mut sim = three_stack();
    let root = sim.start_state(seed).unwrap();
    let last = Arc::new(Mutex::new(Vec::new()));
    let rnd = Recording { rnd: WorldModel::rnd(&sim.spec(), WorldConfig::paper(RND_THRESHOLD), seed).unwrap(), last: last.clone() };
    let mut planner = Planner::new(sim, rnd, RandomPolicy::new(), root, PlannerConfig::paper(), seed).unwrap();
    let mut watch = Watch { last, ..Watch::default() };
    planner.solve(&MaxSamples(128 * batches), &mut watch).unwrap();
    watch
}

#[test]
fn the_gate_opens_on_its_threshold_within_the_first_batches() {
    // Seeds 100..139 (`curio plan three-stack --no-arm --policy random --seed S`, the `batch`
    // of the first inserted node in tree.json, which counts from 1): the first insertion comes
    // at batch 2 (33 seeds) or 3 (7 seeds). Under the appendix's lr 5e-5 it waited for the
    // 4,096-sample buffer to force the gate, at batch 31.
    for seed in [3, 11, 29] {
        let w = run(seed, 6);
        let Some((b, _, _)) = w.batches.iter().find(|(b, _, _)| b.inserted > 0) else {
            panic!("seed {seed}: nothing inserted in {} batches", w.batches.len())
        };
        assert!(b.mean_novelty <= RND_THRESHOLD, "seed {seed}: batch {} inserted above the threshold", b.batch);
        assert!(b.batch < 5, "seed {seed}: first insertion at batch {}", b.batch);
    }
}

#[test]
fn inserted_children_are_the_most_novel_of_their_buffer() {
    // The paper keeps the top 10% of the candidate buffer, most novel first.
    let w = run(5, 6);
    let mut checked = 0;
    for (b, added, buffer) in w.batches.iter().filter(|(b, _, _)| b.inserted > 0) {
        let mut sorted = buffer.clone();
        sorted.sort_by(|x, y| y.total_cmp(x));
        let k = ((buffer.len() as f64) * 0.1).round() as usize;
        assert_eq!(added.len(), k, "batch {}: {} of {} buffered inserted", b.batch, added.len(), buffer.len());
        assert_eq!(added, &sorted[..k], "batch {}: not the top of the buffer", b.batch);
        checked += 1;
    }
    assert!(checked > 0, "no insertion to check");
}

#[test]
fn a_stack_is_novel_after_training_on_scattered_blocks() {
    let mut sim = three_stack();
    let spec = sim.spec();
    let d = spec.obs_dim;
    // 1,024 scattered start states (different seeds), then fresh ones the module has not seen.
    let scattered = |sim: &mut RapierSim, seeds: std::ops::Range<u64>| -> Vec<f32> {
        seeds.flat_map(|s| sim.start_state(s).unwrap().obs().to_vec()).collect()
    };
    let seen = scattered(&mut sim, 0..1024);
    let fresh = scattered(&mut sim, 5000..5064);
    let stack = sim
        .state_from_poses(&[
            Pose::from_translation(Vec3::new(0.55, 0.0, 0.05)),
            Pose::from_translation(Vec3::new(0.55, 0.0, 0.15)),
            Pose::from_translation(Vec3::new(-0.5, 0.2, 0.05)),
        ])
        .unwrap()
        .obs()
        .to_vec();
    let mut rnd = WorldModel::rnd(&spec, WorldConfig::paper(RND_THRESHOLD), 1).unwrap();
    rnd.reserve(&spec, 1024);
    let actions = vec![0.0; 1024 * spec.action_dim];
    let feasible = vec![true; 1024];
    let a = spec.action_dim;
    fn samples<'a>(obs: &'a [f32], actions: &'a [f32], feasible: &'a [bool], d: usize, a: usize, n: usize) -> Samples<'a> {
        Samples {
            obs_dim: d,
            action_dim: a,
            parent_obs: &obs[..n * d],
            actions: &actions[..n * a],
            child_obs: &obs[..n * d],
            before_obs: &obs[..n * d],
            feasible: &feasible[..n],
        }
    }
    let mut rng = curio::rng::stream(2, 0);
    for _ in 0..3 {
        rnd.train(samples(&seen, &actions, &feasible, d, a, 1024), &mut rng);
    }
    let mut fresh_nov = vec![0.0; 64];
    rnd.score(samples(&fresh, &actions, &feasible, d, a, 64), &mut fresh_nov, &mut rng);
    let mut stack_nov = [0.0];
    rnd.score(samples(&stack, &actions, &feasible, d, a, 1), &mut stack_nov, &mut rng);
    fresh_nov.sort_by(f32::total_cmp);
    let p95 = fresh_nov[60];
    assert!(stack_nov[0] > 2.0 * p95, "stack novelty {} vs scattered 95th percentile {p95}", stack_nov[0]);
}

#[test]
fn the_state_before_settling_holds_the_placed_pose() {
    // Both settle rules: the reference one compares consecutive observations while it steps.
    for profile in [Profile::Paper, Profile::Reference] {
        let mut sim = curio_rapier::build("three-stack", &TaskOptions::profile(profile)).unwrap();
        let root = sim.start_state(4).unwrap();
        let (mut obs, mut before) = (vec![0.0; sim.spec().obs_dim], vec![0.0; sim.spec().obs_dim]);
        assert!(sim.observe_before_settle(&root, &mut before));
        sim.observe(&root, &mut obs);
        assert_eq!(before, obs, "{profile:?}: a start state was made by no macro-action");
        // Dropped from 0.4 m onto the open table: placed in the air, settled on the floor.
        let target = [0.0, -0.55, 0.4];
        let Outcome::Child(child) = sim.expand(&root, &MacroAction::PickPlace { object: 1, position: target, yaw: 0.0 }, 7) else {
            panic!("{profile:?}: the drop is feasible")
        };
        assert!(sim.observe_before_settle(&child, &mut before));
        sim.observe(&child, &mut obs);
        let row = obs.len() / 3;
        for (axis, &t) in target.iter().enumerate() {
            assert!((before[row + axis] - t).abs() < 1e-5, "{profile:?}: placed {target:?}, before settling {:?}", &before[row..row + 3]);
        }
        assert!(obs[row + 2] < 0.1, "{profile:?}: settled at z = {}", obs[row + 2]);
        for (i, (b, o)) in before.iter().zip(&obs).enumerate().filter(|(i, _)| !(row..row + 3).contains(i)) {
            assert!((b - o).abs() < 1e-3, "{profile:?}: unmoved component {i}: {b} before settling, {o} after");
        }
    }
}

/// Planner batch reports of FD with `input` on three-stack (paper profile, teleporting, uniform
/// actions), `batches` batches long.
fn fd_batches(seed: u64, input: DynamicsInput, batches: u64) -> Vec<BatchReport> {
    let mut sim = three_stack();
    let root = sim.start_state(seed).unwrap();
    let config = WorldConfig { dynamics_input: input, ..WorldConfig::paper(FD_THRESHOLD) };
    let fd = WorldModel::fd(&sim.spec(), config, seed).unwrap();
    let mut planner = Planner::new(sim, fd, RandomPolicy::new(), root, PlannerConfig::paper(), seed).unwrap();
    let mut watch = Watch::default();
    planner.solve(&MaxSamples(128 * batches), &mut watch).unwrap();
    watch.batches.into_iter().map(|(b, _, _)| b).collect()
}

#[test]
fn fd_opens_its_gate_from_the_prestate_and_never_from_the_parent() {
    // From the prestate (the released code's input, the reference profile's) only the physics
    // of a placement is left to predict: the first insertion came at batch 3 on each of these
    // seeds. From the parent (the paper's wording, the paper profile's) FD must also learn the
    // action decoding, and its buffer error stays at 0.03-0.04 against the 1e-3 gate; only a
    // full 4,096-sample buffer (32 batches) inserts. `curio plan three-stack --no-arm
    // --curiosity fd --policy random --seed S [--profile reference]` logs it in batches.jsonl.
    for seed in [3, 11, 29] {
        let before = fd_batches(seed, DynamicsInput::BeforeSettle, 8);
        let Some(b) = before.iter().find(|b| b.inserted > 0) else { panic!("seed {seed}: nothing inserted in 8 batches") };
        assert!(b.mean_novelty <= FD_THRESHOLD, "seed {seed}: batch {} inserted above the threshold", b.batch);
        assert!(b.batch < 6, "seed {seed}: first insertion at batch {}", b.batch);
        let parent = fd_batches(seed, DynamicsInput::Parent, 8);
        assert!(parent.iter().all(|b| b.inserted == 0 && b.mean_novelty > 10.0 * FD_THRESHOLD), "seed {seed}: {parent:?}");
    }
}

/// Five-stack observation rows (x, y, z per cube; the paper profile leaves cubes' orientations
/// out): the start state of `seed` with the cubes `seed % 5, seed % 5 + 1, …` (mod 5) moved into
/// a tower of `height` at the first one's place.
fn five_stack_rows(sim: &mut RapierSim, seeds: std::ops::Range<u64>, height: impl Fn(u64) -> usize) -> Vec<f32> {
    let mut rows = Vec::new();
    for s in seeds {
        let mut obs = sim.start_state(s).unwrap().obs().to_vec();
        assert_eq!(obs.len(), 15, "five cubes, positions only");
        let base = (s % 5) as usize;
        let (x, y) = (obs[3 * base], obs[3 * base + 1]);
        for level in 0..height(s) {
            let cube = (base + level) % 5;
            obs[3 * cube..3 * cube + 3].copy_from_slice(&[x, y, 0.05 + 0.1 * level as f32]);
        }
        rows.extend(obs);
    }
    rows
}

/// Novelty of `scored` rows after three passes of `config`'s RND over `seen`.
fn rnd_novelty(config: WorldConfig, seen: &[f32], scored: &[f32]) -> Vec<f32> {
    let spec = five_stack().spec();
    let (d, a) = (spec.obs_dim, spec.action_dim);
    let (n, m) = (seen.len() / d, scored.len() / d);
    let mut rnd = WorldModel::rnd(&spec, config, 1).unwrap();
    rnd.reserve(&spec, n.max(m));
    let actions = vec![0.0; n.max(m) * a];
    let feasible = vec![true; n.max(m)];
    fn samples<'s>(obs: &'s [f32], actions: &'s [f32], feasible: &'s [bool], d: usize, a: usize) -> Samples<'s> {
        let k = obs.len() / d;
        Samples {
            obs_dim: d,
            action_dim: a,
            parent_obs: obs,
            actions: &actions[..k * a],
            child_obs: obs,
            before_obs: obs,
            feasible: &feasible[..k],
        }
    }
    let mut rng = curio::rng::stream(2, 0);
    for _ in 0..3 {
        rnd.train(samples(seen, &actions, &feasible, d, a), &mut rng);
    }
    let mut out = vec![0.0; m];
    rnd.score(samples(scored, &actions, &feasible, d, a), &mut out, &mut rng);
    out
}

fn five_stack() -> RapierSim {
    curio_rapier::build("five-stack", &TaskOptions::profile(Profile::Paper)).unwrap()
}

#[test]
fn a_clipped_input_normaliser_sees_a_four_block_tower_as_a_three_block_one_and_an_unclipped_one_does_not() {
    // What the search has seen halfway up five-stack: mostly scattered cubes, one state in eight
    // a two-block tower, one in sixteen a three-block one. The paper profile's inputs are
    // standardised and clipped at 5σ, which puts the top cube of a four-block tower (z = 0.35,
    // ~6σ above the mean height) where a three-block tower's is, so RND scores the first
    // four-block tower like the three-block ones around it; without the clip it stands out.
    // The paper profile keeps the clip: over the eval seeds, taking it away sped up
    // launch-block and slowed push-away by about 2× each and left three- and five-stack level
    // (docs/search-efficiency.md, "Tower heights and the input clip").
    let mut sim = five_stack();
    let seen = five_stack_rows(&mut sim, 0..2048, |s| match s % 16 {
        0 => 3,
        1 | 2 => 2,
        _ => 0,
    });
    let three = five_stack_rows(&mut sim, 5000..5064, |_| 3);
    let four = five_stack_rows(&mut sim, 5000..5064, |_| 4);
    // Median four-block tower against the 95th percentile of the three-block ones.
    let contrast = |clip: f32| {
        let config = WorldConfig { inputs: curio::nn::Inputs::Standardized { clip }, ..WorldConfig::paper(RND_THRESHOLD) };
        let mut scored = three.clone();
        scored.extend_from_slice(&four);
        let novelty = rnd_novelty(config, &seen, &scored);
        let (mut t, mut f) = (novelty[..64].to_vec(), novelty[64..].to_vec());
        t.sort_by(f32::total_cmp);
        f.sort_by(f32::total_cmp);
        f[32] / t[60]
    };
    // Measured: 1.33× at 5σ (the paper profile's, and 1.34× at 7σ), 1.90× at 10σ, 1.94× unclipped.
    assert_eq!(WorldConfig::paper(RND_THRESHOLD).inputs, curio::nn::Inputs::Standardized { clip: 5.0 });
    let (clipped, unclipped) = (contrast(5.0), contrast(f32::INFINITY));
    assert!(clipped < 1.5, "clipped at 5σ, a four-block tower scored {clipped}× the three-block towers' 95th percentile");
    assert!(unclipped > 1.6, "unclipped, a four-block tower scored {unclipped}×, clipped {clipped}×");
}
