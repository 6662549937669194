//! A planning run as a file: the catalogue of tasks by name, the seeds a run derives from its
//! master seed, the `run.json` record, and the one replay of such a record that `curio replay`
//! and an embedding program share — so a library user and the CLI accept the same file and
//! agree about it.

use crate::RapierWorld;
use curio::{ReplayError, Simulator, StepRecord};
use curio_sims::analytic::{Blocks, Simple2d};
use curio_sims::arm::{Arm, ArmExpander, ArmPlanner, FeasibilityConfig};
use curio_sims::{ManipSim, RobotMount, TaskOptions, TaskSpec};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Stream of the master seed that draws the task's start state.
pub const START_STREAM: u64 = 0x57a7;
/// Stream of the master seed that initialises the curiosity networks.
pub const CURIOSITY_STREAM: u64 = 0xc0;
/// Stream of the master seed that initialises the policy networks.
pub const POLICY_STREAM: u64 = 0x90;

/// The seed of a run's start state, from the run's master seed (`run.json`'s `seed`).
pub fn start_seed(master: u64) -> u64 {
    curio::derive_seed(master, START_STREAM)
}

/// A run's curiosity module and policy.
pub type RunNets = (Box<dyn curio::nn::CuriosityNets>, Box<dyn curio::nn::PolicyNets>);

/// The curiosity module and policy named `curiosity` and `policy` (see
/// [`curio::nn::curiosity_by_name`], [`curio::nn::policy_by_name`]) for a world of `spec`, their
/// weights drawn from the run's master seed as `curio plan` draws them, so that an embedder
/// (the C ABI, the Python bindings) planning with the same names and seed starts from the same
/// networks.
pub fn nets_by_name(
    curiosity: &str,
    policy: &str,
    spec: &curio::SimSpec,
    profile: curio::Profile,
    master: u64,
) -> Result<RunNets, curio::Error> {
    Ok((
        curio::nn::curiosity_by_name(curiosity, spec, profile, curio::derive_seed(master, CURIOSITY_STREAM))?,
        curio::nn::policy_by_name(policy, spec, profile, curio::derive_seed(master, POLICY_STREAM))?,
    ))
}

/// A task on rapier with the 7-DOF arm deciding feasibility (IK + RRT-Connect).
pub type ArmSim = ManipSim<RapierWorld, ArmExpander>;

/// A task resolved from its name: the analytic worlds of curio-sims or a physical task.
#[derive(Debug, Clone)]
pub enum Task {
    /// `simple-2d`.
    Simple2d,
    /// `blocks-K`.
    Blocks(Blocks),
    /// A physical task of the paper's suite (`curio_sims::tasks()`).
    Physical(&'static str),
}

/// Analytic tasks: (name, summary).
pub const ANALYTIC: &[(&str, &str)] = &[
    ("simple-2d", "analytic: the released code's 2-D point world (goal x, y > 0.5)"),
    ("blocks-3", "analytic: 3 blocks, goal a 3-block tower"),
    ("blocks-4", "analytic: 4 blocks, goal a 4-block tower"),
    ("blocks-5", "analytic: 5 blocks, goal a 5-block tower"),
];

impl Task {
    /// Resolves `name`, or says which names exist.
    pub fn by_name(name: &str) -> Result<Task, String> {
        if name == "simple-2d" {
            return Ok(Task::Simple2d);
        }
        if let Some(k) = name.strip_prefix("blocks-").and_then(|k| k.parse::<usize>().ok())
            && let Some(b) = Blocks::new(k)
        {
            return Ok(Task::Blocks(b));
        }
        if let Some(t) = curio_sims::tasks().iter().find(|t| t.name == name) {
            return Ok(Task::Physical(t.name));
        }
        Err(format!("unknown task '{name}'; known tasks: {}", task_names().join(", ")))
    }
}

/// Every task name, in catalogue order.
pub fn task_names() -> Vec<&'static str> {
    curio_sims::tasks().iter().map(|t| t.name).chain(ANALYTIC.iter().map(|(n, _)| *n)).collect()
}

