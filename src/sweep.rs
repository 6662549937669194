//! `curio sweep`: a claim about search quality is a distribution over seeds, so this runs a grid
//! of tasks × named configurations × seeds, appends one JSON line per finished trial, resumes a
//! stopped sweep where it left off, and summarises samples-to-goal per task and configuration.

use crate::CliError;
use crate::run::{PlanArgs, execute};
use curio::Profile;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;

/// Arguments of `curio sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Comma-separated task names (see `curio tasks`).
    #[arg(long, value_delimiter = ',', required = true)]
    pub tasks: Vec<String>,
    /// Comma-separated configuration names. The planner: csp, csp-noac, csp-noarm, csp-fd,
    /// csp-none, reference, reference-none. The paper's baselines (paper profile, the arm): rrt,
    /// ppo, a2c, ppo-rnd (alpha 0.5) and ppo-rnd-A for alpha A in 0, 0.1, 0.5, 0.9, 0.99, 1.
    #[arg(long, value_delimiter = ',', default_value = "csp")]
    pub algos: Vec<String>,
    /// Seeds: `N` for 0..N-1, or `A..B` for A to B inclusive.
    #[arg(long, default_value = "10", value_parser = parse_seeds)]
    pub seeds: Seeds,
    /// Sample budget of each trial.
    #[arg(long, default_value_t = 100_000, value_parser = crate::run::positive_u64)]
    pub max_samples: u64,
    /// Wall-time budget of each trial, in seconds.
    #[arg(long, value_parser = crate::run::positive_f64)]
    pub max_seconds: Option<f64>,
    /// Trial log (JSON lines); appended to, and trials already in it are skipped.
    #[arg(long)]
    pub out: PathBuf,
    /// Trials run at once (default: every core). Each gets cores / jobs expansion threads; the
    /// results do not depend on either.
    #[arg(long, value_parser = crate::run::positive_usize)]
    pub jobs: Option<usize>,
}

/// A seed range, inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Seeds {
    /// First seed.
    pub first: u64,
    /// Last seed (inclusive).
    pub last: u64,
}

fn parse_seeds(s: &str) -> Result<Seeds, String> {
    let num = |t: &str| t.trim().parse::<u64>().map_err(|_| format!("'{t}' is not a seed (a non-negative integer)"));
    match s.split_once("..") {
        Some((a, b)) => {
            let (first, last) = (num(a)?, num(b)?);
            if last < first {
                return Err(format!("seed range {first}..{last} is empty"));
            }
            Ok(Seeds { first, last })
        }
        None => match num(s)? {
            0 => Err("the seed count must be at least 1".into()),
            n => Ok(Seeds { first: 0, last: n - 1 }),
        },
    }
}

/// A named configuration of `curio plan`: what `--algos` accepts.
#[derive(Debug, Clone, Copy)]
struct Algo {
    name: &'static str,
    /// `curio plan --algo`.
    algo: &'static str,
    profile: Profile,
    /// The planner's parts (`None` for a baseline, which fixes its own).
    curiosity: Option<&'static str>,
    policy: Option<&'static str>,
    /// `--alpha` (read by `ppo-rnd` only).
    alpha: f32,
    no_arm: bool,
    summary: &'static str,
}

/// A configuration of the planner itself (`--algo csp`).
const fn csp(
    name: &'static str,
    profile: Profile,
    curiosity: &'static str,
    policy: &'static str,
    no_arm: bool,
    summary: &'static str,
) -> Algo {
    Algo { name, algo: "csp", profile, curiosity: Some(curiosity), policy: Some(policy), alpha: 0.5, no_arm, summary }
}

/// A baseline in the paper profile with the arm, like `csp`.
const fn baseline(name: &'static str, algo: &'static str, alpha: f32, summary: &'static str) -> Algo {
    Algo { name, algo, profile: Profile::Paper, curiosity: None, policy: None, alpha, no_arm: false, summary }
}

