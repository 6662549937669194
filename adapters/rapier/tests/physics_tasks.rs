//! Every task builds, its goal predicate judges hand-built states correctly, and a scripted
//! sequence of macro-actions solves it in the rapier world (proof that each scene is solvable).

use curio::{Outcome, Simulator};
use curio_rapier::{RapierSim, build};
use curio_sims::tasks::launch::{LaunchParams, launch_block_with};
use curio_sims::{MacroAction, Physics, Pose, Profile, TaskError, TaskOptions, tasks};
use glam::{Quat, Vec3};

mod common;
use common::{State, at, pp, run};

const PROFILES: [Profile; 2] = [Profile::Paper, Profile::Reference];

fn options(p: Profile) -> TaskOptions {
    TaskOptions::profile(p)
}

#[test]
fn catalogue_builds_in_both_profiles_with_the_released_dimensions() {
    // The paper profile's layout per task, written out by hand: rows of 3 (cubes only) or 9
    // values per body (objects, then observed bodies), k² link bits, the seesaw angle and the
    // knot bit; actions are macro logits (when there is more than one kind), k object logits,
    // 4 pose values and one logit per unordered pair of objects.
    let paper = [
        ("two-stack", (6, 6)),
        ("three-stack", (9, 7)),
        ("four-stack", (12, 8)),
        ("five-stack", (15, 9)),
        ("three-stack-5obj", (15, 9)),
        ("push-away", (36, 8)),
        ("push-away-sphere", (36, 8)),
        ("push-away-sticky", (36, 8)),
        ("push-away-5obj", (45, 9)),
        ("bookshelf", (31, 9)),
        ("launch-block", (20, 11)),
        ("launch-block-reference", (72, 9)),
    ];
    assert_eq!(paper.len(), tasks().len(), "every catalogue task has its expected layout here");
    for info in tasks() {
        let &(_, dims) = paper.iter().find(|(n, _)| *n == info.name).unwrap_or_else(|| panic!("{} has no expected layout", info.name));
        for p in PROFILES {
            let sim = build(info.name, &options(p)).unwrap_or_else(|e| panic!("{}: {e}", info.name));
            assert_eq!(sim.task().k(), info.objects);
            if p == Profile::Paper {
                assert_eq!((sim.spec().obs_dim, sim.spec().action_dim), dims, "{}", info.name);
            }
        }
    }
    // original-code.md §3.6 (released code, reference profile).
    for (name, dims) in [
        ("two-stack", (12, 6)),
        ("three-stack", (18, 7)),
        ("four-stack", (24, 8)),
        ("five-stack", (30, 9)),
        ("push-away", (24, 8)),
        ("bookshelf", (22, 10)),
        ("launch-block-reference", (48, 9)),
    ] {
        let s = build(name, &options(Profile::Reference)).unwrap().spec();
        assert_eq!((s.obs_dim, s.action_dim), dims, "{name}");
    }
    let bookshelf = build("bookshelf", &options(Profile::Reference)).unwrap().spec();
    assert_eq!(bookshelf.predict_mask, vec![0, 1, 2, 6, 7, 8, 18, 19, 20, 21]);
    // The paper profile leaves orientations out where every body is a cube (3 values per body)
    // and encodes them as two rotation-matrix columns where one is not (9 values per body).
    let three = build("three-stack", &options(Profile::Paper)).unwrap();
    assert_eq!((three.spec().obs_dim, three.spec().action_dim), (9, 7));
    assert_eq!(three.task().orientation, curio_sims::Orientation::Omitted);
    for name in ["push-away", "bookshelf", "launch-block-reference"] {
        let sim = build(name, &options(Profile::Paper)).unwrap();
        assert_eq!(sim.task().orientation, curio_sims::Orientation::Matrix, "{name} has a body that is not a cube");
    }
    for name in ["push-away", "three-stack"] {
        assert_eq!(build(name, &options(Profile::Reference)).unwrap().task().orientation, curio_sims::Orientation::Euler);
    }
    // Paper launch-block: 5 cubes + red block, seesaw angle, knot bit; macro logits + objects + pose.
    let launch = build("launch-block", &options(Profile::Paper)).unwrap().spec();
    assert_eq!((launch.obs_dim, launch.action_dim), (20, 11));
}

