//! The paper's tasks with the 7-DOF arm deciding feasibility (IK + RRT-Connect through
//! `ArmExpander`) on rapier: plan trajectories, the Block-Stack "clear of the arm" goal, scripted
//! and planned solutions.
//!
//! Samples-to-goal with and without the arm is a distribution over seeds:
//! `curio sweep --tasks three-stack --algos csp-noac,csp-noarm --seeds 10..29`.

use curio::{MaxSamples, NoCuriosity, Outcome, Planner, PlannerConfig, RandomPolicy, ReplayError, Simulator, Status, StepRecord};
use curio_rapier::RapierWorld;
use curio_sims::arm::{Arm, ArmExpander, ArmPlanner, FeasibilityConfig, StepMotion, plan_trajectories};
use curio_sims::{MacroAction, ManipSim, Profile, TaskOptions, TaskSpec, task_spec};

type ArmSim = ManipSim<RapierWorld, ArmExpander>;
mod common;
use common::{at, pp, run};

/// The arm as the CLI builds it: iiwa 14 at the released per-task scale, default budgets.
fn arm_sim(task: &str, profile: Profile) -> ArmSim {
    let spec = task_spec(task, &TaskOptions::profile(profile)).unwrap();
    let planner = ArmPlanner::new(Arm::iiwa14_mounted(&spec.robot).unwrap(), FeasibilityConfig::default()).unwrap();
    let expander = ArmExpander::new(planner, &spec).unwrap();
    ManipSim::with_expander(spec, expander).unwrap()
}

/// A scripted plan of `(raw action, seed)` steps as run.json records it, by expanding each step.
fn records(sim: &mut ArmSim, root: &<ArmSim as Simulator>::State, steps: &[(Vec<f32>, u64)]) -> Vec<StepRecord> {
    let mut state = root.clone();
    let mut out = Vec::new();
    for (raw, seed) in steps {
        let m = sim.decode(&state, raw).expect("scripted steps decode");
        state = match sim.expand(&state, &m, *seed) {
            Outcome::Child(c) => c,
            Outcome::Infeasible(why) => panic!("scripted step {m:?} infeasible: {why:?}"),
        };
        out.push(StepRecord {
            macro_action: serde_json::to_value(&m).unwrap(),
            raw_action: raw.clone(),
            seed: *seed,
            state: state.obs().to_vec(),
            motion: None,
        });
    }
    out
}

/// Inverse of `curio_sims::manip::reparameterize` on `[lo, hi)`.
fn unparam(v: f32, lo: f32, hi: f32) -> f32 {
    2.0 * (v - lo) / (hi - lo) - 1.0
}

/// A paper-codec raw action for a PickPlace on a task without links or knots.
fn raw_pick_place(spec: &TaskSpec, object: usize, r: f32, theta: f32, h: f32, yaw: f32) -> Vec<f32> {
    assert!(!spec.linking && spec.knots.is_empty());
    let k = spec.k();
    let mut raw = vec![0.0; spec.action_dim()];
    raw[object] = 1.0;
    let pi = std::f32::consts::PI;
    raw[k] = unparam(theta, -pi, pi);
    raw[k + 1] = unparam(r, spec.reach.radius[0], spec.reach.radius[1]);
    raw[k + 2] = unparam(h, spec.reach.height[0], spec.reach.height[1]);
    raw[k + 3] = unparam(yaw, -pi, pi);
    raw
}

