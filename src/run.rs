//! `curio plan` and `curio replay`: build the task and parts, run the planner, write the run folder
//! (run.json, tree.graphml, tree.json), and re-simulate a saved plan.

use crate::CliError;
use crate::atomic::write_atomic;
use crate::checkpoint::{Identity, Resume};
use crate::progress::{Bar, BatchLog};
use curio::nn::{CURIOSITY_FILE, Nets, POLICY_FILE};
use curio::{
    MaxSamples, MaxWallTime, Planner, PlannerConfig, Profile, SampleConfiguration, Simulator, StateCodec, Status, StepRecord,
    TerminationExt,
};
use curio_rapier::run::{ArmSim, BestNode, CURIOSITY_STREAM, POLICY_STREAM, RunFile, Task, build_spec_with_arm, parse_profile, start_seed};
use std::cell::RefCell;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Default `--max-nodes`: 2^20 nodes, a few hundred MB of reserved address space on the
/// largest tasks, far more than any run within the paper's 10^7-sample cap has needed here.
pub const DEFAULT_MAX_NODES: usize = 1 << 20;

/// Arguments of `curio plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Task name (see `curio tasks`); with `--scene`, the file's task instead.
    #[arg(required_unless_present_any = ["scene", "resume"], default_value = "")]
    pub task: String,
    /// Plan the task a scene file describes (`curio scene show NAME` prints a built-in one to
    /// start from; docs/scene-files.md describes the format).
    #[arg(long, conflicts_with = "task")]
    pub scene: Option<PathBuf>,
    /// The scene file's content, read once (`crate::scene::resolve`).
    #[arg(skip)]
    pub scene_source: Option<curio_rapier::run::SceneSource>,
    /// Master seed: start state, networks and search all derive from it.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The search: `csp` (the planner) or a baseline of the paper's: `rrt`, `ppo`, `a2c` (an
    /// actor-critic acting in the environment), `ppo-rnd` (PPO rewarded by RND novelty too) or
    /// `her` (DDPG with hindsight experience replay in the task's goal space).
    #[arg(long, default_value = "csp", value_parser = clap::builder::PossibleValuesParser::new(ALGO_NAMES))]
    pub algo: String,
    /// `ppo-rnd`'s weight of the environment reward: reward = alpha · extrinsic + (1 − alpha) ·
    /// novelty. The supplement names no best value (it found no clear benefit over vanilla PPO
    /// for any of 0, 0.1, 0.5, 0.9, 0.99, 1), hence the middle one.
    #[arg(long, default_value_t = 0.5, value_parser = unit_interval)]
    pub alpha: f32,
    /// Curiosity module of `--algo csp` (the kernel's `curio::nn::CURIOSITY_NAMES`; default
    /// rnd; `se` renders the scene, so physical tasks only). The baselines fix their own.
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(curio::nn::CURIOSITY_NAMES))]
    pub curiosity: Option<String>,
    /// Action-selection policy of `--algo csp` (the kernel's `curio::nn::POLICY_NAMES`; default
    /// ppo). The baselines fix their own.
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(curio::nn::POLICY_NAMES))]
    pub policy: Option<String>,
    /// paper (what the paper describes) or reference (what the released code does).
    #[arg(long, default_value = "paper", value_parser = parse_profile)]
    pub profile: Profile,
    /// Sample budget (macro-action attempts); the paper's cap is 10^7.
    #[arg(long, default_value_t = 10_000_000, value_parser = positive_u64)]
    pub max_samples: u64,
    /// Wall-time budget in seconds.
    #[arg(long, value_parser = positive_f64)]
    pub max_seconds: Option<f64>,
    /// Resident-memory limit of the process: bytes, or a number with K, M, G or T (powers of
    /// 1024), e.g. `8G`. A run that reaches it stops with status `budget:memory` and writes its
    /// folder as any exhausted run does, instead of being killed by the operating system. Linux only.
    #[arg(long, value_parser = byte_size)]
    pub max_memory: Option<u64>,
    /// Expansion threads; results do not depend on it. Default: every core for physical tasks,
    /// 1 for analytic ones (a sub-microsecond expansion gains nothing from a second thread).
    #[arg(long, value_parser = positive_usize)]
    pub threads: Option<usize>,
    /// Samples per batch step (B); at most the sample budget and [`MAX_BATCH_SIZE`] (the batch's
    /// buffers are reserved up front). For `--algo her`, transitions per gradient step.
    #[arg(long, value_parser = positive_usize)]
    pub batch_size: Option<usize>,
    /// Run folder (default runs/<task>-seed<seed>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Save the trained curiosity and policy networks (safetensors) into this folder at the end.
    #[arg(long)]
    pub save_nets: Option<PathBuf>,
    /// Start from the networks saved in this folder (e.g. trained on another task).
    #[arg(long)]
    pub load_nets: Option<PathBuf>,
    /// Which of the networks in `--load-nets` to start from: the paper's transfer conditions
    /// `curiosity` (the curiosity module only), `policy` (action selection only) or `full`.
    #[arg(long, value_enum, default_value_t = Transfer::Full, requires = "load_nets")]
    pub transfer: Transfer,
    /// Physical tasks in the paper profile: teleport objects instead of checking each macro-action
    /// with the arm's IK and motion planning (the reference profile never uses the arm).
    #[arg(long)]
    pub no_arm: bool,
    /// Tree size limit: the tree's memory is reserved for this many nodes up front, and a run
    /// that fills it stops with status `budget:tree-full`.
    #[arg(long, default_value_t = DEFAULT_MAX_NODES, value_parser = positive_usize)]
    pub max_nodes: usize,
    /// A serial arm from a URDF file in place of the KUKA iiwa 14 (base = the link no joint
    /// moves, tip = the chain's last link, home = the zero configuration). Overrides a scene
    /// file's `[robot]` arm (its `urdf`, `scale`, `home` and `home_bearing`): the URDF is used
    /// unscaled at its own home.
    #[arg(long, conflicts_with = "no_arm")]
    pub robot: Option<PathBuf>,
    /// Which tree files the run folder gets: `both` (tree.graphml and tree.json), `json`,
    /// `graphml` or `none` (a run of millions of samples writes hundreds of MB of tree).
    #[arg(long, default_value = "both", value_enum)]
    pub tree: TreeFiles,
    /// Write the whole search state into the run folder's checkpoint.bin every N samples (at
    /// the first batch boundary past each N), and when the run stops unsolved (Ctrl-C, a
    /// budget); `--resume` continues from it. 0 disables checkpoints. Default: 10000 on
    /// physical tasks, 0 on analytic ones (a run of seconds). The baselines, which have no
    /// batches, write it every N samples exactly.
    #[arg(long)]
    pub checkpoint_every: Option<u64>,
    /// Continue the run in this folder from its checkpoint: task, seed and every setting come
    /// from the checkpoint; only the budget (`--max-samples`, `--max-seconds`, `--max-memory`),
    /// `--threads` and `--checkpoint-every` may be given. The run ends with the plan the
    /// uninterrupted run would have found, and its run.json counts the whole run.
    #[arg(long, conflicts_with_all = ["task", "scene", "seed", "algo", "alpha", "curiosity", "policy", "profile", "batch_size", "out", "save_nets", "load_nets", "transfer", "no_arm", "max_nodes", "robot", "tree"])]
    pub resume: Option<PathBuf>,
}

