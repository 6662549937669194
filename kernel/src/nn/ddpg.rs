//! DDPG's networks and losses (Lillicrap et al.; the HER paper's variant): a deterministic actor
//! μ(x) with a tanh output, a critic Q(x, a), their Polyak-averaged target copies, and the two
//! fused loss-and-backward passes. Kept generic over the scalar, apart from the agent that feeds
//! it ([`crate::baselines::Her`]), so the gradient tests can run the very same code in f64.
//!
//! `x` is whatever the actor conditions on, already normalised; HER passes the observation and
//! the goal side by side. The critic's input row is `[x, a]`.

use crate::checkpoint::{CheckpointError, Reader, Writer};
use crate::error::Error;
use crate::nn::act::Activation;
use crate::nn::adam::{Adam, AdamConfig};
use crate::nn::mlp::{Init, Mlp, MlpConfig, MlpWork};
use crate::nn::real::Real;
use crate::rng::PlanRng;

/// Actor, critic, their targets, gradients, optimisers and workspaces for batches of up to
/// [`Ddpg::rows`] rows, all sized at construction.
#[derive(Debug, Clone)]
pub struct Ddpg<T: Real = f32> {
    /// μ(x): `input_dim` → `action_dim`, ReLU hidden layers, tanh output.
    pub actor: Mlp<T>,
    /// Q(x, a): `input_dim + action_dim` → 1, ReLU hidden layers, linear output.
    pub critic: Mlp<T>,
    /// The actor the critic's targets act with (Polyak average of [`Ddpg::actor`]).
    pub actor_target: Mlp<T>,
    /// The critic the targets bootstrap from (Polyak average of [`Ddpg::critic`]).
    pub critic_target: Mlp<T>,
    /// Adam over the actor's parameters.
    pub actor_adam: Adam<T>,
    /// Adam over the critic's parameters.
    pub critic_adam: Adam<T>,
    /// Gradient of the actor loss with respect to the actor's parameters.
    pub g_actor: Vec<T>,
    /// Gradient of the critic loss with respect to the critic's parameters.
    pub g_critic: Vec<T>,
    input_dim: usize,
    action_dim: usize,
    rows: usize,
    aw: MlpWork<T>,
    cw: MlpWork<T>,
    taw: MlpWork<T>,
    tcw: MlpWork<T>,
    /// Critic input rows `[x, a]`.
    critic_in: Vec<T>,
    /// Target critic input rows `[x', μ'(x')]`.
    target_in: Vec<T>,
}

impl<T: Real> Ddpg<T> {
    /// Fresh networks (PyTorch's default init, as the HER paper's PyTorch ports use) with the
    /// targets equal to them and workspaces for `rows` rows.
    pub fn new(
        input_dim: usize,
        action_dim: usize,
        hidden: &[usize],
        actor_adam: AdamConfig,
        critic_adam: AdamConfig,
        rows: usize,
        rng: &mut PlanRng,
    ) -> Result<Self, Error> {
        if rows == 0 {
            return Err(Error::InvalidConfig("DDPG needs batches of at least one row".into()));
        }
        let actor_cfg = MlpConfig { hidden: hidden.to_vec(), hidden_act: Activation::Relu, out_act: Activation::Tanh };
        let actor = Mlp::new(input_dim, &actor_cfg, action_dim, Init::Default, rng)?;
        let critic = Mlp::new(input_dim + action_dim, &MlpConfig::new(hidden, Activation::Relu), 1, Init::Default, rng)?;
        Ok(Self::from_parts(actor, critic, actor_adam, critic_adam, rows))
    }

    /// Assembles DDPG from an actor and a critic (for tests); the targets start as copies.
    ///
    /// # Panics
    /// If the critic's input is not the actor's input plus its output, or it has more than one
    /// output.
    pub fn from_parts(actor: Mlp<T>, critic: Mlp<T>, actor_adam: AdamConfig, critic_adam: AdamConfig, rows: usize) -> Self {
        let (input_dim, action_dim) = (actor.input_dim(), actor.output_dim());
        assert_eq!(critic.input_dim(), input_dim + action_dim, "critic input is [x, a]");
        assert_eq!(critic.output_dim(), 1, "critic has one output");
        Self {
            aw: MlpWork::new(&actor, rows),
            cw: MlpWork::new(&critic, rows),
            taw: MlpWork::new(&actor, rows),
            tcw: MlpWork::new(&critic, rows),
            g_actor: vec![T::ZERO; actor.num_params()],
            g_critic: vec![T::ZERO; critic.num_params()],
            actor_adam: Adam::new(actor_adam, actor.num_params()),
            critic_adam: Adam::new(critic_adam, critic.num_params()),
            critic_in: vec![T::ZERO; rows * (input_dim + action_dim)],
            target_in: vec![T::ZERO; rows * (input_dim + action_dim)],
            actor_target: actor.clone(),
            critic_target: critic.clone(),
            actor,
            critic,
            input_dim,
            action_dim,
            rows,
        }
    }

