//! Gradients of every layer type, activation and loss against central finite differences in f64.

use curio::nn::gaussian;
use curio::nn::loss::{LossMask, masked_mse};
use curio::nn::{Activation, ActorCritic, AdamConfig, Algo, Backend, Init, Mlp, MlpConfig, MlpWork, PolicyConfig};
mod gradcheck;

use curio::rng::stream;
use gradcheck::{assert_close, numeric_grad, randn};

/// Masked MSE through an MLP, as RND (input = state) and FD (input = state ⊕ action) use it.
fn check_mlp_mse(input: usize, hidden: &[usize], act: Activation, out: usize, mask: &[usize], backend: Backend, seed: u64) {
    let rows = 5;
    let mut rng = stream(seed, 1);
    let mut net: Mlp<f64> = Mlp::new(input, &MlpConfig::new(hidden, act), out, Init::Default, &mut rng).unwrap();
    net.set_backend(backend);
    let x = randn(rows * input, seed + 1);
    let target = randn(rows * out, seed + 2);
    let mask = LossMask::new(out, mask).unwrap();
    let mut work = MlpWork::new(&net, rows);
    net.forward(&x, rows, &mut work);
    let (o, d) = work.output_and_grad(rows);
    let o = o.to_vec();
    masked_mse(&o, &target, &mask, rows, None, Some(d));
    let mut grads = vec![0.0; net.num_params()];
    net.backward(&x, rows, &mut work, &mut grads, false);
    let base = net.params().to_vec();
    let numeric = numeric_grad(&base, |p| {
        let mut n2 = net.clone();
        n2.params_mut().copy_from_slice(p);
        let mut w = MlpWork::new(&n2, rows);
        let o = n2.forward(&x, rows, &mut w).to_vec();
        masked_mse(&o, &target, &mask, rows, None, None)
    });
    assert_close(&format!("mlp {input}-{hidden:?}-{out} {act:?} {backend:?}"), &grads, &numeric, 1e-6);
}

#[test]
fn mlp_gradients_every_activation_and_backend() {
    for (k, act) in [Activation::Tanh, Activation::Relu, Activation::Identity].into_iter().enumerate() {
        for backend in [Backend::Hand, Backend::Faer] {
            // RND shape: state → state, loss on a subset of the outputs.
            check_mlp_mse(6, &[7, 5], act, 6, &[0, 2, 3, 5], backend, 10 + k as u64);
            // FD shape: state ⊕ action → state; a deeper net.
            check_mlp_mse(6 + 3, &[8, 8, 4], act, 6, &[1, 4], backend, 20 + k as u64);
        }
    }
}

#[test]
fn masked_mse_value_and_gradient() {
    // 21 outputs: one full 16-lane block and a tail; the mask touches both and skips slots.
    let (rows, out) = (4, 21);
    let slots = [1, 3, 4, 16, 20];
    let mask = LossMask::new(out, &slots).unwrap();
    let o = randn(rows * out, 3);
    let mut t = randn(rows * out, 4);
    let mut per = vec![0.0; rows];
    let mut d = vec![0.0; rows * out];
    let l = masked_mse(&o, &t, &mask, rows, Some(&mut per), Some(&mut d));
    let mut manual = 0.0;
    for b in 0..rows {
        let s: f64 = slots.iter().map(|&m| (o[b * out + m] - t[b * out + m]).powi(2)).sum::<f64>() / slots.len() as f64;
        assert!((per[b] - s).abs() < 1e-12);
        manual += s / rows as f64;
    }
    assert!((l - manual).abs() < 1e-12);
    let numeric = numeric_grad(&o, |p| masked_mse(p, &t, &mask, rows, None, None));
    assert_close("masked mse", &d, &numeric, 1e-7);
    // Targets outside the mask are not read.
    for (j, v) in t.iter_mut().enumerate() {
        if !slots.contains(&(j % out)) {
            *v = 1e300;
        }
    }
    assert_eq!(masked_mse(&o, &t, &mask, rows, None, None), l);
    // A repeated or out-of-range slot is a typed error.
    assert!(LossMask::<f64>::new(out, &[1, 3, 1]).is_err());
    assert!(LossMask::<f64>::new(out, &[21]).is_err());
    assert!(LossMask::<f64>::new(out, &[]).is_err());
}

