//! The task catalogue the CLI can plan: the analytic worlds of curio-sims, and the paper's
//! physical tasks (curio-sims' task specs on the rapier backend, with or without the arm).

use curio::{Profile, Simulator};
use curio_rapier::RapierWorld;
use curio_sims::analytic::{Blocks, Simple2d};
use curio_sims::arm::{Arm, ArmExpander, ArmPlanner, FeasibilityConfig};
use curio_sims::{ManipSim, TaskOptions, TaskProfile};
use std::path::Path;

/// A task on rapier with the 7-DOF arm deciding feasibility (IK + RRT-Connect).
pub type ArmSim = ManipSim<RapierWorld, ArmExpander>;

/// A task the CLI knows, resolved from its name.
pub enum Task {
    /// `simple-2d`.
    Simple2d,
    /// `blocks-K`.
    Blocks(Blocks),
    /// A physical task of the paper's suite (`curio_sims::tasks()`).
    Physical(&'static str),
}

/// Analytic tasks: (name, summary).
const ANALYTIC: &[(&str, &str)] = &[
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
        Err(format!("unknown task '{name}'; known tasks: {}", names().join(", ")))
    }
}

/// Every task name, in catalogue order.
pub fn names() -> Vec<&'static str> {
    curio_sims::tasks().iter().map(|t| t.name).chain(ANALYTIC.iter().map(|(n, _)| *n)).collect()
}

/// Task options for a planner profile.
pub fn options(profile: Profile) -> TaskOptions {
    TaskOptions::profile(TaskProfile::from(profile))
}

/// The arm's scale per task, as released: 1.2 for the stacking tasks and Launch-Block, 1.0 for
/// Push-Away and Bookshelf.
fn arm_scale(task: &str) -> f64 {
    if task.starts_with("push-away") || task == "bookshelf" { 1.0 } else { 1.2 }
}

/// Capsule radius of every link of an arm loaded from a URDF file (m): the URDF's collision
/// geometry is not read. 0.05 m clears a grasped 0.1 m cube with the default gripper; 0.06 m does not.
const URDF_LINK_RADIUS: f32 = 0.05;

/// Builds `task` on rapier with the arm deciding feasibility: the iiwa 14 at the task's scale,
/// or the serial arm described by the URDF file `robot`.
pub fn build_with_arm(task: &str, options: &TaskOptions, robot: Option<&Path>) -> Result<ArmSim, String> {
    let spec = curio_sims::task_spec(task, options).map_err(|e| e.to_string())?;
    let arm = match robot {
        None => Arm::iiwa14(arm_scale(task)).map_err(|e| e.to_string())?,
        Some(path) => {
            let xml = std::fs::read_to_string(path).map_err(|e| format!("cannot read robot '{}': {e}", path.display()))?;
            Arm::from_serial_urdf(&xml, URDF_LINK_RADIUS).map_err(|e| format!("robot '{}': {e}", path.display()))?
        }
    };
    let planner = ArmPlanner::new(arm, FeasibilityConfig::default()).map_err(|e| e.to_string())?;
    let expander = ArmExpander::new(planner, &spec).map_err(|e| e.to_string())?;
    ManipSim::with_expander(spec, expander).map_err(|e| e.to_string())
}

/// Prints the catalogue: name, state and action dimensions (paper profile), summary.
pub fn print_tasks() {
    println!("{:<24} {:>5} {:>6}  summary", "task", "state", "action");
    for t in curio_sims::tasks() {
        let (s, a) = t.dims(TaskProfile::Paper);
        println!("{:<24} {:>5} {:>6}  {}", t.name, s, a, t.summary);
    }
    for (name, summary) in ANALYTIC {
        let spec = match Task::by_name(name).expect("catalogue names resolve") {
            Task::Simple2d => Simple2d.spec(),
            Task::Blocks(b) => b.spec(),
            Task::Physical(_) => unreachable!("analytic names are not physical"),
        };
        println!("{:<24} {:>5} {:>6}  {}", name, spec.obs_dim, spec.action_dim, summary);
    }
}