    /// Largest batch the workspaces hold.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Width of the actor's input.
    pub fn input_dim(&self) -> usize {
        self.input_dim
    }

    /// Width of an action.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// μ(x) for `rows` input rows.
    pub fn act(&mut self, x: &[T], rows: usize) -> &[T] {
        self.actor.forward(x, rows, &mut self.aw)
    }

    /// Q(x, a) for `rows` rows into `out`.
    pub fn q(&mut self, x: &[T], actions: &[T], rows: usize, out: &mut [T]) {
        let (i, a) = (self.input_dim, self.action_dim);
        interleave(&mut self.critic_in, x, actions, rows, i, a);
        let q = self.critic.forward(&self.critic_in[..rows * (i + a)], rows, &mut self.cw);
        out[..rows].copy_from_slice(q);
    }

    /// The critic's bootstrapped targets `clamp(r + γ (1 − done) Q'(x', μ'(x')), lo, hi)` into
    /// `targets`. Clipping to `[lo, hi]`, the range of returns the reward can produce, only
    /// removes the targets' extrapolation error; it must contain every reachable return, or it
    /// erases what the critic should learn (the released HER's mistake: clipped at 0 while its
    /// rewards were positive).
    #[allow(clippy::too_many_arguments)]
    pub fn targets(&mut self, next_x: &[T], rewards: &[T], done: &[T], rows: usize, gamma: T, lo: T, hi: T, targets: &mut [T]) {
        let (i, a) = (self.input_dim, self.action_dim);
        let mu = self.actor_target.forward(next_x, rows, &mut self.taw);
        interleave(&mut self.target_in, next_x, mu, rows, i, a);
        let q = self.critic_target.forward(&self.target_in[..rows * (i + a)], rows, &mut self.tcw);
        for b in 0..rows {
            let y = rewards[b] + gamma * (T::ONE - done[b]) * q[b];
            targets[b] = y.max(lo).min(hi);
        }
    }

    /// The critic's loss `mean_b (Q(x_b, a_b) − y_b)²` against fixed `targets`, with its gradient
    /// written into [`Ddpg::g_critic`] (overwritten). Returns the loss.
    pub fn critic_loss(&mut self, x: &[T], actions: &[T], targets: &[T], rows: usize) -> T {
        let (i, a) = (self.input_dim, self.action_dim);
        interleave(&mut self.critic_in, x, actions, rows, i, a);
        let input = &self.critic_in[..rows * (i + a)];
        self.critic.forward(input, rows, &mut self.cw);
        let inv = T::ONE / T::from_f64(rows as f64);
        let two = T::from_f64(2.0);
        let mut loss = T::ZERO;
        {
            let (q, d) = self.cw.output_and_grad(rows);
            for b in 0..rows {
                let e = q[b] - targets[b];
                loss += e * e;
                d[b] = two * e * inv;
            }
        }
        self.critic.backward(input, rows, &mut self.cw, &mut self.g_critic, false);
        loss * inv
    }

    /// The actor's loss `−mean_b Q(x_b, μ(x_b)) + action_l2 · mean_{b,j} μ(x_b)_j²` (the HER
    /// paper's action penalty keeps the pre-tanh outputs from saturating), with its gradient
    /// written into [`Ddpg::g_actor`] (overwritten); the critic's parameters are not touched.
    /// Returns the loss.
    pub fn actor_loss(&mut self, x: &[T], rows: usize, action_l2: T) -> T {
        let (i, a) = (self.input_dim, self.action_dim);
        let mu = self.actor.forward(x, rows, &mut self.aw);
        interleave(&mut self.critic_in, x, mu, rows, i, a);
        let input = &self.critic_in[..rows * (i + a)];
        self.critic.forward(input, rows, &mut self.cw);
        let inv = T::ONE / T::from_f64(rows as f64);
        let mut loss = T::ZERO;
        {
            let (q, d) = self.cw.output_and_grad(rows);
            for b in 0..rows {
                loss -= q[b];
                d[b] = -inv;
            }
        }
        loss *= inv;
        let dx = self.critic.backward_input(input, rows, &mut self.cw, None, false);
        let l2_scale = action_l2 * inv / T::from_f64(a as f64);
        let two = T::from_f64(2.0);
        let mut penalty = T::ZERO;
        {
            let (mu, d_mu) = self.aw.output_and_grad(rows);
            for b in 0..rows {
                for j in 0..a {
                    let m = mu[b * a + j];
                    penalty += m * m;
                    d_mu[b * a + j] = dx[b * (i + a) + i + j] + two * l2_scale * m;
                }
            }
        }
        self.actor.backward(x, rows, &mut self.aw, &mut self.g_actor, false);
        loss + l2_scale * penalty
    }