/// Tasks the arm cannot act in, with the reason: planning them with the arm would spend the
/// whole budget on infeasible samples, so `curio plan` refuses the combination.
const ARM_UNREACHABLE: &[(&str, &str)] = &[(
    "launch-block-reference",
    "the released fixed-cup world was laid out for teleporting and the arm finds no feasible macro-action in it (0 of 30,000 samples)",
)];

/// Why the arm cannot act in `task`, when it cannot (see `ARM_UNREACHABLE`); `None` for a task
/// the arm can plan.
pub fn arm_unreachable(task: &str) -> Option<&'static str> {
    ARM_UNREACHABLE.iter().find(|(t, _)| *t == task).map(|(_, why)| *why)
}

/// Builds `task` on rapier with the arm deciding feasibility: the iiwa 14 as the task mounts it,
/// or the serial arm described by the URDF file `robot`.
pub fn build_with_arm(task: &str, options: &TaskOptions, robot: Option<&Path>) -> Result<ArmSim, String> {
    build_spec_with_arm(curio_sims::task_spec(task, options).map_err(|e| e.to_string())?, robot)
}

/// [`build_with_arm`] for a task already described (a scene file's, a hand-built one).
pub fn build_spec_with_arm(spec: TaskSpec, robot: Option<&Path>) -> Result<ArmSim, String> {
    let expander = arm_expander(&spec, robot)?;
    ManipSim::with_expander(spec, expander).map_err(|e| e.to_string())
}

/// The arm that decides feasibility for `spec`: the one its [`curio_sims::RobotMount`] describes
/// (the iiwa 14 as the task mounts it, or a scene file's URDF arm), or, when `robot` names a URDF
/// file (`curio plan --robot`), that serial arm, unscaled at its own home, whatever the task says
/// about its arm — standing on the task's base, which is part of the scene's layout.
pub fn task_arm(spec: &TaskSpec, robot: Option<&Path>) -> Result<Arm, String> {
    match robot {
        None => spec.robot.build_arm().map_err(|e| match &spec.robot.urdf {
            Some(u) => format!("robot '{}': {e}", u.path.display()),
            None => e.to_string(),
        }),
        Some(path) => {
            let xml = std::fs::read_to_string(path).map_err(|e| format!("cannot read robot '{}': {e}", path.display()))?;
            // The scene's base stays: it is where the robot stands, whichever robot it is.
            let mount = RobotMount { base: spec.robot.base, ..RobotMount::from_urdf(path, &xml) };
            mount.build_arm().map_err(|e| format!("robot '{}': {e}", path.display()))
        }
    }
}

/// The arm's feasibility checks for `spec` as [`build_spec_with_arm`] plugs them in, for a caller
/// that runs the task on another engine or on a wrapper of this one (`curio render` records the
/// physics steps).
pub fn arm_expander(spec: &TaskSpec, robot: Option<&Path>) -> Result<ArmExpander, String> {
    let planner = ArmPlanner::new(task_arm(spec, robot)?, FeasibilityConfig::default()).map_err(|e| e.to_string())?;
    ArmExpander::new(planner, spec).map_err(|e| e.to_string())
}

/// A user's scene file as a run records it: where it was read from (mesh and URDF paths resolve
/// against it), its whole text, the text of the URDF arm it names and the vertices of the mesh
/// files it names, so the run replays without the files and whatever became of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneSource {
    /// The file's path as given.
    pub path: PathBuf,
    /// Its content.
    pub text: String,
    /// The content of the URDF file its `[robot] urdf` names, when it names one that could be
    /// read (absent from older run files: the URDF is then read from its path again).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<String>,
    /// The mesh files its shapes name (`mesh = "wedge.obj"`), by the path as the file writes it,
    /// each that could be read (absent from older run files: meshes are then read from their
    /// paths again).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub meshes: BTreeMap<String, RecordedMesh>,
}

/// A mesh file as a run records it: its vertices (all a convex hull needs, before the shape's
/// `scale`) and their hash, which a replay checks so that an edited record is refused rather than
/// replayed as a different body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedMesh {
    /// The vertices, in file order.
    pub points: Vec<[f32; 3]>,
    /// `curio_sims::scene_file::mesh::points_hash` of the vertices, 16 hex digits.
    pub hash: String,
}

