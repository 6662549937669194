//! Expansion is a pure function of (state, action, seed) on rapier: restoring a snapshot gives
//! bit-identical children whatever ran before, clones are independent worlds, the planner's
//! result does not depend on the thread count, saved plans replay to the goal, and bad input is
//! an infeasible outcome or a typed error, never a panic.

use curio::{
    Infeasible, MaxSamples, NoCuriosity, Outcome, Planner, PlannerConfig, RandomPolicy, ReplayError, Simulator, Status, StepRecord,
    replay_records,
};
use curio_rapier::{RapierSim, build};
use curio_sims::{MacroAction, ManipState, Physics, Profile, TaskError, TaskOptions};

type State = ManipState<curio_rapier::Snapshot>;

/// Every body's pose and velocity as raw bits (the snapshot_roundtrip test's byte equality).
fn fingerprint(sim: &mut RapierSim, s: &State) -> Vec<u32> {
    sim.load(s);
    let w = sim.world();
    let mut out = Vec::new();
    for b in curio_sims::BodyId::all(w.body_count()) {
        let p = w.pose(b);
        let v = w.velocity(b);
        for x in p.translation.to_array().into_iter().chain(p.rotation.to_array()).chain(v.linear.to_array()).chain(v.angular.to_array()) {
            out.push(x.to_bits());
        }
    }
    out.extend(s.obs().iter().map(|x| x.to_bits()));
    out
}

fn child(sim: &mut RapierSim, s: &State, a: &MacroAction, seed: u64) -> State {
    match sim.expand(s, a, seed) {
        Outcome::Child(c) => c,
        Outcome::Infeasible(why) => panic!("{a:?}: {why:?}"),
    }
}

/// `n` uniform random raw actions decoded as from `state`.
fn random_actions(sim: &RapierSim, state: &State, n: usize, seed: u64) -> Vec<MacroAction> {
    let mut rng = curio::rng::stream(seed, 1);
    let dim = sim.spec().action_dim;
    (0..n)
        .map(|_| {
            let raw: Vec<f32> = (0..dim).map(|_| curio::rng::uniform_f32(&mut rng, -1.0, 1.0)).collect();
            sim.decode(state, &raw).unwrap()
        })
        .collect()
}

#[test]
fn restored_expansions_are_bit_identical_after_interleaving() {
    for (task, profile) in [
        ("three-stack", Profile::Paper),
        ("five-stack", Profile::Reference),
        ("bookshelf", Profile::Paper),
        ("launch-block", Profile::Paper),
    ] {
        let mut sim = build(task, &TaskOptions::profile(profile)).unwrap();
        let root = sim.start_state(5).unwrap();
        // A chain of three feasible children, fingerprinted the first time.
        let mut chain = vec![root.clone()];
        let mut first = Vec::new();
        let mut actions = Vec::new();
        for a in random_actions(&sim, &root, 40, 9) {
            if chain.len() == 4 {
                actions.push(a);
                if actions.len() == 6 {
                    break;
                }
                continue;
            }
            if let Outcome::Child(c) = sim.expand(chain.last().unwrap(), &a, 3) {
                first.push(fingerprint(&mut sim, &c));
                chain.push(c);
                actions.insert(chain.len() - 2, a);
            }
        }
        assert_eq!(actions.len(), 6, "{task}: too few feasible random actions");
        // Interleave unrelated expansions from other states, then redo the chain's steps.
        for (i, a) in actions[3..].iter().enumerate() {
            let _ = sim.expand(&chain[i], a, 77);
        }
        for (i, a) in actions[..3].iter().enumerate().rev() {
            let again = child(&mut sim, &chain[i], a, 3);
            assert_eq!(fingerprint(&mut sim, &again), first[i], "{task}: step {i} differs after restore");
            let _ = sim.expand(&root, &actions[5], 1);
        }
        // A fresh world built from the same task reproduces the chain too.
        let mut fresh = build(task, &TaskOptions::profile(profile)).unwrap();
        let mut s = fresh.start_state(5).unwrap();
        for (i, a) in actions[..3].iter().enumerate() {
            s = child(&mut fresh, &s, a, 3);
            assert_eq!(fingerprint(&mut fresh, &s), first[i], "{task}: fresh world differs at step {i}");
        }
    }
}