    /// One Adam step of the critic on [`Ddpg::g_critic`].
    pub fn step_critic(&mut self) {
        self.critic_adam.step(&mut [(self.critic.params_mut(), &mut self.g_critic[..])]);
    }

    /// One Adam step of the actor on [`Ddpg::g_actor`].
    pub fn step_actor(&mut self) {
        self.actor_adam.step(&mut [(self.actor.params_mut(), &mut self.g_actor[..])]);
    }

    /// Moves the targets towards the networks: `target ← polyak · target + (1 − polyak) · net`.
    pub fn update_targets(&mut self, polyak: T) {
        let keep = polyak;
        let take = T::ONE - polyak;
        for (t, &p) in self.actor_target.params_mut().iter_mut().zip(self.actor.params()) {
            *t = keep * *t + take * p;
        }
        for (t, &p) in self.critic_target.params_mut().iter_mut().zip(self.critic.params()) {
            *t = keep * *t + take * p;
        }
    }
}

impl Ddpg<f32> {
    /// Appends what training changes — the four networks' parameters and both optimisers'
    /// step counts and moments — so a checkpointed agent ([`crate::baselines::Her`]) goes on
    /// learning exactly where it was. Workspaces and gradients are not saved: every pass
    /// overwrites them before reading.
    pub(crate) fn write_state(&self, w: &mut Writer) {
        for net in [&self.actor, &self.critic, &self.actor_target, &self.critic_target] {
            w.f32s(net.params());
        }
        for adam in [&self.actor_adam, &self.critic_adam] {
            let (t, m, v) = adam.state();
            w.u32(t);
            w.f32s(m);
            w.f32s(v);
        }
    }

    /// Reads what [`Ddpg::write_state`] wrote into networks built with the saved shapes. Every
    /// length is checked before anything changes, so a refused read leaves `self` as it was.
    pub(crate) fn read_state(&mut self, r: &mut Reader<'_>) -> Result<(), CheckpointError> {
        let sized = |v: Vec<f32>, n: usize, what: &str| {
            if v.len() == n { Ok(v) } else { Err(CheckpointError::Corrupt(format!("{what}: {} parameters, the network has {n}", v.len()))) }
        };
        let (na, nc) = (self.actor.num_params(), self.critic.num_params());
        let actor = sized(r.f32s("actor parameters")?, na, "actor parameters")?;
        let critic = sized(r.f32s("critic parameters")?, nc, "critic parameters")?;
        let actor_target = sized(r.f32s("target actor parameters")?, na, "target actor parameters")?;
        let critic_target = sized(r.f32s("target critic parameters")?, nc, "target critic parameters")?;
        let mut adams = Vec::with_capacity(2);
        for (n, what) in [(na, "actor optimiser"), (nc, "critic optimiser")] {
            let t = r.u32(what)?;
            let m = sized(r.f32s(what)?, n, what)?;
            let v = sized(r.f32s(what)?, n, what)?;
            adams.push((t, m, v));
        }
        self.actor.params_mut().copy_from_slice(&actor);
        self.critic.params_mut().copy_from_slice(&critic);
        self.actor_target.params_mut().copy_from_slice(&actor_target);
        self.critic_target.params_mut().copy_from_slice(&critic_target);
        for (adam, (t, m, v)) in [&mut self.actor_adam, &mut self.critic_adam].into_iter().zip(&adams) {
            // The lengths were checked above, so this cannot refuse.
            let fits = adam.set_state(*t, m, v);
            debug_assert!(fits);
        }
        Ok(())
    }
}

/// Writes rows `[x_b, a_b]` (`i + a` wide) into `dst`.
fn interleave<T: Real>(dst: &mut [T], x: &[T], actions: &[T], rows: usize, i: usize, a: usize) {
    for b in 0..rows {
        let row = &mut dst[b * (i + a)..(b + 1) * (i + a)];
        row[..i].copy_from_slice(&x[b * i..(b + 1) * i]);
        row[i..].copy_from_slice(&actions[b * a..(b + 1) * a]);
    }
}