/// Which saved networks a run starts from: the paper's transfer conditions (§4.4) beyond "none".
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum Transfer {
    /// The curiosity module only; the policy starts untrained.
    Curiosity,
    /// The action-selection policy only; the curiosity module starts untrained.
    Policy,
    /// Both networks.
    Full,
}

impl Transfer {
    /// The name on the command line and in records.
    pub fn name(self) -> &'static str {
        match self {
            Transfer::Curiosity => "curiosity",
            Transfer::Policy => "policy",
            Transfer::Full => "full",
        }
    }

    fn curiosity(self) -> bool {
        self != Transfer::Policy
    }

    fn policy(self) -> bool {
        self != Transfer::Curiosity
    }
}

/// The tree files a run folder gets (`--tree`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TreeFiles {
    /// tree.graphml and tree.json.
    Both,
    /// tree.json only.
    Json,
    /// tree.graphml only.
    Graphml,
    /// No tree files.
    None,
}

impl TreeFiles {
    fn json(self) -> bool {
        matches!(self, TreeFiles::Both | TreeFiles::Json)
    }
    fn graphml(self) -> bool {
        matches!(self, TreeFiles::Both | TreeFiles::Graphml)
    }
    /// Whether any tree file is written (and so the tree is exported at all).
    pub(crate) fn any(self) -> bool {
        self != TreeFiles::None
    }
}

/// The largest `--batch-size`: 512 times the paper's B = 128. A batch's candidate buffer and
/// expansion scratch are reserved up front, so an unbounded value would allocate until the
/// machine runs out of memory before the first sample.
pub const MAX_BATCH_SIZE: usize = 1 << 16;

/// Valid `--algo` names.
pub const ALGO_NAMES: [&str; 6] = ["csp", "rrt", "ppo", "a2c", "ppo-rnd", "her"];

impl PlanArgs {
    /// Whether the arm decides feasibility: the paper profile's default on physical tasks.
    pub(crate) fn arm(&self) -> bool {
        self.profile == Profile::Paper && !self.no_arm
    }

    /// The curiosity module and policy the run uses, by name: `--curiosity`/`--policy` for the
    /// planner, the algorithm's own for a baseline (which refuses either flag rather than
    /// silently ignore it).
    pub(crate) fn parts(&self) -> Result<(&str, &str), CliError> {
        let fixed = match self.algo.as_str() {
            "csp" => return Ok((self.curiosity.as_deref().unwrap_or("rnd"), self.policy.as_deref().unwrap_or("ppo"))),
            "rrt" => ("none", "random"),
            "ppo" => ("none", "ppo"),
            "a2c" => ("none", "a2c"),
            "ppo-rnd" => ("rnd", "ppo"),
            // HER's networks are its own (`curio::nn::Ddpg`), not a curiosity module or policy.
            "her" => ("none", "random"),
            other => return Err(CliError::Input(format!("unknown algo '{other}'; valid: {}", ALGO_NAMES.join(", ")))),
        };
        if self.curiosity.is_some() || self.policy.is_some() {
            return Err(CliError::Input(format!(
                "--curiosity and --policy choose the planner's parts; --algo {} fixes its own",
                self.algo
            )));
        }
        Ok(fixed)
    }