impl RecordedMesh {
    /// The record of the vertices `points`.
    pub fn new(points: &[glam::Vec3]) -> Self {
        Self { points: points.iter().map(|p| p.to_array()).collect(), hash: hash_hex(points) }
    }

    /// The vertices, when they still hash to the recorded hash.
    pub fn verified(&self) -> Option<Vec<glam::Vec3>> {
        let points: Vec<glam::Vec3> = self.points.iter().map(|&p| glam::Vec3::from_array(p)).collect();
        (hash_hex(&points) == self.hash).then_some(points)
    }
}

fn hash_hex(points: &[glam::Vec3]) -> String {
    format!("{:016x}", curio_sims::scene_file::mesh::points_hash(points))
}

impl SceneSource {
    /// Reads the scene file at `path`, and the URDF and mesh files it names (one that is missing,
    /// unreadable or malformed is left to [`SceneSource::load`] to report, with its line).
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read scene '{}': {e}", path.display()))?;
        let urdf = curio_sims::scene_file::urdf_path(&text, path).and_then(|p| std::fs::read_to_string(p).ok());
        let meshes = curio_sims::scene_file::mesh_paths(&text, path)
            .into_iter()
            .filter_map(|(rel, file)| curio_sims::scene_file::mesh::read_points(&file).ok().map(|p| (rel, RecordedMesh::new(&p))))
            .collect();
        Ok(Self { path: path.to_path_buf(), text, urdf, meshes })
    }

    /// The task the file describes under `options`
    /// (`curio_sims::scene_file::load_scene_attached`), its URDF arm from the recorded text and
    /// its meshes from the recorded vertices; an error when a recorded mesh no longer matches its
    /// hash (the record was edited).
    pub fn load(&self, options: &TaskOptions) -> Result<TaskSpec, String> {
        let mut meshes = BTreeMap::new();
        for (rel, m) in &self.meshes {
            let points = m.verified().ok_or_else(|| {
                format!(
                    "{}: the recorded vertices of mesh '{rel}' do not match their hash {}: the record was edited",
                    self.path.display(),
                    m.hash
                )
            })?;
            meshes.insert(rel.clone(), points);
        }
        let attached = curio_sims::scene_file::Attached { urdf: self.urdf.as_deref(), meshes: Some(&meshes) };
        curio_sims::scene_file::load_scene_attached(&self.text, &self.path, options, attached).map_err(|e| e.to_string())
    }

    /// Checks that `arm` reaches the file's placement region and every object's start region
    /// (`curio_sims::scene_file::check_reach`): an error when it reaches none of one, a warning
    /// line (returned) per region it misses part of.
    pub fn check_reach(&self, spec: &TaskSpec, arm: &Arm) -> Result<Vec<String>, String> {
        curio_sims::scene_file::check_reach(&self.text, &self.path, spec, arm)
            .map(|w| w.iter().map(ToString::to_string).collect())
            .map_err(|e| e.to_string())
    }
}

fn csp() -> String {
    "csp".into()
}

/// Where a run's starting networks came from (`curio plan --load-nets DIR --transfer PARTS`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoadedNets {
    /// The folder the networks were loaded from.
    pub from: PathBuf,
    /// Which were loaded: `curiosity`, `policy` or `full`.
    pub parts: String,
}

