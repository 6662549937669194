//! DDPG's hand-written backward passes (HER's networks) against central finite differences in
//! f64: the MLP's input gradient, the critic's loss against fixed targets, the actor's loss
//! through the critic, and the targets' clipping to the returns the reward allows.

use curio::nn::{Activation, AdamConfig, Backend, Ddpg, Init, Mlp, MlpConfig, MlpWork};
mod gradcheck;

use curio::rng::stream;
use gradcheck::{assert_close, numeric_grad, randn};

// Tanh hidden layers: ReLU's kinks make central differences unreliable at a few points, and the
// backward code does not depend on the activation beyond `Activation::backprop` (checked for
// every activation in nn_grad.rs).
const ROWS: usize = 5;
const X: usize = 4;
const A: usize = 3;

fn nets(seed: u64) -> Ddpg<f64> {
    let mut rng = stream(seed, 1);
    let actor_cfg = MlpConfig { hidden: vec![7, 6], hidden_act: Activation::Tanh, out_act: Activation::Tanh };
    let actor: Mlp<f64> = Mlp::new(X, &actor_cfg, A, Init::Default, &mut rng).unwrap();
    let critic: Mlp<f64> = Mlp::new(X + A, &MlpConfig::new(&[8, 5], Activation::Tanh), 1, Init::Default, &mut rng).unwrap();
    Ddpg::from_parts(actor, critic, AdamConfig::with_lr(1e-3), AdamConfig::with_lr(1e-3), ROWS)
}

#[test]
fn mlp_input_gradient_matches_finite_differences() {
    for (k, act) in [Activation::Tanh, Activation::Identity].into_iter().enumerate() {
        for backend in [Backend::Hand, Backend::Faer] {
            let mut rng = stream(30 + k as u64, 1);
            let cfg = MlpConfig { hidden: vec![6, 5], hidden_act: act, out_act: Activation::Tanh };
            let mut net: Mlp<f64> = Mlp::new(7, &cfg, 3, Init::Default, &mut rng).unwrap();
            net.set_backend(backend);
            let x = randn(ROWS * 7, 40 + k as u64);
            let w = randn(ROWS * 3, 50 + k as u64);
            // L = Σ w ⊙ net(x).
            let loss = |net: &Mlp<f64>, x: &[f64]| {
                let mut work = MlpWork::new(net, ROWS);
                net.forward(x, ROWS, &mut work).iter().zip(&w).map(|(o, w)| o * w).sum::<f64>()
            };
            let mut work = MlpWork::new(&net, ROWS);
            net.forward(&x, ROWS, &mut work);
            work.output_and_grad(ROWS).1.copy_from_slice(&w);
            let mut grads = vec![0.0; net.num_params()];
            let dx = net.backward_input(&x, ROWS, &mut work, Some(&mut grads), false).to_vec();
            assert_close(&format!("d/dx {act:?} {backend:?}"), &dx, &numeric_grad(&x, |p| loss(&net, p)), 1e-6);
            let base = net.params().to_vec();
            let numeric = numeric_grad(&base, |p| {
                let mut n2 = net.clone();
                n2.params_mut().copy_from_slice(p);
                loss(&n2, &x)
            });
            assert_close(&format!("d/dparams {act:?} {backend:?}"), &grads, &numeric, 1e-6);
            // Without parameter gradients the input gradient is the same.
            net.forward(&x, ROWS, &mut work);
            work.output_and_grad(ROWS).1.copy_from_slice(&w);
            assert_eq!(net.backward_input(&x, ROWS, &mut work, None, false), &dx[..]);
        }
    }
}

#[test]
fn critic_loss_gradient_matches_finite_differences() {
    let mut d = nets(1);
    let x = randn(ROWS * X, 2);
    let a: Vec<f64> = randn(ROWS * A, 3).iter().map(|v| v.tanh()).collect();
    let y = randn(ROWS, 4);
    let loss = d.critic_loss(&x, &a, &y, ROWS);
    let analytic = d.g_critic.clone();
    let base = d.critic.params().to_vec();
    let numeric = numeric_grad(&base, |p| {
        let mut d2 = d.clone();
        d2.critic.params_mut().copy_from_slice(p);
        d2.critic_loss(&x, &a, &y, ROWS)
    });
    assert_close("critic", &analytic, &numeric, 1e-6);
    // The loss is the mean squared error of Q against the targets.
    let mut q = vec![0.0; ROWS];
    d.q(&x, &a, ROWS, &mut q);
    let mse = q.iter().zip(&y).map(|(q, y)| (q - y).powi(2)).sum::<f64>() / ROWS as f64;
    assert!((loss - mse).abs() < 1e-12);
}

