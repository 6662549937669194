//! The task catalogue the CLI can plan: the analytic worlds here, the physical tasks from
//! curio-sims/curio-rapier.

use curio::Simulator;
use curio_sims::analytic::{Blocks, Simple2d};

/// A task the CLI knows, resolved from its name.
pub enum Task {
    /// `simple-2d`.
    Simple2d,
    /// `blocks-K`.
    Blocks(Blocks),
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
        match name {
            "simple-2d" => Ok(Task::Simple2d),
            _ => {
                if let Some(k) = name.strip_prefix("blocks-").and_then(|k| k.parse::<usize>().ok())
                    && let Some(b) = Blocks::new(k)
                {
                    return Ok(Task::Blocks(b));
                }
                Err(format!("unknown task '{name}'; known tasks: {}", names().join(", ")))
            }
        }
    }
}

/// Every task name, in catalogue order.
pub fn names() -> Vec<&'static str> {
    ANALYTIC.iter().map(|(n, _)| *n).collect()
}

/// Prints the catalogue: name, state and action dimensions, summary.
pub fn print_tasks() {
    println!("{:<24} {:>5} {:>6}  summary", "task", "state", "action");
    for (name, summary) in ANALYTIC {
        let spec = match Task::by_name(name).expect("catalogue names resolve") {
            Task::Simple2d => Simple2d.spec(),
            Task::Blocks(b) => b.spec(),
        };
        println!("{:<24} {:>5} {:>6}  {}", name, spec.obs_dim, spec.action_dim, summary);
    }
}
