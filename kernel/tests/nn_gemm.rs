//! The GEMM microkernels against a naive f64 triple loop and faer on odd shapes, with and without
//! accumulation, bias and fused (de)activation; every instruction-set level gives the same bits;
//! an f32 MLP's gradient through the SIMD kernels matches the f64 one.

use curio::nn::gemm::{self, Backend};
use curio::nn::simd::{self, Level};
use curio::nn::{Activation, Init, Mlp, MlpConfig, MlpWork};
use curio::rng::{stream, uniform_f32};

const ROWS: [usize; 5] = [1, 3, 17, 62, 128];
const WIDTHS: [usize; 6] = [1, 9, 30, 62, 64, 128];

fn data(n: usize, seed: u64) -> Vec<f32> {
    let mut r = stream(seed, 0);
    (0..n).map(|_| uniform_f32(&mut r, -1.0, 1.0)).collect()
}

/// The levels this CPU can run (each compared with the others).
fn levels() -> Vec<Level> {
    [Level::Portable, Level::Avx2, Level::Avx512].into_iter().filter(|&l| l <= simd::detected()).collect()
}

/// `got` within f32 rounding of the f64 reference: the error bound scales with Σ|a·b| (`mag`).
fn check(what: &str, got: &[f32], want: &[f64], mag: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (i, ((&g, &w), &m)) in got.iter().zip(want).zip(mag).enumerate() {
        let tol = 1e-5 * m + 2e-6;
        assert!((g as f64 - w).abs() <= tol, "{what}[{i}]: {g} vs {w} (tol {tol:e})");
    }
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn tanh_f64(x: f64) -> f64 {
    x.tanh()
}

#[test]
fn products_match_naive_f64_on_odd_shapes() {
    let lv = levels();
    assert!(lv.contains(&Level::Portable));
    let mut compared = 0;
    for &rows in &ROWS {
        for &k in &WIDTHS {
            for &n in &WIDTHS {
                let seed = (rows * 10_000 + k * 100 + n) as u64;
                let a = data(rows * k, seed); // rows × k
                let b = data(k * n, seed + 1); // k × n
                let dy = data(rows * n, seed + 2); // rows × n
                let prev_y = data(rows * n, seed + 3);
                let prev_w = data(k * n, seed + 4);
                let prev_x = data(rows * k, seed + 5);
                let bias = data(n, seed + 6);
                let y_act = data(rows * k, seed + 7); // tanh outputs in (-1, 1) for nt_deriv
                let f = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
                let (af, bf, dyf) = (f(&a), f(&b), f(&dy));
                // Naive references and magnitudes.
                let mut nn_ref = vec![0.0; rows * n];
                let mut nn_mag = vec![0.0; rows * n];
                for r in 0..rows {
                    for j in 0..n {
                        for p in 0..k {
                            nn_ref[r * n + j] += af[r * k + p] * bf[p * n + j];
                            nn_mag[r * n + j] += (af[r * k + p] * bf[p * n + j]).abs();
                        }
                    }
                }
                let mut tn_ref = vec![0.0; k * n];
                let mut tn_mag = vec![0.0; k * n];
                for p in 0..k {
                    for j in 0..n {
                        for r in 0..rows {
                            tn_ref[p * n + j] += af[r * k + p] * dyf[r * n + j];
                            tn_mag[p * n + j] += (af[r * k + p] * dyf[r * n + j]).abs();
                        }
                    }
                }
                let mut nt_ref = vec![0.0; rows * k];
                let mut nt_mag = vec![0.0; rows * k];
                for r in 0..rows {
                    for p in 0..k {
                        for j in 0..n {
                            nt_ref[r * k + p] += dyf[r * n + j] * bf[p * n + j];
                            nt_mag[r * k + p] += (dyf[r * n + j] * bf[p * n + j]).abs();
                        }
                    }
                }
                let add = |r: &[f64], prev: &[f32]| r.iter().zip(prev).map(|(&x, &p)| x + p as f64).collect::<Vec<f64>>();
                let mut outs: Vec<[Vec<u32>; 7]> = Vec::new();
                let backends = lv.iter().map(|&l| Backend::HandAt(l)).chain([Backend::Faer, Backend::Auto]);
                for backend in backends {
                    let id = format!("{rows}x{k}x{n} {backend:?}");
                    let mut y = vec![f32::NAN; rows * n];
                    gemm::nn(backend, &mut y, &a, &b, rows, k, n, false);
                    check(&format!("nn {id}"), &y, &nn_ref, &nn_mag);
                    let mut y_acc = prev_y.clone();
                    gemm::nn(backend, &mut y_acc, &a, &b, rows, k, n, true);
                    check(&format!("nn accumulate {id}"), &y_acc, &add(&nn_ref, &prev_y), &nn_mag);
                    let mut y_fused = vec![f32::NAN; rows * n];
                    gemm::nn_bias_act(backend, &mut y_fused, &a, &b, &bias, Activation::Tanh, rows, k, n);
                    let fused_ref: Vec<f64> = (0..rows * n).map(|i| tanh_f64(nn_ref[i] + bias[i % n] as f64)).collect();
                    check(&format!("nn bias tanh {id}"), &y_fused, &fused_ref, &nn_mag);
                    let mut y_relu = vec![f32::NAN; rows * n];
                    gemm::nn_bias_act(backend, &mut y_relu, &a, &b, &bias, Activation::Relu, rows, k, n);
                    let relu_ref: Vec<f64> = (0..rows * n).map(|i| (nn_ref[i] + bias[i % n] as f64).max(0.0)).collect();
                    check(&format!("nn bias relu {id}"), &y_relu, &relu_ref, &nn_mag);
                    let mut w = vec![f32::NAN; k * n];
                    gemm::tn(backend, &mut w, &a, &dy, rows, k, n, false);
                    check(&format!("tn {id}"), &w, &tn_ref, &tn_mag);
                    let mut w_acc = prev_w.clone();
                    gemm::tn(backend, &mut w_acc, &a, &dy, rows, k, n, true);
                    check(&format!("tn accumulate {id}"), &w_acc, &add(&tn_ref, &prev_w), &tn_mag);
                    let mut pack = vec![0.0f32; gemm::nt_pack_len(k, n)];
                    let mut x = prev_x.clone();
                    gemm::nt(backend, &mut x, &dy, &b, rows, k, n, &mut pack);
                    check(&format!("nt {id}"), &x, &nt_ref, &nt_mag);
                    let mut xd = vec![f32::NAN; rows * k];
                    gemm::nt_deriv(backend, &mut xd, &dy, &b, Activation::Tanh, &y_act, rows, k, n, &mut pack);
                    let deriv_ref: Vec<f64> = (0..rows * k).map(|i| nt_ref[i] * (1.0 - (y_act[i] as f64).powi(2))).collect();
                    check(&format!("nt tanh' {id}"), &xd, &deriv_ref, &nt_mag);
                    if matches!(backend, Backend::HandAt(_)) {
                        outs.push([bits(&y), bits(&y_acc), bits(&y_fused), bits(&y_relu), bits(&w), bits(&w_acc), bits(&xd)]);
                    }
                }
                for o in &outs[1..] {
                    assert!(o == &outs[0], "{rows}x{k}x{n}: levels {lv:?} disagree bitwise");
                }
                compared += 1;
            }
        }
    }
    assert_eq!(compared, ROWS.len() * WIDTHS.len() * WIDTHS.len());
    println!("compared levels {lv:?} bit for bit");
}

#[test]
fn fused_epilogue_equals_separate_passes() {
    // Bias + activation inside the kernel = bias copy, product, then `Activation::apply`.
    let (rows, k, n) = (17, 30, 62);
    let a = data(rows * k, 1);
    let b: Vec<f32> = data(k * n, 2).iter().map(|v| 3.0 * v).collect(); // reach the tanh clamp
    let bias = data(n, 3);
    for act in [Activation::Tanh, Activation::Relu, Activation::Identity] {
        for backend in [Backend::Hand, Backend::HandAt(Level::Portable)] {
            let mut fused = vec![0.0f32; rows * n];
            gemm::nn_bias_act(backend, &mut fused, &a, &b, &bias, act, rows, k, n);
            let mut sep: Vec<f32> = (0..rows * n).map(|i| bias[i % n]).collect();
            gemm::nn(backend, &mut sep, &a, &b, rows, k, n, true);
            act.apply(&mut sep);
            assert_eq!(bits(&fused), bits(&sep), "{act:?} {backend:?}");
        }
    }
}

#[test]
fn nan_and_clamp_behaviour_is_the_same_on_every_level() {
    let (rows, k, n) = (3, 2, 20);
    let mut a = data(rows * k, 4);
    a[1] = f32::NAN;
    let b: Vec<f32> = data(k * n, 5).iter().map(|v| 40.0 * v).collect();
    let bias = vec![0.0f32; n];
    for act in [Activation::Tanh, Activation::Relu] {
        let outs: Vec<Vec<u32>> = levels()
            .into_iter()
            .map(|l| {
                let mut y = vec![0.0f32; rows * n];
                gemm::nn_bias_act(Backend::HandAt(l), &mut y, &a, &b, &bias, act, rows, k, n);
                bits(&y)
            })
            .collect();
        assert!(outs.iter().all(|o| o == &outs[0]), "{act:?}");
    }
}

#[test]
fn f32_mlp_gradient_through_simd_kernels_matches_f64() {
    // RND's paper shape d → 64 → 64 → d, tanh, a minibatch that is not a multiple of any tile.
    let (d, rows) = (30, 37);
    let mut rng = stream(9, 0);
    let mut net: Mlp<f32> = Mlp::new(d, &MlpConfig::new(&[64, 64], Activation::Tanh), d, Init::Default, &mut rng).unwrap();
    net.set_backend(Backend::Hand);
    let net64: Mlp<f64> = net.cast();
    let x = data(rows * d, 10);
    let dy = data(rows * d, 11);
    let mut grads = vec![0.0f32; net.num_params()];
    let mut work = MlpWork::new(&net, rows);
    net.forward(&x, rows, &mut work);
    work.output_and_grad(rows).1.copy_from_slice(&dy);
    net.backward(&x, rows, &mut work, &mut grads, false);
    let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
    let mut g64 = vec![0.0f64; net64.num_params()];
    let mut w64 = MlpWork::new(&net64, rows);
    net64.forward(&x64, rows, &mut w64);
    for (g, &v) in w64.output_and_grad(rows).1.iter_mut().zip(&dy) {
        *g = v as f64;
    }
    net64.backward(&x64, rows, &mut w64, &mut g64, false);
    let scale = g64.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    for (i, (&g, &r)) in grads.iter().zip(&g64).enumerate() {
        assert!((g as f64 - r).abs() <= 1e-4 * scale, "grad[{i}]: f32 {g} vs f64 {r}");
    }
    // And the same bits on every level.
    let per_level: Vec<Vec<u32>> = levels()
        .into_iter()
        .map(|l| {
            let mut n2 = net.clone();
            n2.set_backend(Backend::HandAt(l));
            let mut w = MlpWork::new(&n2, rows);
            let mut g = vec![0.0f32; n2.num_params()];
            n2.forward(&x, rows, &mut w);
            w.output_and_grad(rows).1.copy_from_slice(&dy);
            n2.backward(&x, rows, &mut w, &mut g, false);
            let mut v = bits(w.output(rows));
            v.extend(bits(&g));
            v
        })
        .collect();
    assert!(per_level.iter().all(|v| v == &per_level[0]));
}