    /// Refuses, before anything is built or created, a command line whose flags cannot all take
    /// effect: a flag that would silently do nothing, a batch larger than the budget or
    /// [`MAX_BATCH_SIZE`], a task the arm cannot act in.
    pub(crate) fn validate(&self) -> Result<(), CliError> {
        let fail = |m: String| Err(CliError::Input(m));
        // A scene file's task is physical and not in the catalogue.
        let task = match self.scene_source {
            Some(_) => None,
            None => Some(Task::by_name(&self.task).map_err(CliError::Input)?),
        };
        let physical = task.is_none() || matches!(task, Some(Task::Physical(_)));
        if let Some(b) = self.batch_size {
            let most = (MAX_BATCH_SIZE as u64).min(self.max_samples);
            if b as u64 > most {
                return fail(format!(
                    "--batch-size {b} is above {most}: a batch is at most --max-samples ({}) and {MAX_BATCH_SIZE} samples",
                    self.max_samples
                ));
            }
        }
        if let Some(bytes) = self.max_memory
            && let Err(e) = curio::MaxMemory::new(bytes)
        {
            return fail(format!("--max-memory: {e}"));
        }
        if let Some(robot) = &self.robot {
            if !physical {
                return fail(format!("--robot {}: task '{}' is analytic and has no arm", robot.display(), self.task));
            }
            if self.profile != Profile::Paper {
                return fail(format!("--robot {}: the reference profile never uses the arm", robot.display()));
            }
        }
        if let Some(Task::Physical(name)) = task
            && self.arm()
            && let Some(why) = curio_rapier::run::arm_unreachable(name)
        {
            return fail(format!("task '{name}' with the arm: {why}; pass --no-arm or --profile reference"));
        }
        let (curiosity, policy) = self.parts()?;
        if curiosity == "se" && !physical {
            return fail(format!("--curiosity se renders the scene: task '{}' is analytic and has none", self.task));
        }
        if self.algo == "her" {
            for (flag, dir) in [("--load-nets", &self.load_nets), ("--save-nets", &self.save_nets)] {
                if let Some(dir) = dir {
                    return fail(format!("{flag} {}: --algo her does not save or load its networks", dir.display()));
                }
            }
        }
        if curiosity == "none" && policy == "random" {
            for (flag, dir) in [("--load-nets", &self.load_nets), ("--save-nets", &self.save_nets)] {
                if let Some(dir) = dir {
                    return fail(format!("{flag} {}: --curiosity none with --policy random has no networks", dir.display()));
                }
            }
        }
        Ok(())
    }

    /// Expansion threads: `--threads`, else every available core on a physical task and 1 on an
    /// analytic one.
    pub(crate) fn threads(&self) -> usize {
        if self.algo != "csp" {
            // Every baseline runs on the calling thread (each sample depends on the last).
            return 1;
        }
        self.threads.unwrap_or_else(|| match Task::by_name(&self.task) {
            _ if self.scene_source.is_some() => std::thread::available_parallelism().map_or(1, |n| n.get().min(MAX_DEFAULT_THREADS)),
            Ok(Task::Physical(_)) => std::thread::available_parallelism().map_or(1, |n| n.get().min(MAX_DEFAULT_THREADS)),
            _ => 1,
        })
    }
}

/// The default thread count stops here: beyond it the serial part of a batch (training,
/// scoring, insertion) dominates.
const MAX_DEFAULT_THREADS: usize = 8;

pub(crate) fn positive_u64(s: &str) -> Result<u64, String> {
    match s.parse::<i128>() {
        Ok(v) if v > 0 && v <= u64::MAX as i128 => Ok(v as u64),
        Ok(v) => Err(format!("must be a positive integer, got {v}")),
        Err(_) => Err(format!("'{s}' is not an integer")),
    }
}

pub(crate) fn positive_usize(s: &str) -> Result<usize, String> {
    positive_u64(s).and_then(|v| usize::try_from(v).map_err(|_| format!("{v} is too large")))
}

/// A byte count: digits with an optional K, M, G or T suffix (powers of 1024, `B`/`iB` allowed
/// after it), more than zero.
pub(crate) fn byte_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let t = t.strip_suffix("iB").or_else(|| t.strip_suffix('B')).unwrap_or(t);
    let (digits, shift) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let shift = match c.to_ascii_uppercase() {
                'K' => 10,
                'M' => 20,
                'G' => 30,
                'T' => 40,
                _ => return Err(format!("'{s}' is not a size: the unit must be K, M, G or T")),
            };
            (&t[..i], shift)
        }
        _ => (t, 0),
    };
    let v: u64 = digits.trim().parse().map_err(|_| format!("'{s}' is not a size (e.g. 1073741824, 512M, 8G)"))?;
    if v == 0 {
        return Err("must be more than 0".into());
    }
    v.checked_mul(1 << shift).ok_or_else(|| format!("'{s}' is too large"))
}

pub(crate) fn unit_interval(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        Ok(v) => Err(format!("must be in [0, 1], got {v}")),
        Err(_) => Err(format!("'{s}' is not a number")),
    }
}

pub(crate) fn positive_f64(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
        Ok(v) => Err(format!("must be a positive number of seconds, got {v}")),
        Err(_) => Err(format!("'{s}' is not a number")),
    }
}

/// `n` and `noun`, plural unless `n` is 1 ("1 node", "2 nodes").
pub(crate) fn count(n: impl Into<u64>, noun: &str) -> String {
    let n = n.into();
    if n == 1 { format!("1 {noun}") } else { format!("{n} {noun}s") }
}

