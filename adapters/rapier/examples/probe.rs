use curio::{Outcome, Simulator};
use curio_rapier::build;
use curio_sims::{MacroAction, TaskOptions, TaskProfile};
use std::time::Instant;

fn pp(object: usize, x: f32, y: f32, z: f32, yaw: f32) -> MacroAction {
    MacroAction::PickPlace { object, position: [x, y, z], yaw }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let task = args.get(1).map(String::as_str).unwrap_or("three-stack");
    let prof = if args.get(2).map(String::as_str) == Some("reference") { TaskProfile::Reference } else { TaskProfile::Paper };
    let mut sim = build(task, &TaskOptions::profile(prof)).unwrap();
    let s0 = sim.start_state(1).unwrap();
    println!("spec {:?}", sim.spec());
    println!("start steps {} obs {:?}", s0.settle_steps(), s0.obs());
    // stack scripted
    let o = s0.obs().to_vec();
    let (x, y) = (o[0], o[1]);
    let a1 = pp(1, x, y, 0.16, 0.0);
    let c1 = match sim.expand(&s0, &a1, 0) {
        Outcome::Child(c) => c,
        Outcome::Infeasible(e) => panic!("{e:?}"),
    };
    println!("c1 steps {} obs {:?} goal {}", c1.settle_steps(), &c1.obs()[..], sim.is_goal(&c1));
    let a2 = pp(2, x, y, 0.26, 0.0);
    let c2 = match sim.expand(&c1, &a2, 0) {
        Outcome::Child(c) => c,
        Outcome::Infeasible(e) => panic!("{e:?}"),
    };
    println!("c2 steps {} obs {:?} goal {} ev {:?}", c2.settle_steps(), &c2.obs()[..], sim.is_goal(&c2), c2.evidence());
    // random samples timing
    let mut rng = curio::rng::stream(5, 0);
    let dim = sim.spec().action_dim;
    let mut raw = vec![0.0; dim];
    let n = 2000;
    let t = Instant::now();
    let mut steps = 0u64;
    let mut hist = [0u32; 4];
    for i in 0..n {
        for r in raw.iter_mut() {
            *r = curio::rng::uniform_f32(&mut rng, -1.0, 1.0);
        }
        let a = sim.decode(&raw).unwrap();
        match sim.expand(&s0, &a, i) {
            Outcome::Child(c) => {
                steps += c.settle_steps() as u64;
                let s = c.settle_steps();
                hist[if s < 50 {
                    0
                } else if s < 200 {
                    1
                } else if s < 1000 {
                    2
                } else {
                    3
                }] += 1;
            }
            Outcome::Infeasible(_) => {}
        }
    }
    let el = t.elapsed();
    {
        use curio_sims::Physics;
        let mut w = sim.world().clone();
        let snap = w.snapshot();
        let t = Instant::now();
        for _ in 0..10000 {
            w.restore(&snap);
        }
        println!("restore {:.2} us", t.elapsed().as_secs_f64() * 1e6 / 1e4);
        let t = Instant::now();
        for _ in 0..10000 {
            std::hint::black_box(w.snapshot());
        }
        println!("snapshot {:.2} us", t.elapsed().as_secs_f64() * 1e6 / 1e4);
        let t = Instant::now();
        for _ in 0..10000 {
            w.step();
        }
        println!("step (resting) {:.2} us", t.elapsed().as_secs_f64() * 1e6 / 1e4);
    }
    println!("{n} samples {:.3} ms/sample, mean steps {:.1}, hist {:?}", el.as_secs_f64() * 1e3 / n as f64, steps as f64 / n as f64, hist);
}

#[allow(dead_code)]
fn clone_cost() {}