#[test]
fn trajectories_of_a_scripted_two_stack_plan() {
    let mut sim = arm_sim("two-stack", Profile::Paper);
    let root = sim.start_state(7).unwrap();
    let o = root.obs();
    let w = sim.task().row_len();
    let (r, theta) = (o[w].hypot(o[w + 1]), o[w + 1].atan2(o[w]));
    // Cube 0 onto cube 1, one raw action (the decoded position is cube 1's, up to rounding).
    let script = vec![(raw_pick_place(sim.task(), 0, r, theta, 0.16, 0.2), 11u64)];
    let steps = records(&mut sim, &root, &script);
    let end = match sim.expand(&root, &sim.task().decode(&script[0].0, 0).unwrap(), script[0].1) {
        Outcome::Child(c) => c,
        Outcome::Infeasible(why) => panic!("scripted stack infeasible for the arm: {why:?}"),
    };
    assert!(sim.is_goal(&end), "{:?}", end.obs());

    let motions = plan_trajectories(&mut sim, &root, &steps).unwrap();
    assert_eq!(motions.len(), 1);
    let Some(StepMotion::PickPlace { approach, carry, retreat }) = &motions[0] else { panic!("{:?}", motions[0]) };
    let arm = Arm::iiwa14(1.2).unwrap();
    let home: Vec<f32> = arm.home().iter().map(|v| *v as f32).collect();
    let (lo, hi): (Vec<f64>, Vec<f64>) = (arm.chain().lower().collect(), arm.chain().upper().collect());
    for (name, seg) in [("approach", approach), ("carry", carry), ("retreat", retreat)] {
        assert!(seg.len() >= 2, "{name} has {} waypoints", seg.len());
        for q in seg {
            assert_eq!(q.len(), arm.dof());
            for (j, v) in q.iter().enumerate() {
                assert!((lo[j] as f32..=hi[j] as f32).contains(v), "{name}: joint {j} = {v} outside [{}, {}]", lo[j], hi[j]);
            }
        }
    }
    assert_eq!(approach[0], home, "the approach starts at home");
    assert_eq!(retreat.last().unwrap(), &home, "the retreat ends at home");
    assert_eq!(approach.last(), carry.first(), "the carry starts at the pick configuration");
    assert_eq!(carry.last(), retreat.first(), "the retreat starts at the place configuration");

    // Deterministic, and recording changes nothing the planner sees.
    assert_eq!(plan_trajectories(&mut sim, &root, &steps).unwrap(), motions);
    let again = match sim.expand(&root, &sim.task().decode(&script[0].0, 0).unwrap(), script[0].1) {
        Outcome::Child(c) => c,
        Outcome::Infeasible(why) => panic!("{why:?}"),
    };
    assert_eq!(again.obs(), end.obs());
    // A clone made after recording behaves the same.
    assert_eq!(plan_trajectories(&mut sim.clone(), &root, &steps).unwrap(), motions);

    // Bad input is an error, not a panic.
    let short = vec![StepRecord { raw_action: vec![0.0; 2], ..steps[0].clone() }];
    assert!(matches!(plan_trajectories(&mut sim, &root, &short), Err(ReplayError::Dimension { step: 0, .. })));
    let far = vec![steps[0].clone(), StepRecord { raw_action: vec![f32::NAN; 6], ..steps[0].clone() }];
    assert!(matches!(plan_trajectories(&mut sim, &root, &far), Err(ReplayError::NonFinite { step: 1 })));
}