/// `run.json`: what a planning run was asked to do and what it found.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunFile {
    /// Task name.
    pub task: String,
    /// The search: `csp` (the planner) or a baseline (`rrt`, `ppo`, `a2c`, `ppo-rnd`). Absent
    /// from run files written before the baselines existed, which are all `csp`.
    #[serde(default = "csp")]
    pub algo: String,
    /// `paper` or `reference`.
    pub profile: String,
    /// Curiosity module name.
    pub curiosity: String,
    /// Policy name.
    pub policy: String,
    /// Master seed: the start state ([`start_seed`]), the networks and the search derive from it
    /// (a string above 2^53, which double-based JSON readers round: [`curio::json_u64`]).
    #[serde(with = "curio::json_u64")]
    pub seed: u64,
    /// Whether a plan was found.
    pub solved: bool,
    /// `solved`, `budget:samples`, `budget:wall-time`, …
    pub status: String,
    /// Samples spent (to the goal when solved).
    pub samples: u64,
    /// Feasible samples.
    pub feasible_samples: u64,
    /// Infeasible samples per reason (`unreachable`, `no_path`, `not_touching`, …): where the
    /// run spent its failed samples. Absent from run files written before it existed.
    #[serde(default)]
    pub infeasible: BTreeMap<String, u64>,
    /// Tree size (0 for the DRL baselines, which keep no tree).
    pub nodes: usize,
    /// Batch steps run (a baseline's progress reports).
    pub batches: u64,
    /// Planning wall time (s).
    pub wall_s: f64,
    /// Samples per second of wall time.
    pub samples_per_s: f64,
    /// Expansion threads.
    pub threads: usize,
    /// Whether the arm decided feasibility (physical tasks).
    #[serde(default)]
    pub arm: bool,
    /// The URDF file of the arm, when not the built-in iiwa 14.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<PathBuf>,
    /// The trained networks the run started from, when it did not start untrained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loaded_nets: Option<LoadedNets>,
    /// The scene file of a task planned from one (`curio plan --scene`); absent for built-in
    /// tasks, which `task` names.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<SceneSource>,
    /// The planner's (or the baseline's) configuration.
    pub config: serde_json::Value,
    /// Observation of the start state.
    pub start_state: Vec<f32>,
    /// The plan (empty when not solved).
    pub plan: Vec<StepRecord>,
    /// For a search that kept a tree and stopped without a plan (a spent budget, or `aborted` by
    /// Ctrl-C): its best node so far and the path to it. Absent otherwise and in older files.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best: Option<BestNode>,
}

/// The best node of an unsolved search: the deepest one (most macro-actions from the start),
/// the earliest inserted among equals. CSP has no distance to the goal to rank nodes by; depth is
/// what the search has built on (on the stacking tasks, the tallest structure found) and what the
/// paper's Fig. 4a follows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestNode {
    /// Its id in the tree (tree.json's `id`).
    pub node: u32,
    /// Macro-actions from the start state.
    pub depth: u32,
    /// The path from the start state to it, as a plan records its steps (no arm motions: they
    /// are derived only for a found plan).
    pub path: Vec<StepRecord>,
}

/// Why a run file does not replay.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The file names a task, profile or robot this build cannot construct.
    #[error("{0}")]
    Task(String),
    /// The file holds no plan.
    #[error("the run holds no plan to replay (status {status})")]
    NoPlan {
        /// The run's status.
        status: String,
    },
    /// The file contradicts itself (`solved` against `status`, `arm` against the recorded
    /// motions): it was edited, so nothing it records is trusted.
    #[error("the run file contradicts itself: {0}")]
    Inconsistent(String),
    /// A step's recorded arm motion is not the one the arm plans for it on replay.
    #[error("step {step}'s recorded arm motion {what}")]
    Motion {
        /// The step (0-based).
        step: usize,
        /// What is wrong with it.
        what: &'static str,
    },
    /// The start state drawn from the file's seed is not the one the file records.
    #[error("the recorded start state does not match task '{task}' with seed {seed}")]
    StartMismatch {
        /// Task name.
        task: String,
        /// Master seed.
        seed: u64,
    },
    /// The plan does not re-simulate as recorded.
    #[error("plan {0}")]
    Replay(#[from] ReplayError),
}

/// The outcome of re-simulating a run's plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunReplay {
    /// Macro-actions replayed.
    pub steps: usize,
    /// Whether the goal holds at the end.
    pub goal_reached: bool,
}

/// Parses a profile name (`paper` or `reference`).
pub fn parse_profile(s: &str) -> Result<curio::Profile, String> {
    curio::Profile::by_name(s).ok_or_else(|| format!("unknown profile '{s}' (paper or reference)"))
}

