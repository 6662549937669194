//! Weights files: save → load reproduces outputs exactly; mismatched or corrupt files are typed
//! errors that leave the module untouched.

use curio::nn::{Nets, curiosity_by_name, policy_by_name};
use curio::rng::{stream, uniform_f32};
use curio::{Error, Feedback, Samples, SimSpec};
use std::path::PathBuf;
use tempfile::TempDir;

/// A file in the test's own temporary folder, which is removed with `dir`.
fn tmp(dir: &TempDir, name: &str) -> PathBuf {
    dir.path().join(name)
}

fn data(n: usize, seed: u64) -> Vec<f32> {
    let mut r = stream(seed, 0);
    (0..n).map(|_| uniform_f32(&mut r, -1.0, 1.0)).collect()
}

fn spec() -> SimSpec {
    SimSpec::new(8, 5).with_predict_mask(vec![0, 1, 2, 5])
}

fn samples<'a>(s: &SimSpec, p: &'a [f32], a: &'a [f32], c: &'a [f32], f: &'a [bool]) -> Samples<'a> {
    Samples { obs_dim: s.obs_dim, action_dim: s.action_dim, parent_obs: p, actions: a, child_obs: c, before_obs: p, feasible: f }
}

#[test]
fn curiosity_round_trip_and_mismatch() {
    let dir = tempfile::tempdir().unwrap();
    let s = spec();
    let n = 300;
    let (p, a, c) = (data(n * 8, 1), data(n * 5, 2), data(n * 8, 3));
    let f = vec![true; n];
    for name in ["rnd", "rnd-mlp", "fd"] {
        let mut rng = stream(7, 9);
        let mut trained = curiosity_by_name(name, &s, curio::Profile::Paper, 11).unwrap();
        trained.reserve(&s, n);
        trained.train(samples(&s, &p, &a, &c, &f), &mut rng);
        let mut want = vec![0.0; n];
        trained.score(samples(&s, &p, &a, &c, &f), &mut want, &mut rng);
        let path = tmp(&dir, &format!("{name}.safetensors"));
        trained.save(&path).unwrap();

        // A fresh module from another seed (other weights and permutation) loads them.
        let mut fresh = curiosity_by_name(name, &s, curio::Profile::Paper, 99).unwrap();
        fresh.reserve(&s, n);
        let mut before = vec![0.0; n];
        fresh.score(samples(&s, &p, &a, &c, &f), &mut before, &mut rng);
        assert_ne!(before, want, "{name}: different seeds should differ before loading");
        fresh.load(&path).unwrap();
        let mut got = vec![0.0; n];
        fresh.score(samples(&s, &p, &a, &c, &f), &mut got, &mut rng);
        assert_eq!(got, want, "{name}: outputs after load");

        // Wrong shapes (another observation size) fail with a clear error and change nothing.
        let other = SimSpec::new(9, 5).with_predict_mask(vec![0, 1, 2, 5]);
        let mut wrong = curiosity_by_name(name, &other, curio::Profile::Paper, 5).unwrap();
        match wrong.load(&path) {
            Err(Error::Weights(msg)) => assert!(msg.contains("sizes") || msg.contains("shape"), "{name}: {msg}"),
            other => panic!("{name}: expected a weights error, got {other:?}"),
        }
        // Another architecture (reference profile) is refused too.
        let mut arch = curiosity_by_name(name, &s, curio::Profile::Reference, 5).unwrap();
        assert!(matches!(arch.load(&path), Err(Error::Weights(_))));
    }
    // Kind mismatch: RND weights into FD.
    let mut fd = curiosity_by_name("fd", &s, curio::Profile::Paper, 1).unwrap();
    match fd.load(&tmp(&dir, "rnd.safetensors")) {
        Err(Error::Weights(msg)) => assert!(msg.contains("rnd"), "{msg}"),
        other => panic!("expected a kind error, got {other:?}"),
    }
}

#[test]
fn regression_weights_kind_error_names_the_kinds_without_debug_syntax() {
    let dir = tempfile::tempdir().unwrap();
    let s = spec();
    let path = tmp(&dir, "rnd.safetensors");
    curiosity_by_name("rnd", &s, curio::Profile::Paper, 1).unwrap().save(&path).unwrap();
    let mut fd = curiosity_by_name("fd", &s, curio::Profile::Paper, 1).unwrap();
    match fd.load(&path) {
        // It read `weights are for Some("rnd"), loading into "fd"`.
        Err(Error::Weights(msg)) => assert_eq!(msg, "the file holds 'rnd' networks, not 'fd' ones"),
        other => panic!("expected a kind error, got {other:?}"),
    }
}

