use curio::{Outcome, Simulator};
use curio_rapier::build;
use curio_sims::{MacroAction, TaskOptions, TaskProfile, Physics};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let ncubes: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(5);
    let mut sim = build("launch-block", &TaskOptions::profile(TaskProfile::Paper)).unwrap();
    let mut s = sim.start_state(1).unwrap();
    println!("start steps {} obs {:?}", s.settle_steps(), &s.obs()[30..]);
    let spots = [(0.50f32, -0.1f32), (0.50, 0.0), (0.50, 0.1), (0.58, -0.05), (0.58, 0.05)];
    for i in 0..ncubes {
        let a = MacroAction::PickPlace { object: i, position: [spots[i].0, spots[i].1, 0.7], yaw: 0.0 };
        s = match sim.expand(&s, &a, 0) { Outcome::Child(c) => c, Outcome::Infeasible(e) => panic!("{e:?}") };
        let o = s.obs();
        println!("cube {i}: steps {} cube z {:.3} hinge {:.4} red {:?}", s.settle_steps(), o[6*i+2], o[36], &o[30..33]);
    }
    sim.load(&s);
    let w = sim.world();
    for b in 0..w.body_count() { println!("body {b} {:?}", w.pose(b).translation); }
    {
        let mut w = sim.world().clone();
        w.remove_joint(1);
        for t in 0..400 {
            w.step();
            if t % 40 == 0 {
                let v = w.velocity(2);
                println!("t{t} plank rot {:?} angvel {:?} bucket {:?} red {:?}", w.pose(2).rotation, v.angular, w.pose(4).translation, w.pose(3).translation);
            }
        }
    }
    let u = MacroAction::Untie { knot: 0 };
    match sim.expand(&s, &u, 0) {
        Outcome::Child(c) => println!("untie: steps {} ev {:?} goal {} hinge {:.3} red {:?}", c.settle_steps(), c.evidence(), sim.is_goal(&c), c.obs()[36], &c.obs()[30..33]),
        Outcome::Infeasible(e) => println!("untie infeasible {e:?}"),
    }
}
