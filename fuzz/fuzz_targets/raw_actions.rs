//! Arbitrary f32 bit patterns (NaN payloads, infinities, subnormals, -0) as raw actions for
//! every physical task on both profiles: a raw action with a non-finite value never decodes (the
//! planner counts it as a bad action); a finite one decodes, and expands to a child with a finite
//! observation or to an infeasible outcome — never a panic.
#![no_main]

use curio::{Outcome, Profile, Simulator};
use curio_sims::TaskOptions;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else { return };
    let tasks = curio_sims::tasks();
    let task = tasks[pick as usize % tasks.len()].name;
    let profile = if pick & 0x80 == 0 { Profile::Paper } else { Profile::Reference };
    let mut sim = curio_rapier::build(task, &TaskOptions::profile(profile)).expect("built-in task builds");
    let root = sim.start_state(u64::from(pick)).expect("start state");
    let raw: Vec<f32> = rest.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    let m = sim.decode(&root, &raw);
    if raw.len() != sim.spec().action_dim || raw.iter().any(|v| !v.is_finite()) {
        assert!(m.is_none());
        return;
    }
    let m = m.expect("a finite raw action of the right length decodes");
    if let Outcome::Child(c) = sim.expand(&root, &m, 0) {
        let mut obs = vec![0.0; sim.spec().obs_dim];
        sim.observe(&c, &mut obs);
        assert!(obs.iter().all(|v| v.is_finite()));
    }
});
