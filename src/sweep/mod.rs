//! `curio sweep`: a claim about search quality is a distribution over seeds, so this runs a grid
//! of tasks × named configurations × seeds, appends one JSON line per finished trial, resumes a
//! stopped sweep where it left off, and summarises samples-to-goal per task and configuration.
//! A grid can be split into shards run by separate processes (a Slurm array, a Kubernetes
//! Indexed Job) and their logs merged back with `curio sweep merge`.

mod algos;
pub(crate) mod log;
mod merge;
pub(crate) mod shard;
mod summary;
mod transfer;

pub use log::{Trial, read_finished};
pub use merge::{merge_trials, rows_of};
pub use summary::quantile;

use crate::CliError;
use crate::run::{PlanArgs, execute};
use algos::{Algo, algo};
use shard::{Shard, parse_shard};
use std::collections::BTreeMap;
use std::fs;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;

/// `curio sweep`: run a grid (the flags), or one of the subcommands on finished logs.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepCommand {
    /// What to do with finished logs instead of running a grid.
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The grid to run.
    #[command(flatten)]
    pub run: SweepArgs,
}

/// Subcommands of `curio sweep`.
#[derive(Debug, clap::Subcommand)]
pub enum SweepAction {
    /// Join trial logs (e.g. one per shard) into one log and write its summary beside it.
    Merge(merge::MergeArgs),
}

/// Arguments of `curio sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Comma-separated task names (see `curio tasks`).
    #[arg(long, value_delimiter = ',', required = true)]
    pub tasks: Vec<String>,
    /// Comma-separated configuration names. The planner: csp, csp-noac, csp-noarm, csp-fd,
    /// csp-se (physical tasks), csp-none, reference, reference-fd, reference-none. The paper's
    /// baselines (paper profile, the arm): rrt, ppo, a2c, ppo-rnd (alpha 0.5), ppo-rnd-A for
    /// alpha A in 0, 0.1, 0.5, 0.9, 0.99, 1, and her.
    #[arg(long, value_delimiter = ',', default_value = "csp")]
    pub algos: Vec<String>,
    /// Seeds: `N` for 0..N-1, or `A..B` for A to B inclusive; at most a million ([`MAX_SEEDS`]).
    #[arg(long, default_value = "10", value_parser = parse_seeds)]
    pub seeds: Seeds,
    /// Sample budget of each trial. The default is the paper's cap, 10^7 samples, which takes hours
    /// for an unsolved physical trial on one machine; pass a smaller budget for shorter sweeps.
    #[arg(long, default_value_t = 10_000_000, value_parser = crate::run::positive_u64)]
    pub max_samples: u64,
    /// Wall-time budget of each trial, in seconds.
    #[arg(long, value_parser = crate::run::positive_f64)]
    pub max_seconds: Option<f64>,
    /// Resident-memory limit of the sweep process (all trials running at once), as for `curio
    /// plan --max-memory` (e.g. `8G`). A trial it stops is not logged (the machine stopped it, not
    /// its budget); the sweep then stops with exit status 1, keeping every finished trial, and the
    /// same command with a higher limit or fewer --jobs resumes. Linux only.
    #[arg(long, value_parser = crate::run::byte_size)]
    pub max_memory: Option<u64>,
    /// Trial log (JSON lines); appended to, and trials already in it are skipped. Each shard
    /// needs a log of its own.
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Trials run at once (default: every core). Each gets cores / jobs expansion threads; the
    /// results do not depend on either.
    #[arg(long, value_parser = crate::run::positive_usize)]
    pub jobs: Option<usize>,
    /// Run only shard I of N (0-based): the trials whose position in the grid's order (task,
    /// configuration, seed) is I modulo N. Default: from a Slurm array (SLURM_ARRAY_TASK_ID of
    /// SLURM_ARRAY_TASK_COUNT) or a Kubernetes Indexed Job (JOB_COMPLETION_INDEX of --shards),
    /// else the whole grid.
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// Save each trial's trained networks into DIR/<task>/<configuration>/seed-<seed>/: a run
    /// set that a later sweep's --transfer-from starts from.
    #[arg(long)]
    pub save_nets: Option<PathBuf>,
    /// Start trials from the networks of a run set written by --save-nets (the paper's
    /// transfer). The target's k-th seed starts from the set's k-th run (by seed) of the same
    /// configuration of the source task.
    #[arg(long)]
    pub transfer_from: Option<PathBuf>,
    /// The run set's task to transfer from (default: its only task).
    #[arg(long, requires = "transfer_from")]
    pub transfer_task: Option<String>,
    /// Transfer conditions, each a column of the grid logged as `<configuration>+<condition>`
    /// (`none` keeps the plain name): none, curiosity, policy, full.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "full", requires = "transfer_from")]
    pub transfer: Vec<transfer::Condition>,
    /// The shard count for a Kubernetes Indexed Job, whose index is JOB_COMPLETION_INDEX
    /// (default: the CURIO_SHARDS variable).
    #[arg(long, conflicts_with = "shard", value_parser = crate::run::positive_u64)]
    pub shards: Option<u64>,
}

