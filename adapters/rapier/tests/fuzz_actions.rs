//! Hostile raw actions (NaN, ±infinity, ±f32::MAX, subnormals, -0, huge and tiny values, wrong
//! lengths) through `decode` and `expand` of every built-in task on both profiles, with and
//! without the arm: never a panic; a raw action with a non-finite value never decodes (the
//! planner counts it as `Infeasible::BadAction`); a macro-action with a non-finite parameter is
//! `Infeasible::BadAction`; every child a finite action reaches has a finite observation.

use curio::{Infeasible, Outcome, Profile, Simulator};
use curio_rapier::RapierSim;
use curio_rapier::run::{Task, build_with_arm};
use curio_sims::analytic::{BlocksAction, Move, Simple2d};
use curio_sims::{MacroAction, TaskOptions};
use proptest::prelude::*;

/// The values a policy's raw output must survive: non-finite ones, the extremes of f32, the
/// smallest subnormal, both zeros and ordinary values.
const SPECIAL: [f32; 14] =
    [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::MAX, f32::MIN, f32::MIN_POSITIVE, 1e-45, -1e-45, -0.0, 0.0, 1e30, -1e30, 1.0, -1.0];

/// One raw value: a special one or any f32 bit pattern (NaN payloads, subnormals included).
fn value() -> impl Strategy<Value = f32> {
    prop_oneof![3 => prop::sample::select(SPECIAL.to_vec()), 1 => any::<u32>().prop_map(f32::from_bits), 1 => -2.0f32..2.0]
}

/// Every task, each profile: the physical tasks once per profile, the analytic ones once.
fn physical() -> Vec<(&'static str, Profile)> {
    curio_sims::tasks().iter().flat_map(|t| [(t.name, Profile::Paper), (t.name, Profile::Reference)]).collect()
}

/// Decodes `raw` as from `state`: a non-finite value or a wrong length must not decode; a
/// finite raw action of the right length must.
fn check_decode<S: Simulator>(sim: &S, state: &S::State, raw: &[f32]) -> Option<S::MacroAction> {
    let dim = sim.spec().action_dim;
    let m = sim.decode(state, raw);
    if raw.len() != dim || raw.iter().any(|v| !v.is_finite()) {
        assert!(m.is_none(), "{raw:?} decoded to {m:?}");
    } else {
        assert!(m.is_some(), "{raw:?} did not decode");
    }
    m
}

/// Expands `m` from `state`: a child's observation must be finite.
fn check_expand<S: Simulator>(sim: &mut S, state: &S::State, m: &S::MacroAction) -> Result<bool, Infeasible> {
    match sim.expand(state, m, 7) {
        Outcome::Child(c) => {
            let mut obs = vec![0.0; sim.spec().obs_dim];
            sim.observe(&c, &mut obs);
            assert!(obs.iter().all(|v| v.is_finite()), "{m:?} reached a non-finite state {obs:?}");
            Ok(sim.is_goal(&c))
        }
        Outcome::Infeasible(why) => Err(why),
    }
}

/// Non-finite values in each parameter of each kind of macro-action.
fn non_finite_macro_actions(k: usize) -> Vec<MacroAction> {
    let mut out = Vec::new();
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        for slot in 0..4 {
            let mut v = [0.5f32, 0.0, 0.3, 0.0];
            v[slot] = bad;
            out.push(MacroAction::PickPlace { object: k - 1, position: [v[0], v[1], v[2]], yaw: v[3] });
        }
    }
    out
}

#[test]
fn non_finite_macro_actions_are_bad_actions_on_every_task_and_profile() {
    for (name, profile) in physical() {
        let mut sim = curio_rapier::build(name, &TaskOptions::profile(profile)).unwrap();
        let root = sim.start_state(3).unwrap();
        for m in non_finite_macro_actions(sim.task().k()) {
            assert_eq!(check_expand(&mut sim, &root, &m), Err(Infeasible::BadAction), "{name} {profile:?} {m:?}");
        }
        // Out-of-range object indices and knots are bad actions too, not panics.
        for m in [
            MacroAction::PickPlace { object: usize::MAX, position: [0.5, 0.0, 0.3], yaw: 0.0 },
            MacroAction::Link { a: usize::MAX, b: 0 },
            MacroAction::Untie { knot: usize::MAX },
        ] {
            assert_eq!(check_expand(&mut sim, &root, &m), Err(Infeasible::BadAction), "{name} {profile:?} {m:?}");
        }
    }
}

