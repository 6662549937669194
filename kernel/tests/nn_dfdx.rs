//! The MLP engine, the curiosity loss, the PPO/A2C losses and DDPG's critic and actor losses (HER's
//! networks) against dfdx 0.13 (f64, `Cpu`) on the same weights and batch: loss, gradients and the
//! weights after one Adam step agree to 1e-5 relative (in practice to ~1e-12, both being f64).

use curio::nn::gaussian::{self, LN_2PI};
use curio::nn::loss::{LossMask, masked_mse};
use curio::nn::{Activation, ActorCritic, Algo, Ddpg, Init, Mlp, MlpConfig, MlpWork, PolicyConfig};
use curio::rng::{normal_f32, stream};
use dfdx::prelude::*;

type Tr = OwnedTape<f64, Cpu>;
const B: usize = 4;
const I: usize = 5;
const H1: usize = 7;
const H2: usize = 6;
const O: usize = 4;
const A: usize = 3;

fn randn(n: usize, seed: u64) -> Vec<f64> {
    let mut r = stream(seed, 0);
    (0..n).map(|_| normal_f32(&mut r) as f64).collect()
}

fn close(what: &str, ours: &[f64], theirs: &[f64]) {
    assert_eq!(ours.len(), theirs.len(), "{what}: lengths");
    for (i, (&a, &b)) in ours.iter().zip(theirs).enumerate() {
        let rel = (a - b).abs() / a.abs().max(b.abs()).max(1e-8);
        assert!(rel < 1e-5, "{what}[{i}]: curio {a:e} vs dfdx {b:e}");
    }
}

type Layers<const IN: usize, const OUT: usize> = (
    Tensor<Rank2<IN, H1>, f64, Cpu>,
    Tensor<Rank1<H1>, f64, Cpu>,
    Tensor<Rank2<H1, H2>, f64, Cpu>,
    Tensor<Rank1<H2>, f64, Cpu>,
    Tensor<Rank2<H2, OUT>, f64, Cpu>,
    Tensor<Rank1<OUT>, f64, Cpu>,
);

/// dfdx tensors holding `net`'s parameters (curio's input-major weight = dfdx's `IN × OUT`).
fn to_dfdx<const IN: usize, const OUT: usize>(dev: &Cpu, net: &Mlp<f64>) -> Layers<IN, OUT> {
    let l = |k: usize| (net.layer(k).0.to_vec(), net.layer(k).1.to_vec());
    let (w0, b0) = l(0);
    let (w1, b1) = l(1);
    let (w2, b2) = l(2);
    (
        dev.tensor_from_vec(w0, (Const::<IN>, Const::<H1>)),
        dev.tensor_from_vec(b0, (Const::<H1>,)),
        dev.tensor_from_vec(w1, (Const::<H1>, Const::<H2>)),
        dev.tensor_from_vec(b1, (Const::<H2>,)),
        dev.tensor_from_vec(w2, (Const::<H2>, Const::<OUT>)),
        dev.tensor_from_vec(b2, (Const::<OUT>,)),
    )
}

fn act<S: Shape>(t: Tensor<S, f64, Cpu, Tr>, a: Activation) -> Tensor<S, f64, Cpu, Tr> {
    match a {
        Activation::Tanh => t.tanh(),
        Activation::Relu => t.relu(),
        Activation::Identity => t,
    }
}

fn forward<const IN: usize, const OUT: usize>(
    x: Tensor<Rank2<B, IN>, f64, Cpu, Tr>,
    m: &Layers<IN, OUT>,
    a: Activation,
) -> Tensor<Rank2<B, OUT>, f64, Cpu, Tr> {
    let h = act(x.matmul(m.0.retaped::<Tr>()) + m.1.retaped::<Tr>().broadcast::<Rank2<B, H1>, _>(), a);
    let h = act(h.matmul(m.2.retaped::<Tr>()) + m.3.retaped::<Tr>().broadcast::<Rank2<B, H2>, _>(), a);
    h.matmul(m.4.retaped::<Tr>()) + m.5.retaped::<Tr>().broadcast::<Rank2<B, OUT>, _>()
}