/// Every configuration `--algos` names: the planner's and the paper's baselines.
const ALGOS: &[Algo] = &[
    csp("csp", Profile::Paper, "rnd", "ppo", false, "the defaults: paper profile, RND, PPO rewarded by novelty, the arm"),
    csp("csp-noac", Profile::Paper, "rnd", "random", false, "paper profile, RND, uniform actions (the paper's CSP-RND No AC)"),
    csp("csp-noarm", Profile::Paper, "rnd", "ppo", true, "the defaults with objects teleported (no arm deciding feasibility)"),
    csp("csp-fd", Profile::Paper, "fd", "ppo", false, "paper profile, forward-dynamics curiosity, PPO"),
    csp("csp-none", Profile::Paper, "none", "random", false, "paper profile, no curiosity, uniform actions (CSP-No Curiosity)"),
    csp("reference", Profile::Reference, "rnd", "random", true, "the released code: reference profile, RND, uniform actions, teleport"),
    csp("reference-none", Profile::Reference, "none", "random", true, "the released code with no curiosity (RandomSearchPlanner)"),
    baseline("rrt", "rrt", 1.0, "RRT: nearest node to a random configuration, uniformly random macro-action"),
    baseline("ppo", "ppo", 1.0, "vanilla PPO acting in the environment, reset with p = 1e-4"),
    baseline("a2c", "a2c", 1.0, "vanilla A2C acting in the environment, reset with p = 1e-4"),
    baseline("ppo-rnd", "ppo-rnd", 0.5, "PPO rewarded 0.5 * environment + 0.5 * RND novelty (curio plan's default alpha)"),
    baseline("ppo-rnd-0", "ppo-rnd", 0.0, "PPO-RND, alpha 0 (novelty only)"),
    baseline("ppo-rnd-0.1", "ppo-rnd", 0.1, "PPO-RND, alpha 0.1"),
    baseline("ppo-rnd-0.5", "ppo-rnd", 0.5, "PPO-RND, alpha 0.5 (the same runs as ppo-rnd)"),
    baseline("ppo-rnd-0.9", "ppo-rnd", 0.9, "PPO-RND, alpha 0.9"),
    baseline("ppo-rnd-0.99", "ppo-rnd", 0.99, "PPO-RND, alpha 0.99"),
    baseline("ppo-rnd-1", "ppo-rnd", 1.0, "PPO-RND, alpha 1 (vanilla PPO's reward; RND still scores and trains)"),
];

fn algo(name: &str) -> Result<&'static Algo, CliError> {
    ALGOS.iter().find(|a| a.name == name).ok_or_else(|| {
        CliError::Input(format!("unknown configuration '{name}'; known: {}", ALGOS.iter().map(|a| a.name).collect::<Vec<_>>().join(", ")))
    })
}

/// One line of the trial log.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Trial {
    /// Task name.
    pub task: String,
    /// Configuration name.
    pub algo: String,
    /// Master seed.
    pub seed: u64,
    /// Whether a plan was found.
    pub solved: bool,
    /// `solved`, `budget:samples`, `budget:wall-time`, …
    pub status: String,
    /// Samples spent (to the goal when solved).
    pub samples: u64,
    /// Feasible samples. Absent from logs written before it existed.
    #[serde(default)]
    pub feasible_samples: u64,
    /// Infeasible samples per reason, as in run.json.
    #[serde(default)]
    pub infeasible: BTreeMap<String, u64>,
    /// Tree size at the end.
    pub nodes: usize,
    /// Planning wall time (s).
    pub wall_s: f64,
    /// Macro-actions in the plan (0 when not solved).
    pub plan_len: usize,
    /// The trial's sample budget.
    pub max_samples: u64,
    /// The resolved configuration: profile, curiosity, policy, arm and the planner's settings.
    pub config: serde_json::Value,
}

impl Trial {
    fn key(&self) -> (String, String, u64, u64) {
        (self.task.clone(), self.algo.clone(), self.seed, self.max_samples)
    }
}

/// Reads the finished trials of `path`. A torn last line (a sweep killed mid-write) is dropped
/// from the file, so appending continues on a line boundary; any other bad line is an error, so
/// a file that is not a trial log is never appended to.
fn read_log(path: &Path) -> Result<Vec<Trial>, CliError> {
    let text = match fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(CliError::Input(format!("cannot read '{}': {e}", path.display()))),
    };
    let complete = match text.rfind('\n') {
        Some(i) => i + 1,
        None => 0,
    };
    let mut trials = Vec::new();
    for (n, line) in text[..complete].lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let t: Trial = serde_json::from_str(line)
            .map_err(|e| CliError::Input(format!("'{}' line {} is not a sweep trial: {e}", path.display(), n + 1)))?;
        trials.push(t);
    }
    if complete < text.len() {
        let f =
            OpenOptions::new().write(true).open(path).map_err(|e| CliError::Input(format!("cannot repair '{}': {e}", path.display())))?;
        f.set_len(complete as u64).map_err(|e| CliError::Input(format!("cannot repair '{}': {e}", path.display())))?;
    }
    Ok(trials)
}