#[test]
fn unknown_task_lists_the_valid_names() {
    match build("six-stack", &TaskOptions::default()) {
        Err(TaskError::Unknown { name, valid }) => {
            assert_eq!(name, "six-stack");
            assert!(valid.contains("three-stack") && valid.contains("launch-block-reference"));
        }
        Err(other) => panic!("wrong error {other}"),
        Ok(_) => panic!("six-stack built"),
    }
}

#[test]
fn start_states_are_seeded_collision_free_and_on_the_annulus() {
    let mut sim = build("five-stack", &options(Profile::Reference)).unwrap();
    let a = sim.start_state(11).unwrap();
    let b = sim.start_state(11).unwrap();
    let c = sim.start_state(12).unwrap();
    assert_eq!(a.obs(), b.obs());
    assert_ne!(a.obs(), c.obs());
    for i in 0..5 {
        let o = &a.obs()[6 * i..6 * i + 6];
        let r = o[0].hypot(o[1]);
        assert!((0.45..0.65).contains(&r), "r = {r}");
        for j in 0..i {
            let q = &a.obs()[6 * j..6 * j + 3];
            assert!((o[0] - q[0]).abs() > 0.1 || (o[1] - q[1]).abs() > 0.1, "cubes {i} and {j} overlap");
        }
    }
}

#[test]
fn stack_goals_judge_hand_built_towers() {
    for p in PROFILES {
        let mut sim = build("three-stack", &options(p)).unwrap();
        let tower = sim.state_from_poses(&[at(0.5, 0.0, 0.05), at(0.5, 0.0, 0.15), at(0.5, 0.0, 0.25)]).unwrap();
        assert!(sim.is_goal(&tower), "{p:?}: a built tower must pass");
        let scattered = sim.state_from_poses(&[at(0.5, 0.0, 0.05), at(0.0, 0.5, 0.05), at(-0.5, 0.0, 0.05)]).unwrap();
        assert!(!sim.is_goal(&scattered), "{p:?}: a scattered scene must fail");
        let two = sim.state_from_poses(&[at(0.5, 0.0, 0.05), at(0.5, 0.0, 0.15), at(-0.5, 0.0, 0.05)]).unwrap();
        assert!(!sim.is_goal(&two), "{p:?}: a 2-tower is not a 3-tower");
    }
    // The paper's 2-second hold: a top block hanging 70 % over the edge is above 0.2 m at first
    // but topples, so it fails; the same block centred passes.
    let mut sim = build("three-stack", &options(Profile::Paper)).unwrap();
    let toppling = sim.state_from_poses(&[at(0.5, 0.0, 0.05), at(0.5, 0.0, 0.15), at(0.57, 0.0, 0.25)]).unwrap();
    assert!(!toppling.evidence().held);
    assert!(!sim.is_goal(&toppling));
    let tower = sim.state_from_poses(&[at(0.5, 0.0, 0.05), at(0.5, 0.0, 0.15), at(0.5, 0.0, 0.25)]).unwrap();
    assert!(tower.evidence().held);
    // The released band test has no hold: the same toppling tower passes it at the instant it is
    // built (the released code judges only settled states, which such a tower never is).
    let mut reference = build("three-stack", &options(Profile::Reference)).unwrap();
    let toppling = reference.state_from_poses(&[at(0.5, 0.0, 0.05), at(0.5, 0.0, 0.15), at(0.57, 0.0, 0.25)]).unwrap();
    assert!(reference.is_goal(&toppling));
}

#[test]
fn other_goals_judge_hand_built_states() {
    let mut push = build("push-away", &options(Profile::Paper)).unwrap();
    let near = push.state_from_poses(&[at(0.6, 0.0, 0.025), at(0.0, 0.5, 0.05), at(0.0, -0.5, 0.05), at(-0.5, 0.0, 0.01)]).unwrap();
    assert!(!push.is_goal(&near));
    let far = push.state_from_poses(&[at(0.0, 1.2, 0.025), at(0.0, 0.5, 0.05), at(0.0, -0.5, 0.05), at(-0.5, 0.0, 0.01)]).unwrap();
    assert!(push.is_goal(&far));

    let mut shelf = build("bookshelf", &options(Profile::Paper)).unwrap();
    let start = shelf.start_state(0).unwrap();
    assert!(!shelf.is_goal(&start), "the book starts on the shelf");
    let w = shelf.task().row_len();
    assert!((start.obs()[2 * w + 2] - 0.488).abs() < 0.01, "book z");

    let mut cup = build("launch-block-reference", &options(Profile::Reference)).unwrap();
    let in_cup: Vec<Pose> = (0..5).map(|i| at(0.6 + 0.05 * i as f32, 0.1, 0.95)).collect();
    let full = cup.state_from_poses(&in_cup).unwrap();
    assert!(cup.is_goal(&full));
    let start = cup.start_state(0).unwrap();
    assert!(!cup.is_goal(&start));
}

