use curio::{Outcome, Simulator};
use curio_rapier::build;
use curio_sims::{MacroAction, TaskOptions, TaskProfile};

fn pp(o: usize, x: f32, y: f32, z: f32, yaw: f32) -> MacroAction { MacroAction::PickPlace { object: o, position: [x, y, z], yaw } }

fn main() {
    let task = std::env::args().nth(1).unwrap_or("push-away".into());
    let prof = if std::env::args().nth(2).as_deref() == Some("reference") { TaskProfile::Reference } else { TaskProfile::Paper };
    let mut sim = build(&task, &TaskOptions::profile(prof)).unwrap();
    let mut s = sim.start_state(3).unwrap();
    let h = std::f32::consts::FRAC_PI_2;
    let dz: f32 = std::env::args().nth(3).map(|v| v.parse().unwrap()).unwrap_or(0.3);
    let dr: f32 = std::env::args().nth(4).map(|v| v.parse().unwrap()).unwrap_or(0.6);
    let script = vec![pp(1, 0.45, 0.0, 0.1, 0.0), pp(2, 0.45, 0.0, 0.2, 0.0), pp(3, 0.64, 0.0, 0.25, h), pp(0, dr, 0.0, dz, 0.0)];
    let script = if std::env::var("SQ").is_ok() { let off: f32 = std::env::var("SQ").unwrap().parse().unwrap(); vec![pp(0, 0.6, 0.0, 0.1, 0.0), pp(1, 0.6 - off, 0.0, dz, 0.0)] } else { script };
    for (i, a) in script.iter().enumerate() {
        match sim.expand(&s, a, 0) {
            Outcome::Child(c) => { s = c; let o = s.obs(); println!("{i} steps {} target {:?} plank {:?} goal {}", s.settle_steps(), &o[0..3], &o[18..24], sim.is_goal(&s)); }
            Outcome::Infeasible(e) => { println!("{i} infeasible {e:?}"); return; }
        }
    }
}
