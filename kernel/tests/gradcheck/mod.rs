//! Finite-difference gradient checking shared by the hand-written backward passes' tests.
#![allow(dead_code)] // each test binary uses its own subset

use curio::rng::{normal_f32, stream};

/// `n` standard-normal values from stream `seed`, in f64.
pub fn randn(n: usize, seed: u64) -> Vec<f64> {
    let mut r = stream(seed, 0);
    (0..n).map(|_| normal_f32(&mut r) as f64).collect()
}

/// Each analytic gradient element within relative `tol` of its numeric twin (or both ~0).
pub fn assert_close(what: &str, analytic: &[f64], numeric: &[f64], tol: f64) {
    assert_eq!(analytic.len(), numeric.len());
    for (i, (&a, &n)) in analytic.iter().zip(numeric).enumerate() {
        let err = (a - n).abs() / (1e-6 + a.abs().max(n.abs()));
        assert!(err < tol || (a - n).abs() < 1e-9, "{what}[{i}]: analytic {a:e} vs numeric {n:e}");
    }
}

/// Central differences of `f` with respect to every element of `params`.
pub fn numeric_grad(params: &[f64], mut f: impl FnMut(&[f64]) -> f64) -> Vec<f64> {
    let h = 1e-6;
    let mut p = params.to_vec();
    (0..p.len())
        .map(|i| {
            let orig = p[i];
            p[i] = orig + h;
            let up = f(&p);
            p[i] = orig - h;
            let down = f(&p);
            p[i] = orig;
            (up - down) / (2.0 * h)
        })
        .collect()
}
