//! Curiosity modules behave as curiosity should: training lowers the error on what was seen,
//! unseen states stay novel, infeasible samples are scored but train only the released
//! profile's module, and the same seed gives the same scores bit for bit.

use curio::nn::{FD_THRESHOLD, RND_THRESHOLD, WorldConfig, WorldModel};
use curio::rng::{stream, uniform_f32};
use curio::{Curiosity, Samples, SimSpec};

struct Data {
    parent: Vec<f32>,
    action: Vec<f32>,
    child: Vec<f32>,
    feasible: Vec<bool>,
}

/// States in a box around `centre`; the child is the parent moved by a tenth of the action.
fn data(spec: &SimSpec, n: usize, centre: f32, seed: u64) -> Data {
    let mut r = stream(seed, 0);
    let parent: Vec<f32> = (0..n * spec.obs_dim).map(|_| centre + uniform_f32(&mut r, -0.3, 0.3)).collect();
    let action: Vec<f32> = (0..n * spec.action_dim).map(|_| uniform_f32(&mut r, -1.0, 1.0)).collect();
    let mut child = parent.clone();
    for i in 0..n {
        for k in 0..spec.obs_dim {
            child[i * spec.obs_dim + k] += 0.1 * action[i * spec.action_dim + k % spec.action_dim];
        }
    }
    Data { parent, action, child, feasible: vec![true; n] }
}

impl Data {
    fn samples(&self, spec: &SimSpec) -> Samples<'_> {
        Samples {
            obs_dim: spec.obs_dim,
            action_dim: spec.action_dim,
            parent_obs: &self.parent,
            actions: &self.action,
            child_obs: &self.child,
            // A world without a settle phase: the planner hands FD the parent here.
            before_obs: &self.parent,
            feasible: &self.feasible,
        }
    }
}

fn mean(v: &[f32]) -> f32 {
    v.iter().sum::<f32>() / v.len() as f32
}

fn modules(spec: &SimSpec, seed: u64) -> Vec<WorldModel> {
    vec![
        WorldModel::rnd(spec, WorldConfig::paper(RND_THRESHOLD), seed).unwrap(),
        WorldModel::rnd_mlp(spec, WorldConfig::paper(RND_THRESHOLD), seed).unwrap(),
        WorldModel::fd(spec, WorldConfig::paper(FD_THRESHOLD), seed).unwrap(),
        WorldModel::rnd(spec, WorldConfig::reference(RND_THRESHOLD), seed).unwrap(),
        WorldModel::fd(spec, WorldConfig::reference(FD_THRESHOLD), seed).unwrap(),
    ]
}

#[test]
fn training_lowers_seen_error_and_unseen_stays_novel() {
    let spec = SimSpec::new(6, 3).with_predict_mask(vec![0, 1, 2, 3]);
    let seen = data(&spec, 512, 0.0, 1);
    let unseen = data(&spec, 256, 2.0, 2);
    let mut rng = stream(3, 0);
    for mut c in modules(&spec, 5) {
        c.reserve(&spec, 512);
        let mut nov = vec![0.0; 512];
        c.score(seen.samples(&spec), &mut nov, &mut rng);
        let before = mean(&nov);
        let mut losses = Vec::new();
        for _ in 0..20 {
            losses.push(c.train(seen.samples(&spec), &mut rng));
        }
        c.score(seen.samples(&spec), &mut nov, &mut rng);
        let after = mean(&nov);
        let mut nov_u = vec![0.0; 256];
        c.score(unseen.samples(&spec), &mut nov_u, &mut rng);
        let novel = mean(&nov_u);
        println!("{} {:?}: seen {before:.4} -> {after:.4}, unseen {novel:.4}", c.name(), c.config().arch.hidden_act);
        assert!(after < 0.5 * before, "{}: {before} -> {after}", c.name());
        assert!(losses[19] < losses[0], "{}: training loss did not fall", c.name());
        assert!(novel > 2.0 * after, "{}: unseen {novel} vs seen {after}", c.name());
    }
}