/// Runs `curio plan`: plans, writes the run folder and prints one line. A run that fails leaves
/// no folder behind that it created and left empty; one stopped by Ctrl-C or SIGTERM writes its
/// folder with status `aborted` and exits with [`crate::interrupt::INTERRUPTED`].
pub fn plan(args: &PlanArgs) -> Result<ExitCode, CliError> {
    crate::interrupt::install()?;
    // A folder that exists is locked before anything in it is read: a resume must not read a
    // checkpoint another process is about to replace. One that does not is locked as it is
    // created (`execute_resumed`), so a refused command leaves no folder behind.
    let folder = args.resume.as_ref().or(args.out.as_ref()).filter(|d| d.is_dir());
    let lock = folder.map(|d| crate::lock::run_folder(d)).transpose()?;
    let resume = match &args.resume {
        Some(dir) => Some(crate::checkpoint::load(args, dir)?),
        None => None,
    };
    let args = resume.as_ref().map_or(args, |r| &r.args);
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("runs/{}-seed{}", args.task, args.seed)));
    let run = execute_into(args, &out, true, resume.as_ref(), lock)?;
    println!(
        "{}: {} after {} ({}, {:.2} s, {:.0} samples/s) -> {}",
        args.task,
        if run.solved { format!("solved in {}", count(run.plan.len() as u64, "macro-action")) } else { run.status.clone() },
        count(run.samples, "sample"),
        count(run.nodes as u64, "node"),
        run.wall_s,
        run.samples_per_s,
        out.display()
    );
    Ok(if run.solved {
        ExitCode::SUCCESS
    } else if run.status == "aborted" {
        ExitCode::from(crate::interrupt::INTERRUPTED)
    } else {
        ExitCode::from(1)
    })
}

/// Plans `args` and returns the run record; writes the run folder into `out` when given (checked
/// for writability before any planning time is spent) and draws a progress bar when `progress`.
pub fn execute(args: &PlanArgs, out: Option<&Path>, progress: bool) -> Result<RunFile, CliError> {
    execute_resumed(args, out, progress, None, None)
}

/// [`execute_resumed`] into the run folder `out`, removing `out` again when the run fails and
/// `out` was created for it and is still empty.
pub(crate) fn execute_into(
    args: &PlanArgs,
    out: &Path,
    progress: bool,
    resume: Option<&Resume>,
    lock: Option<crate::lock::Held>,
) -> Result<RunFile, CliError> {
    let existed = out.exists();
    execute_resumed(args, Some(out), progress, resume, lock).inspect_err(|_| {
        if !existed {
            // remove_dir removes only an empty folder: whatever was written stays.
            let _ = fs::remove_dir(out);
        }
    })
}

/// [`execute`], continuing from `resume`'s checkpoint when given; `lock` is `out`'s lock when the
/// caller took it already, else it is taken here as `out` is created.
fn execute_resumed(
    args: &PlanArgs,
    out: Option<&Path>,
    progress: bool,
    resume: Option<&Resume>,
    lock: Option<crate::lock::Held>,
) -> Result<RunFile, CliError> {
    args.validate()?;
    // Held until the run folder is written.
    let claim = |out: &Path| -> Result<crate::lock::Held, CliError> {
        fs::create_dir_all(out).map_err(|e| CliError::Input(format!("cannot write to output folder '{}': {e}", out.display())))?;
        let held = match lock {
            Some(held) => held,
            None => crate::lock::run_folder(out)?,
        };
        ensure_writable(out)?;
        Ok(held)
    };
    let options = curio_sims::TaskOptions::profile(args.profile);
    if let Some(scene) = &args.scene_source {
        let spec = scene.load(&options).map_err(CliError::Input)?;
        if args.arm() {
            // An arm that cannot reach the placement region or an object's start would spend the
            // budget on infeasible samples: refused (or warned about) before anything is planned.
            let arm = curio_rapier::run::task_arm(&spec, args.robot.as_deref()).map_err(CliError::Input)?;
            for warning in scene.check_reach(&spec, &arm).map_err(CliError::Input)? {
                eprintln!("warning: {warning}");
            }
        }
        let _lock = out.map(claim).transpose()?;
        return plan_physical(args, out, progress, spec, resume);
    }
    let task = Task::by_name(&args.task).map_err(CliError::Input)?;
    let _lock = out.map(claim).transpose()?;
    let start_seed = start_seed(args.seed);
    match task {
        Task::Simple2d => {
            let sim = curio_sims::analytic::Simple2d;
            let root = sim.start_state();
            plan_with(args, out, progress, sim, root, &no_motions, resume, None)
        }
        Task::Blocks(sim) => {
            let root = sim.start_state(start_seed);
            plan_with(args, out, progress, sim, root, &no_motions, resume, None)
        }
        Task::Physical(name) => {
            let spec = curio_sims::task_spec(name, &options).map_err(|e| CliError::Input(e.to_string()))?;
            plan_physical(args, out, progress, spec, resume)
        }
    }
}

/// Plans a physical task on rapier, with the arm or teleporting.
fn plan_physical(
    args: &PlanArgs,
    out: Option<&Path>,
    progress: bool,
    spec: curio_sims::TaskSpec,
    resume: Option<&Resume>,
) -> Result<RunFile, CliError> {
    let start_seed = start_seed(args.seed);
    let frames = frames_for(args, &spec)?;
    if args.arm() {
        let mut sim = build_spec_with_arm(spec, args.robot.as_deref()).map_err(CliError::Input)?;
        let root = sim.start_state(start_seed).map_err(|e| CliError::Input(e.to_string()))?;
        plan_with(args, out, progress, sim, root, &arm_motions, resume, frames)
    } else {
        let mut sim = curio_rapier::RapierSim::new(spec).map_err(|e| CliError::Input(e.to_string()))?;
        let root = sim.start_state(start_seed).map_err(|e| CliError::Input(e.to_string()))?;
        plan_with(args, out, progress, sim, root, &no_motions, resume, frames)
    }
}