/// A seed range, inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Seeds {
    /// First seed.
    pub first: u64,
    /// Last seed (inclusive).
    pub last: u64,
}

/// The most seeds one sweep takes: a grid is built in memory before the first trial runs, so a
/// range like `0..18446744073709551615` would allocate until the machine runs out (and its
/// length would not fit a u64). A million seeds per task and configuration is far past any sweep
/// the paper's statistics need.
pub const MAX_SEEDS: u64 = 1_000_000;

pub(crate) fn parse_seeds(s: &str) -> Result<Seeds, String> {
    let num = |t: &str| t.trim().parse::<u64>().map_err(|_| format!("'{t}' is not a seed (a non-negative integer)"));
    let seeds = match s.split_once("..") {
        Some((a, b)) => {
            let (first, last) = (num(a)?, num(b)?);
            if last < first {
                return Err(format!("seed range {first}..{last} is empty"));
            }
            Seeds { first, last }
        }
        None => match num(s)? {
            0 => return Err("the seed count must be at least 1".into()),
            n => Seeds { first: 0, last: n - 1 },
        },
    };
    // `last - first` cannot overflow (last >= first); `+ 1` could, so compare before adding.
    if seeds.last - seeds.first >= MAX_SEEDS {
        return Err(format!("'{s}' is more than {MAX_SEEDS} seeds"));
    }
    Ok(seeds)
}

/// Runs `curio sweep` or its subcommand.
pub fn command(cmd: &SweepCommand) -> Result<ExitCode, CliError> {
    match &cmd.action {
        Some(SweepAction::Merge(m)) => merge::merge(m),
        None => sweep(&cmd.run),
    }
}

