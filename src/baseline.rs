//! `curio plan --algo rrt|ppo|a2c|ppo-rnd|her`: the paper's baselines on the same tasks, budgets,
//! start states and run folder as the planner, so `curio sweep` and `curio replay` treat them
//! alike. Every baseline checkpoints and resumes as the planner does, every N samples exactly
//! (none has batches); RRT, the actor-critic family and HER each save their whole search.

use crate::CliError;
use crate::checkpoint::{Identity, Resume};
use crate::progress::{Bar, BatchLog};
use crate::run::{Motions, PlanArgs, Searched, budget, checkpoint_every, ensure_writable, finish_run, nets_for, save_nets};
use curio::{
    Curiosity, DrlAgent, DrlConfig, GoalConditioned, Her, HerConfig, MaxSamples, Observer, Policy, Rrt, RrtConfig, SampleConfiguration,
    StateCodec, Status, StopReason, Termination, TerminationExt,
};
use curio_rapier::run::RunFile;
use std::path::Path;
use std::time::Instant;

/// A baseline search that runs in pieces (each `solve` call continues the last, and any sample
/// boundary is one it continues from exactly) and is checkpointed between them.
trait Pieces<S: SampleConfiguration> {
    fn solve<T: Termination, O: Observer<S>>(&mut self, termination: &T, observer: &mut O) -> Result<Status<S>, curio::Error>;
    fn checkpoint(&self, meta: &[u8]) -> Result<Vec<u8>, curio::Error>;
    fn samples(&self) -> u64;
}

impl<S: SampleConfiguration + StateCodec> Pieces<S> for Rrt<S> {
    fn solve<T: Termination, O: Observer<S>>(&mut self, termination: &T, observer: &mut O) -> Result<Status<S>, curio::Error> {
        Rrt::solve(self, termination, observer)
    }
    fn checkpoint(&self, meta: &[u8]) -> Result<Vec<u8>, curio::Error> {
        Rrt::checkpoint(self, meta)
    }
    fn samples(&self) -> u64 {
        self.progress().samples
    }
}

impl<S: SampleConfiguration + StateCodec, C: Curiosity, P: Policy> Pieces<S> for DrlAgent<S, C, P> {
    fn solve<T: Termination, O: Observer<S>>(&mut self, termination: &T, observer: &mut O) -> Result<Status<S>, curio::Error> {
        DrlAgent::solve(self, termination, observer)
    }
    fn checkpoint(&self, meta: &[u8]) -> Result<Vec<u8>, curio::Error> {
        DrlAgent::checkpoint(self, meta)
    }
    fn samples(&self) -> u64 {
        self.progress().samples
    }
}

impl<S: SampleConfiguration + GoalConditioned> Pieces<S> for Her<S> {
    fn solve<T: Termination, O: Observer<S>>(&mut self, termination: &T, observer: &mut O) -> Result<Status<S>, curio::Error> {
        Her::solve(self, termination, observer)
    }
    fn checkpoint(&self, meta: &[u8]) -> Result<Vec<u8>, curio::Error> {
        Her::checkpoint(self, meta)
    }
    fn samples(&self) -> u64 {
        self.progress().samples
    }
}

/// Runs `search` under the run's budget, writing its checkpoint into `out` every
/// [`checkpoint_every`] samples and when it stops unsolved; returns the status and the wall time
/// of the whole run (the time before `resume`'s checkpoint included).
fn solve_in_pieces<S: SampleConfiguration, B: Pieces<S>>(
    search: &mut B,
    args: &PlanArgs,
    out: Option<&Path>,
    resume: Option<&Resume>,
    watch: &mut (Bar, BatchLog),
) -> Result<(Status<S>, f64), CliError> {
    let started = Instant::now();
    let prior_wall = resume.map_or(0.0, |r| r.wall_s);
    let wall = || prior_wall + started.elapsed().as_secs_f64();
    let every = checkpoint_every(args);
    let Some(dir) = out.filter(|_| every > 0) else {
        let status = search.solve(&budget(args), watch)?;
        return Ok((status, wall()));
    };
    let write = |search: &B, log: &mut BatchLog| -> Result<(), CliError> {
        // The lines go to disk before the checkpoint that counts them.
        let batches = log.flush(dir)?;
        let meta = serde_json::to_vec(&Identity::of(args, wall(), batches)).expect("a run description serialises");
        crate::checkpoint::write(dir, &search.checkpoint(&meta)?)
    };
    loop {
        let next = search.samples().saturating_add(every);
        let status = search.solve(&budget(args).or(MaxSamples(next)), watch)?;
        // Stopped by the piece's end, not by the run's budget: checkpoint and go on.
        let piece_ended = matches!(status, Status::Exhausted(StopReason::Samples)) && search.samples() < args.max_samples;
        if matches!(status, Status::Solved(_)) {
            return Ok((status, wall()));
        }
        write(search, &mut watch.1)?;
        if !piece_ended {
            return Ok((status, wall()));
        }
    }
}