#[test]
fn clones_are_independent_worlds() {
    let mut sim = build("three-stack", &TaskOptions::default()).unwrap();
    let root = sim.start_state(2).unwrap();
    let actions = random_actions(&sim, &root, 4, 4);
    let mut copy = sim.clone();
    let first = child(&mut copy, &root, &actions[0], 0);
    let want = fingerprint(&mut sim, &first);
    let mut other = sim.clone();
    let moved = child(&mut other, &root, &actions[1], 0);
    let _ = child(&mut other, &moved, &actions[2], 0);
    // The original world is untouched by the clone's work and still reproduces the child.
    let got = child(&mut sim, &root, &actions[0], 0);
    assert_eq!(fingerprint(&mut sim, &got), want);
    let threaded = std::thread::scope(|scope| {
        let h = scope.spawn(|| {
            let mut c = sim.clone();
            let s = child(&mut c, &root, &actions[0], 0);
            fingerprint(&mut c, &s)
        });
        h.join().unwrap()
    });
    assert_eq!(threaded, want);
}

/// (samples, the plan as run.json records it, final observation).
type PlanSummary = (u64, Vec<StepRecord>, Vec<f32>);

fn plan(threads: usize, budget: u64) -> PlanSummary {
    let mut sim = build("three-stack", &TaskOptions::default()).unwrap();
    let root = sim.start_state(1).unwrap();
    let config = PlannerConfig::paper().with_threads(threads);
    let mut planner = Planner::new(sim, NoCuriosity, RandomPolicy::new(), root, config, 1).unwrap();
    match planner.solve(&MaxSamples(budget), &mut ()).unwrap() {
        Status::Solved(p) => {
            let last = p.steps.last().unwrap().obs.clone();
            (p.samples, p.steps.iter().map(StepRecord::of).collect(), last)
        }
        other => panic!("three-stack not solved within {budget} samples: {other:?}"),
    }
}

/// Measured: seed 1 solves three-stack (paper profile, CSP-No-Curiosity, uniform actions) in 931
/// samples; the budget leaves room without letting a regression hide.
const THREE_STACK_BUDGET: u64 = 2_000;

#[test]
fn planner_solves_three_stack_identically_on_one_and_two_threads() {
    let (samples1, steps1, last1) = plan(1, THREE_STACK_BUDGET);
    let (samples2, steps2, last2) = plan(2, THREE_STACK_BUDGET);
    assert_eq!(samples1, samples2);
    assert_eq!(steps1, steps2);
    assert_eq!(last1.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), last2.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    assert!(samples1 <= THREE_STACK_BUDGET);

    // The plan, saved the way run.json holds it, replays to the goal on a fresh world.
    let json = serde_json::to_string(&steps1).unwrap();
    let loaded: Vec<StepRecord> = serde_json::from_str(&json).unwrap();
    assert_eq!(loaded, steps1);
    let (mut fresh, root) = three_stack(1);
    let replayed = replay_records(&mut fresh, root.clone(), &loaded, |_, _| ()).unwrap();
    assert!(replayed.goal_reached);
    assert_eq!(replayed.steps.last().unwrap().obs, last1);
    // Without its last step it does not.
    let short = replay_records(&mut fresh, root, &loaded[..loaded.len() - 1], |_, _| ()).unwrap();
    assert!(!short.goal_reached);
}

fn three_stack(start_seed: u64) -> (RapierSim, State) {
    let mut sim = build("three-stack", &TaskOptions::default()).unwrap();
    let root = sim.start_state(start_seed).unwrap();
    (sim, root)
}

