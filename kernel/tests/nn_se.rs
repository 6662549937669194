//! SE curiosity on a small analytic image world — a red square on a black frame, the state its
//! centre: after training on squares in the left part of the frame, squares in the right part
//! score higher (the mechanism that makes SE a novelty signal), scores are a function of the
//! seed, the state round-trips, and the batch calls allocate nothing after `reserve`.

use curio::alloc_count::{CountingAllocator, allocations_during as allocations};
use curio::nn::{Activation, Nets};
use curio::nn::{AdamConfig, ConvNetConfig, ConvSpec, ImageSource, SeConfig, StateEstimation};
use curio::rng::{stream, uniform_f32};
use curio::{Curiosity, Samples, SimSpec};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

const SIDE: usize = 32;
const SQUARE: usize = 6;

/// Draws the state `[x, y] ∈ [0, 1]²` as a `SQUARE`-pixel red square centred at `(x, y)`.
struct Squares;

impl ImageSource for Squares {
    fn shape(&self) -> [usize; 3] {
        [3, SIDE, SIDE]
    }

    fn render(&mut self, obs: &[f32], frame: &mut [u8]) {
        frame.fill(0);
        let span = (SIDE - SQUARE) as f32;
        let x0 = (obs[0].clamp(0.0, 1.0) * span).round() as usize;
        let y0 = (obs[1].clamp(0.0, 1.0) * span).round() as usize;
        for y in y0..y0 + SQUARE {
            frame[y * SIDE + x0..y * SIDE + x0 + SQUARE].fill(255);
        }
    }
}

fn spec() -> SimSpec {
    SimSpec::new(2, 1)
}

/// The paper's network shape (strided convs, ReLU, two FC layers) scaled to a 32×32 frame.
fn config() -> SeConfig {
    SeConfig {
        net: ConvNetConfig {
            input: [3, SIDE, SIDE],
            convs: vec![ConvSpec { out_ch: 8, kernel: 4, stride: 2 }, ConvSpec { out_ch: 8, kernel: 3, stride: 2 }],
            hidden: vec![32, 32],
            act: Activation::Relu,
        },
        adam: AdamConfig::with_lr(1e-3),
        minibatch: 32,
        epochs: 20,
        window: None,
        loss_threshold: curio::nn::SE_THRESHOLD,
        train_infeasible: false,
    }
}

fn module(seed: u64) -> StateEstimation {
    StateEstimation::new(&spec(), config(), Box::new(Squares), seed).unwrap()
}

/// `n` states with x in `xs`, y uniform, as children of feasible samples.
struct Batch {
    obs: Vec<f32>,
    actions: Vec<f32>,
    feasible: Vec<bool>,
}

impl Batch {
    fn new(n: usize, xs: (f32, f32), seed: u64) -> Self {
        let mut r = stream(seed, 0);
        let obs = (0..n).flat_map(|_| [uniform_f32(&mut r, xs.0, xs.1), uniform_f32(&mut r, 0.0, 1.0)]).collect::<Vec<_>>();
        Self { obs, actions: vec![0.0; n], feasible: vec![true; n] }
    }

    fn samples(&self) -> Samples<'_> {
        Samples {
            obs_dim: 2,
            action_dim: 1,
            parent_obs: &self.obs,
            actions: &self.actions,
            child_obs: &self.obs,
            before_obs: &self.obs,
            feasible: &self.feasible,
        }
    }
}

fn mean(v: &[f32]) -> f32 {
    v.iter().sum::<f32>() / v.len() as f32
}

#[test]
fn squares_outside_the_trained_region_score_higher() {
    for seed in 0..3u64 {
        let mut se = module(seed);
        let mut rng = stream(seed, 9);
        let familiar = Batch::new(256, (0.0, 0.4), 100 + seed);
        se.reserve(&spec(), 256);
        let before = {
            let mut n = vec![0.0; 128];
            se.score(Batch::new(128, (0.0, 0.4), 200 + seed).samples(), &mut n, &mut rng);
            mean(&n)
        };
        let loss = se.train(familiar.samples(), &mut rng);
        let mut held_out = vec![0.0; 128];
        se.score(Batch::new(128, (0.0, 0.4), 200 + seed).samples(), &mut held_out, &mut rng);
        let mut novel = vec![0.0; 128];
        se.score(Batch::new(128, (0.6, 1.0), 300 + seed).samples(), &mut novel, &mut rng);
        let (held_out, novel) = (mean(&held_out), mean(&novel));
        eprintln!("seed {seed}: untrained {before:.4}, train loss {loss:.5}, familiar {held_out:.5}, novel {novel:.5}");
        // Training learned the familiar squares (not just the mean state)…
        assert!(held_out < before / 5.0, "seed {seed}: familiar {held_out} vs untrained {before}");
        // …and did not generalise to where it never saw one.
        assert!(novel > 4.0 * held_out, "seed {seed}: novel {novel} vs familiar {held_out}");
    }
}