fn flat<const IN: usize, const OUT: usize>(m: &Layers<IN, OUT>) -> Vec<f64> {
    let mut v = m.0.as_vec();
    for t in [m.1.as_vec(), m.2.as_vec(), m.3.as_vec(), m.4.as_vec(), m.5.as_vec()] {
        v.extend(t);
    }
    v
}

fn flat_grads<const IN: usize, const OUT: usize>(g: &Gradients<f64, Cpu>, m: &Layers<IN, OUT>) -> Vec<f64> {
    let mut v = g.get(&m.0).as_vec();
    for t in [g.get(&m.1).as_vec(), g.get(&m.2).as_vec(), g.get(&m.3).as_vec(), g.get(&m.4).as_vec(), g.get(&m.5).as_vec()] {
        v.extend(t);
    }
    v
}

fn dfdx_adam(lr: f64, eps: f64) -> dfdx::optim::AdamConfig {
    dfdx::optim::AdamConfig { lr, betas: [0.9, 0.999], eps, weight_decay: None }
}

/// RND/FD's masked MSE through an MLP, for each hidden activation.
#[test]
fn mlp_masked_mse_and_adam_match_dfdx() {
    let dev = Cpu::default();
    let mask = [0usize, 2, 3];
    for (k, a) in [Activation::Tanh, Activation::Relu, Activation::Identity].into_iter().enumerate() {
        let mut rng = stream(100 + k as u64, 0);
        let mut net: Mlp<f64> = Mlp::new(I, &MlpConfig::new(&[H1, H2], a), O, Init::Default, &mut rng).unwrap();
        let x = randn(B * I, 200 + k as u64);
        let t = randn(B * mask.len(), 300 + k as u64);

        // curio
        let mut work = MlpWork::new(&net, B);
        net.forward(&x, B, &mut work);
        let (o, d) = work.output_and_grad(B);
        let o = o.to_vec();
        let mut t_out = vec![0.0; B * O];
        for b in 0..B {
            for (i, &m) in mask.iter().enumerate() {
                t_out[b * O + m] = t[b * mask.len() + i];
            }
        }
        let loss = masked_mse(&o, &t_out, &LossMask::new(O, &mask).unwrap(), B, None, Some(d));
        let mut grads = vec![0.0; net.num_params()];
        net.backward(&x, B, &mut work, &mut grads, false);
        let before = net.clone();
        let mut adam = curio::nn::Adam::new(curio::nn::AdamConfig::with_lr(1e-2), net.num_params());
        adam.step(&mut [(net.params_mut(), &mut grads.clone()[..])]);

        // dfdx: the mask as 0/1 weights, the targets scattered into their output slots.
        let mut model: Layers<I, O> = to_dfdx(&dev, &before);
        let mut mw = vec![0.0; B * O];
        let mut tf = vec![0.0; B * O];
        for b in 0..B {
            for (i, &m) in mask.iter().enumerate() {
                mw[b * O + m] = 1.0;
                tf[b * O + m] = t[b * mask.len() + i];
            }
        }
        let mw = dev.tensor_from_vec(mw, (Const::<B>, Const::<O>));
        let tf = dev.tensor_from_vec(tf, (Const::<B>, Const::<O>));
        let xt = dev.tensor_from_vec(x.clone(), (Const::<B>, Const::<I>)).traced(model.alloc_grads());
        let out = forward(xt, &model, a);
        let l = ((out - tf) * mw).square().sum::<Rank0, _>() * (1.0 / (mask.len() * B) as f64);
        let l_val = l.array();
        let g = l.backward();
        let g_flat = flat_grads(&g, &model);
        let mut opt = dfdx::optim::Adam::new(&model, dfdx_adam(1e-2, 1e-8));
        opt.update(&mut model, &g).unwrap();

        close(&format!("{a:?} loss"), &[loss], &[l_val]);
        close(&format!("{a:?} gradients"), &grads, &g_flat);
        close(&format!("{a:?} weights after Adam"), net.params(), &flat(&model));
    }
}

type AcModel = (Layers<I, A>, Layers<I, 1>, Tensor<Rank1<A>, f64, Cpu>);