#[test]
fn replay_rejects_mismatched_plans_with_typed_errors() {
    let (mut sim, root) = three_stack(0);
    let raw = vec![0.5; 7];
    let probe = sim.decode(&root, &raw).unwrap();
    let Outcome::Child(child) = sim.expand(&root, &probe, 0) else { panic!("the probe step is feasible") };
    let mut replay = |steps: &[StepRecord]| replay_records(&mut sim, root.clone(), steps, |_, _| ());
    let good = StepRecord {
        macro_action: serde_json::to_value(probe).unwrap(),
        raw_action: raw,
        seed: 0,
        state: child.obs().to_vec(),
        motion: None,
    };
    let ok = replay(std::slice::from_ref(&good)).unwrap();
    assert_eq!(ok.steps.len(), 1);
    let short = StepRecord { raw_action: vec![0.5; 6], ..good.clone() };
    assert!(matches!(replay(&[good.clone(), short]), Err(ReplayError::Dimension { step: 1, expected: 7, got: 6 })));
    let mut nan = good.clone();
    nan.raw_action[3] = f32::NAN;
    assert!(matches!(replay(&[nan]), Err(ReplayError::NonFinite { step: 0 })));
    let wrong = StepRecord { macro_action: serde_json::to_value(MacroAction::Untie { knot: 0 }).unwrap(), ..good.clone() };
    assert!(matches!(replay(&[wrong]), Err(ReplayError::MacroMismatch { step: 0, .. })));
    let mut elsewhere = good.clone();
    elsewhere.state[0] += 1e-3;
    assert!(matches!(replay(&[elsewhere]), Err(ReplayError::Diverged { step: 0 })));
    let unchecked = StepRecord { macro_action: serde_json::Value::Null, ..good };
    assert!(replay(&[unchecked]).is_ok(), "a null macro-action is not checked");
}

#[test]
fn bad_actions_are_infeasible_never_panics() {
    for task in ["three-stack", "bookshelf", "launch-block", "launch-block-reference"] {
        for profile in [Profile::Paper, Profile::Reference] {
            let mut sim = build(task, &TaskOptions::profile(profile)).unwrap();
            let root = sim.start_state(0).unwrap();
            let dim = sim.spec().action_dim;
            for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                for i in 0..dim {
                    let mut raw = vec![0.3; dim];
                    raw[i] = bad;
                    assert!(sim.decode(&root, &raw).is_none(), "{task}: {bad} at {i} decoded");
                }
            }
            assert!(sim.decode(&root, &vec![0.3; dim + 1]).is_none());
            // Huge but finite values wrap into range (the released modulo reparameterisation).
            let raw = vec![1e30; dim];
            let a = sim.decode(&root, &raw).unwrap();
            assert!(!matches!(sim.expand(&root, &a, 0), Outcome::Infeasible(Infeasible::BadAction)));
            let k = sim.task().k();
            let cases = [
                (MacroAction::PickPlace { object: k, position: [0.5, 0.0, 0.2], yaw: 0.0 }, Infeasible::BadAction),
                (MacroAction::PickPlace { object: 0, position: [f32::NAN, 0.0, 0.2], yaw: 0.0 }, Infeasible::BadAction),
                (MacroAction::PickPlace { object: 0, position: [0.5, 0.0, -0.5], yaw: 0.0 }, Infeasible::OutOfWorld),
                (MacroAction::PickPlace { object: 0, position: [40.0, 0.0, 0.2], yaw: 0.0 }, Infeasible::OutOfWorld),
                (MacroAction::PickPlace { object: 0, position: [0.5, 0.0, 0.2], yaw: f32::INFINITY }, Infeasible::BadAction),
                (MacroAction::Link { a: 0, b: k }, Infeasible::BadAction),
                (MacroAction::Untie { knot: 3 }, Infeasible::BadAction),
            ];
            for (a, want) in cases {
                match sim.expand(&root, &a, 0) {
                    Outcome::Infeasible(got) => assert_eq!(got, want, "{task}: {a:?}"),
                    Outcome::Child(_) => panic!("{task}: {a:?} was feasible"),
                }
            }
        }
    }
}

