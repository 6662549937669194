//! `curio report`: turns trial logs into the paper's kind of evidence — samples-to-goal per task
//! and configuration as figures (PNG and SVG), pairwise Welch t-tests on log samples, and a
//! `report.md` that embeds the figures and states every number in text.

mod plots;
mod stats;

use crate::CliError;
use crate::sweep::{Trial, merge_trials, read_finished, rows_of};
use plots::{Bar, fmt_p};
pub(crate) use plots::{encode_png, tree_figure};
use stats::{GroupStats, Welch, group_stats, samples_at_cap, welch};
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `curio report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// Trial logs written by `curio sweep` or `curio sweep merge`; several are merged as
    /// `sweep merge` does.
    #[arg(required_unless_present = "run")]
    pub inputs: Vec<PathBuf>,
    /// A run folder (from `curio plan`) whose search tree to draw as well: node depth against
    /// insertion order, from its tree.json (`tree.png` / `tree.svg`).
    #[arg(long)]
    pub run: Option<PathBuf>,
    /// Folder for report.md and the figures (created; files in it are replaced atomically).
    #[arg(long)]
    pub out: PathBuf,
}

/// The trials of one task at one budget: one samples figure, one test matrix.
struct Panel<'a> {
    task: &'a str,
    budget: u64,
    /// File-name stem: the task, plus the budget when the task was run at several.
    stem: String,
    /// Configurations in report order, each with its trials in seed order.
    groups: Vec<(&'a str, Vec<&'a Trial>)>,
}

/// Keeps letters, digits, `-` and `_`, so a task name is a safe file name.
fn slug(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

fn panels(trials: &[Trial]) -> Vec<Panel<'_>> {
    let (tasks, algos) = rows_of(trials);
    let mut out = Vec::new();
    for task in &tasks {
        let task = trials.iter().find(|t| &t.task == task).map(|t| t.task.as_str()).unwrap_or_default();
        let budgets: BTreeSet<u64> = trials.iter().filter(|t| t.task == task).map(|t| t.max_samples).collect();
        for &budget in &budgets {
            let groups: Vec<(&str, Vec<&Trial>)> = algos
                .iter()
                .filter_map(|a| {
                    let name = trials.iter().find(|t| &t.algo == a).map(|t| t.algo.as_str())?;
                    let g: Vec<&Trial> = trials.iter().filter(|t| t.task == task && t.max_samples == budget && t.algo == *a).collect();
                    (!g.is_empty()).then_some((name, g))
                })
                .collect();
            let stem = if budgets.len() > 1 { format!("{}-b{budget}", slug(task)) } else { slug(task) };
            out.push(Panel { task, budget, stem, groups });
        }
    }
    out
}

/// The pairwise Welch tests of a panel on ln samples (unsolved at the cap).
fn welch_matrix(groups: &[(&str, Vec<&Trial>)]) -> Vec<Vec<Option<Welch>>> {
    let logs: Vec<Vec<f64>> = groups.iter().map(|(_, g)| g.iter().map(|t| samples_at_cap(t).ln()).collect()).collect();
    logs.iter().map(|a| logs.iter().map(|b| welch(a, b)).collect()).collect()
}

/// The table row of a group, as report.md states it.
fn stats_row(algo: &str, s: &GroupStats) -> String {
    format!(
        "| {algo} | {} | {} | {:.3} | {:.1} | {:.1} | {:.1} | {:.1} | {:.4} |\n",
        s.n,
        s.solved,
        s.solved as f64 / s.n as f64,
        s.median,
        s.mean,
        s.sem,
        s.geo_mean,
        s.mean_wall_s
    )
}

/// Runs `curio report`.
pub fn report(args: &ReportArgs) -> Result<ExitCode, CliError> {
    // Everything is read and checked before anything is written, so bad input leaves DIR alone.
    let trials = if args.inputs.is_empty() {
        Vec::new()
    } else {
        let logs = args.inputs.iter().map(|p| read_finished(p)).collect::<Result<Vec<_>, _>>()?;
        let trials = merge_trials(logs)?;
        if trials.is_empty() {
            return Err(CliError::Input("the logs hold no trials to report".into()));
        }
        trials
    };
    let tree = args.run.as_deref().map(read_tree).transpose()?;
    std::fs::create_dir_all(&args.out).map_err(|e| CliError::Input(format!("cannot create '{}': {e}", args.out.display())))?;
    let mut md = String::from("# curio report\n");
    let mut figures = 0;
    if !trials.is_empty() {
        figures += trials_section(args, &trials, &mut md)?;
    }
    if let (Some(dir), Some(depths)) = (&args.run, &tree) {
        let title = format!("search tree of {}", dir.display());
        plots::tree_figure(&args.out.join("tree"), &title, depths, None)?;
        figures += 2;
        let deepest = depths.iter().max().copied().unwrap_or(0);
        let _ = writeln!(
            md,
            "\n## Search tree\n\n{} nodes, deepest at depth {deepest}, from `{}`.\n",
            depths.len(),
            dir.join("tree.json").display()
        );
        let _ = writeln!(
            md,
            "![{title}](tree.png)\n\nEach dot is a node at its depth, by insertion order (its id); the red line is the deepest node so far."
        );
    }
    let path = args.out.join("report.md");
    crate::atomic::write_atomic(&path, md.as_bytes())?;
    eprintln!("report: {} trials, {figures} figures and {} -> {}", trials.len(), path.display(), args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// Node depths in insertion (id) order from a run folder's tree.json.
fn read_tree(dir: &Path) -> Result<Vec<u32>, CliError> {
    let path = dir.join("tree.json");
    let text = std::fs::read_to_string(&path).map_err(|e| CliError::Input(format!("cannot read '{}': {e}", path.display())))?;
    let tree = curio::TreeData::from_json(&text).map_err(|e| CliError::Input(format!("'{}': {e}", path.display())))?;
    Ok(tree.nodes.iter().map(|n| n.depth).collect())
}

/// The trial logs' part of report.md and its figures; returns how many figures it drew.
fn trials_section(args: &ReportArgs, trials: &[Trial], md: &mut String) -> Result<usize, CliError> {
    let inputs: Vec<String> = args.inputs.iter().map(|p| format!("`{}`", p.display())).collect();
    let _ = writeln!(md, "\n{} trials from {}.\n", trials.len(), inputs.join(", "));
    md.push_str(
        "Samples to goal count an unsolved trial at its cap (the sample budget), so its value is a lower bound. \
         Median, mean and SEM (sample standard deviation / √n) are over all trials so counted; the bars of the \
         figures are the geometric mean (exp of the mean of ln samples) with whiskers ×/÷ exp(SEM of ln samples); \
         the tests are two-sided Welch t-tests on ln samples.\n",
    );
    let mut figures = 0;
    for panel in panels(trials) {
        let stats: Vec<GroupStats> = panel.groups.iter().map(|(_, g)| group_stats(g)).collect();
        let names: Vec<&str> = panel.groups.iter().map(|(a, _)| *a).collect();
        let title = format!("{}: samples to goal (budget {})", panel.task, panel.budget);
        let bars: Vec<Bar> = panel
            .groups
            .iter()
            .zip(&stats)
            .map(|((algo, g), s)| Bar { algo, stats: s, points: g.iter().map(|t| (samples_at_cap(t), t.solved)).collect() })
            .collect();
        let samples = format!("samples-{}", panel.stem);
        plots::samples_figure(&args.out.join(&samples), &title, &bars)?;
        let matrix = welch_matrix(&panel.groups);
        let tests = format!("welch-{}", panel.stem);
        plots::welch_figure(&args.out.join(&tests), &format!("{}: Welch t-test p-values", panel.task), &names, &matrix)?;
        figures += 4;

        let _ = writeln!(md, "\n## {} (budget {})\n", panel.task, panel.budget);
        let _ = writeln!(md, "![{title}]({samples}.png)\n");
        md.push_str("| algo | trials | solved | solved fraction | median | mean | SEM | geometric mean | mean wall s |\n");
        md.push_str("|---|---|---|---|---|---|---|---|---|\n");
        for ((algo, _), s) in panel.groups.iter().zip(&stats) {
            md.push_str(&stats_row(algo, s));
        }
        let _ = writeln!(md, "\n![{}: Welch t-test p-values]({tests}.png)\n", panel.task);
        let _ = writeln!(md, "Welch t-test on ln samples, row against column: p (t, df).\n");
        let _ = writeln!(md, "| | {} |", names.join(" | "));
        let _ = writeln!(md, "|---|{}", "---|".repeat(names.len()));
        for (name, row) in names.iter().zip(&matrix) {
            let cells: Vec<String> = row
                .iter()
                .enumerate()
                .map(|(j, w)| match w {
                    Some(w) if names[j] != *name => format!("{} (t = {:.2}, df = {:.1})", fmt_p(w.p), w.t, w.df),
                    _ => "—".to_string(),
                })
                .collect();
            let _ = writeln!(md, "| {name} | {} |", cells.join(" | "));
        }
    }
    Ok(figures)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_are_safe_file_names() {
        assert_eq!(slug("blocks-3"), "blocks-3");
        assert_eq!(slug("a/b c"), "a_b_c");
    }
}
