//! How often a random PickPlace stacks a cube on three-stack, per profile: the physics behind
//! samples-to-goal (docs/search-efficiency.md). Prints P(two-stack | scattered start),
//! P(three-block tower | two-stack) and how far off-centre a dropped cube may land on another and
//! stay. `scripts/stack_odds_pybullet.py` measures the same on pybullet.
//!
//! `cargo run --release -p curio-rapier --example stack_odds`

use curio::{Outcome, Simulator};
use curio_rapier::RapierSim;
use curio_sims::{MacroAction, Pose, Profile, TaskOptions};
use glam::Vec3;

/// Random raw actions expanded from `state`; the fraction whose child satisfies `hit`.
fn odds(sim: &mut RapierSim, state: &<RapierSim as Simulator>::State, n: usize, seed: u64, hit: impl Fn(&[f32]) -> bool) -> f64 {
    let a = sim.spec().action_dim;
    let mut rng = curio::rng::stream(seed, 1);
    let mut hits = 0;
    for i in 0..n {
        let raw: Vec<f32> = (0..a).map(|_| curio::rng::uniform_f32(&mut rng, -1.0, 1.0)).collect();
        let m = sim.decode(state, &raw).expect("finite raw action");
        if let Outcome::Child(c) = sim.expand(state, &m, i as u64) {
            hits += usize::from(hit(c.obs()));
        }
    }
    hits as f64 / n as f64
}

fn main() {
    for profile in [Profile::Reference, Profile::Paper] {
        let mut sim = curio_rapier::build("three-stack", &TaskOptions::profile(profile)).expect("three-stack builds");
        let w = sim.task().row_len();
        let z = move |o: &[f32], i: usize| o[w * i + 2];
        let (starts, per) = (50, 200);
        let mut two = 0.0;
        for seed in 0..starts {
            let s0 = sim.start_state(seed).expect("start state");
            two += odds(&mut sim, &s0, per, seed, |o| (0..3).any(|i| z(o, i) > 0.1));
        }
        let at = |x: f32, y: f32, h: f32| Pose::from_translation(Vec3::new(x, y, h));
        let stack = sim.state_from_poses(&[at(0.55, 0.0, 0.05), at(0.55, 0.0, 0.15), at(-0.55, 0.0, 0.05)]).expect("two-stack");
        let three = odds(&mut sim, &stack, 20_000, 99, |o| (0..3).any(|i| z(o, i) > 0.2));
        println!(
            "{profile:?}: P(two-stack | scattered) = {:.4} ({} starts x {per}), P(three-block tower | two-stack) = {three:.4} (20000)",
            two / starts as f64,
            starts
        );
        let base = sim.state_from_poses(&[at(0.55, 0.0, 0.05), at(-0.55, 0.0, 0.05), at(0.0, 0.55, 0.05)]).expect("scattered");
        for h in [0.3f32, 0.7] {
            let mut line = format!("  cube dropped from {h} m onto another, yaw 0.3, offset (cm) kept:");
            for dx in [2.5f32, 3.0, 3.5, 4.0, 4.5, 5.0] {
                let m = MacroAction::PickPlace { object: 1, position: [0.55 + dx / 100.0, 0.0, h], yaw: 0.3 };
                let kept = matches!(sim.expand(&base, &m, 1), Outcome::Child(c) if z(c.obs(), 1) > 0.1);
                line += &format!(" {dx}:{}", if kept { "yes" } else { "no" });
            }
            println!("{line}");
        }
    }
}