fn config_for(args: &PlanArgs) -> PlannerConfig {
    let mut c = PlannerConfig::for_profile(args.profile).with_threads(args.threads()).with_node_capacity(args.max_nodes);
    if let Some(b) = args.batch_size {
        c = c.with_batch_size(b);
    }
    c
}

/// What draws a task's states for SE curiosity.
pub(crate) type Frames = Box<dyn curio::nn::ImageSource>;

/// SE's frames of `spec`'s states when the run's curiosity is `se`.
fn frames_for(args: &PlanArgs, spec: &curio_sims::TaskSpec) -> Result<Option<Frames>, CliError> {
    if args.algo != "csp" || args.parts()?.0 != "se" {
        return Ok(None);
    }
    let frames = curio_sims::render::SeFrames::new(spec).map_err(|e| CliError::Input(format!("SE frames: {e}")))?;
    Ok(Some(Box::new(frames)))
}

pub(crate) use curio_rapier::run::RunNets;

/// `frames` draws the task's states for `--curiosity se` (physical tasks only).
pub(crate) fn nets_for(args: &PlanArgs, spec: &curio::SimSpec, frames: Option<Frames>) -> Result<RunNets, CliError> {
    let (curiosity, policy) = args.parts()?;
    let curiosity_seed = curio::derive_seed(args.seed, CURIOSITY_STREAM);
    let mut curiosity = match (curiosity, frames) {
        ("se", Some(frames)) => curio::nn::state_estimation(spec, frames, curiosity_seed)?,
        ("se", None) => return Err(CliError::Input("--curiosity se renders the scene: it needs a physical task".into())),
        (name, _) => curio::nn::curiosity_by_name(name, spec, args.profile, curiosity_seed)?,
    };
    let mut policy = curio::nn::policy_by_name(policy, spec, args.profile, curio::derive_seed(args.seed, POLICY_STREAM))?;
    // A resumed run's networks come from its checkpoint.
    if let Some(dir) = args.load_nets.as_ref().filter(|_| args.resume.is_none()) {
        let (want_curiosity, want_policy) = (args.transfer.curiosity(), args.transfer.policy());
        // Loading nothing would run a transfer condition that is really "no transfer".
        if !(want_curiosity && curiosity.has_nets() || want_policy && policy.has_nets()) {
            let (c, p) = args.parts()?;
            return Err(CliError::Input(format!(
                "--load-nets with --transfer {}: the {c} curiosity module and the {p} policy have no such networks to load",
                args.transfer.name()
            )));
        }
        let load = |nets: &mut dyn Nets, file: &str| -> Result<(), CliError> {
            if nets.has_nets() {
                let path = dir.join(file);
                nets.load(&path).map_err(|e| CliError::Input(load_error(args, spec, dir, &path, &e)))?;
            }
            Ok(())
        };
        if want_curiosity {
            load(&mut curiosity, CURIOSITY_FILE)?;
        }
        if want_policy {
            load(&mut policy, POLICY_FILE)?;
        }
    }
    Ok((curiosity, policy))
}

/// `nets.json`, written beside saved networks: what they were trained on, so a load that does not
/// fit can say so in the user's terms (tasks) rather than in tensor shapes.
const NETS_INFO_FILE: &str = "nets.json";

/// The contents of [`NETS_INFO_FILE`].
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct NetsInfo {
    task: String,
    profile: String,
    curiosity: String,
    policy: String,
    obs_dim: usize,
    action_dim: usize,
}

impl NetsInfo {
    fn of(args: &PlanArgs, spec: &curio::SimSpec) -> Result<Self, CliError> {
        let (curiosity, policy) = args.parts()?;
        Ok(Self {
            task: args.task.clone(),
            profile: args.profile.name().into(),
            curiosity: curiosity.into(),
            policy: policy.into(),
            obs_dim: spec.obs_dim,
            action_dim: spec.action_dim,
        })
    }
}

/// The simulator description of `task` in `profile`, without the arm: the networks' inputs and
/// outputs do not depend on it.
fn spec_of(task: &str, profile: Profile) -> Option<curio::SimSpec> {
    Some(match Task::by_name(task).ok()? {
        Task::Simple2d => curio_sims::analytic::Simple2d.spec(),
        Task::Blocks(b) => b.spec(),
        Task::Physical(n) => curio_rapier::build(n, &curio_sims::TaskOptions::profile(profile)).ok()?.spec(),
    })
}

/// The tasks whose networks have the same inputs and outputs as `spec`'s in `profile` (same state
/// size and layout, same action size): where networks trained on `spec`'s task can be loaded.
fn tasks_that_fit(spec: &curio::SimSpec, profile: Profile) -> Vec<&'static str> {
    curio_rapier::run::task_names()
        .into_iter()
        .filter(|name| {
            spec_of(name, profile)
                .is_some_and(|o| o.obs_dim == spec.obs_dim && o.action_dim == spec.action_dim && o.predict_mask == spec.predict_mask)
        })
        .collect()
}

