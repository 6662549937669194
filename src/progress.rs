//! Watching a run as it goes: the progress bar of long runs (samples, tree size, curiosity loss,
//! feasible fraction, samples/s), drawn on a terminal and silent otherwise; the warning that a run
//! has found nothing feasible yet; and the per-batch log a run folder keeps (`batches.jsonl`).

use crate::CliError;
use curio::{BatchReport, Observer, Plan, Simulator};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::fs::OpenOptions;
use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;

/// Batches without a single feasible sample after which `curio plan` warns: at the paper's
/// B = 128 that is 1,280 samples, where every task that can be planned here has had feasible ones.
pub const ZERO_FEASIBLE_BATCHES: u64 = 10;

/// Watches batch reports for a run whose feasible fraction stays 0: such a run (a task the
/// configuration cannot act in) would otherwise spend its whole budget silently.
#[derive(Debug, Default)]
pub struct ZeroFeasible {
    seen_feasible: bool,
    warned: bool,
}

impl ZeroFeasible {
    /// The warning to print after `r`, once, when the first [`ZERO_FEASIBLE_BATCHES`] batches
    /// held no feasible sample.
    pub fn observe(&mut self, r: &BatchReport) -> Option<String> {
        self.seen_feasible |= r.feasible_fraction > 0.0;
        if self.seen_feasible || self.warned || r.batch + 1 < ZERO_FEASIBLE_BATCHES {
            return None;
        }
        self.warned = true;
        let worst = r
            .infeasible
            .iter()
            .filter(|&(_, n)| n > 0)
            .max_by_key(|&(_, n)| n)
            .map(|(reason, _)| format!(" (the last batch's mostly {})", reason.name()));
        Some(format!(
            "warning: no feasible sample in the first {} batches ({} samples){}; this configuration may not be able to act in the task",
            r.batch + 1,
            r.samples,
            worst.unwrap_or_default()
        ))
    }
}

/// An observer that drives an indicatif bar over the sample budget.
pub struct Bar {
    bar: ProgressBar,
    started: Instant,
    /// Warns on stderr when shown (`curio plan`, not a sweep's trials).
    zero_feasible: Option<ZeroFeasible>,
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
        Self { bar, started: Instant::now(), zero_feasible: show.then(ZeroFeasible::default) }
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl<S: Simulator> Observer<S> for Bar {
    fn batch_trained(&mut self, r: &BatchReport) {
        if let Some(warning) = self.zero_feasible.as_mut().and_then(|z| z.observe(r)) {
            self.bar.suspend(|| eprintln!("{warning}"));
        }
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

/// The run folder's `batches.jsonl`: every batch step's [`BatchReport`], the released code's
/// per-batch "Sampled / Graph Size / WM Loss / Feasibility" print-out as data, so a user can see
/// when the adaptive gate opened and what the curiosity loss did. One report is ~100 bytes (a
/// 10^7-sample run at B = 128 writes ~8 MB), so the file is appended to, never rewritten: a
/// checkpoint records how many of its bytes it covers ([`BatchLog::flush`]) instead of holding
/// them (and their checksum, so a file changed since is noticed), and a resumed run cuts the
/// file back to that length and appends from there.
#[derive(Debug)]
pub struct BatchLog {
    /// Reports not yet in the file.
    pending: Vec<BatchReport>,
    /// Bytes of the file this run stands on: what it (or the run it resumes) has written.
    written: u64,
    /// [`curio::checkpoint::fnv1a64`] of those bytes.
    checksum: u64,
}

impl Default for BatchLog {
    fn default() -> Self {
        Self::resumed(0, curio::checkpoint::FNV1A64_START)
    }
}

/// The log's file name inside a run folder.
pub const BATCHES_FILE: &str = "batches.jsonl";

impl BatchLog {
    /// A log that continues the first `bytes` bytes (of checksum `checksum`) of a run folder's
    /// file, a resumed run's, from its checkpoint; whatever the file holds past them is cut at
    /// the next flush.
    pub fn resumed(bytes: u64, checksum: u64) -> Self {
        Self { pending: Vec::new(), written: bytes, checksum }
    }

    /// Appends the reports since the last flush to `dir`'s [`BATCHES_FILE`], first cutting the
    /// file to what this run stands on (nothing, for a fresh run into a used folder), and syncs
    /// it; returns the file's length and checksum, what a checkpoint taken now covers.
    pub fn flush(&mut self, dir: &Path) -> Result<(u64, u64), CliError> {
        use std::io::{Seek, SeekFrom, Write};
        let path = dir.join(BATCHES_FILE);
        let fail = |e: std::io::Error| CliError::Input(format!("cannot write '{}': {e}", path.display()));
        let mut text = String::new();
        for r in &self.pending {
            text.push_str(&line(r));
            text.push('\n');
        }
        let mut f = OpenOptions::new().create(true).write(true).truncate(false).open(&path).map_err(fail)?;
        f.set_len(self.written).map_err(fail)?;
        f.seek(SeekFrom::End(0)).map_err(fail)?;
        f.write_all(text.as_bytes()).map_err(fail)?;
        f.sync_data().map_err(fail)?;
        self.written += text.len() as u64;
        self.checksum = curio::checkpoint::fnv1a64_continue(self.checksum, text.as_bytes());
        self.pending.clear();
        Ok((self.written, self.checksum))
    }
}

/// One report as its JSON line (without the line break), every infeasibility reason named.
fn line(r: &BatchReport) -> String {
    let infeasible: serde_json::Map<String, serde_json::Value> =
        r.infeasible.iter().map(|(why, n)| (why.name().to_string(), n.into())).collect();
    serde_json::json!({
        "batch": r.batch,
        "samples": r.samples,
        "nodes": r.nodes,
        "buffered": r.buffered,
        "train_loss": r.train_loss,
        "mean_novelty": r.mean_novelty,
        "feasible_fraction": r.feasible_fraction,
        "inserted": r.inserted,
        "infeasible": infeasible,
    })
    .to_string()
}

impl<S: Simulator> Observer<S> for BatchLog {
    fn batch_trained(&mut self, r: &BatchReport) {
        self.pending.push(*r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(batch: u64, feasible_fraction: f32) -> BatchReport {
        BatchReport { batch, samples: (batch + 1) * 128, feasible_fraction, ..BatchReport::default() }
    }

    #[test]
    fn regression_zero_feasible_runs_warn_once_after_the_first_batches() {
        let mut z = ZeroFeasible::default();
        for b in 0..ZERO_FEASIBLE_BATCHES - 1 {
            assert_eq!(z.observe(&report(b, 0.0)), None, "batch {b}");
        }
        let w = z.observe(&report(ZERO_FEASIBLE_BATCHES - 1, 0.0)).expect("warns");
        assert!(w.starts_with("warning: no feasible sample in the first 10 batches (1280 samples)"), "{w}");
        assert_eq!(z.observe(&report(ZERO_FEASIBLE_BATCHES, 0.0)), None, "once");
        let mut ok = ZeroFeasible::default();
        assert_eq!(ok.observe(&report(0, 0.1)), None);
        for b in 1..2 * ZERO_FEASIBLE_BATCHES {
            assert_eq!(ok.observe(&report(b, 0.0)), None, "a run that had feasible samples does not warn");
        }
    }
}