#[test]
fn actor_loss_gradient_matches_finite_differences() {
    for l2 in [0.0, 1.0] {
        let mut d = nets(5);
        let x = randn(ROWS * X, 6);
        let loss = d.actor_loss(&x, ROWS, l2);
        let analytic = d.g_actor.clone();
        let critic_before = d.critic.params().to_vec();
        let base = d.actor.params().to_vec();
        let numeric = numeric_grad(&base, |p| {
            let mut d2 = d.clone();
            d2.actor.params_mut().copy_from_slice(p);
            d2.actor_loss(&x, ROWS, l2)
        });
        assert_close(&format!("actor, action_l2 {l2}"), &analytic, &numeric, 1e-6);
        assert_eq!(d.critic.params(), &critic_before[..], "the actor's loss leaves the critic alone");
        // −mean Q(x, μ(x)) + l2 · mean μ².
        let mu = d.act(&x, ROWS).to_vec();
        let mut q = vec![0.0; ROWS];
        d.q(&x, &mu, ROWS, &mut q);
        let expect = -q.iter().sum::<f64>() / ROWS as f64 + l2 * mu.iter().map(|m| m * m).sum::<f64>() / (ROWS * A) as f64;
        assert!((loss - expect).abs() < 1e-12, "{loss} vs {expect}");
    }
}

#[test]
fn targets_bootstrap_unless_done_and_stay_in_the_reward_s_range() {
    let mut d = nets(7);
    let gamma = 0.98;
    let (lo, hi) = (-1.0 / (1.0 - gamma), 0.0);
    let next_x = randn(ROWS * X, 8);
    // Q'(x', μ'(x')) as the target networks give it.
    let mu: Vec<f64> = {
        let mut t = d.clone();
        std::mem::swap(&mut t.actor, &mut t.actor_target);
        t.act(&next_x, ROWS).to_vec()
    };
    let mut q = vec![0.0; ROWS];
    let mut t = d.clone();
    std::mem::swap(&mut t.critic, &mut t.critic_target);
    t.q(&next_x, &mu, ROWS, &mut q);
    let rewards = [-1.0, -1.0, 0.0, -1.0, 0.0];
    let done = [0.0, 0.0, 1.0, 0.0, 1.0];
    let mut y = vec![0.0; ROWS];
    d.targets(&next_x, &rewards, &done, ROWS, gamma, lo, hi, &mut y);
    for b in 0..ROWS {
        let raw = rewards[b] + gamma * (1.0 - done[b]) * q[b];
        assert_eq!(y[b], raw.clamp(lo, hi), "row {b}");
    }
    assert_eq!((y[2], y[4]), (0.0, 0.0), "a met goal's target is its reward");
    // A critic that overestimates is clipped to the best return, 0, and never beyond the worst.
    d.critic_target.params_mut().iter_mut().for_each(|p| *p = 0.0);
    let last = d.critic_target.num_params() - 1;
    d.critic_target.params_mut()[last] = 1e3;
    d.targets(&next_x, &rewards, &[0.0; ROWS], ROWS, gamma, lo, hi, &mut y);
    assert!(y.iter().all(|&v| v == 0.0), "{y:?}");
    d.critic_target.params_mut()[last] = -1e6;
    d.targets(&next_x, &rewards, &[0.0; ROWS], ROWS, gamma, lo, hi, &mut y);
    assert!(y.iter().all(|&v| v == lo), "{y:?}");
}

#[test]
fn polyak_moves_the_targets_by_one_minus_polyak() {
    let mut d = nets(9);
    let before = d.actor_target.params().to_vec();
    d.actor.params_mut().iter_mut().for_each(|p| *p += 1.0);
    d.update_targets(0.95);
    for (t, b) in d.actor_target.params().iter().zip(&before) {
        assert!((t - (b + 0.05)).abs() < 1e-12);
    }
}