/// The one-line message of a failed `--load-nets`: which task the networks were saved from
/// (from [`NETS_INFO_FILE`]) and which tasks they fit, when they do not fit this one.
fn load_error(args: &PlanArgs, spec: &curio::SimSpec, dir: &Path, path: &Path, e: &curio::Error) -> String {
    let saved = fs::read_to_string(dir.join(NETS_INFO_FILE)).ok().and_then(|t| serde_json::from_str::<NetsInfo>(&t).ok());
    let Some(saved) = saved else {
        return format!("cannot load '{}': {e}", path.display());
    };
    let (curiosity, policy) = args.parts().unwrap_or(("?", "?"));
    if saved.curiosity != curiosity || saved.policy != policy {
        return format!(
            "cannot load the networks in '{}': they are --curiosity {} --policy {} (saved from task '{}'), this run uses --curiosity {curiosity} --policy {policy}",
            dir.display(),
            saved.curiosity,
            saved.policy,
            saved.task
        );
    }
    if saved.profile != args.profile.name() {
        return format!(
            "cannot load the networks in '{}': they were saved from task '{}' in the {} profile, this run is in the {} profile",
            dir.display(),
            saved.task,
            saved.profile,
            args.profile.name()
        );
    }
    if saved.obs_dim != spec.obs_dim || saved.action_dim != spec.action_dim || saved.task != args.task {
        let fits = spec_of(&saved.task, args.profile).map(|s| tasks_that_fit(&s, args.profile)).unwrap_or_default();
        if fits.contains(&args.task.as_str()) {
            // The layouts agree, so the file itself is at fault: say what is wrong with it.
            return format!("cannot load '{}': {e}", path.display());
        }
        return format!(
            "cannot load the networks in '{}' into task '{}' (states of {} values, actions of {}): they were saved from task '{}' (states of {}, actions of {}) and fit {}",
            dir.display(),
            args.task,
            spec.obs_dim,
            spec.action_dim,
            saved.task,
            saved.obs_dim,
            saved.action_dim,
            if fits.is_empty() { format!("only '{}'", saved.task) } else { fits.join(", ") }
        );
    }
    format!("cannot load '{}': {e}", path.display())
}

/// Saves the run's networks into `dir`, with [`NETS_INFO_FILE`] saying what they were trained on.
pub(crate) fn save_nets(
    args: &PlanArgs,
    spec: &curio::SimSpec,
    dir: &Path,
    curiosity: &dyn Nets,
    policy: &dyn Nets,
) -> Result<(), CliError> {
    let fail = |e: String| CliError::Input(format!("cannot save networks to '{}': {e}", dir.display()));
    fs::create_dir_all(dir).map_err(|e| fail(e.to_string()))?;
    let info = serde_json::to_string_pretty(&NetsInfo::of(args, spec)?).map_err(|e| fail(e.to_string()))?;
    write_atomic(&dir.join(NETS_INFO_FILE), info.as_bytes())?;
    if curiosity.has_nets() {
        curiosity.save(&dir.join(CURIOSITY_FILE)).map_err(|e| fail(e.to_string()))?;
    }
    if policy.has_nets() {
        policy.save(&dir.join(POLICY_FILE)).map_err(|e| fail(e.to_string()))?;
    }
    Ok(())
}

/// Re-derives the arm's joint trajectories of a found plan: (simulator, root, (raw action, seed)
/// per step) → one JSON motion per step.
pub(crate) type Motions<'a, S> =
    &'a dyn Fn(&mut S, &<S as Simulator>::State, &[StepRecord]) -> Result<Vec<Option<serde_json::Value>>, String>;

fn no_motions<S: Simulator>(_: &mut S, _: &S::State, steps: &[StepRecord]) -> Result<Vec<Option<serde_json::Value>>, String> {
    Ok(vec![None; steps.len()])
}

fn arm_motions(
    sim: &mut ArmSim,
    root: &<ArmSim as Simulator>::State,
    steps: &[StepRecord],
) -> Result<Vec<Option<serde_json::Value>>, String> {
    let motions = curio_sims::arm::plan_trajectories(sim, root, steps).map_err(|e| e.to_string())?;
    Ok(motions.into_iter().map(|m| m.and_then(|m| serde_json::to_value(m).ok())).collect())
}

