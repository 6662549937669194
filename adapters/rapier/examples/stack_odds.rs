//! How often a random PickPlace stacks a cube on three-stack, per profile: the physics behind
//! samples-to-goal (docs/search-efficiency.md). Prints P(two-stack | scattered start),
//! P(three-block tower | two-stack) and how far off-centre a dropped cube may land on another and
//! stay. `scripts/stack_odds_pybullet.py` measures the same on pybullet. Then, in the paper
//! profile, the last step of five-stack: P(five-block tower | four-block tower and a loose cube).
//!
//! `cargo run --release -p curio-rapier --example stack_odds`

use curio::{Outcome, Simulator};
use curio_sims::{MacroAction, Pose, Profile, TaskOptions};
use glam::Vec3;

/// Random raw actions expanded from `state`; the fraction whose child satisfies `hit` (on its
/// observation), and the fraction that was feasible.
fn odds<S: Simulator>(sim: &mut S, state: &S::State, n: usize, seed: u64, hit: impl Fn(&[f32]) -> bool) -> (f64, f64) {
    let (a, d) = (sim.spec().action_dim, sim.spec().obs_dim);
    let mut rng = curio::rng::stream(seed, 1);
    let (mut hits, mut feasible) = (0, 0);
    let mut obs = vec![0.0; d];
    for i in 0..n {
        let raw: Vec<f32> = (0..a).map(|_| curio::rng::uniform_f32(&mut rng, -1.0, 1.0)).collect();
        let m = sim.decode(state, &raw).expect("finite raw action");
        if let Outcome::Child(c) = sim.expand(state, &m, i as u64) {
            sim.observe(&c, &mut obs);
            hits += usize::from(hit(&obs));
            feasible += 1;
        }
    }
    (hits as f64 / n as f64, feasible as f64 / n as f64)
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
            two += odds(&mut sim, &s0, per, seed, |o| (0..3).any(|i| z(o, i) > 0.1)).0;
        }
        let at = |x: f32, y: f32, h: f32| Pose::from_translation(Vec3::new(x, y, h));
        let stack = sim.state_from_poses(&[at(0.55, 0.0, 0.05), at(0.55, 0.0, 0.15), at(-0.55, 0.0, 0.05)]).expect("two-stack");
        let three = odds(&mut sim, &stack, 20_000, 99, |o| (0..3).any(|i| z(o, i) > 0.2)).0;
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
    // Four towers at different bearings, the loose cube across the annulus from each; neat, and
    // staggered as the four-block towers a five-stack search keeps often are (each cube 1.7 cm
    // further out than the one below it, the top 5 cm off the bottom's axis).
    let options = TaskOptions::profile(Profile::Paper);
    let mut teleport = curio_rapier::build("five-stack", &options).expect("five-stack builds");
    let mut arm = curio_rapier::run::build_with_arm("five-stack", &options, None).expect("five-stack builds with the arm");
    let w = teleport.task().row_len();
    let at = |x: f32, y: f32, h: f32| Pose::from_translation(Vec3::new(x, y, h));
    let n = 20_000;
    for (label, stagger) in [("neat", 0.0f32), ("staggered", 0.017)] {
        let (mut by_teleport, mut by_arm, mut arm_feasible) = (0.0, 0.0, 0.0);
        for (i, th) in [0.3f32, 1.9, 3.4, 5.0].into_iter().enumerate() {
            let (x, y) = (0.55 * th.cos(), 0.55 * th.sin());
            let mut poses: Vec<Pose> =
                (0..4).map(|k| at(x + stagger * k as f32 * th.sin(), y - stagger * k as f32 * th.cos(), 0.05 + 0.1 * k as f32)).collect();
            poses.push(at(-x, -y, 0.05));
            let five = |o: &[f32]| (0..5).any(|c| o[w * c + 2] > 0.4);
            let four = teleport.state_from_poses(&poses).expect("a four-block tower");
            by_teleport += odds(&mut teleport, &four, n / 4, 7 + i as u64, five).0 / 4.0;
            let four = arm.state_from_poses(&poses).expect("a four-block tower");
            let (hit, feasible) = odds(&mut arm, &four, n / 4, 7 + i as u64, five);
            by_arm += hit / 4.0;
            arm_feasible += feasible / 4.0;
        }
        println!(
            "Paper: P(five-block tower | {label} four-block tower) = {by_teleport:.5} teleporting, {by_arm:.5} with the arm \
             ({:.0} % of its PickPlaces feasible; {n} actions from 4 towers)",
            100.0 * arm_feasible
        );
    }
}
