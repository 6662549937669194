//! The progress bar of long runs (samples, tree size, curiosity loss, feasible fraction,
//! samples/s): drawn on a terminal, silent otherwise.

use curio::{BatchReport, Observer, Plan, Simulator};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

/// An observer that drives an indicatif bar over the sample budget.
pub struct Bar {
    bar: ProgressBar,
    started: Instant,
}

impl Bar {
    /// A bar over `max_samples`, hidden unless `show` and stderr is a terminal.
    pub fn new(max_samples: u64, show: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(max_samples), ProgressDrawTarget::hidden());
        if show && std::io::stderr().is_terminal() {
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} samples  {msg}")
                .expect("static template")
                .progress_chars("=> "),
        );
        Self { bar, started: Instant::now() }
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl<S: Simulator> Observer<S> for Bar {
    fn batch_trained(&mut self, r: &BatchReport) {
        let rate = r.samples as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
        self.bar.set_position(r.samples);
        self.bar.set_message(format!(
            "nodes {}  loss {:.2e}  novelty {:.2e}  feasible {:.0}%  {:.0}/s",
            r.nodes,
            r.train_loss,
            r.mean_novelty,
            100.0 * r.feasible_fraction,
            rate
        ));
    }

    fn solution_found(&mut self, plan: &Plan<S>) {
        self.bar.set_position(plan.samples);
    }
}
