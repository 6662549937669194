use curio::{Outcome, Simulator};
use curio_rapier::RapierSim;
use curio_sims::tasks::launch::{LaunchParams, launch_block_with};
use curio_sims::{MacroAction, TaskOptions, TaskProfile};

fn run(p: &LaunchParams, n: usize, spots: &[(f32, f32)], untie: bool) -> (bool, f32, u32) {
    let mut sim = RapierSim::new(launch_block_with("launch-block", &TaskOptions::profile(TaskProfile::Paper), p)).unwrap();
    let mut s = sim.start_state(1).unwrap();
    let mut steps = s.settle_steps();
    for i in 0..n {
        let a = MacroAction::PickPlace { object: i, position: [spots[i].0, spots[i].1, 0.9], yaw: 0.0 };
        s = match sim.expand(&s, &a, 0) {
            Outcome::Child(c) => c,
            Outcome::Infeasible(e) => panic!("{e:?}"),
        };
        steps += s.settle_steps();
        if std::env::var("W").is_ok() && s.settle_steps() >= 1254 { use curio_sims::Physics; sim.load(&s); let w = sim.world(); for b in 0..w.body_count() { if w.is_dynamic(b) { let v = w.velocity(b); println!("    body {b} v {:.5} w {:.5}", v.linear.length(), v.angular.length()); } } }
        if std::env::var("V").is_ok() {
            let o = s.obs();
            println!(
                "  place {i}: steps {} cubes z {:?} hinge {:.3} red z {:.3}",
                s.settle_steps(),
                (0..5).map(|j| (o[6 * j], o[6 * j + 2])).collect::<Vec<_>>(),
                o[36],
                o[32]
            );
        }
        if sim.is_goal(&s) {
            return (true, s.evidence().peak_gap, steps);
        }
    }
    if untie {
        s = match sim.expand(&s, &MacroAction::Untie { knot: 0 }, 0) {
            Outcome::Child(c) => c,
            Outcome::Infeasible(e) => panic!("{e:?}"),
        };
        steps += s.settle_steps();
    }
    if std::env::var("V").is_ok() {
        let o = s.obs();
        println!(
            "  end: steps {} cubes z {:?} hinge {:.3} red {:?}",
            s.settle_steps(),
            (0..5).map(|j| (o[6 * j], o[6 * j + 2])).collect::<Vec<_>>(),
            o[36],
            &o[30..33]
        );
    }
    (sim.is_goal(&s), s.evidence().peak_gap, steps)
}

fn diag(p: &LaunchParams) {
    use curio_sims::Physics;
    let mut sim = RapierSim::new(launch_block_with("launch-block", &TaskOptions::profile(TaskProfile::Paper), p)).unwrap();
    let s = sim.start_state(1).unwrap();
    println!("start settle steps {}", s.settle_steps());
    sim.load(&s);
    let mut w = sim.world().clone();
    let cube0 = sim.task().objects[0];
    w.set_pose(cube0, curio_sims::Pose::from_translation(glam::Vec3::new(0.5, 0.0, 0.9)));
    for t in 0..1200 {
        w.step();
        if t % 100 == 0 {
            let mut worst = (0, 0.0f32, 0.0f32);
            for b in 0..w.body_count() {
                if w.is_dynamic(b) {
                    let v = w.velocity(b);
                    let m = v.linear.length().max(v.angular.length() * 0.1);
                    if m > worst.1 {
                        worst = (b, v.linear.length(), v.angular.length());
                    }
                }
            }
            println!("t{t} worst body {:?}", worst);
        }
    }
}

fn main() {
    if std::env::var("D").is_ok() {
        let mut p = LaunchParams::default();
        p.cube_mass = std::env::var("D").unwrap().parse().unwrap();
        diag(&p);
        return;
    }
    let args: Vec<f32> = std::env::args().skip(1).map(|s| s.parse().unwrap()).collect();
    let mut p = LaunchParams::default();
    if let Some(m) = args.first() {
        p.plank_mass = *m;
    }
    if let Some(f) = args.get(1) {
        p.pivot_friction = *f;
    }
    if let Some(c) = args.get(2) {
        p.cube_mass = *c;
    }
    if let Some(z) = args.get(3) {
        p.pivot_z = *z;
    }
    let spot_sets: [[(f32, f32); 5]; 3] = [
        [(0.47, -0.08), (0.47, 0.0), (0.47, 0.08), (0.6, -0.05), (0.6, 0.05)],
        [(0.6, -0.08), (0.6, 0.0), (0.6, 0.08), (0.47, -0.05), (0.47, 0.05)],
        [(0.55, 0.0), (0.5, 0.05), (0.62, -0.06), (0.5, -0.07), (0.58, 0.07)],
    ];
    for (si, spots) in spot_sets.iter().enumerate() {
        for n in [3, 4, 5] {
            let r = run(&p, n, spots, true);
            println!("mass {} fr {} spots {si} n {n} untie: goal {} gap {:.3} steps {}", p.plank_mass, p.pivot_friction, r.0, r.1, r.2);
        }
        let r = run(&p, 5, spots, false);
        println!("mass {} fr {} spots {si} n 5 tied: goal {} gap {:.3} steps {}", p.plank_mass, p.pivot_friction, r.0, r.1, r.2);
    }
}