#[test]
fn policy_round_trip_and_mismatch() {
    let dir = tempfile::tempdir().unwrap();
    let s = spec();
    let rows = 64;
    let obs = data(rows * 8, 4);
    for name in ["ppo", "a2c"] {
        let mut pol = policy_by_name(name, &s, curio::Profile::Paper, 3).unwrap();
        pol.reserve(&s, rows);
        // Train once so the weights are not the initial ones.
        let mut rng = stream(1, 9);
        let mut act = vec![0.0; rows * 5];
        let rewards: Vec<f32> = (0..rows).map(|i| i as f32 / rows as f32).collect();
        let feasible = vec![true; rows];
        for _ in 0..16 {
            pol.act(&obs, &mut act, &mut rng);
            pol.feedback(Feedback { obs_dim: 8, rewards: &rewards, next_obs: &obs, feasible: &feasible }, &mut rng);
        }
        let path = tmp(&dir, &format!("{name}.safetensors"));
        pol.save(&path).unwrap();
        let mut want = vec![0.0; rows * 5];
        pol.act(&obs, &mut want, &mut stream(5, 9));

        let mut fresh = policy_by_name(name, &s, curio::Profile::Paper, 77).unwrap();
        fresh.reserve(&s, rows);
        fresh.load(&path).unwrap();
        let mut got = vec![0.0; rows * 5];
        fresh.act(&obs, &mut got, &mut stream(5, 9));
        assert_eq!(got, want, "{name}: actions after load");

        let mut wrong = policy_by_name(name, &SimSpec::new(8, 6), curio::Profile::Paper, 1).unwrap();
        assert!(matches!(wrong.load(&path), Err(Error::Weights(_))));
    }
}

#[test]
fn corrupt_and_missing_files_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let s = spec();
    let mut rnd = curiosity_by_name("rnd", &s, curio::Profile::Paper, 1).unwrap();
    let path = tmp(&dir, "good.safetensors");
    rnd.save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    // Truncated, garbage header, flipped length prefix.
    let cases: Vec<Vec<u8>> = vec![
        bytes[..bytes.len() / 2].to_vec(),
        b"not a safetensors file at all".to_vec(),
        {
            let mut b = bytes.clone();
            b[0] ^= 0x55;
            b
        },
        vec![],
    ];
    for (i, case) in cases.iter().enumerate() {
        let p = tmp(&dir, &format!("bad{i}.safetensors"));
        std::fs::write(&p, case).unwrap();
        assert!(matches!(rnd.load(&p), Err(Error::Weights(_))), "case {i}");
    }
    assert!(matches!(rnd.load(&tmp(&dir, "does-not-exist.safetensors")), Err(Error::Io(_))));
    // The module still works after failed loads.
    rnd.load(&path).unwrap();
}

#[test]
fn factory_names() {
    let s = spec();
    for n in ["rnd", "rnd-mlp", "fd", "none"] {
        assert_eq!(curiosity_by_name(n, &s, curio::Profile::Paper, 0).unwrap().name(), n);
    }
    for n in ["ppo", "a2c", "random"] {
        assert_eq!(policy_by_name(n, &s, curio::Profile::Reference, 0).unwrap().name(), n);
    }
    match curiosity_by_name("icm", &s, curio::Profile::Paper, 0) {
        Err(Error::InvalidConfig(m)) => assert!(m.contains("rnd, rnd-mlp, fd, se, none"), "{m}"),
        _ => panic!("unknown curiosity accepted"),
    }
    // SE needs a frame source, which a name alone does not give.
    match curiosity_by_name("se", &s, curio::Profile::Paper, 0) {
        Err(Error::InvalidConfig(m)) => assert!(m.contains("state_estimation"), "{m}"),
        _ => panic!("se built without frames"),
    }
    match policy_by_name("ddpg", &s, curio::Profile::Paper, 0) {
        Err(Error::InvalidConfig(m)) => assert!(m.contains("ppo, a2c, random"), "{m}"),
        _ => panic!("unknown policy accepted"),
    }
    assert!(curiosity_by_name("rnd", &SimSpec::new(4, 2).with_predict_mask(vec![7]), curio::Profile::Paper, 0).is_err());
}
