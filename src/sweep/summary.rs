//! The samples-to-goal table a sweep prints and writes beside its log: the one definition of
//! the summary, shared by `sweep` and `sweep merge` so a merged log reads like an unsharded one.

use super::log::Trial;
use crate::CliError;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// `runs/x.jsonl` → `runs/x.summary.md`.
pub fn summary_path(out: &Path) -> PathBuf {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "sweep".into());
    out.with_file_name(format!("{stem}.summary.md"))
}

/// The value at quantile `q` of sorted, non-empty `v` (linear interpolation; an infinite
/// neighbour, a censored trial, makes the value infinite).
pub fn quantile(v: &[f64], q: f64) -> f64 {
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
fn summary_table(trials: &[&Trial], tasks: &[String], algos: &[&str], max_samples: u64) -> String {
    let mut s = format!(
        "samples to goal, budget {max_samples} per trial (unsolved = above the budget in median/quartiles; mean ± SEM over solved)\n\n"
    );
    s.push_str("| task | algo | solved | median | p25 | p75 | min | max | mean ± SEM | median wall s |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    for task in tasks {
        for a in algos {
            let rows: Vec<&&Trial> = trials.iter().filter(|t| &t.task == task && t.algo == *a).collect();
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
                a,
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

/// The summary of `trials`, one table per budget among them (a sweep has one; a log that
/// gathered runs at several budgets gets one each, since their samples do not compare), rows in
/// the order of `tasks` × `algos`.
pub fn summarise(trials: &[&Trial], tasks: &[String], algos: &[&str]) -> String {
    let budgets: BTreeSet<u64> = trials.iter().map(|t| t.max_samples).collect();
    let tables: Vec<String> = budgets
        .iter()
        .map(|&b| {
            let at: Vec<&Trial> = trials.iter().copied().filter(|t| t.max_samples == b).collect();
            summary_table(&at, tasks, algos, b)
        })
        .collect();
    tables.join("\n")
}

/// Prints `table` and writes it (atomically) as the summary beside the log `out`.
pub fn write_summary(out: &Path, table: &str) -> Result<(), CliError> {
    print!("{table}");
    let path = summary_path(out);
    crate::atomic::write_atomic(&path, table.as_bytes())?;
    eprintln!("sweep: summary written to {}", path.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_and_censor() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.5), 2.5);
        assert_eq!(quantile(&[1.0, 2.0, f64::INFINITY], 0.5), 2.0);
        assert!(quantile(&[1.0, f64::INFINITY, f64::INFINITY], 0.5).is_infinite());
    }

    #[test]
    fn the_summary_sits_beside_the_log() {
        assert_eq!(summary_path(Path::new("runs/s.jsonl")), Path::new("runs/s.summary.md"));
    }
}