/// Re-simulates `run`'s plan on a fresh world built as the run was (task, profile, arm or
/// teleport, robot): the start state from the run's master seed must be the recorded one, every
/// step must decode to its recorded macro-action and reach its recorded state bit for bit. When
/// the run used the arm, every step must also be feasible for the arm again and carry the joint
/// trajectory the arm plans for it (a deleted or edited motion is refused); when it did not, no
/// step may carry one. `Ok` says whether the goal holds at the end.
pub fn replay_run(run: &RunFile) -> Result<RunReplay, RunError> {
    if run.solved != (run.status == "solved") {
        return Err(RunError::Inconsistent(format!("solved is {} but status is '{}'", run.solved, run.status)));
    }
    if !run.solved || run.plan.is_empty() {
        return Err(RunError::NoPlan { status: run.status.clone() });
    }
    if !run.arm && run.plan.iter().any(|s| s.motion.is_some()) {
        return Err(RunError::Inconsistent("the plan records arm motions but arm is false".into()));
    }
    let seed = start_seed(run.seed);
    if let Some(scene) = &run.scene {
        let options = TaskOptions::profile(parse_profile(&run.profile).map_err(RunError::Task)?);
        let spec = scene.load(&options).map_err(RunError::Task)?;
        let goal_reached = replay_spec(spec, run, seed)?;
        return Ok(RunReplay { steps: run.plan.len(), goal_reached });
    }
    let goal_reached = match Task::by_name(&run.task).map_err(RunError::Task)? {
        Task::Simple2d | Task::Blocks(_) if run.arm => {
            return Err(RunError::Inconsistent(format!("arm is true but task '{}' is analytic", run.task)));
        }
        Task::Simple2d => replay_on(Simple2d, Simple2d.start_state(), run)?,
        Task::Blocks(sim) => {
            let root = sim.start_state(seed);
            replay_on(sim, root, run)?
        }
        Task::Physical(name) => {
            let options = TaskOptions::profile(parse_profile(&run.profile).map_err(RunError::Task)?);
            let spec = curio_sims::task_spec(name, &options).map_err(|e| RunError::Task(e.to_string()))?;
            replay_spec(spec, run, seed)?
        }
    };
    Ok(RunReplay { steps: run.plan.len(), goal_reached })
}

/// Re-plans the arm's motion of every step of `run` from `root` (which re-checks each step's
/// feasibility for the arm) and compares it with the recorded one.
fn check_motions(sim: &mut ArmSim, root: &<ArmSim as Simulator>::State, run: &RunFile) -> Result<(), RunError> {
    let planned = curio_sims::arm::plan_trajectories(sim, root, &run.plan)?;
    for (step, (record, motion)) in run.plan.iter().zip(planned).enumerate() {
        let motion = motion.map(|m| serde_json::to_value(m).unwrap_or(serde_json::Value::Null));
        let what = match (&record.motion, &motion) {
            (None, Some(_)) => "is missing",
            (Some(_), None) => "is recorded for a step the arm does not make",
            (Some(a), Some(b)) if a != b => "differs from the one the arm plans",
            _ => continue,
        };
        return Err(RunError::Motion { step, what });
    }
    Ok(())
}

/// Replays `run` on the task `spec` describes, re-checking the arm's motions when it used the arm.
fn replay_spec(spec: TaskSpec, run: &RunFile, seed: u64) -> Result<bool, RunError> {
    let task_error = |e: curio_sims::TaskError| RunError::Task(e.to_string());
    if run.arm {
        let mut sim = build_spec_with_arm(spec, run.robot.as_deref()).map_err(RunError::Task)?;
        let root = sim.start_state(seed).map_err(task_error)?;
        let goal = replay_on(sim.clone(), root.clone(), run)?;
        check_motions(&mut sim, &root, run)?;
        Ok(goal)
    } else {
        let mut sim = crate::RapierSim::new(spec).map_err(task_error)?;
        let root = sim.start_state(seed).map_err(task_error)?;
        replay_on(sim, root, run)
    }
}

fn replay_on<S: Simulator>(mut sim: S, root: S::State, run: &RunFile) -> Result<bool, RunError> {
    let mut obs = vec![0.0; sim.spec().obs_dim];
    sim.observe(&root, &mut obs);
    if run.start_state.len() != obs.len() || run.start_state.iter().zip(&obs).any(|(a, b)| a.to_bits() != b.to_bits()) {
        return Err(RunError::StartMismatch { task: run.task.clone(), seed: run.seed });
    }
    Ok(curio::replay_records(&mut sim, root, &run.plan, |_, _| ())?.goal_reached)
}