fn check_actor_critic(algo: Algo) {
    let dev = Cpu::default();
    let mut config = PolicyConfig::paper(algo);
    config.hidden = MlpConfig::new(&[H1, H2], Activation::Tanh);
    config.actor_head_gain = 1.0;
    // The step is compared with dfdx's Adam for both algorithms (A2C's own RMSprop is checked
    // against torch's formula in nn_grad: dfdx puts RMSprop's ε inside the root). dfdx's Adam has
    // no clipping; clipping is tested in nn_grad.
    config.adam = curio::nn::AdamConfig { eps: 1e-5, ..curio::nn::AdamConfig::with_lr(1e-2) };
    let mut rng = stream(500, 0);
    let mut ac: ActorCritic<f64> = ActorCritic::new(I, A, &config, B, &mut rng).unwrap();
    for (i, v) in ac.log_std.iter_mut().enumerate() {
        *v = 0.2 * i as f64 - 0.2;
    }
    let obs = randn(B * I, 501);
    let u = randn(B * A, 502);
    let adv = randn(B, 503);
    let ret = randn(B, 504);
    let mu = ac.means(&obs, B).to_vec();
    let offsets = [-0.5, 0.1, 0.0, 0.3];
    let old: Vec<f64> =
        (0..B).map(|b| gaussian::log_prob(&mu[b * A..(b + 1) * A], &ac.log_std, &u[b * A..(b + 1) * A]) + offsets[b]).collect();

    let mut model: AcModel = (to_dfdx(&dev, &ac.actor), to_dfdx(&dev, &ac.critic), dev.tensor_from_vec(ac.log_std.clone(), (Const::<A>,)));

    // curio
    ac.zero_grad();
    let (loss, _, _) = ac.accumulate_loss(config.loss(), &obs, &u, &old, &adv, &ret, B, 1.0 / B as f64);
    let mut ours = ac.g_actor.clone();
    ours.extend_from_slice(&ac.g_critic);
    ours.extend_from_slice(&ac.g_log_std);
    ac.step();

    // dfdx
    let x = dev.tensor_from_vec(obs.clone(), (Const::<B>, Const::<I>)).traced(model.alloc_grads());
    let xc = x.with_empty_tape();
    let mu = forward(x, &model.0, Activation::Tanh);
    let ut = dev.tensor_from_vec(u.clone(), (Const::<B>, Const::<A>));
    let inv_std = model.2.retaped::<Tr>().negate().exp().broadcast::<Rank2<B, A>, _>();
    let z = (mu - ut) * inv_std;
    let ls = model.2.retaped::<Tr>().broadcast::<Rank2<B, A>, _>();
    let logp = ((z.square() * 0.5 + ls) + 0.5 * LN_2PI).sum::<Rank1<B>, _>().negate();
    let old_t = dev.tensor_from_vec(old.clone(), (Const::<B>,));
    let adv_t = dev.tensor_from_vec(adv.clone(), (Const::<B>,));
    let ret_t = dev.tensor_from_vec(ret.clone(), (Const::<B>,));
    let action_loss = match algo {
        Algo::Ppo => {
            let ratio = (logp - old_t).exp();
            let s1 = ratio.with_empty_tape() * adv_t.clone();
            let s2 = ratio.clamp(0.8, 1.2) * adv_t;
            s1.minimum(s2).mean::<Rank0, _>().negate()
        }
        Algo::A2c => (logp * adv_t).mean::<Rank0, _>().negate(),
    };
    let v = forward(xc, &model.1, Activation::Tanh).reshape::<Rank1<B>>();
    let value_loss = (v - ret_t).square().mean::<Rank0, _>() * 0.5;
    let total = value_loss * 0.5 + action_loss;
    let total_val = total.array();
    let g = total.backward();
    let mut theirs = flat_grads(&g, &model.0);
    theirs.extend(flat_grads(&g, &model.1));
    theirs.extend(g.get(&model.2).as_vec());
    let mut opt = dfdx::optim::Adam::new(&model, dfdx_adam(1e-2, config.adam.eps));
    opt.update(&mut model, &g).unwrap();

    close(&format!("{algo:?} loss"), &[loss], &[total_val]);
    close(&format!("{algo:?} gradients"), &ours, &theirs);
    close(&format!("{algo:?} actor after Adam"), ac.actor.params(), &flat(&model.0));
    close(&format!("{algo:?} critic after Adam"), ac.critic.params(), &flat(&model.1));
    close(&format!("{algo:?} log-std after Adam"), &ac.log_std, &model.2.as_vec());
}