#[test]
fn gaussian_log_prob_gradient() {
    let a = 6;
    let mu = randn(a, 5);
    let ls: Vec<f64> = randn(a, 6).iter().map(|v| 0.3 * v).collect();
    let u = randn(a, 7);
    let g = 0.7;
    let mut d_mu = vec![0.0; a];
    let mut d_ls = vec![0.0; a];
    gaussian::grad_log_prob(&mu, &ls, &u, g, &mut d_mu, &mut d_ls);
    let n_mu = numeric_grad(&mu, |p| g * gaussian::log_prob(p, &ls, &u));
    let n_ls = numeric_grad(&ls, |p| g * gaussian::log_prob(&mu, p, &u));
    assert_close("d log_prob / d mu", &d_mu, &n_mu, 1e-7);
    assert_close("d log_prob / d log_std", &d_ls, &n_ls, 1e-7);
    // The batched form (inverse std and normaliser prepared once) agrees.
    let mut inv = vec![0.0; a];
    let norm = gaussian::prepare(&ls, &mut inv);
    assert!((gaussian::log_prob_with(&mu, &u, &inv, norm) - gaussian::log_prob(&mu, &ls, &u)).abs() < 1e-12);
    let (mut d_mu2, mut d_ls2) = (vec![0.0; a], vec![0.0; a]);
    gaussian::grad_log_prob_with(&mu, &u, &inv, g, &mut d_mu2, &mut d_ls2);
    assert_close("batched d mu", &d_mu2, &d_mu, 1e-12);
    assert_close("batched d log_std", &d_ls2, &d_ls, 1e-12);
    // Against the closed form of a 1-D normal density.
    let lp = gaussian::log_prob(&mu[..1], &ls[..1], &u[..1]);
    let s = ls[0].exp();
    let pdf = (-(u[0] - mu[0]).powi(2) / (2.0 * s * s)).exp() / (s * (2.0 * std::f64::consts::PI).sqrt());
    assert!((lp - pdf.ln()).abs() < 1e-12);
}

/// All parameters of an actor-critic, flattened (actor, critic, log-std).
fn flat(ac: &ActorCritic<f64>) -> Vec<f64> {
    let mut v = ac.actor.params().to_vec();
    v.extend_from_slice(ac.critic.params());
    v.extend_from_slice(&ac.log_std);
    v
}

fn set_flat(ac: &mut ActorCritic<f64>, p: &[f64]) {
    let na = ac.actor.num_params();
    let nc = ac.critic.num_params();
    ac.actor.params_mut().copy_from_slice(&p[..na]);
    ac.critic.params_mut().copy_from_slice(&p[na..na + nc]);
    ac.log_std.copy_from_slice(&p[na + nc..]);
}

fn check_actor_critic(algo: Algo, entropy_coef: f64) {
    let (d, a, rows) = (5, 3, 7);
    let mut config = PolicyConfig::paper(algo);
    config.hidden = MlpConfig::new(&[6, 6], Activation::Tanh);
    config.actor_head_gain = 1.0;
    config.entropy_coef = entropy_coef;
    let mut rng = stream(40, 0);
    let mut ac: ActorCritic<f64> = ActorCritic::new(d, a, &config, rows, &mut rng).unwrap();
    for (i, v) in ac.log_std.iter_mut().enumerate() {
        *v = 0.1 * i as f64 - 0.1;
    }
    let obs = randn(rows * d, 41);
    let u = randn(rows * a, 42);
    let adv = randn(rows, 43);
    let ret = randn(rows, 44);
    // Old log-probs chosen so that some ratios fall inside the clip range and some outside.
    let mut old = vec![0.0; rows];
    {
        let mu = ac.means(&obs, rows).to_vec();
        for b in 0..rows {
            let lp = gaussian::log_prob(&mu[b * a..(b + 1) * a], &ac.log_std, &u[b * a..(b + 1) * a]);
            old[b] = lp + [-0.5, -0.1, 0.05, 0.0, 0.4, -0.3, 0.12][b];
        }
    }
    let weight = 1.0 / rows as f64;
    ac.zero_grad();
    let (loss, _, _) = ac.accumulate_loss(config.loss(), &obs, &u, &old, &adv, &ret, rows, weight);
    let mut analytic = ac.g_actor.clone();
    analytic.extend_from_slice(&ac.g_critic);
    analytic.extend_from_slice(&ac.g_log_std);
    let base = flat(&ac);
    let mut probe = ac.clone();
    let numeric = numeric_grad(&base, |p| {
        set_flat(&mut probe, p);
        probe.zero_grad();
        probe.accumulate_loss(config.loss(), &obs, &u, &old, &adv, &ret, rows, weight).0
    });
    assert!(loss.is_finite());
    assert_close(&format!("{algo:?} loss, entropy {entropy_coef}"), &analytic, &numeric, 1e-5);
}