#[allow(clippy::too_many_arguments)]
fn plan_with<S>(
    args: &PlanArgs,
    out: Option<&Path>,
    progress: bool,
    sim: S,
    root: S::State,
    motions: Motions<'_, S>,
    resume: Option<&Resume>,
    frames: Option<Frames>,
) -> Result<RunFile, CliError>
where
    S: SampleConfiguration + curio::GoalConditioned + StateCodec,
{
    if args.algo != "csp" {
        return crate::baseline::plan_baseline(args, out, progress, sim, root, motions, resume);
    }
    let config = config_for(args);
    if let Some(dir) = &args.save_nets {
        ensure_writable(dir)?;
    }
    let (curiosity, policy) = nets_for(args, &sim.spec(), frames)?;
    let mut planner = match resume {
        Some(r) => Planner::resume(sim, curiosity, policy, root, config.clone(), args.seed, &r.bytes)
            .map_err(|e| CliError::Input(format!("cannot resume from '{}': {e}", out.unwrap_or(Path::new(".")).display())))?,
        None => Planner::new(sim, curiosity, policy, root, config.clone(), args.seed)?,
    };
    if let Some(dir) = out.filter(|_| resume.is_some()) {
        crate::checkpoint::remove_stale(dir);
    }
    let every = checkpoint_every(args);
    let ck_dir = out.filter(|_| every > 0);
    let prior_wall = resume.map_or(0.0, |r| r.wall_s);
    let log = RefCell::new(resume.map_or_else(BatchLog::default, |r| BatchLog::resumed(r.batches.0, r.batches.1)));
    let mut watch = (Bar::new(args.max_samples, progress), SharedLog(&log));
    let started = Instant::now();
    let write_checkpoint = |p: &Planner<S, _, _>, dir: &Path| -> Result<(), CliError> {
        let wall = prior_wall + started.elapsed().as_secs_f64();
        // The lines go to disk before the checkpoint that counts them.
        let batches = log.borrow_mut().flush(dir)?;
        let meta = serde_json::to_vec(&Identity::of(args, wall, batches)).expect("a run description serialises");
        let bytes = p.checkpoint(&meta)?;
        crate::checkpoint::write(dir, &bytes)
    };
    let mut last = planner.progress().samples;
    // Set once the budget shortens the next batch: the checkpoint taken just before it is the
    // last one a run with a larger budget shares, so nothing after it is saved.
    let mut frozen = false;
    let status = planner.solve_with(&budget(args), &mut watch, |p, b| {
        let Some(dir) = ck_dir.filter(|_| !frozen) else { return Ok(()) };
        let samples = p.progress().samples;
        if samples >= last.saturating_add(every) || b.shortened {
            write_checkpoint(p, dir).map_err(|CliError::Input(m)| curio::Error::Io(m))?;
            last = samples;
        }
        frozen = b.shortened;
        Ok(())
    })?;
    if let Some(dir) = ck_dir
        && !frozen
        && !matches!(status, Status::Solved(_))
    {
        write_checkpoint(&planner, dir)?;
    }
    let wall_s = prior_wall + started.elapsed().as_secs_f64();
    watch.0.finish();
    if let Some(dir) = &args.save_nets {
        save_nets(args, &planner.simulator().spec(), dir, planner.curiosity(), planner.policy())?;
    }
    let searched = Searched {
        batches: &mut log.borrow_mut(),
        status: &status,
        progress: planner.progress(),
        nodes: planner.tree().len(),
        config: serde_json::to_value(&config).unwrap_or(serde_json::Value::Null),
        wall_s,
        tree: out.filter(|_| args.tree.any()).map(|_| planner.export()),
        best: best_node(planner.tree(), planner.simulator()),
    };
    let run = finish_run(args, out, planner.simulator(), planner.tree().root_state(), searched, motions)?;
    crate::checkpoint::remove_if_solved(out, &run);
    Ok(run)
}

/// `--checkpoint-every`, or its default: [`crate::checkpoint::DEFAULT_EVERY_PHYSICAL`] on
/// physical tasks, 0 (off) on analytic ones.
pub(crate) fn checkpoint_every(args: &PlanArgs) -> u64 {
    args.checkpoint_every.unwrap_or_else(|| {
        let physical = args.scene_source.is_some() || matches!(Task::by_name(&args.task), Ok(Task::Physical(_)));
        if physical { crate::checkpoint::DEFAULT_EVERY_PHYSICAL } else { 0 }
    })
}

/// The batch log as an observer, shared with the checkpoint hook that saves it.
struct SharedLog<'a>(&'a RefCell<BatchLog>);

impl<S: Simulator> curio::Observer<S> for SharedLog<'_> {
    fn batch_trained(&mut self, r: &curio::BatchReport) {
        curio::Observer::<S>::batch_trained(&mut *self.0.borrow_mut(), r);
    }
}

/// The best node of `tree` as [`BestNode`] defines it, with the path to it; `None` for a tree
/// that holds only its root.
pub(crate) fn best_node<S: Simulator>(tree: &curio::Tree<S::State>, sim: &S) -> Option<BestNode> {
    // max_by_key keeps the last of equals; ordering equal depths by reversed id makes that the
    // earliest inserted.
    let best = tree.ids().max_by_key(|&id| (tree.depth(id).unwrap_or(0), std::cmp::Reverse(id.0)))?;
    let depth = tree.depth(best)?;
    if depth == 0 {
        return None;
    }
    let path = tree.path(best)?[1..]
        .iter()
        .filter_map(|&id| {
            let raw = tree.action(id)?;
            let parent = tree.state(tree.parent(id)?)?;
            Some(StepRecord {
                macro_action: sim.decode(parent, raw).and_then(|m| serde_json::to_value(m).ok()).unwrap_or(serde_json::Value::Null),
                raw_action: raw.to_vec(),
                seed: tree.seed(id)?,
                state: tree.obs(id)?.to_vec(),
                motion: None,
            })
        })
        .collect();
    Some(BestNode { node: best.0, depth, path })
}

/// The run's termination: `--max-samples`, `--max-seconds` when given, and the process's stop
/// flag (Ctrl-C, SIGTERM: [`crate::interrupt`]).
/// The `--max-memory` condition. [`PlanArgs::validate`] has already refused the flag where the
/// platform cannot read the resident set, so the `None` of a failed `new` is never reached.
fn memory_limit(bytes: Option<u64>) -> Option<curio::MaxMemory> {
    bytes.and_then(|b| curio::MaxMemory::new(b).ok())
}

pub(crate) fn budget(args: &PlanArgs) -> impl curio::Termination {
    // A limit past what a Duration holds (~5.8e11 years; `1e20` parses) is no limit at all.
    let wall = MaxWallTime(args.max_seconds.and_then(|s| Duration::try_from_secs_f64(s).ok()).unwrap_or(Duration::MAX));
    MaxSamples(args.max_samples).or(wall).or(crate::interrupt::flag()).or(memory_limit(args.max_memory))
}

