//! Scene files on rapier: every built-in file starts exactly like the Rust builder it replaced,
//! and user-made scenes (a wedge ramp from an OBJ mesh, blocks of mixed sizes) play out.

use curio::Simulator;
use curio_rapier::RapierSim;
use curio_sims::scene_file::{BUILTIN, load_builtin, load_scene};
use curio_sims::tasks::coded_task_spec;
use curio_sims::{Profile, TaskOptions};
use std::path::PathBuf;

// The helpers are shared with the other scripted-plan tests; this one needs two of them.
#[allow(dead_code)]
mod common;
use common::{pp, run};

fn scene(name: &str) -> (String, PathBuf) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/scenes").join(name);
    (std::fs::read_to_string(&path).unwrap(), path)
}

fn load(name: &str) -> RapierSim {
    let (text, path) = scene(name);
    RapierSim::new(load_scene(&text, &path, &TaskOptions::default()).unwrap_or_else(|e| panic!("{e}"))).unwrap()
}

#[test]
fn builtin_files_start_like_their_coded_tasks() {
    for &(name, _) in BUILTIN {
        for p in [Profile::Paper, Profile::Reference] {
            let o = TaskOptions::profile(p);
            let mut coded = RapierSim::new(coded_task_spec(name, &o).unwrap()).unwrap();
            let mut file = RapierSim::new(load_builtin(name, &o).unwrap().unwrap()).unwrap();
            assert_eq!(coded.spec(), file.spec(), "{name} {p:?}");
            for seed in [0, 3] {
                let (a, b) = (coded.start_state(seed).unwrap(), file.start_state(seed).unwrap());
                let bits = |s: &[f32]| s.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(a.obs()), bits(b.obs()), "{name} {p:?} seed {seed}");
            }
        }
    }
}

#[test]
fn a_wedge_from_an_obj_mesh_makes_a_ramp_that_solves_push_away() {
    let mut sim = load("push-away-wedge.toml");
    let start = sim.start_state(3).unwrap();
    assert!(!sim.is_goal(&start));
    // The wedge with its high end towards the robot, then the target dropped onto its slope.
    let ramp = run(&mut sim, &start, &[pp(1, 0.55, 0.0, 0.0, 0.0)]);
    assert!(!sim.is_goal(&ramp));
    let end = run(&mut sim, &ramp, &[pp(0, 0.45, 0.0, 0.3, 0.0)]);
    let o = end.obs();
    assert!(sim.is_goal(&end), "target ended at r = {}", o[0].hypot(o[1]));
    // Dropped on the floor instead, it stays within reach.
    let floor = run(&mut sim, &start, &[pp(0, 0.6, 0.0, 0.1, 0.0)]);
    assert!(!sim.is_goal(&floor));
}

#[test]
fn blocks_of_mixed_sizes_stack_into_a_tower_of_three() {
    let mut sim = load("mixed-tower.toml");
    let start = sim.start_state(7).unwrap();
    let (x, y) = (start.obs()[0], start.obs()[1]);
    let two = run(&mut sim, &start, &[pp(1, x, y, 0.18, 0.0)]);
    assert!(!sim.is_goal(&two), "two blocks are not a tower of three");
    let three = run(&mut sim, &two, &[pp(2, x, y, 0.24, 0.0)]);
    assert!(sim.is_goal(&three), "{:?}", three.obs());
}
