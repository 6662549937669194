//! Helpers the scripted-plan tests share (with and without the arm).

use curio::{Outcome, Simulator};
use curio_rapier::RapierWorld;
use curio_sims::{Expander, MacroAction, ManipSim, ManipState, Pose};
use glam::Vec3;

/// A node's state on rapier.
pub type State = ManipState<curio_rapier::Snapshot>;

/// PickPlace of `object` to `(x, y, z)` with `yaw`.
pub fn pp(object: usize, x: f32, y: f32, z: f32, yaw: f32) -> MacroAction {
    MacroAction::PickPlace { object, position: [x, y, z], yaw }
}

/// A pose at `(x, y, z)`, no rotation.
pub fn at(x: f32, y: f32, z: f32) -> Pose {
    Pose::from_translation(Vec3::new(x, y, z))
}

/// Expands `script` from `start` (seed = step index); every step must be feasible.
pub fn run<E: Expander>(sim: &mut ManipSim<RapierWorld, E>, start: &State, script: &[MacroAction]) -> State {
    let mut s = start.clone();
    for (i, a) in script.iter().enumerate() {
        s = match sim.expand(&s, a, i as u64) {
            Outcome::Child(c) => c,
            Outcome::Infeasible(why) => panic!("{}: step {i} {a:?} infeasible: {why:?}", sim.task().name),
        };
    }
    s
}