fn stack_script(start: &State, k: usize) -> Vec<MacroAction> {
    let (x, y) = (start.obs()[0], start.obs()[1]);
    (1..k).map(|i| pp(i, x, y, 0.1 * i as f32 + 0.06, 0.0)).collect()
}

#[test]
fn scripted_stacks_solve_every_stack_task() {
    for p in PROFILES {
        for (name, k) in [("two-stack", 2), ("three-stack", 3), ("four-stack", 4), ("five-stack", 5), ("three-stack-5obj", 3)] {
            let mut sim = build(name, &options(p)).unwrap();
            let start = sim.start_state(7).unwrap();
            assert!(!sim.is_goal(&start), "{name} {p:?}: start is a goal");
            let script = stack_script(&start, k);
            let end = run(&mut sim, &start, &script);
            assert!(sim.is_goal(&end), "{name} {p:?}: scripted tower failed: {:?}", end.obs());
            // Every intermediate tower is below the goal.
            let part = run(&mut sim, &start, &script[..k - 2]);
            assert!(!sim.is_goal(&part), "{name} {p:?}: a partial tower passed");
        }
    }
}

/// Two cubes stacked, the plank dropped so it tips over the stack's edge into a ~20° ramp, the
/// target dropped onto the ramp: it slides down and out past 0.95 m.
fn ramp_script() -> Vec<MacroAction> {
    let h = std::f32::consts::FRAC_PI_2;
    vec![pp(1, 0.45, 0.0, 0.1, 0.0), pp(2, 0.45, 0.0, 0.2, 0.0), pp(3, 0.64, 0.0, 0.25, h), pp(0, 0.55, 0.0, 0.3, 0.0)]
}

#[test]
fn scripted_ramps_solve_push_away_and_its_variants() {
    for p in PROFILES {
        for name in ["push-away", "push-away-sphere", "push-away-sticky", "push-away-5obj"] {
            let mut sim = build(name, &options(p)).unwrap();
            let start = sim.start_state(3).unwrap();
            let script = ramp_script();
            let before = run(&mut sim, &start, &script[..3]);
            assert!(!sim.is_goal(&before), "{name} {p:?}");
            let end = run(&mut sim, &before, &script[3..]);
            let o = end.obs();
            assert!(sim.is_goal(&end), "{name} {p:?}: target ended at r = {}", o[0].hypot(o[1]));
        }
    }
    // Dropping the target on the floor next to the robot does not solve it.
    let mut sim = build("push-away", &options(Profile::Paper)).unwrap();
    let start = sim.start_state(3).unwrap();
    let end = run(&mut sim, &start, &[pp(0, 0.6, 0.0, 0.3, 0.0)]);
    assert!(!sim.is_goal(&end));
}

/// Link the rods side by side, walk the overlap out to 0.54 m by alternately carrying and
/// unlinking, then drop the 1.34 m tool onto the book's overhanging front edge.
fn bookshelf_script() -> Vec<MacroAction> {
    let l = MacroAction::Link { a: 0, b: 1 };
    vec![
        pp(0, 0.0, -0.45, 0.1, 0.0),
        pp(1, 0.04, -0.645, 0.1, 0.0),
        l.clone(),
        pp(1, 0.04, -0.45, 0.1, 0.0),
        l.clone(),
        pp(1, 0.04, -0.645, 0.1, 0.0),
        l.clone(),
        pp(1, 0.04, -0.45, 0.1, 0.0),
        l.clone(),
        pp(1, 0.04, -0.60, 0.1, 0.0),
        l.clone(),
        pp(0, 0.0, -0.45, 0.58, 0.0),
    ]
}