#[test]
fn a_physics_blow_up_is_infeasible() {
    // A world whose gravity flings everything away: the settle notices the runaway bodies.
    let mut spec = curio_sims::task_spec("three-stack", &TaskOptions::default()).unwrap();
    spec.scene.gravity = glam::Vec3::new(0.0, 0.0, 5.0e3);
    spec.settle_start = false;
    let mut sim = RapierSim::new(spec).unwrap();
    let root = sim.start_state(0).unwrap();
    let a = MacroAction::PickPlace { object: 0, position: [0.5, 0.0, 0.2], yaw: 0.0 };
    assert!(matches!(sim.expand(&root, &a, 0), Outcome::Infeasible(Infeasible::PhysicsBlowUp)));
    // And a world that cannot be built is an error, not a panic.
    let mut bad = curio_sims::task_spec("three-stack", &TaskOptions::default()).unwrap();
    bad.scene.bodies[1].mass = f32::NAN;
    assert!(matches!(RapierSim::new(bad), Err(TaskError::Physics(_))));
}

/// Bookshelf's two rods, hand-placed side by side so they touch: `offset` slides the second
/// rod along the first, so each start links them with a different relative frame.
fn touching_rods(sim: &mut RapierSim, offset: f32) -> State {
    use curio_sims::Pose;
    let w = curio_sims::tasks::bookshelf::ROD[0];
    let poses = [Pose::from_translation(glam::Vec3::new(0.5, 0.0, 0.02)), Pose::from_translation(glam::Vec3::new(0.5 + w, offset, 0.02))];
    sim.state_from_poses(&poses).unwrap()
}

/// The bug behind `ReplayDiverged { step: 6 }` on Bookshelf without the arm: rapier's pipeline
/// (a workspace outside the snapshot) memoised its joint selection and solver joint assembly
/// under epoch counters that live inside the snapshot, so after a restore the counters repeated
/// and a link made in another branch was solved in place of this branch's link. Every child
/// of a chain that links, carries, unlinks and moves the rods must come back bit-identical when
/// its parent is restored after links were added and removed elsewhere, and must equal what a
/// fresh world computes.
///
/// This scripted scenario does not hit the counter collision (it passes either way), so it
/// guards link restores in general; the failing-before test of that bug is
/// `regression_reused_world_expands_like_a_fresh_one_across_link_branches`.
#[test]
fn link_restores_are_bit_identical_across_branches() {
    let opts = TaskOptions::profile(Profile::Paper);
    let mut sim = build("bookshelf", &opts).unwrap();
    let link = MacroAction::Link { a: 0, b: 1 };
    let place = |object, position, yaw| MacroAction::PickPlace { object, position, yaw };
    let chain_actions =
        [link.clone(), place(0, [0.0, 0.55, 0.3], 0.7), place(1, [-0.5, 0.2, 0.1], -1.2), link.clone(), place(0, [0.3, -0.5, 0.2], 2.0)];
    let run = |sim: &mut RapierSim, offset: f32| {
        let mut s = touching_rods(sim, offset);
        let mut states = vec![s.clone()];
        let mut prints = Vec::new();
        for a in &chain_actions {
            s = child(sim, &s, a, 11);
            prints.push(fingerprint(sim, &s));
            states.push(s.clone());
        }
        (states, prints)
    };
    let (states, first) = run(&mut sim, 0.1);
    assert!(states[1].linked(2, 0, 1) && states[3].linked(2, 0, 1) && !states[4].linked(2, 0, 1));
    // Other branches on the same world: a link with another relative frame, links removed and
    // re-added, carries of the linked pair.
    let (_, other) = run(&mut sim, -0.25);
    assert_ne!(other, first, "the two starts must differ for the test to mean anything");
    let _ = child(&mut sim, &states[1], &place(1, [0.4, 0.4, 0.5], 0.3), 5);
    let _ = child(&mut sim, &states[3], &link, 5);
    let elsewhere = touching_rods(&mut sim, 0.3);
    let _ = child(&mut sim, &elsewhere, &link, 5);
    // Re-expand every step from its restored parent, newest first, each right after a branch
    // that leaves the world linked or unlinked (the pipeline's last joint set).
    let linked_elsewhere = child(&mut sim, &elsewhere, &link, 5);
    let branches = [(&linked_elsewhere, place(0, [0.1, 0.6, 0.2], 1.0)), (&elsewhere, place(1, [0.6, 0.1, 0.3], -0.4))];
    for (from, branch) in branches {
        for i in (0..chain_actions.len()).rev() {
            let _ = child(&mut sim, from, &branch, 5);
            let again = child(&mut sim, &states[i], &chain_actions[i], 11);
            assert_eq!(fingerprint(&mut sim, &again), first[i], "step {i} differs after restore");
        }
    }
    // A fresh world reproduces the chain, and so does a clone of the used world.
    let (_, fresh) = run(&mut build("bookshelf", &opts).unwrap(), 0.1);
    assert_eq!(fresh, first, "a fresh world differs");
    let (_, cloned) = run(&mut sim.clone(), 0.1);
    assert_eq!(cloned, first, "a clone of the used world differs");
}