#[test]
fn non_finite_macro_actions_are_bad_actions_with_the_arm() {
    for name in ["three-stack", "push-away", "bookshelf"] {
        let mut sim = build_with_arm(name, &TaskOptions::profile(Profile::Paper), None).unwrap();
        let root = sim.start_state(3).unwrap();
        for m in non_finite_macro_actions(sim.task().k()) {
            assert_eq!(check_expand(&mut sim, &root, &m), Err(Infeasible::BadAction), "{name} arm {m:?}");
        }
    }
}

#[test]
fn regression_simple_2d_non_finite_move_is_a_bad_action_not_a_nan_state() {
    let mut sim = Simple2d;
    let root = sim.start_state();
    for angle in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        assert_eq!(check_expand(&mut sim, &root, &Move { angle }), Err(Infeasible::BadAction));
    }
    // Only a raw action of the task's length decodes, and only when every value is finite.
    assert!(sim.decode(&root, &[0.5]).is_none());
    assert!(sim.decode(&root, &[0.5, f32::NAN]).is_none());
    assert!(sim.decode(&root, &[0.5, 0.5, 0.5]).is_none());
}

#[test]
fn regression_blocks_decode_refuses_non_finite_object_scores_and_wrong_lengths() {
    let Ok(Task::Blocks(mut sim)) = Task::by_name("blocks-3") else { panic!("blocks-3") };
    let root = sim.start_state(1);
    let dim = sim.spec().action_dim;
    let mut raw = vec![0.1; dim];
    raw[0] = f32::NAN;
    assert!(sim.decode(&root, &raw).is_none());
    assert!(sim.decode(&root, &vec![0.1; dim + 1]).is_none());
    let bad = BlocksAction { object: 0, x: f32::NAN, y: 0.0, z: 0.1, yaw: 0.0 };
    assert_eq!(check_expand(&mut sim, &root, &bad), Err(Infeasible::BadAction));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    /// Decoding is cheap: a hostile raw action per task and profile per case, hostile lengths
    /// included.
    #[test]
    fn hostile_raw_actions_decode_or_are_refused(values in prop::collection::vec(value(), 128), len_delta in -2i32..=2) {
        let sized = |dim: usize, i: usize| -> Vec<f32> {
            let n = (dim as i32 + len_delta).max(0) as usize;
            values.iter().cycle().skip(i).take(n).copied().collect()
        };
        for (i, (name, profile)) in physical().into_iter().enumerate() {
            let mut sim = curio_rapier::build(name, &TaskOptions::profile(profile)).unwrap();
            let root = sim.start_state(0).unwrap();
            check_decode(&sim, &root, &sized(sim.spec().action_dim, i));
        }
        check_decode(&Simple2d, &Simple2d.start_state(), &sized(Simple2d.spec().action_dim, 0));
        for name in ["blocks-3", "blocks-5"] {
            let Ok(Task::Blocks(b)) = Task::by_name(name) else { panic!("{name}") };
            check_decode(&b, &b.start_state(0), &sized(b.spec().action_dim, 1));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, failure_persistence: None, ..ProptestConfig::default() })]

    /// Expanding settles the physics, so fewer cases: each case expands one hostile raw action
    /// on every physical task and profile from a settled start state.
    #[test]
    fn hostile_raw_actions_expand_to_finite_children_or_infeasible(values in prop::collection::vec(value(), 64)) {
        for (i, (name, profile)) in physical().into_iter().enumerate() {
            let mut sim: RapierSim = curio_rapier::build(name, &TaskOptions::profile(profile)).unwrap();
            let root = sim.start_state(i as u64).unwrap();
            let dim = sim.spec().action_dim;
            let r: Vec<f32> = values.iter().cycle().skip(i).take(dim).copied().collect();
            if let Some(m) = check_decode(&sim, &root, &r) {
                let _ = check_expand(&mut sim, &root, &m);
            }
        }
    }

    #[test]
    fn hostile_raw_actions_never_panic_the_analytic_worlds(values in prop::collection::vec(value(), 16)) {
        let mut s2 = Simple2d;
        let root = s2.start_state();
        if let Some(m) = check_decode(&s2, &root, &values[..2]) {
            let _ = check_expand(&mut s2, &root, &m);
        }
        for name in ["blocks-3", "blocks-5"] {
            let Ok(Task::Blocks(mut b)) = Task::by_name(name) else { panic!("{name}") };
            let root = b.start_state(values.len() as u64);
            let dim = b.spec().action_dim;
            if let Some(m) = check_decode(&b, &root, &values[..dim]) {
                let _ = check_expand(&mut b, &root, &m);
            }
        }
    }
}