#[test]
fn scripted_tool_solves_bookshelf() {
    for p in PROFILES {
        let mut sim = build("bookshelf", &options(p)).unwrap();
        let start = sim.start_state(3).unwrap();
        let script = bookshelf_script();
        let linked = run(&mut sim, &start, &script[..3]);
        assert!(linked.linked(2, 0, 1) && linked.linked(2, 1, 0));
        let (lo, book_z) = (sim.task().link_offset(), 2 * sim.task().row_len() + 2);
        assert_eq!(&linked.obs()[lo..lo + 4], &[0.0, 1.0, 1.0, 0.0]);
        let almost = run(&mut sim, &linked, &script[3..11]);
        assert!(!sim.is_goal(&almost), "{p:?}");
        let end = run(&mut sim, &almost, &script[11..]);
        assert!(sim.is_goal(&end), "{p:?}: book z {}", end.obs()[book_z]);
        // One rod alone cannot reach: the same final drop without the link leaves the book.
        let mut unlinked = almost.clone();
        unlinked = match sim.expand(&unlinked, &MacroAction::Link { a: 0, b: 1 }, 0) {
            Outcome::Child(c) => c,
            Outcome::Infeasible(e) => panic!("unlink infeasible: {e:?}"),
        };
        assert!(!unlinked.linked(2, 0, 1));
        let end = run(&mut sim, &unlinked, &script[11..]);
        assert!(!sim.is_goal(&end), "{p:?}: a single rod knocked the book off");
    }
}

#[test]
fn linking_needs_touching_objects() {
    let mut sim = build("bookshelf", &options(Profile::Paper)).unwrap();
    let start = sim.start_state(3).unwrap();
    let apart = run(&mut sim, &start, &[pp(0, 0.0, -0.45, 0.1, 0.0), pp(1, 0.3, 0.5, 0.1, 0.0)]);
    assert!(matches!(sim.expand(&apart, &MacroAction::Link { a: 0, b: 1 }, 0), Outcome::Infeasible(curio::Infeasible::NotTouching)));
    assert!(matches!(sim.expand(&apart, &MacroAction::Link { a: 1, b: 1 }, 0), Outcome::Infeasible(curio::Infeasible::NotTouching)));
}

const SPOTS: [[(f32, f32); 5]; 3] = [
    [(0.47, -0.08), (0.47, 0.0), (0.47, 0.08), (0.6, -0.05), (0.6, 0.05)],
    [(0.6, -0.08), (0.6, 0.0), (0.6, 0.08), (0.47, -0.05), (0.47, 0.05)],
    [(0.55, 0.0), (0.5, 0.05), (0.62, -0.06), (0.5, -0.07), (0.58, 0.07)],
];

fn fill_bucket(sim: &mut RapierSim, start: &State, spots: &[(f32, f32)]) -> State {
    let script: Vec<_> = spots.iter().enumerate().map(|(i, &(x, y))| pp(i, x, y, 0.9, 0.0)).collect();
    run(sim, start, &script)
}

// Regression: launch-block spent 3–33 % of a search's samples on Untie from nodes whose knot
// was already untied (`not_applicable`); decoding now leaves Untie out where it cannot apply.
#[test]
fn regression_launch_block_untie_logit_on_an_untied_node_decodes_as_a_pick_place() {
    let mut sim = build("launch-block", &options(Profile::Paper)).unwrap();
    let start = sim.start_state(1).unwrap();
    let mut raw = vec![0.0; sim.spec().action_dim];
    raw[1] = 1.0; // the untie kind's logit is the largest
    assert_eq!(sim.decode(&start, &raw), Some(MacroAction::Untie { knot: 0 }));
    let Outcome::Child(untied) = sim.expand(&start, &MacroAction::Untie { knot: 0 }, 0) else { panic!("untie from the start") };
    assert!(untied.untied(0));
    assert!(matches!(sim.decode(&untied, &raw), Some(MacroAction::PickPlace { .. })));
}