/// Regression for Bookshelf's `ReplayDiverged { step: 6 }` without the arm: the pipeline's solver
/// memoises its joint assembly under (active-set epoch, joint-assembly epoch), counters that live
/// in the snapshot, so after a restore they can repeat values cached for another branch, and a
/// kept pipeline then solved this branch's link with another branch's joint frames. A planner-like
/// mix of expansions (random parents, a third of them links) on one reused world must match a
/// fresh clone of it, expansion by expansion. With the pipeline kept across restores this failed
/// at expansion 38 (a PickPlace of a linked rod).
#[test]
fn regression_reused_world_expands_like_a_fresh_one_across_link_branches() {
    let opts = TaskOptions::profile(Profile::Paper);
    let mut sim = build("bookshelf", &opts).unwrap();
    let link = MacroAction::Link { a: 0, b: 1 };
    let mut states = vec![sim.start_state(1).unwrap()];
    for offset in [0.1, -0.25, 0.3, -0.1, 0.2] {
        states.push(touching_rods(&mut sim, offset));
    }
    let actions = random_actions(&sim, &states[0], 120, 9);
    let mut rng = curio::rng::stream(5, 0);
    let mut compared = 0;
    for (it, action) in actions.iter().enumerate() {
        let i = curio::rng::below(&mut rng, states.len());
        let a = if curio::rng::below(&mut rng, 3) == 0 { link.clone() } else { action.clone() };
        let got = sim.expand(&states[i], &a, it as u64);
        let mut fresh = sim.clone();
        match (got, fresh.expand(&states[i], &a, it as u64)) {
            (Outcome::Child(g), Outcome::Child(w)) => {
                assert_eq!(fingerprint(&mut fresh, &g), fingerprint(&mut fresh, &w), "expansion {it} ({a:?} from state {i}) differs");
                compared += 1;
                if states.len() < 40 {
                    states.push(g);
                }
            }
            (Outcome::Infeasible(x), Outcome::Infeasible(y)) => assert_eq!(x, y, "expansion {it}"),
            (g, w) => panic!("expansion {it} ({a:?}): reused world {g:?}, fresh world {w:?}"),
        }
    }
    assert!(compared > 60, "too few feasible expansions ({compared}) to mean anything");
    assert!(states.iter().any(|s| s.linked(2, 0, 1)), "no linked state was reached");
}