#[test]
fn infeasible_samples_are_scored_and_learned_only_where_the_profile_says() {
    // An infeasible sample's child row is its parent: a state the search visited. The module
    // scores every sample by its error (whether an infeasible one counts as 0, the paper's
    // L(A = ∅) = 0, is the planner's `zero_infeasible`, in one place). The released code trains
    // on it too; the paper profile does not, so a tower whose picks fail stays novel.
    let spec = SimSpec::new(6, 3);
    let mut d = data(&spec, 256, 0.0, 4);
    d.child = d.parent.clone();
    d.feasible.iter_mut().for_each(|f| *f = false);
    let as_feasible =
        |d: &Data| Data { feasible: vec![true; 256], parent: d.parent.clone(), action: d.action.clone(), child: d.child.clone() };
    let probe = as_feasible(&d);
    for config in [WorldConfig::reference(RND_THRESHOLD), WorldConfig::paper(RND_THRESHOLD)] {
        let learns = config.train_infeasible;
        let mut rng = stream(3, 0);
        let mut c = WorldModel::rnd(&spec, config, 1).unwrap();
        c.reserve(&spec, 256);
        let mut nov = vec![0.0; 256];
        c.score(d.samples(&spec), &mut nov, &mut rng);
        assert!(nov.iter().all(|&v| v > 0.0), "an infeasible sample is scored by its prediction error");
        let mut probed = vec![0.0; 256];
        c.score(probe.samples(&spec), &mut probed, &mut rng);
        assert_eq!(probed, nov, "feasibility does not change the module's score");
        let before = nov.clone();
        for _ in 0..5 {
            let loss = c.train(d.samples(&spec), &mut rng);
            assert_eq!(loss > 0.0, learns, "loss {loss}");
        }
        c.score(probe.samples(&spec), &mut nov, &mut rng);
        if learns {
            assert!(mean(&nov) < 0.5 * mean(&before), "visited states stay novel: {} -> {}", mean(&before), mean(&nov));
        } else {
            assert_eq!(nov, before, "the paper module learned from infeasible samples");
        }
    }
}

#[test]
fn the_paper_module_trains_on_the_feasible_rows_alone() {
    // Training on feasible rows A with infeasible rows B mixed in leaves the same network as
    // training on A alone: B reaches neither the gradient nor the input statistics.
    let spec = SimSpec::new(6, 3);
    let a = data(&spec, 200, 0.0, 5);
    let b = data(&spec, 100, 2.0, 6);
    let mut mixed = Data { parent: Vec::new(), action: Vec::new(), child: Vec::new(), feasible: Vec::new() };
    for i in 0..300 {
        let (src, k, feasible) = if i % 3 == 2 { (&b, i / 3, false) } else { (&a, i - i / 3, true) };
        let (d, m) = (spec.obs_dim, spec.action_dim);
        mixed.parent.extend_from_slice(&src.parent[k * d..(k + 1) * d]);
        mixed.child.extend_from_slice(&src.child[k * d..(k + 1) * d]);
        mixed.action.extend_from_slice(&src.action[k * m..(k + 1) * m]);
        mixed.feasible.push(feasible);
    }
    let probe = data(&spec, 64, 1.0, 7);
    let scores = |train: &Data| {
        let mut c = WorldModel::rnd(&spec, WorldConfig::paper(RND_THRESHOLD), 2).unwrap();
        c.reserve(&spec, 300);
        let mut rng = stream(8, 0);
        let loss = c.train(train.samples(&spec), &mut rng);
        let mut nov = vec![0.0; 64];
        c.score(probe.samples(&spec), &mut nov, &mut rng);
        (loss, nov)
    };
    assert_eq!(scores(&mixed), scores(&a));
}

#[test]
fn permutation_target_is_a_permutation_of_the_mask() {
    let spec = SimSpec::new(10, 2).with_predict_mask(vec![0, 1, 2, 5, 6, 7, 9]);
    let c = WorldModel::rnd(&spec, WorldConfig::paper(RND_THRESHOLD), 8).unwrap();
    let curio::nn::Target::Permutation { transform } = c.target() else { panic!("not a permutation target") };
    let mut sorted = transform.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, spec.predict_mask);
    assert_ne!(transform, &spec.predict_mask, "seed 8 should shuffle");
    assert_eq!(c.loss_threshold(), RND_THRESHOLD);
}

#[test]
fn same_seed_same_scores() {
    let spec = SimSpec::new(6, 3);
    let d = data(&spec, 300, 0.0, 9);
    let run = |seed: u64| {
        let mut out = Vec::new();
        for mut c in modules(&spec, seed) {
            let mut rng = stream(seed, 1);
            c.reserve(&spec, 300);
            c.train(d.samples(&spec), &mut rng);
            let mut nov = vec![0.0; 300];
            c.score(d.samples(&spec), &mut nov, &mut rng);
            out.extend(nov);
        }
        out
    };
    let a = run(1);
    assert_eq!(a, run(1));
    assert_ne!(a, run(2));
}
