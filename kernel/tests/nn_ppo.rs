//! The actor-critic policies learn: on a contextual bandit (reward peaks at an action that depends
//! on the observation) the mean reward of later rollouts rises well above the first one's.

use curio::nn::{ActorCriticPolicy, Algo, PolicyConfig};
use curio::rng::{stream, uniform_f32};
use curio::{Feedback, Policy, SimSpec};

/// Runs `updates` rollouts of 1024 one-step episodes in batches of 128; returns the mean reward
/// of each rollout.
fn run(algo: Algo, updates: usize, seed: u64) -> Vec<f64> {
    let spec = SimSpec::new(2, 1);
    let mut p = ActorCriticPolicy::new(&spec, PolicyConfig::paper(algo), seed).unwrap();
    p.reserve(&spec, 128);
    let mut rng = stream(seed, 1);
    let mut env = stream(seed, 2);
    let mut obs = vec![0.0f32; 128 * 2];
    let mut act = vec![0.0f32; 128];
    let mut rew = vec![0.0f32; 128];
    let feasible = vec![false; 128]; // one-step episodes: the return is the reward
    let mut means = Vec::new();
    let mut sum = 0.0;
    for batch in 0..updates * 8 {
        obs.iter_mut().for_each(|o| *o = uniform_f32(&mut env, -1.0, 1.0));
        p.act(&obs, &mut act, &mut rng);
        for i in 0..128 {
            let best = 0.5 + 0.5 * obs[2 * i];
            rew[i] = -(act[i] - best).powi(2);
            sum += rew[i] as f64;
        }
        p.feedback(Feedback { obs_dim: 2, rewards: &rew, next_obs: &obs, feasible: &feasible }, &mut rng);
        if batch % 8 == 7 {
            means.push(sum / 1024.0);
            sum = 0.0;
            assert_eq!(p.stats().updates as usize, means.len());
        }
    }
    means
}

#[test]
fn ppo_learns_a_contextual_bandit() {
    let m = run(Algo::Ppo, 40, 7);
    let first = m[0];
    let last = m[m.len() - 5..].iter().sum::<f64>() / 5.0;
    println!("PPO mean reward: first rollout {first:.3}, last five {last:.3}");
    // σ = 1 at the start: E[r] ≈ −(1 + E[best²]) ≈ −1.33. Measured with this seed: last five
    // ≈ −0.19 (σ shrinks and the mean tracks the context).
    assert!(first < -1.1, "first {first}");
    assert!(last > -0.7, "PPO did not learn: first {first}, last {last}");
}

#[test]
fn a2c_learns_a_contextual_bandit() {
    let m = run(Algo::A2c, 40, 8);
    let first = m[0];
    let last = m[m.len() - 5..].iter().sum::<f64>() / 5.0;
    println!("A2C mean reward: first rollout {first:.3}, last five {last:.3}");
    // One step per 1024 samples learns far slower than PPO's 32; it must still improve.
    assert!(last > first + 0.02, "A2C did not improve: first {first}, last {last}");
}

#[test]
fn same_seed_same_actions() {
    assert_eq!(run(Algo::Ppo, 2, 3), run(Algo::Ppo, 2, 3));
    assert_ne!(run(Algo::Ppo, 2, 3), run(Algo::Ppo, 2, 4));
}