#[test]
fn ppo_clipped_surrogate_and_value_gradient() {
    check_actor_critic(Algo::Ppo, 0.0);
    check_actor_critic(Algo::Ppo, 0.01);
}

#[test]
fn a2c_loss_gradient() {
    check_actor_critic(Algo::A2c, 0.0);
    check_actor_critic(Algo::A2c, 0.01);
}

#[test]
fn gradient_clipping_caps_the_global_norm() {
    let mut adam = curio::nn::Adam::<f64>::new(AdamConfig { max_grad_norm: Some(0.5), ..AdamConfig::with_lr(0.1) }, 4);
    let mut p1 = [0.0; 2];
    let mut p2 = [0.0; 2];
    let mut g1 = [3.0, 0.0];
    let mut g2 = [0.0, 4.0];
    let norm = adam.step(&mut [(&mut p1[..], &mut g1[..]), (&mut p2[..], &mut g2[..])]);
    assert!((norm - 5.0).abs() < 1e-12);
    let clipped = (g1[0] * g1[0] + g2[1] * g2[1]).sqrt();
    assert!((clipped - 0.5).abs() < 1e-6, "clipped norm {clipped}");
    // Adam's first step moves every parameter with a non-zero gradient by ≈ lr.
    assert!((p1[0] + 0.1).abs() < 1e-6 && (p2[1] + 0.1).abs() < 1e-6 && p1[1] == 0.0);
}

/// RMSprop as `torch.optim.RMSprop` computes it (ε outside the square root, no bias
/// correction), over three steps in f64. dfdx is no reference here: its RMSprop puts ε inside
/// the root.
#[test]
fn rmsprop_matches_the_torch_update() {
    let (lr, alpha, eps) = (0.01, 0.99, 1e-5);
    let mut opt = curio::nn::Adam::<f64>::new(AdamConfig::rmsprop(lr, alpha, eps, None), 3);
    let mut p = [0.5, -1.0, 2.0];
    let (mut want, mut sq) = (p, [0.0; 3]);
    for step in 0..3 {
        let g: Vec<f64> = p.iter().enumerate().map(|(i, x)| x * x - 0.3 * i as f64 + step as f64 * 0.1).collect();
        for i in 0..3 {
            sq[i] = alpha * sq[i] + (1.0 - alpha) * g[i] * g[i];
            want[i] -= lr * g[i] / (sq[i].sqrt() + eps);
        }
        let mut g = g;
        opt.step(&mut [(&mut p[..], &mut g[..])]);
        for i in 0..3 {
            assert!((p[i] - want[i]).abs() < 1e-14, "step {step} parameter {i}: {} vs {}", p[i], want[i]);
        }
    }
    // A2C's paper configuration is this optimizer.
    let a2c = curio::nn::PolicyConfig::paper(curio::nn::Algo::A2c).adam;
    assert!(!a2c.bias_correction && a2c.beta1 == 0.0 && a2c.beta2 == 0.99 && a2c.max_grad_norm == Some(0.5));
}