/// Runs the baseline `args.algo` from `root` (continuing `resume`'s checkpoint when given) and
/// returns (and, into `out`, writes) its run.
pub(crate) fn plan_baseline<S: SampleConfiguration + GoalConditioned + StateCodec>(
    args: &PlanArgs,
    out: Option<&Path>,
    progress: bool,
    sim: S,
    root: S::State,
    motions: Motions<'_, S>,
    resume: Option<&Resume>,
) -> Result<RunFile, CliError> {
    args.parts()?;
    let log = resume.map_or_else(BatchLog::default, |r| BatchLog::resumed(r.batches.0, r.batches.1));
    let mut watch = (Bar::new(args.max_samples, progress), log);
    let resume_failed = |e: curio::Error| CliError::Input(format!("cannot resume from '{}': {e}", out.unwrap_or(Path::new(".")).display()));
    if args.algo == "rrt" {
        if args.save_nets.is_some() || args.load_nets.is_some() {
            return Err(CliError::Input("--algo rrt has no networks to save or load".into()));
        }
        let config = RrtConfig::default().with_node_capacity(args.max_nodes);
        let mut rrt = match resume {
            Some(r) => Rrt::resume(sim, root, config, args.seed, &r.bytes).map_err(resume_failed)?,
            None => Rrt::new(sim, root, config, args.seed)?,
        };
        if let Some(dir) = out.filter(|_| resume.is_some()) {
            crate::checkpoint::remove_stale(dir);
        }
        let (status, wall_s) = solve_in_pieces(&mut rrt, args, out, resume, &mut watch)?;
        watch.0.finish();
        let searched = Searched {
            batches: &mut watch.1,
            status: &status,
            progress: rrt.progress(),
            nodes: rrt.tree().len(),
            config: serde_json::json!({ "rrt": config }),
            wall_s,
            tree: out.filter(|_| args.tree.any()).map(|_| rrt.export()),
            best: crate::run::best_node(rrt.tree(), rrt.simulator()),
        };
        let run = finish_run(args, out, rrt.simulator(), rrt.tree().root_state(), searched, motions)?;
        crate::checkpoint::remove_if_solved(out, &run);
        return Ok(run);
    }
    if args.algo == "her" {
        if args.save_nets.is_some() || args.load_nets.is_some() {
            return Err(CliError::Input("--algo her does not save or load its networks".into()));
        }
        let mut config = HerConfig::paper();
        if let Some(b) = args.batch_size {
            config.batch_size = b;
        }
        let mut her = match resume {
            Some(r) => Her::resume(sim, root, config, args.seed, &r.bytes).map_err(resume_failed)?,
            None => Her::new(sim, root, config, args.seed)?,
        };
        if let Some(dir) = out.filter(|_| resume.is_some()) {
            crate::checkpoint::remove_stale(dir);
        }
        let (status, wall_s) = solve_in_pieces(&mut her, args, out, resume, &mut watch)?;
        watch.0.finish();
        let searched = Searched {
            batches: &mut watch.1,
            status: &status,
            progress: her.progress(),
            nodes: 0,
            config: serde_json::json!({ "her": her.config(), "episodes": her.episodes() }),
            wall_s,
            tree: None,
            best: None,
        };
        let run = finish_run(args, out, her.simulator(), her.root_state(), searched, motions)?;
        crate::checkpoint::remove_if_solved(out, &run);
        return Ok(run);
    }
    if let Some(dir) = &args.save_nets {
        ensure_writable(dir)?;
    }
    let (curiosity, policy) = nets_for(args, &sim.spec(), None)?;
    let mut config = DrlConfig::with_novelty(if args.algo == "ppo-rnd" { args.alpha } else { 1.0 });
    if let Some(b) = args.batch_size {
        config.batch_size = b;
    }
    let mut agent = match resume {
        Some(r) => DrlAgent::resume(sim, curiosity, policy, root, config, args.seed, &r.bytes).map_err(resume_failed)?,
        None => DrlAgent::new(sim, curiosity, policy, root, config, args.seed)?,
    };
    if let Some(dir) = out.filter(|_| resume.is_some()) {
        crate::checkpoint::remove_stale(dir);
    }
    let (status, wall_s) = solve_in_pieces(&mut agent, args, out, resume, &mut watch)?;
    watch.0.finish();
    if let Some(dir) = &args.save_nets {
        save_nets(args, &agent.simulator().spec(), dir, agent.curiosity(), agent.policy())?;
    }
    let searched = Searched {
        batches: &mut watch.1,
        status: &status,
        progress: agent.progress(),
        nodes: 0,
        config: serde_json::json!({ "drl": config, "resets": agent.resets() }),
        wall_s,
        tree: None,
        best: None,
    };
    let run = finish_run(args, out, agent.simulator(), agent.root_state(), searched, motions)?;
    crate::checkpoint::remove_if_solved(out, &run);
    Ok(run)
}