/// Runs `curio sweep`. Ctrl-C or SIGTERM stops the running trials at their next sample boundary
/// and drops them (an interrupted trial is not a finished one); every trial finished before is in
/// the log already, the summary is written over them, and the exit status is
/// [`crate::interrupt::INTERRUPTED`]. Running the same command again resumes.
pub fn sweep(args: &SweepArgs) -> Result<ExitCode, CliError> {
    let out = args.out.as_deref().ok_or_else(|| CliError::Input("the sweep needs --out LOG".into()))?;
    crate::interrupt::install()?;
    for t in &args.tasks {
        curio_rapier::run::Task::by_name(t).map_err(CliError::Input)?;
    }
    let algos = args.algos.iter().map(|a| algo(a)).collect::<Result<Vec<_>, _>>()?;
    // A combination `curio plan` refuses (the arm on a task it cannot act in) is refused before
    // any trial runs, not hours into the sweep when its turn comes.
    for task in &args.tasks {
        for a in &algos {
            plan_args(task, a, a.name, args.seeds.first, args, 1)
                .validate()
                .map_err(|CliError::Input(e)| CliError::Input(format!("{}: {e}", a.name)))?;
        }
    }
    let shard = shard::resolve(args.shard, args.shards, &|k| std::env::var(k).ok())?;
    // Locked before it is read (and perhaps repaired), so a live sweep's log is never cut.
    let mut lock = crate::lock::existing_log(out)?;
    let done = log::read_log(out)?;

    let conditions = if args.transfer_from.is_some() { args.transfer.clone() } else { vec![transfer::Condition::None] };
    let source_task = args.transfer_from.as_deref().map(|set| transfer::source_task(set, args.transfer_task.as_deref())).transpose()?;
    let needed = (args.seeds.last - args.seeds.first + 1) as usize;
    let mut full = 0;
    let mut grid = Vec::new();
    for task in &args.tasks {
        for a in &algos {
            for &c in &conditions {
                transfer::check(a, c)?;
            }
            // Checked before any trial runs, so a short run set fails the sweep at once.
            let sources = match (&args.transfer_from, &source_task) {
                (Some(set), Some(src)) if conditions.iter().any(|c| c.transfer().is_some()) => {
                    let s = transfer::sources(set, src, a.name)?;
                    s.seed_for(needed - 1, a.name, needed)?;
                    Some(s)
                }
                _ => None,
            };
            for &condition in &conditions {
                for (i, seed) in (args.seeds.first..=args.seeds.last).enumerate() {
                    if shard.is_none_or(|s| s.owns(full)) {
                        let from = match (condition.transfer(), &sources, &args.transfer_from) {
                            (Some(parts), Some(src), Some(set)) => {
                                let source_seed = src.seed_for(i, a.name, needed)?;
                                Some(Source { dir: transfer::run_dir(set, &src.task, a.name, source_seed), parts })
                            }
                            _ => None,
                        };
                        grid.push(Cell { task: task.clone(), algo: a, name: condition.trial_name(a.name), seed, from });
                    }
                    full += 1;
                }
            }
        }
    }
    let have: std::collections::HashSet<_> = done.iter().map(Trial::key).collect();
    let todo: Vec<_> = grid.iter().filter(|c| !have.contains(&c.key(args.max_samples))).cloned().collect();
    // Created only once the grid is valid, so a refused sweep leaves no log behind.
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(|e| CliError::Input(format!("cannot create '{}': {e}", dir.display())))?;
    }
    let file = match lock.take() {
        Some(held) => held,
        None => crate::lock::create_log(out)?,
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = args.jobs.unwrap_or(cores).min(todo.len().max(1));
    let threads = (cores / jobs).max(1);
    let scope = match shard {
        Some(s) => format!("shard {s} runs {} of the {full} trials in the grid", grid.len()),
        None => format!("{full} trials in the grid"),
    };
    eprintln!("sweep: {scope}, {} already in {}, {} to run on {jobs} jobs", grid.len() - todo.len(), out.display(), todo.len());
    let queue = Mutex::new(todo.into_iter());
    let log = Mutex::new((file, Vec::<Trial>::new()));
    let failure = Mutex::new(None::<CliError>);
    let out_of_memory = std::sync::atomic::AtomicBool::new(false);
    let started = Instant::now();
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                loop {
                    if failure.lock().map(|f| f.is_some()).unwrap_or(true)
                        || crate::interrupt::raised()
                        || out_of_memory.load(std::sync::atomic::Ordering::Relaxed)
                    {
                        break;
                    }
                    let Some(cell) = queue.lock().ok().and_then(|mut q| q.next()) else { break };
                    match run_trial(&cell, args, threads) {
                        // Stopped by the signal, not by its budget: rerun on resume, never logged.
                        Ok(trial) if trial.status == "aborted" => break,
                        // Stopped by the machine's memory, not by its budget: the same.
                        Ok(trial) if trial.status == "budget:memory" => {
                            out_of_memory.store(true, std::sync::atomic::Ordering::Relaxed);
                            break;
                        }
                        Ok(trial) => {
                            let mut line = serde_json::to_string(&trial).expect("trial serialises");
                            line.push('\n');
                            let mut guard = log.lock().expect("log lock");
                            let (held, trials) = &mut *guard;
                            let file = held.file();
                            if let Err(e) = file.write_all(line.as_bytes()).and_then(|_| file.sync_data()) {
                                *failure.lock().expect("failure lock") =
                                    Some(CliError::Input(format!("cannot write '{}': {e}", out.display())));
                                break;
                            }
                            eprintln!(
                                "[{:>6.0} s] {} {} seed {}: {} after {} samples ({:.1} s)",
                                started.elapsed().as_secs_f64(),
                                trial.task,
                                trial.algo,
                                trial.seed,
                                trial.status,
                                trial.samples,
                                trial.wall_s
                            );
                            trials.push(trial);
                        }
                        Err(e) => {
                            *failure.lock().expect("failure lock") = Some(e);
                            break;
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = failure.into_inner().expect("failure lock") {
        return Err(e);
    }
    // The log stays locked until the summary over it is written.
    let (_held, fresh) = log.into_inner().expect("log lock");
    let mut all: BTreeMap<(String, String, u64, u64), Trial> = BTreeMap::new();
    for t in done.into_iter().chain(fresh) {
        all.insert(t.key(), t);
    }
    let in_grid: Vec<&Trial> = grid.iter().filter_map(|c| all.get(&c.key(args.max_samples))).collect();
    let mut names: Vec<&str> = Vec::new();
    for c in &grid {
        if !names.contains(&c.name.as_str()) {
            names.push(&c.name);
        }
    }
    summary::write_summary(out, &summary::summarise(&in_grid, &args.tasks, &names))?;
    if out_of_memory.into_inner() {
        eprintln!(
            "sweep: stopped at the --max-memory limit; {} trials of this grid are in {} (rerun with a higher limit or fewer --jobs to resume)",
            in_grid.len(),
            out.display()
        );
        return Ok(ExitCode::from(1));
    }
    if crate::interrupt::raised() {
        eprintln!("sweep: interrupted; {} trials of this grid are in {} (run the same command to resume)", in_grid.len(), out.display());
        return Ok(ExitCode::from(crate::interrupt::INTERRUPTED));
    }
    Ok(ExitCode::SUCCESS)
}

/// One trial of the grid.
#[derive(Debug, Clone)]
struct Cell {
    task: String,
    algo: &'static Algo,
    /// The name it is logged under: the configuration's, with the transfer condition.
    name: String,
    seed: u64,
    /// The networks it starts from, under a transfer condition.
    from: Option<Source>,
}

/// A transfer trial's starting networks.
#[derive(Debug, Clone)]
struct Source {
    dir: PathBuf,
    parts: crate::run::Transfer,
}

impl Cell {
    fn key(&self, budget: u64) -> log::TrialKey {
        (self.task.clone(), self.name.clone(), self.seed, budget)
    }
}

/// The `curio plan` arguments of one trial (`cell.from` aside): the configuration's, saving
/// its networks into the run set when `--save-nets` asks and it has any.
fn plan_args(task: &str, a: &Algo, name: &str, seed: u64, args: &SweepArgs, threads: usize) -> PlanArgs {
    let has_nets = a.algo == "csp" && (a.curiosity != Some("none") || a.policy != Some("random"));
    PlanArgs {
        task: task.to_string(),
        scene: None,
        scene_source: None,
        seed,
        algo: a.algo.to_string(),
        alpha: a.alpha,
        curiosity: a.curiosity.map(str::to_string),
        policy: a.policy.map(str::to_string),
        profile: a.profile,
        max_samples: args.max_samples,
        max_seconds: args.max_seconds,
        max_memory: args.max_memory,
        threads: Some(threads),
        batch_size: None,
        out: None,
        save_nets: args.save_nets.as_deref().filter(|_| has_nets).map(|set| transfer::run_dir(set, task, name, seed)),
        load_nets: None,
        transfer: crate::run::Transfer::Full,
        no_arm: a.no_arm,
        max_nodes: crate::run::DEFAULT_MAX_NODES,
        robot: None,
        tree: crate::run::TreeFiles::None,
        // A trial is rerun whole when a sweep resumes (its log keeps finished trials only).
        checkpoint_every: Some(0),
        resume: None,
    }
}

fn run_trial(cell: &Cell, args: &SweepArgs, threads: usize) -> Result<Trial, CliError> {
    let (a, seed) = (cell.algo, cell.seed);
    let mut plan = plan_args(&cell.task, a, &cell.name, seed, args, threads);
    if let Some(from) = &cell.from {
        plan.load_nets = Some(from.dir.clone());
        plan.transfer = from.parts;
    }
    let run = execute(&plan, None, false)?;
    let config = serde_json::json!({
        "algo": run.algo,
        "profile": run.profile,
        "curiosity": run.curiosity,
        "policy": run.policy,
        "arm": run.arm,
        "summary": a.summary,
        "planner": run.config,
        "loaded_nets": run.loaded_nets,
    });
    Ok(Trial {
        task: run.task,
        algo: cell.name.clone(),
        seed,
        solved: run.solved,
        status: run.status,
        samples: run.samples,
        feasible_samples: run.feasible_samples,
        infeasible: run.infeasible,
        nodes: run.nodes,
        wall_s: run.wall_s,
        plan_len: run.plan.len(),
        max_samples: args.max_samples,
        config,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_parse_as_count_or_inclusive_range() {
        assert_eq!(parse_seeds("10"), Ok(Seeds { first: 0, last: 9 }));
        assert_eq!(parse_seeds("5..14"), Ok(Seeds { first: 5, last: 14 }));
        assert!(parse_seeds("0").is_err());
        assert!(parse_seeds("9..3").is_err());
        assert!(parse_seeds("x").is_err());
    }

    #[test]
    fn every_named_configuration_resolves() {
        for a in algos::ALGOS {
            assert!(crate::run::ALGO_NAMES.contains(&a.algo), "{}", a.name);
            assert_eq!(a.algo == "csp", a.curiosity.is_some() && a.policy.is_some(), "{}", a.name);
            assert!(a.curiosity.is_none_or(|c| curio::nn::CURIOSITY_NAMES.contains(&c)), "{}", a.name);
            assert!(a.policy.is_none_or(|p| curio::nn::POLICY_NAMES.contains(&p)), "{}", a.name);
            assert!((0.0..=1.0).contains(&a.alpha), "{}", a.name);
        }
        let names: std::collections::HashSet<_> = algos::ALGOS.iter().map(|a| a.name).collect();
        assert_eq!(names.len(), algos::ALGOS.len(), "configuration names are unique");
        assert!(algo("nope").is_err());
    }
}
