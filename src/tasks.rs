//! `curio tasks`: the catalogue (`curio_rapier::run::Task`) as a table.

use curio::{Profile, Simulator};
use curio_rapier::run::{ANALYTIC, Task};
use curio_sims::analytic::Simple2d;

/// Prints the catalogue: name, state and action dimensions (paper profile), summary.
pub fn print_tasks() {
    println!("{:<24} {:>5} {:>6}  summary", "task", "state", "action");
    for t in curio_sims::tasks() {
        let (s, a) = t.dims(Profile::Paper);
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