#[test]
fn ppo_loss_gradients_and_adam_match_dfdx() {
    check_actor_critic(Algo::Ppo);
}

#[test]
fn a2c_loss_gradients_and_adam_match_dfdx() {
    check_actor_critic(Algo::A2c);
}

/// DDPG's critic as dfdx tensors, its first layer split into the rows that multiply the state and
/// the rows that multiply the action: `[x, a] · W0 = x · Wx + a · Wa`, so the actor's loss
/// reaches μ(x) through the critic without a concatenation in the graph.
/// (dfdx's collections are tuples of at most six, hence the pair.)
type Critic = (
    (Tensor<Rank2<I, H1>, f64, Cpu>, Tensor<Rank2<A, H1>, f64, Cpu>),
    Tensor<Rank1<H1>, f64, Cpu>,
    Tensor<Rank2<H1, H2>, f64, Cpu>,
    Tensor<Rank1<H2>, f64, Cpu>,
    Tensor<Rank2<H2, 1>, f64, Cpu>,
    Tensor<Rank1<1>, f64, Cpu>,
);

fn critic_to_dfdx(dev: &Cpu, net: &Mlp<f64>) -> Critic {
    let (w0, b0) = net.layer(0);
    let (w1, b1) = net.layer(1);
    let (w2, b2) = net.layer(2);
    (
        (
            dev.tensor_from_vec(w0[..I * H1].to_vec(), (Const::<I>, Const::<H1>)),
            dev.tensor_from_vec(w0[I * H1..].to_vec(), (Const::<A>, Const::<H1>)),
        ),
        dev.tensor_from_vec(b0.to_vec(), (Const::<H1>,)),
        dev.tensor_from_vec(w1.to_vec(), (Const::<H1>, Const::<H2>)),
        dev.tensor_from_vec(b1.to_vec(), (Const::<H2>,)),
        dev.tensor_from_vec(w2.to_vec(), (Const::<H2>, Const::<1>)),
        dev.tensor_from_vec(b2.to_vec(), (Const::<1>,)),
    )
}

fn q_dfdx(
    x: Tensor<Rank2<B, I>, f64, Cpu, Tr>,
    a: Tensor<Rank2<B, A>, f64, Cpu, Tr>,
    c: &Critic,
    act_fn: Activation,
) -> Tensor<Rank1<B>, f64, Cpu, Tr> {
    let h = x.matmul(c.0.0.retaped::<Tr>()) + a.matmul(c.0.1.retaped::<Tr>()) + c.1.retaped::<Tr>().broadcast::<Rank2<B, H1>, _>();
    let h = act(h, act_fn);
    let h = act(h.matmul(c.2.retaped::<Tr>()) + c.3.retaped::<Tr>().broadcast::<Rank2<B, H2>, _>(), act_fn);
    (h.matmul(c.4.retaped::<Tr>()) + c.5.retaped::<Tr>().broadcast::<Rank2<B, 1>, _>()).reshape::<Rank1<B>>()
}

fn critic_flat(v: [Vec<f64>; 7]) -> Vec<f64> {
    v.into_iter().flatten().collect()
}

fn critic_params(c: &Critic) -> Vec<f64> {
    critic_flat([c.0.0.as_vec(), c.0.1.as_vec(), c.1.as_vec(), c.2.as_vec(), c.3.as_vec(), c.4.as_vec(), c.5.as_vec()])
}

fn critic_grads(g: &Gradients<f64, Cpu>, c: &Critic) -> Vec<f64> {
    critic_flat([
        g.get(&c.0.0).as_vec(),
        g.get(&c.0.1).as_vec(),
        g.get(&c.1).as_vec(),
        g.get(&c.2).as_vec(),
        g.get(&c.3).as_vec(),
        g.get(&c.4).as_vec(),
        g.get(&c.5).as_vec(),
    ])
}

