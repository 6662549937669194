//! `curio plan --algo rrt|ppo|a2c|ppo-rnd|her`: the paper's baselines on the same tasks, budgets,
//! start states and run folder as the planner, so `curio sweep` and `curio replay` treat them
//! alike.

use crate::CliError;
use crate::progress::{Bar, BatchLog};
use crate::run::{Motions, PlanArgs, Searched, budget, ensure_writable, finish_run, nets_for, save_nets};
use curio::{DrlAgent, DrlConfig, GoalConditioned, Her, HerConfig, Rrt, RrtConfig, SampleConfiguration};
use curio_rapier::run::RunFile;
use std::path::Path;
use std::time::Instant;

/// Runs the baseline `args.algo` from `root` and returns (and, into `out`, writes) its run.
pub(crate) fn plan_baseline<S: SampleConfiguration + GoalConditioned>(
    args: &PlanArgs,
    out: Option<&Path>,
    progress: bool,
    sim: S,
    root: S::State,
    motions: Motions<'_, S>,
) -> Result<RunFile, CliError> {
    args.parts()?;
    let mut watch = (Bar::new(args.max_samples, progress), BatchLog::default());
    if args.algo == "rrt" {
        if args.save_nets.is_some() || args.load_nets.is_some() {
            return Err(CliError::Input("--algo rrt has no networks to save or load".into()));
        }
        let config = RrtConfig::default().with_node_capacity(args.max_nodes);
        let mut rrt = Rrt::new(sim, root, config, args.seed)?;
        let started = Instant::now();
        let status = rrt.solve(&budget(args), &mut watch)?;
        let wall_s = started.elapsed().as_secs_f64();
        watch.0.finish();
        let searched = Searched {
            batches: &watch.1,
            status: &status,
            progress: rrt.progress(),
            nodes: rrt.tree().len(),
            config: serde_json::json!({ "rrt": config }),
            wall_s,
            tree: out.filter(|_| args.tree.any()).map(|_| rrt.export()),
            best: crate::run::best_node(rrt.tree(), rrt.simulator()),
        };
        return finish_run(args, out, rrt.simulator(), rrt.tree().root_state(), searched, motions);
    }
    if args.algo == "her" {
        if args.save_nets.is_some() || args.load_nets.is_some() {
            return Err(CliError::Input("--algo her does not save or load its networks".into()));
        }
        let mut config = HerConfig::paper();
        if let Some(b) = args.batch_size {
            config.batch_size = b;
        }
        let mut her = Her::new(sim, root, config, args.seed)?;
        let started = Instant::now();
        let status = her.solve(&budget(args), &mut watch)?;
        let wall_s = started.elapsed().as_secs_f64();
        watch.0.finish();
        let searched = Searched {
            batches: &watch.1,
            status: &status,
            progress: her.progress(),
            nodes: 0,
            config: serde_json::json!({ "her": her.config(), "episodes": her.episodes() }),
            wall_s,
            tree: None,
            best: None,
        };
        return finish_run(args, out, her.simulator(), her.root_state(), searched, motions);
    }
    if let Some(dir) = &args.save_nets {
        ensure_writable(dir)?;
    }
    let (curiosity, policy) = nets_for(args, &sim.spec(), None)?;
    let mut config = DrlConfig::with_novelty(if args.algo == "ppo-rnd" { args.alpha } else { 1.0 });
    if let Some(b) = args.batch_size {
        config.batch_size = b;
    }
    let mut agent = DrlAgent::new(sim, curiosity, policy, root, config, args.seed)?;
    let started = Instant::now();
    let status = agent.solve(&budget(args), &mut watch)?;
    let wall_s = started.elapsed().as_secs_f64();
    watch.0.finish();
    if let Some(dir) = &args.save_nets {
        save_nets(args, &agent.simulator().spec(), dir, agent.curiosity(), agent.policy())?;
    }
    let searched = Searched {
        batches: &watch.1,
        status: &status,
        progress: agent.progress(),
        nodes: 0,
        config: serde_json::json!({ "drl": config, "resets": agent.resets() }),
        wall_s,
        tree: None,
        best: None,
    };
    finish_run(args, out, agent.simulator(), agent.root_state(), searched, motions)
}