/// What a search (the planner or a baseline) hands to [`finish_run`].
pub(crate) struct Searched<'a, S: Simulator> {
    /// Every batch step's report, for the run folder's `batches.jsonl`.
    pub(crate) batches: &'a mut BatchLog,
    pub(crate) status: &'a Status<S>,
    pub(crate) progress: curio::Progress,
    pub(crate) nodes: usize,
    /// The search's configuration as run.json records it.
    pub(crate) config: serde_json::Value,
    pub(crate) wall_s: f64,
    /// The search tree, for a run folder (none for a search without one).
    pub(crate) tree: Option<curio::TreeData>,
    /// The tree's best node (none for a search without a tree); recorded for an unsolved run.
    pub(crate) best: Option<BestNode>,
}

/// Builds the run record of a finished search — the plan's steps with the arm's trajectories
/// re-derived from `root` — and writes the run folder into `out` when given.
pub(crate) fn finish_run<S: Simulator>(
    args: &PlanArgs,
    out: Option<&Path>,
    sim: &S,
    root: &S::State,
    searched: Searched<'_, S>,
    motions: Motions<'_, S>,
) -> Result<RunFile, CliError> {
    let p = searched.progress;
    let status_name = searched.status.label();
    let (solved, samples, mut steps) = match searched.status {
        Status::Solved(plan) => (true, plan.samples, plan.steps.iter().map(StepRecord::of).collect::<Vec<_>>()),
        Status::Exhausted(_) | Status::Aborted => (false, p.samples, Vec::new()),
    };
    if !steps.is_empty() {
        let mut sim = sim.clone();
        let found =
            motions(&mut sim, root, &steps).map_err(|e| CliError::Input(format!("cannot re-derive the arm's trajectories: {e}")))?;
        for (step, m) in steps.iter_mut().zip(found) {
            step.motion = m;
        }
    }
    let (curiosity, policy) = args.parts()?;
    let mut start_state = vec![0.0; sim.spec().obs_dim];
    sim.observe(root, &mut start_state);
    let run = RunFile {
        task: args.task.clone(),
        algo: args.algo.clone(),
        profile: args.profile.name().into(),
        curiosity: curiosity.into(),
        policy: policy.into(),
        seed: args.seed,
        solved,
        status: status_name,
        samples,
        feasible_samples: p.feasible,
        infeasible: p.infeasible.iter().map(|(r, n)| (r.name().to_string(), n)).collect(),
        nodes: searched.nodes,
        batches: p.batches,
        wall_s: searched.wall_s,
        samples_per_s: p.samples as f64 / searched.wall_s.max(1e-9),
        threads: args.threads(),
        arm: (args.scene_source.is_some() || matches!(Task::by_name(&args.task), Ok(Task::Physical(_)))) && args.arm(),
        robot: args.robot.clone(),
        loaded_nets: args
            .load_nets
            .as_ref()
            .map(|from| curio_rapier::run::LoadedNets { from: from.clone(), parts: args.transfer.name().into() }),
        scene: args.scene_source.clone(),
        config: searched.config,
        start_state,
        plan: steps,
        best: if solved { None } else { searched.best },
    };
    if let Some(out) = out {
        if let Some(tree) = &searched.tree {
            if args.tree.graphml() {
                write_atomic(&out.join("tree.graphml"), tree.to_graphml().as_bytes())?;
            }
            if args.tree.json() {
                write_atomic(&out.join("tree.json"), tree.to_json().as_bytes())?;
            }
        }
        searched.batches.flush(out)?;
        write_atomic(&out.join("run.json"), serde_json::to_string_pretty(&run).expect("run file serialises").as_bytes())?;
    }
    Ok(run)
}

/// Creates `dir` and proves a file can be written there, before any planning time is spent.
pub(crate) fn ensure_writable(dir: &Path) -> Result<(), CliError> {
    let fail = |e: std::io::Error| CliError::Input(format!("cannot write to output folder '{}': {e}", dir.display()));
    fs::create_dir_all(dir).map_err(fail)?;
    let probe = dir.join(".curio-write-test");
    fs::write(&probe, b"").map_err(fail)?;
    let _ = fs::remove_file(&probe);
    Ok(())
}

/// Runs `curio replay DIR`: re-simulates the run folder's plan as [`curio_rapier::run::replay_run`]
/// does for any embedder.
pub fn replay(dir: &Path) -> Result<ExitCode, CliError> {
    let (run, done) = replay_folder(dir)?;
    let holds = if done.goal_reached { "holds" } else { "does not hold" };
    println!("{}: replayed {}; the goal {holds}", run.task, count(done.steps as u64, "macro-action"));
    Ok(if done.goal_reached { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// The run record in `dir` and its plan re-simulated from its start state.
pub(crate) fn replay_folder(dir: &Path) -> Result<(RunFile, curio_rapier::run::RunReplay), CliError> {
    let path = dir.join("run.json");
    let text = fs::read_to_string(&path).map_err(|e| CliError::Input(format!("cannot read '{}': {e}", path.display())))?;
    let run: RunFile =
        serde_json::from_str(&text).map_err(|e| CliError::Input(format!("'{}' is not a curio run file: {e}", path.display())))?;
    let done = curio_rapier::run::replay_run(&run).map_err(|e| CliError::Input(format!("'{}': {e}", path.display())))?;
    Ok((run, done))
}
