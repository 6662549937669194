//! Samples-to-goal of CSP with uniform random actions on the rapier tasks over several seeds
//! (an experiment, not a check: `#[ignore]`d). Run with
//! `cargo test --release -p curio-rapier --test samples_to_goal -- --ignored --nocapture`
//! and optionally `CURIO_TASKS=three-stack,push-away CURIO_SEEDS=5 CURIO_BUDGET=300000
//! CURIO_PROFILE=paper|reference CURIO_CURIOSITY=none|rnd CURIO_PRINT_PLAN=1`.

use curio::nn::world::{WorldConfig, WorldModel};
use curio::{Curiosity, MaxSamples, NoCuriosity, Planner, PlannerConfig, RandomPolicy, Simulator, Status};
use curio_rapier::RapierSim;
use curio_sims::{TaskOptions, TaskProfile};

fn solve<C: Curiosity>(sim: RapierSim, curiosity: C, config: PlannerConfig, seed: u64, budget: u64, task: &str) -> Option<u64> {
    let root = {
        let mut s = sim.clone();
        s.start_state(seed).unwrap()
    };
    let mut planner = Planner::new(sim, curiosity, RandomPolicy::new(), root, config, seed).unwrap();
    let t = std::time::Instant::now();
    let status = planner.solve(&MaxSamples(budget), &mut ()).unwrap();
    let secs = t.elapsed().as_secs_f64();
    match status {
        Status::Solved(plan) => {
            println!("{task} seed {seed}: solved in {} samples, {} steps, {secs:.1} s", plan.samples, plan.steps.len());
            if std::env::var("CURIO_PRINT_PLAN").is_ok() {
                for step in &plan.steps {
                    println!("    {:?} -> {:?}", step.macro_action, &step.obs[..6]);
                }
            }
            Some(plan.samples)
        }
        other => {
            println!("{task} seed {seed}: {other:?} after {} samples, {secs:.1} s", planner.progress().samples);
            None
        }
    }
}

#[test]
#[ignore = "experiment: minutes in release; prints samples-to-goal per task and seed"]
fn samples_to_goal_over_seeds() {
    let tasks = std::env::var("CURIO_TASKS").unwrap_or_else(|_| "three-stack,push-away,five-stack".into());
    let seeds: u64 = std::env::var("CURIO_SEEDS").ok().and_then(|s| s.parse().ok()).unwrap_or(5);
    let budget: u64 = std::env::var("CURIO_BUDGET").ok().and_then(|s| s.parse().ok()).unwrap_or(200_000);
    let profile = match std::env::var("CURIO_PROFILE").as_deref() {
        Ok("reference") => TaskProfile::Reference,
        _ => TaskProfile::Paper,
    };
    let rnd = std::env::var("CURIO_CURIOSITY").as_deref() == Ok("rnd");
    for task in tasks.split(',') {
        let mut solved = Vec::new();
        for seed in 0..seeds {
            let sim = curio_rapier::build(task, &TaskOptions::profile(profile)).unwrap();
            let config = PlannerConfig::for_profile(profile.into());
            let result = if rnd {
                let world = match profile {
                    TaskProfile::Paper => WorldConfig::paper(5e-4),
                    TaskProfile::Reference => WorldConfig::reference(5e-4),
                };
                let curiosity = WorldModel::rnd(&sim.spec(), world, seed).unwrap();
                solve(sim, curiosity, config, seed, budget, task)
            } else {
                solve(sim, NoCuriosity, config, seed, budget, task)
            };
            solved.push(result);
        }
        let mut ok: Vec<u64> = solved.iter().flatten().copied().collect();
        ok.sort();
        println!("{task} ({profile:?}, {}): solved {}/{}, samples {ok:?}", if rnd { "rnd" } else { "none" }, ok.len(), solved.len());
    }
}
