//! The fast tanh's documented error bound, and the activations' derivatives.

use curio::nn::{Activation, fast_tanh};

#[test]
fn fast_tanh_error_bound() {
    // 2,000,001 points on [-10, 10] plus the clamp region edges.
    let mut max_err = 0.0f64;
    let mut at = 0.0;
    let n = 2_000_000;
    for k in 0..=n {
        let x = -10.0 + 20.0 * k as f64 / n as f64;
        let e = (fast_tanh(x as f32) as f64 - (x as f32 as f64).tanh()).abs();
        if e > max_err {
            max_err = e;
            at = x;
        }
    }
    for x in [0.0f32, 1e-30, -1e-30, 1e-8, 7.9, 7.905_311, 7.91, 100.0, -100.0, f32::MAX, f32::MIN] {
        let e = (fast_tanh(x) as f64 - (x as f64).tanh()).abs();
        max_err = max_err.max(e);
    }
    println!("fast_tanh max abs error {max_err:.3e} at x = {at}");
    assert!(max_err <= 1e-6, "max error {max_err:e} at {at}");
    assert!(fast_tanh(f32::NAN).is_nan());
    assert_eq!(fast_tanh(0.0), 0.0);
    assert!(fast_tanh(3.0) > 0.0 && fast_tanh(-3.0) < 0.0 && fast_tanh(50.0) <= 1.0);
}

#[test]
fn activation_backprop_matches_derivative() {
    let z: Vec<f64> = (-20..=20).map(|k| k as f64 * 0.173 + 0.01).collect();
    for act in [Activation::Tanh, Activation::Relu, Activation::Identity] {
        let mut y = z.clone();
        act.apply(&mut y);
        let mut g = vec![1.0; z.len()];
        act.backprop(&y, &mut g);
        for (i, &zi) in z.iter().enumerate() {
            let h = 1e-6;
            let f = |v: f64| {
                let mut a = [v];
                act.apply(&mut a);
                a[0]
            };
            let fd = (f(zi + h) - f(zi - h)) / (2.0 * h);
            assert!((fd - g[i]).abs() < 1e-6, "{act:?} at {zi}: {fd} vs {}", g[i]);
        }
    }
}