fn ddpg(hidden: Activation, seed: u64) -> Ddpg<f64> {
    let mut rng = stream(seed, 0);
    let actor_cfg = MlpConfig { hidden: vec![H1, H2], hidden_act: hidden, out_act: Activation::Tanh };
    let actor: Mlp<f64> = Mlp::new(I, &actor_cfg, A, Init::Default, &mut rng).unwrap();
    let critic: Mlp<f64> = Mlp::new(I + A, &MlpConfig::new(&[H1, H2], hidden), 1, Init::Default, &mut rng).unwrap();
    let adam = curio::nn::AdamConfig::with_lr(1e-2);
    Ddpg::from_parts(actor, critic, adam, adam, B)
}

/// The critic's regression on fixed targets, for ReLU (what HER uses) and tanh hidden layers.
#[test]
fn ddpg_critic_loss_gradients_and_adam_match_dfdx() {
    let dev = Cpu::default();
    for (k, hidden) in [Activation::Relu, Activation::Tanh].into_iter().enumerate() {
        let mut d = ddpg(hidden, 600 + k as u64);
        let x = randn(B * I, 601 + k as u64);
        let a: Vec<f64> = randn(B * A, 602 + k as u64).iter().map(|v| v.tanh()).collect();
        let y = randn(B, 603 + k as u64);
        let mut model = critic_to_dfdx(&dev, &d.critic);

        let loss = d.critic_loss(&x, &a, &y, B);
        let ours = d.g_critic.clone();
        d.step_critic();

        let g0 = model.alloc_grads();
        let xt = dev.tensor_from_vec(x.clone(), (Const::<B>, Const::<I>)).traced(g0);
        let at = dev.tensor_from_vec(a.clone(), (Const::<B>, Const::<A>)).retaped::<Tr>();
        let yt = dev.tensor_from_vec(y.clone(), (Const::<B>,));
        let l = (q_dfdx(xt, at, &model, hidden) - yt).square().mean::<Rank0, _>();
        let l_val = l.array();
        let g = l.backward();
        let theirs = critic_grads(&g, &model);
        let mut opt = dfdx::optim::Adam::new(&model, dfdx_adam(1e-2, 1e-8));
        opt.update(&mut model, &g).unwrap();

        close(&format!("{hidden:?} critic loss"), &[loss], &[l_val]);
        close(&format!("{hidden:?} critic gradients"), &ours, &theirs);
        close(&format!("{hidden:?} critic after Adam"), d.critic.params(), &critic_params(&model));
    }
}

/// The actor's loss −mean Q(x, μ(x)) + l2 · mean μ², differentiated through the critic into the
/// actor only.
#[test]
fn ddpg_actor_loss_gradients_and_adam_match_dfdx() {
    let dev = Cpu::default();
    for (k, (hidden, l2)) in [(Activation::Relu, 1.0), (Activation::Tanh, 0.0), (Activation::Tanh, 0.5)].into_iter().enumerate() {
        let mut d = ddpg(hidden, 700 + k as u64);
        let x = randn(B * I, 701 + k as u64);
        let mut actor: Layers<I, A> = to_dfdx(&dev, &d.actor);
        let critic = critic_to_dfdx(&dev, &d.critic);
        let critic_before = d.critic.params().to_vec();

        let loss = d.actor_loss(&x, B, l2);
        let ours = d.g_actor.clone();
        d.step_actor();

        let xt = dev.tensor_from_vec(x.clone(), (Const::<B>, Const::<I>)).traced(actor.alloc_grads());
        let xc = xt.with_empty_tape();
        let mu = forward(xt, &actor, hidden).tanh();
        let penalty = mu.with_empty_tape().square().mean::<Rank0, _>() * l2;
        let q = q_dfdx(xc, mu, &critic, hidden);
        let l = q.mean::<Rank0, _>().negate() + penalty;
        let l_val = l.array();
        let g = l.backward();
        let theirs = flat_grads(&g, &actor);
        let mut opt = dfdx::optim::Adam::new(&actor, dfdx_adam(1e-2, 1e-8));
        opt.update(&mut actor, &g).unwrap();

        close(&format!("{hidden:?} l2 {l2} actor loss"), &[loss], &[l_val]);
        close(&format!("{hidden:?} l2 {l2} actor gradients"), &ours, &theirs);
        close(&format!("{hidden:?} l2 {l2} actor after Adam"), d.actor.params(), &flat(&actor));
        assert_eq!(d.critic.params(), &critic_before[..], "the actor's step leaves the critic alone");
    }
}
