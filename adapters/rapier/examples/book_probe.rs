use curio::{Outcome, Simulator};
use curio_rapier::build;
use curio_sims::{MacroAction, TaskOptions, TaskProfile, Physics};

fn pp(o: usize, x: f32, y: f32, z: f32) -> MacroAction { MacroAction::PickPlace { object: o, position: [x, y, z], yaw: 0.0 } }

fn main() {
    let prof = if std::env::args().nth(1).as_deref() == Some("reference") { TaskProfile::Reference } else { TaskProfile::Paper };
    let mut sim = build("bookshelf", &TaskOptions::profile(prof)).unwrap();
    let mut s = sim.start_state(3).unwrap();
    let l = MacroAction::Link { a: 0, b: 1 };
    let tipz: f32 = std::env::args().nth(2).map(|v| v.parse().unwrap()).unwrap_or(0.58);
    let script = vec![
        pp(0, 0.0, -0.45, 0.1), pp(1, 0.04, -0.645, 0.1), l.clone(), pp(1, 0.04, -0.45, 0.1), l.clone(),
        pp(1, 0.04, -0.645, 0.1), l.clone(), pp(1, 0.04, -0.45, 0.1), l.clone(), pp(1, 0.04, -0.60, 0.1), l.clone(),
        pp(0, 0.0, -0.45, tipz),
    ];
    for (i, a) in script.iter().enumerate() {
        sim.load(&s);
        let d = sim.world().distance(sim.task().objects[0], sim.task().objects[1]);
        match sim.expand(&s, a, 0) {
            Outcome::Child(c) => { s = c; let o = s.obs(); println!("{i} {a:?} dist-before {d:.4} steps {} rod0 {:?} rod1 {:?} book {:?} links {:?} goal {}", s.settle_steps(), &o[0..3], &o[6..9], &o[12..15], &o[18..22], sim.is_goal(&s)); }
            Outcome::Infeasible(e) => { println!("{i} {a:?} infeasible {e:?} dist {d}"); return; }
        }
    }
}
