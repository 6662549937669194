//! What a checkpoint of a physical search costs: its size, the time to encode and write it, and
//! the time `Planner::resume` takes to rebuild the tree by re-expansion, on three-stack with RND
//! and PPO at a few thousand nodes. A measurement, not a check: run it with
//! `cargo test --workspace --test checkpoint_cost -- --ignored --nocapture`.

use curio::{Outcome, Planner, PlannerConfig, SimSpec, Simulator, StateCodec, StateStorage, from_fn};
use curio_rapier::RapierSim;
use std::time::Instant;

/// Three-stack with its goal switched off, so the tree grows to the size being measured.
#[derive(Clone)]
struct NoGoal(RapierSim);

impl Simulator for NoGoal {
    type State = <RapierSim as Simulator>::State;
    type MacroAction = <RapierSim as Simulator>::MacroAction;
    fn spec(&self) -> SimSpec {
        self.0.spec()
    }
    fn observe(&self, s: &Self::State, obs: &mut [f32]) {
        self.0.observe(s, obs)
    }
    fn observe_before_settle(&self, s: &Self::State, obs: &mut [f32]) -> bool {
        self.0.observe_before_settle(s, obs)
    }
    fn decode(&self, state: &Self::State, raw: &[f32]) -> Option<Self::MacroAction> {
        self.0.decode(state, raw)
    }
    fn expand(&mut self, s: &Self::State, a: &Self::MacroAction, seed: u64) -> Outcome<Self::State> {
        self.0.expand(s, a, seed)
    }
    fn is_goal(&self, _s: &Self::State) -> bool {
        false
    }
}

impl StateCodec for NoGoal {
    fn state_storage(&self) -> StateStorage {
        self.0.state_storage()
    }
}

#[test]
#[ignore = "a measurement; prints sizes and times"]
fn three_stack_checkpoint_size_and_times() {
    let mut sim = NoGoal(curio_rapier::build("three-stack", &curio_sims::TaskOptions::default()).unwrap());
    let root = sim.0.start_state(1).unwrap();
    let spec = sim.spec();
    let parts = || {
        (
            curio::nn::curiosity_by_name("rnd", &spec, curio::Profile::Paper, 1).unwrap(),
            curio::nn::policy_by_name("ppo", &spec, curio::Profile::Paper, 2).unwrap(),
        )
    };
    let config = PlannerConfig::paper().with_threads(2).with_node_capacity(1 << 20);
    let (c, p) = parts();
    let mut planner = Planner::new(sim.clone(), c, p, root.clone(), config.clone(), 1).unwrap();
    for target in [1000usize, 2000, 4000] {
        let started = Instant::now();
        planner.solve(&from_fn(move |p: &curio::Progress| p.nodes >= target), &mut ()).unwrap();
        let searched = started.elapsed();
        let t = Instant::now();
        let bytes = planner.checkpoint(&[]).unwrap();
        let encode = t.elapsed();
        let t = Instant::now();
        let path = std::env::temp_dir().join(format!("curio-checkpoint-cost-{}.bin", std::process::id()));
        {
            use std::io::Write;
            let mut f = std::fs::File::create(&path).unwrap();
            f.write_all(&bytes).unwrap();
            f.sync_all().unwrap();
        }
        let write = t.elapsed();
        let _ = std::fs::remove_file(&path);
        let (c, p) = parts();
        let t = Instant::now();
        let resumed = Planner::resume(sim.clone(), c, p, root.clone(), config.clone(), 1, &bytes).unwrap();
        let resume = t.elapsed();
        assert_eq!(resumed.tree().len(), planner.tree().len());
        println!(
            "{} nodes, {} samples (searched {:.1} s so far): checkpoint {:.2} MB ({:.0} B/node), encode {:.0} ms, write+fsync {:.0} ms, resume {:.2} s",
            planner.tree().len(),
            planner.progress().samples,
            searched.as_secs_f64(),
            bytes.len() as f64 / 1e6,
            bytes.len() as f64 / planner.tree().len() as f64,
            encode.as_secs_f64() * 1e3,
            write.as_secs_f64() * 1e3,
            resume.as_secs_f64()
        );
    }
    let _ = &mut sim;
}