#[test]
fn link_steps_record_the_reach_configuration_and_unlinks_none() {
    let mut sim = arm_sim("bookshelf", Profile::Paper);
    let root = sim.start_state(3).unwrap();
    let spec = sim.task().clone();
    let k = spec.k();
    // Paper codec on Bookshelf: [macro logits (pick-place, link)] [k objects] [4 pose] [one
    // logit per unordered pair: two rods, one pair].
    let mut link = vec![0.0; spec.action_dim()];
    link[1] = 1.0;
    link[2 + k + 4] = 1.0; // pair (0, 1)
    assert_eq!(spec.decode(&link, 0), Some(MacroAction::Link { a: 0, b: 1 }));
    let place = |object: usize, x: f32, y: f32| {
        let mut raw = vec![0.0; spec.action_dim()];
        raw[0] = 1.0;
        raw[2 + object] = 1.0;
        let pi = std::f32::consts::PI;
        raw[2 + k] = unparam(y.atan2(x), -pi, pi);
        raw[2 + k + 1] = unparam(x.hypot(y), spec.reach.radius[0], spec.reach.radius[1]);
        raw[2 + k + 2] = unparam(0.1, spec.reach.height[0], spec.reach.height[1]);
        raw[2 + k + 3] = unparam(0.0, -pi, pi);
        raw
    };
    let script = vec![(place(1, 0.45, -0.05), 0), (place(0, 0.49, -0.40), 1), (link.clone(), 2), (link, 3)];
    let steps = records(&mut sim, &root, &script);
    let motions = plan_trajectories(&mut sim, &root, &steps).unwrap();
    assert!(matches!(motions[0], Some(StepMotion::PickPlace { .. })));
    assert!(matches!(motions[1], Some(StepMotion::PickPlace { .. })));
    match &motions[2] {
        Some(StepMotion::Link { contact, q }) => {
            assert_eq!(q.len(), 7);
            assert!(contact.iter().all(|c| c.is_finite()));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(motions[3], None, "removing a link does not consult the arm");
    let json = serde_json::to_string(&motions).unwrap();
    assert!(json.contains("\"kind\":\"pick_place\"") && json.contains("\"kind\":\"link\""), "{json}");
}

#[test]
fn a_tower_leaning_on_the_arm_at_home_is_not_a_goal() {
    let mut sim = arm_sim("three-stack", Profile::Paper);
    let mut teleport = curio_rapier::build("three-stack", &TaskOptions::profile(Profile::Paper)).unwrap();
    let tower = |x: f32| [at(x, 0.0, 0.05), at(x, 0.0, 0.15), at(x, 0.0, 0.25)];
    // Out on the annulus the tower stands clear of the arm and counts.
    let clear = sim.state_from_poses(&tower(0.5)).unwrap();
    assert!(clear.evidence().held && !clear.evidence().touches_robot);
    assert!(sim.is_goal(&clear));
    // Beside the base the top block (centre 0.25 m) touches the upper arm's capsule (iiwa at
    // scale 1.2: the column from the shoulder up has a 9 cm radius) — it stands, but not on
    // its own, so it does not count.
    let leaning = sim.state_from_poses(&tower(0.13)).unwrap();
    assert!(leaning.evidence().held, "the tower itself stands");
    assert!(leaning.evidence().touches_robot);
    assert!(!sim.is_goal(&leaning));
    // Without the arm the same tower is a goal: only the arm's presence changes the verdict.
    let no_arm = teleport.state_from_poses(&tower(0.13)).unwrap();
    assert!(!no_arm.evidence().touches_robot);
    assert!(teleport.is_goal(&no_arm));
    // The reference profile's band test has no robot clause.
    let mut reference = arm_sim("three-stack", Profile::Reference);
    let leaning = reference.state_from_poses(&tower(0.13)).unwrap();
    assert!(reference.is_goal(&leaning));
}

/// What one planner run found.
#[derive(Debug)]
struct Run {
    /// Samples-to-goal, `None` if the budget ran out.
    solved: Option<u64>,
    /// Plan length.
    steps: usize,
}

/// The paper-profile planner with uniform random actions and `curiosity` ("none" or a neural
/// module name for `curio::nn::curiosity_by_name`), fixed seed.
fn solve<E: curio_sims::Expander + 'static>(sim: ManipSim<RapierWorld, E>, curiosity: &str, seed: u64, budget: u64) -> Run {
    let root = sim.clone().start_state(seed).unwrap();
    let config = PlannerConfig::paper();
    let curiosity: Box<dyn curio::Curiosity + Send> = match curiosity {
        "none" => Box::new(NoCuriosity),
        name => Box::new(curio::nn::curiosity_by_name(name, &sim.spec(), curio::Profile::Paper, seed).unwrap()),
    };
    let mut planner = Planner::new(sim, curiosity, RandomPolicy::new(), root, config, seed).unwrap();
    match planner.solve(&MaxSamples(budget), &mut ()).unwrap() {
        Status::Solved(plan) => Run { solved: Some(plan.samples), steps: plan.steps.len() },
        _ => Run { solved: None, steps: 0 },
    }
}

/// Bookshelf with the arm (scale 1.0): the teleport script of `physics_tasks.rs` lays the rods
/// radially through x = 0, where the inner rod end sits inside the arm's base column; the arm
/// cannot place a rod there. This script walks the overlap out beside the arm instead (x ≈ 0.45,
/// where the annulus allows 0.4 m of travel along y), then carries the linked 1.26 m tool to the
/// shelf by its inner rod.
fn arm_bookshelf_script() -> Vec<MacroAction> {
    let l = MacroAction::Link { a: 0, b: 1 };
    vec![
        pp(1, 0.45, -0.05, 0.1, 0.0),
        pp(0, 0.49, -0.40, 0.1, 0.0),
        l.clone(),
        pp(0, 0.49, -0.29, 0.1, 0.0),
        l.clone(),
        pp(0, 0.49, -0.40, 0.1, 0.0),
        l.clone(),
        pp(1, 0.0, -0.55, 0.58, 0.0),
    ]
}

#[test]
fn scripted_tool_solves_bookshelf_with_the_arm() {
    let mut sim = arm_sim("bookshelf", Profile::Paper);
    let start = sim.start_state(3).unwrap();
    let script = arm_bookshelf_script();
    let linked = run(&mut sim, &start, &script[..7]);
    assert!(linked.linked(2, 0, 1));
    assert!(!sim.is_goal(&linked));
    let end = run(&mut sim, &linked, &script[7..]);
    assert!(sim.is_goal(&end), "book z {}", end.obs()[14]);
    // The teleport script's first placement is one the arm rejects (the rod would lie through
    // its base).
    let teleport_first = pp(0, 0.0, -0.45, 0.1, 0.0);
    assert!(matches!(sim.expand(&start, &teleport_first, 0), Outcome::Infeasible(_)));
    // One rod alone does not reach the book: the same drop without the link leaves it.
    let unlinked = run(&mut sim, &linked, std::slice::from_ref(&script[6]));
    assert!(!unlinked.linked(2, 0, 1));
    let end = run(&mut sim, &unlinked, &script[7..]);
    assert!(!sim.is_goal(&end), "a single rod knocked the book off");
}

/// The paper-profile planner with the arm solves Two-Stack within a small budget (seed 0).
#[test]
fn planner_solves_two_stack_with_the_arm() {
    let run = solve(arm_sim("two-stack", Profile::Paper), "none", 0, 5_000);
    assert!(run.solved.is_some() && run.steps >= 1, "{run:?}");
}

/// The paper-profile planner with the arm solves Three-Stack, and the CLI's trajectory output
/// works on the plan it returns. Seed 1 is used because it is quick (931 samples, ~1 s in the
/// debug profile); seed 0 needs 30 430 samples (~25 s debug). Distributions over seeds, with and
/// without the arm, come from `curio sweep --algos csp-noac,csp-noarm`.
#[test]
fn planner_solves_three_stack_with_the_arm() {
    let solve_once = || {
        let sim = arm_sim("three-stack", Profile::Paper);
        let root = sim.clone().start_state(1).unwrap();
        let mut planner = Planner::new(sim.clone(), NoCuriosity, RandomPolicy::new(), root.clone(), PlannerConfig::paper(), 1).unwrap();
        let Status::Solved(plan) = planner.solve(&MaxSamples(5_000), &mut ()).unwrap() else { panic!("three-stack unsolved with the arm") };
        let p = planner.progress();
        // The arm is consulted: some samples are infeasible for it.
        assert!(p.feasible < p.samples, "{} of {} feasible", p.feasible, p.samples);
        (sim, root, plan)
    };
    let (mut sim, root, plan) = solve_once();
    assert!(sim.is_goal(&plan.steps.last().unwrap().state));
    let steps: Vec<StepRecord> = plan.steps.iter().map(StepRecord::of).collect();
    let motions = plan_trajectories(&mut sim, &root, &steps).unwrap();
    assert_eq!(motions.len(), plan.steps.len());
    // Three-Stack has only PickPlace: every step has a motion through the arm.
    assert!(motions.iter().all(|m| matches!(m, Some(StepMotion::PickPlace { .. }))), "{motions:?}");
    // Same seed, same plan (the arm's checks are deterministic inside the planner too).
    let (_, _, again) = solve_once();
    assert_eq!(again.samples, plan.samples);
    assert_eq!(again.steps.last().unwrap().obs, plan.steps.last().unwrap().obs);
}

/// The planner with RND curiosity solves Bookshelf with the arm, and every step of the plan has
/// its arm motion (PickPlace, AddLink) or none (RemoveLink). Measured: seed 0 in 50 993 samples
/// (9 steps, 24 670 feasible), ~40 s in release (29 893 before session 2's GEMM kernels changed
/// the networks' arithmetic). Run with
/// `cargo test --release -p curio-rapier --test arm_tasks -- --ignored planner_solves_bookshelf`.
#[test]
#[ignore = "about 30 s in release, far longer in debug"]
fn planner_solves_bookshelf_with_the_arm() {
    let sim = arm_sim("bookshelf", Profile::Paper);
    let root = sim.clone().start_state(0).unwrap();
    let curiosity = curio::nn::curiosity_by_name("rnd", &sim.spec(), curio::Profile::Paper, 0).unwrap();
    let mut planner = Planner::new(sim.clone(), curiosity, RandomPolicy::new(), root.clone(), PlannerConfig::paper(), 0).unwrap();
    let Status::Solved(plan) = planner.solve(&MaxSamples(100_000), &mut ()).unwrap() else { panic!("bookshelf unsolved with the arm") };
    let p = planner.progress();
    println!("bookshelf with the arm: {} samples, {} steps, {} feasible", plan.samples, plan.steps.len(), p.feasible);
    let mut sim = sim;
    assert!(sim.is_goal(&plan.steps.last().unwrap().state));
    let steps: Vec<StepRecord> = plan.steps.iter().map(StepRecord::of).collect();
    let motions = plan_trajectories(&mut sim, &root, &steps).unwrap();
    for (step, motion) in plan.steps.iter().zip(&motions) {
        match (&step.macro_action, motion) {
            (MacroAction::PickPlace { .. }, Some(StepMotion::PickPlace { .. })) | (MacroAction::Link { .. }, _) => {}
            (a, m) => panic!("{a:?} has motion {m:?}"),
        }
    }
}

/// Regression: on Launch-Block every PickPlace failed for the arm, so the defaults could not
/// solve it (0 of 10 seeds). The arm's home pose stood in the hanging bucket and the gallows
/// post rose between the robot and the bucket. Now the arm waits facing +y and the gallows
/// stands on the pivot side: the scripted solution (five cubes into the bucket, untie) is
/// feasible for the arm step by step.
#[test]
fn regression_launch_block_bucket_is_reachable_by_the_arm() {
    let mut sim = arm_sim("launch-block", Profile::Paper);
    let start = sim.start_state(1).unwrap();
    let spots = [(0.47, -0.08), (0.47, 0.0), (0.47, 0.08), (0.6, -0.05), (0.6, 0.05)];
    let mut script: Vec<_> = spots.iter().enumerate().map(|(i, &(x, y))| pp(i, x, y, 0.9, 0.0)).collect();
    script.push(MacroAction::Untie { knot: 0 });
    let end = run(&mut sim, &start, &script);
    assert!(sim.is_goal(&end), "launched gap {}", end.evidence().peak_gap);
}