#[test]
fn launch_block_needs_all_five_cubes_and_the_untie() {
    for p in PROFILES {
        let mut sim = build("launch-block", &options(p)).unwrap();
        let start = sim.start_state(1).unwrap();
        let untie = MacroAction::Untie { knot: 0 };
        for spots in &SPOTS {
            let five = fill_bucket(&mut sim, &start, spots);
            assert!(!sim.is_goal(&five), "{p:?}: launched without untying");
            let launched = run(&mut sim, &five, std::slice::from_ref(&untie));
            assert!(sim.is_goal(&launched), "{p:?} {spots:?}: five cubes did not launch (gap {})", launched.evidence().peak_gap);
            assert_eq!(launched.obs().last(), Some(&1.0), "knot bit");
            assert!(matches!(sim.expand(&launched, &untie, 0), Outcome::Infeasible(curio::Infeasible::NotApplicable)));
            let four = fill_bucket(&mut sim, &start, &spots[..4]);
            let four = run(&mut sim, &four, std::slice::from_ref(&untie));
            assert!(!sim.is_goal(&four), "{p:?} {spots:?}: four cubes launched (gap {})", four.evidence().peak_gap);
            assert!(four.evidence().peak_gap < 0.01, "four cubes moved the block: {}", four.evidence().peak_gap);
        }
    }
    // Untying the empty bucket does nothing either.
    let mut sim = build("launch-block", &options(Profile::Paper)).unwrap();
    let start = sim.start_state(1).unwrap();
    let empty = run(&mut sim, &start, &[MacroAction::Untie { knot: 0 }]);
    assert!(!sim.is_goal(&empty));
}

#[test]
fn launch_block_tuning_is_what_makes_four_cubes_fail() {
    // Without the pivot friction four cubes launch the block too: the threshold is the tuning,
    // not an accident of the scene.
    let params = LaunchParams { pivot_friction: 0.0, ..LaunchParams::default() };
    let mut sim = RapierSim::new(launch_block_with("launch-block", &options(Profile::Paper), &params)).unwrap();
    let start = sim.start_state(1).unwrap();
    let four = fill_bucket(&mut sim, &start, &SPOTS[0][..4]);
    let four = run(&mut sim, &four, &[MacroAction::Untie { knot: 0 }]);
    assert!(sim.is_goal(&four));
}

#[test]
fn scripted_cup_fill_solves_launch_block_reference() {
    for p in PROFILES {
        let mut sim = build("launch-block-reference", &options(p)).unwrap();
        let start = sim.start_state(2).unwrap();
        // The cup is centred at (0.7, 0.1); its reachable part lies inside r < 0.65.
        let spots = [(0.55, 0.0), (0.6, 0.1), (0.55, 0.2), (0.6, -0.05), (0.5, 0.1)];
        let script: Vec<_> = spots.iter().enumerate().map(|(i, &(x, y))| pp(i, x, y, 1.0, 0.0)).collect();
        let four = run(&mut sim, &start, &script[..4]);
        assert!(!sim.is_goal(&four), "{p:?}");
        let end = run(&mut sim, &four, &script[4..]);
        assert!(sim.is_goal(&end), "{p:?}: {:?}", end.obs());
    }
}

#[test]
fn pick_place_keeps_roll_and_pitch_and_carries_links() {
    let mut sim = build("bookshelf", &options(Profile::Paper)).unwrap();
    let start = sim.start_state(3).unwrap();
    let linked = run(&mut sim, &start, &bookshelf_script()[..3]);
    let before = linked.obs().to_vec();
    let moved = run(&mut sim, &linked, &[pp(1, 0.04, -0.5, 0.1, 0.0)]);
    let after = moved.obs();
    // Rod 0 kept its offset from rod 1 (to within settling).
    let w = sim.task().row_len();
    let d_before = Vec3::new(before[w] - before[0], before[w + 1] - before[1], 0.0);
    let d_after = Vec3::new(after[w] - after[0], after[w + 1] - after[1], 0.0);
    assert!((d_before - d_after).length() < 2e-3, "{d_before} vs {d_after}");
    // A tipped object stays tipped when moved (the released teleport keeps roll and pitch).
    let mut cubes = build("three-stack", &options(Profile::Paper)).unwrap();
    let tipped = Pose::from_parts(Vec3::new(0.5, 0.0, 0.05), Quat::from_rotation_x(std::f32::consts::FRAC_PI_2));
    let s = cubes.state_from_poses(&[tipped, at(0.0, 0.5, 0.05), at(-0.5, 0.0, 0.05)]).unwrap();
    let s = run(&mut cubes, &s, &[pp(0, 0.0, -0.5, 0.1, 1.0)]);
    cubes.load(&s);
    let (yaw, _, roll) = cubes.world().pose(cubes.task().objects[0]).rotation.to_euler(glam::EulerRot::ZYX);
    assert!((roll.abs() - std::f32::consts::FRAC_PI_2).abs() < 0.05, "roll {roll}");
    assert!((yaw - 1.0).abs() < 0.05, "yaw {yaw}");
}