#[test]
fn same_seed_same_scores_and_state_round_trips() {
    let batch = Batch::new(100, (0.0, 1.0), 5);
    let run = |seed: u64| {
        let mut se = module(seed);
        let mut rng = stream(1, 0);
        se.train(batch.samples(), &mut rng);
        let mut n = vec![0.0; 100];
        se.score(batch.samples(), &mut n, &mut rng);
        (se, n)
    };
    let (a, na) = run(3);
    let (_, nb) = run(3);
    let (_, nc) = run(4);
    assert_eq!(na, nb);
    assert_ne!(na, nc);

    // A fresh module restored from a's state scores and trains as a does.
    let mut bytes = Vec::new();
    a.save_state(&mut bytes).unwrap();
    let mut b = module(11);
    b.load_state(&bytes).unwrap();
    let mut a = a;
    let mut nb = vec![0.0; 100];
    b.score(batch.samples(), &mut nb, &mut stream(0, 0));
    assert_eq!(na, nb);
    let la = a.train(batch.samples(), &mut stream(2, 0));
    let lb = b.train(batch.samples(), &mut stream(2, 0));
    assert_eq!(la.to_bits(), lb.to_bits());

    // Bad bytes are an error and leave the module as it was.
    assert!(b.load_state(&bytes[..bytes.len() / 2]).is_err());
    let mut again = vec![0.0; 100];
    b.score(batch.samples(), &mut again, &mut stream(0, 0));
    let mut na2 = vec![0.0; 100];
    a.score(batch.samples(), &mut na2, &mut stream(0, 0));
    assert_eq!(again, na2);

    // Weights files: saved, loaded into another module, same scores.
    let dir = std::env::temp_dir().join(format!("curio-se-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("se.safetensors");
    a.save(&path).unwrap();
    let mut c = module(12);
    c.load(&path).unwrap();
    let mut nc = vec![0.0; 100];
    c.score(batch.samples(), &mut nc, &mut stream(0, 0));
    assert_eq!(na2, nc);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_source_of_the_wrong_shape_is_an_error() {
    struct Wrong;
    impl ImageSource for Wrong {
        fn shape(&self) -> [usize; 3] {
            [1, SIDE, SIDE]
        }
        fn render(&mut self, _obs: &[f32], _frame: &mut [u8]) {}
    }
    assert!(StateEstimation::new(&spec(), config(), Box::new(Wrong), 0).is_err());
    let mut c = config();
    c.minibatch = 0;
    assert!(StateEstimation::new(&spec(), c, Box::new(Squares), 0).is_err());
}

#[test]
fn no_allocation_after_reserve() {
    let mut se = module(1);
    let cap = 300;
    se.reserve(&spec(), cap);
    let batch = Batch::new(2 * cap, (0.0, 1.0), 8);
    let mut rng = stream(2, 0);
    let mut novelty = vec![0.0; 2 * cap];
    se.train(batch.samples().slice(0..64), &mut rng);
    let n = allocations(|| {
        for len in [64, 200, 300, 600] {
            let s = batch.samples().slice(0..len);
            se.train(s, &mut rng);
            se.score(s, &mut novelty[..len], &mut rng);
            se.rescore(s, &mut novelty[..len], &mut rng);
        }
    });
    assert_eq!(n, 0, "SE allocated {n} times after reserve");
}

/// Noise frames at the paper's 3×84×84, one of 1024 shifts of a fixed buffer per observation.
struct Noise(Vec<u8>);

impl ImageSource for Noise {
    fn shape(&self) -> [usize; 3] {
        [3, 84, 84]
    }

    fn render(&mut self, obs: &[f32], frame: &mut [u8]) {
        let shift = ((obs[0] * 1023.0) as usize).min(1023);
        let n = frame.len();
        frame.copy_from_slice(&self.0[shift..shift + n]);
    }
}

/// Wall-clock cost of the paper's network, printed, not asserted (run it optimised:
/// `CARGO_PROFILE_DEV_OPT_LEVEL=3 cargo test --workspace --test nn_se -- --ignored --nocapture`;
/// `bench/benches/nn.rs` group `se` is the criterion version).
#[test]
#[ignore]
fn paper_network_timing() {
    use std::time::Instant;
    let spec = SimSpec::new(30, 9);
    let mut r = stream(3, 0);
    let noise: Vec<u8> = (0..3 * 84 * 84 + 1024).map(|_| uniform_f32(&mut r, 0.0, 255.0) as u8).collect();
    let mut cfg = SeConfig::paper(curio::nn::SE_THRESHOLD);
    cfg.epochs = 1;
    let mut se = StateEstimation::new(&spec, cfg, Box::new(Noise(noise)), 1).unwrap();
    let n = 1024;
    let obs: Vec<f32> = (0..n * 30).map(|_| uniform_f32(&mut r, 0.0, 1.0)).collect();
    let actions = vec![0.0; n * 9];
    let feasible = vec![true; n];
    let samples =
        Samples { obs_dim: 30, action_dim: 9, parent_obs: &obs, actions: &actions, child_obs: &obs, before_obs: &obs, feasible: &feasible };
    se.reserve(&spec, n);
    let mut rng = stream(4, 0);
    let mut nov = vec![0.0; n];
    se.train(samples.slice(0..128), &mut rng);
    let best = |f: &mut dyn FnMut()| {
        (0..3)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64() * 1e3
            })
            .fold(f64::INFINITY, f64::min)
    };
    let score1 = best(&mut || se.score(samples.slice(0..1), &mut nov[..1], &mut rng));
    let score128 = best(&mut || se.score(samples.slice(0..128), &mut nov[..128], &mut rng));
    let update = best(&mut || {
        se.train(samples, &mut rng);
    });
    eprintln!(
        "SE paper network, best of 3: score 1 image {score1:.2} ms, score 128 images {score128:.1} ms, update on 1024 images (8 Adam steps of 128) {update:.0} ms"
    );
}