/// Runs `curio sweep`.
pub fn sweep(args: &SweepArgs) -> Result<ExitCode, CliError> {
    for t in &args.tasks {
        curio_rapier::run::Task::by_name(t).map_err(CliError::Input)?;
    }
    let algos = args.algos.iter().map(|a| algo(a)).collect::<Result<Vec<_>, _>>()?;
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(|e| CliError::Input(format!("cannot create '{}': {e}", dir.display())))?;
    }
    let done = read_log(&args.out)?;
    let file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&args.out)
        .map_err(|e| CliError::Input(format!("cannot write '{}': {e}", args.out.display())))?;

    let mut grid = Vec::new();
    for task in &args.tasks {
        for a in &algos {
            for seed in args.seeds.first..=args.seeds.last {
                grid.push((task.clone(), *a, seed));
            }
        }
    }
    let have: std::collections::HashSet<_> = done.iter().map(Trial::key).collect();
    let todo: Vec<_> =
        grid.iter().filter(|(t, a, s)| !have.contains(&(t.clone(), a.name.to_string(), *s, args.max_samples))).cloned().collect();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = args.jobs.unwrap_or(cores).min(todo.len().max(1));
    let threads = (cores / jobs).max(1);
    eprintln!(
        "sweep: {} trials in the grid, {} already in {}, {} to run on {jobs} jobs",
        grid.len(),
        grid.len() - todo.len(),
        args.out.display(),
        todo.len()
    );

    let queue = Mutex::new(todo.into_iter());
    let log = Mutex::new((file, Vec::<Trial>::new()));
    let failure = Mutex::new(None::<CliError>);
    let started = Instant::now();
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                loop {
                    if failure.lock().map(|f| f.is_some()).unwrap_or(true) {
                        break;
                    }
                    let Some((task, a, seed)) = queue.lock().ok().and_then(|mut q| q.next()) else { break };
                    match run_trial(&task, a, seed, args, threads) {
                        Ok(trial) => {
                            let mut line = serde_json::to_string(&trial).expect("trial serialises");
                            line.push('\n');
                            let mut guard = log.lock().expect("log lock");
                            let (file, trials) = &mut *guard;
                            if let Err(e) = file.write_all(line.as_bytes()).and_then(|_| file.sync_data()) {
                                *failure.lock().expect("failure lock") =
                                    Some(CliError::Input(format!("cannot write '{}': {e}", args.out.display())));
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
    let (_, fresh) = log.into_inner().expect("log lock");
    let mut all: BTreeMap<(String, String, u64, u64), Trial> = BTreeMap::new();
    for t in done.into_iter().chain(fresh) {
        all.insert(t.key(), t);
    }
    let in_grid: Vec<&Trial> =
        grid.iter().filter_map(|(t, a, s)| all.get(&(t.clone(), a.name.to_string(), *s, args.max_samples))).collect();
    let table = summary_table(&in_grid, &args.tasks, &algos, args.max_samples);
    print!("{table}");
    let path = summary_path(&args.out);
    fs::write(&path, &table).map_err(|e| CliError::Input(format!("cannot write '{}': {e}", path.display())))?;
    eprintln!("sweep: summary written to {}", path.display());
    Ok(ExitCode::SUCCESS)
}

fn run_trial(task: &str, a: &Algo, seed: u64, args: &SweepArgs, threads: usize) -> Result<Trial, CliError> {
    let plan = PlanArgs {
        task: task.to_string(),
        seed,
        algo: a.algo.to_string(),
        alpha: a.alpha,
        curiosity: a.curiosity.map(str::to_string),
        policy: a.policy.map(str::to_string),
        profile: a.profile,
        max_samples: args.max_samples,
        max_seconds: args.max_seconds,
        threads: Some(threads),
        batch_size: None,
        out: None,
        save_nets: None,
        load_nets: None,
        no_arm: a.no_arm,
        max_nodes: crate::run::DEFAULT_MAX_NODES,
        robot: None,
    };
    let run = execute(&plan, None, false)?;
    let config = serde_json::json!({
        "algo": run.algo,
        "profile": run.profile,
        "curiosity": run.curiosity,
        "policy": run.policy,
        "arm": run.arm,
        "summary": a.summary,
        "planner": run.config,
    });
    Ok(Trial {
        task: run.task,
        algo: a.name.to_string(),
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

/// `runs/x.jsonl` → `runs/x.summary.md`.
fn summary_path(out: &Path) -> PathBuf {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "sweep".into());
    out.with_file_name(format!("{stem}.summary.md"))
}

/// The value at quantile `q` of sorted `v` (linear interpolation).
fn quantile(v: &[f64], q: f64) -> f64 {
    let pos = q * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    let frac = pos - lo as f64;
    if frac == 0.0 {
        v[lo]
    } else if v[hi].is_infinite() {
        f64::INFINITY
    } else {
        v[lo] + (v[hi] - v[lo]) * frac
    }
}

/// Per task × configuration: solved fraction and samples-to-goal. Unsolved trials count as
/// "more than the budget" in the median and quartiles (a censored sample: the median is
/// reported only while at most half the trials are unsolved); mean and SEM are over the solved
/// trials alone.
fn summary_table(trials: &[&Trial], tasks: &[String], algos: &[&Algo], max_samples: u64) -> String {
    let mut s = format!(
        "samples to goal, budget {max_samples} per trial (unsolved = above the budget in median/quartiles; mean ± SEM over solved)\n\n"
    );
    s.push_str("| task | algo | solved | median | p25 | p75 | min | max | mean ± SEM | median wall s |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    for task in tasks {
        for a in algos {
            let rows: Vec<&&Trial> = trials.iter().filter(|t| &t.task == task && t.algo == a.name).collect();
            if rows.is_empty() {
                continue;
            }
            let n = rows.len();
            let mut all: Vec<f64> = rows.iter().map(|t| if t.solved { t.samples as f64 } else { f64::INFINITY }).collect();
            all.sort_by(f64::total_cmp);
            let solved: Vec<f64> = rows.iter().filter(|t| t.solved).map(|t| t.samples as f64).collect();
            let mut wall: Vec<f64> = rows.iter().map(|t| t.wall_s).collect();
            wall.sort_by(f64::total_cmp);
            let fmt = |v: f64| if v.is_finite() { format!("{v:.0}") } else { format!(">{max_samples}") };
            let (mean, sem) = if solved.is_empty() {
                ("—".to_string(), String::new())
            } else {
                let m = solved.iter().sum::<f64>() / solved.len() as f64;
                let var =
                    if solved.len() > 1 { solved.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (solved.len() - 1) as f64 } else { 0.0 };
                (format!("{m:.0}"), format!(" ± {:.0}", (var / solved.len() as f64).sqrt()))
            };
            s.push_str(&format!(
                "| {task} | {} | {}/{n} | {} | {} | {} | {} | {} | {mean}{sem} | {:.2} |\n",
                a.name,
                solved.len(),
                fmt(quantile(&all, 0.5)),
                fmt(quantile(&all, 0.25)),
                fmt(quantile(&all, 0.75)),
                fmt(all[0]),
                fmt(all[n - 1]),
                quantile(&wall, 0.5),
            ));
        }
    }
    s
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
    fn quantiles_interpolate_and_censor() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.5), 2.5);
        assert_eq!(quantile(&[1.0, 2.0, f64::INFINITY], 0.5), 2.0);
        assert!(quantile(&[1.0, f64::INFINITY, f64::INFINITY], 0.5).is_infinite());
    }

    #[test]
    fn every_named_configuration_resolves() {
        for a in ALGOS {
            assert!(crate::run::ALGO_NAMES.contains(&a.algo), "{}", a.name);
            assert_eq!(a.algo == "csp", a.curiosity.is_some() && a.policy.is_some(), "{}", a.name);
            assert!(a.curiosity.is_none_or(|c| curio::nn::CURIOSITY_NAMES.contains(&c)), "{}", a.name);
            assert!(a.policy.is_none_or(|p| curio::nn::POLICY_NAMES.contains(&p)), "{}", a.name);
            assert!((0.0..=1.0).contains(&a.alpha), "{}", a.name);
        }
        let names: std::collections::HashSet<_> = ALGOS.iter().map(|a| a.name).collect();
        assert_eq!(names.len(), ALGOS.len(), "configuration names are unique");
        assert!(algo("nope").is_err());
    }
}
