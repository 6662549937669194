//! The `curio` command line as a library, so that the binary and the embedders (the Python
//! bindings) run one implementation: plan a task, list tasks, replay or render a saved plan,
//! sweep seeds, report.
//!
//! Exit status: 0 when solved (or the command succeeded), 1 when the budget ran out, 2 on bad
//! input — with one `error:` line on stderr —, 130 when Ctrl-C or SIGTERM stopped `curio plan` or
//! `curio sweep` (which keep what they finished: `src/interrupt.rs`).

mod atomic;
mod baseline;
mod checkpoint;
#[cfg(test)]
mod fuzz_props;
mod interrupt;
mod lock;
// The input mangler the hostile-input tests of every crate share.
#[cfg(test)]
#[path = "../kernel/tests/mangle/mod.rs"]
mod mangle;
mod progress;
mod render;
mod report;
mod run;
mod scene;
mod sweep;
mod tasks;

pub mod embed;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// The Curious Sample Planner.
#[derive(Debug, Parser)]
#[command(name = "curio", version, about = "The Curious Sample Planner: curiosity-guided tree search over macro-actions")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Plan a task and write the run folder (run.json, tree.graphml, tree.json).
    Plan(Box<run::PlanArgs>),
    /// List the tasks with their state and action dimensions.
    Tasks,
    /// Scene files: `scene check FILE` validates one, `scene show NAME` prints a built-in task's.
    #[command(subcommand)]
    Scene(scene::SceneCommand),
    /// Run tasks × configurations × seeds, append one JSON line per trial, resume, summarise
    /// (`--shard I/N` runs one shard); `sweep merge` joins shard logs.
    Sweep(Box<sweep::SweepCommand>),
    /// Draw figures and a report.md (samples to goal, Welch t-tests, tables) from trial logs.
    Report(Box<report::ReportArgs>),
    /// Pictures of a solved run: strip.png (its states), solution.gif (the re-simulated
    /// solution) and, with --tree, its search tree.
    Render(Box<render::RenderArgs>),
    /// Re-simulate the plan saved in a run folder from its start state; exit 0 only if the goal holds.
    Replay {
        /// The run folder (holding run.json).
        dir: PathBuf,
    },
}

/// A failure the CLI reports as one line.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: exit 2.
    #[error("{0}")]
    Input(String),
}

impl From<curio::Error> for CliError {
    fn from(e: curio::Error) -> Self {
        CliError::Input(e.to_string())
    }
}

/// The error of a clap message on one line. Most messages are one line followed by usage and
/// hints; a few ("the following required arguments were not provided:") end their first line
/// with a colon and list what they mean on the indented lines below it, which must be kept or the
/// line names nothing.
fn first_error_line(msg: &str) -> String {
    let mut lines = msg.lines().skip_while(|l| l.trim().is_empty());
    let Some(first) = lines.next() else { return "invalid arguments".into() };
    if !first.trim_end().ends_with(':') {
        return first.to_string();
    }
    let listed: Vec<&str> = lines.take_while(|l| l.starts_with(' ') && !l.trim().is_empty()).map(str::trim).collect();
    format!("{} {}", first.trim_end(), listed.join(", "))
}

/// A clap failure as one line (its message, the valid values when it names them), or `None` when
/// it is not a failure but help or the version, which clap prints itself.
fn clap_error_line(e: &clap::Error) -> Option<String> {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand) {
        return None;
    }
    // clap's message spans several lines (usage, hints); keep the first, the error itself.
    let msg = e.to_string();
    let first = first_error_line(&msg);
    let first = first.strip_prefix("error: ").unwrap_or(&first);
    let valid = match e.get(clap::error::ContextKind::ValidValue) {
        Some(clap::error::ContextValue::Strings(v)) => format!(" (possible values: {})", v.join(", ")),
        _ => String::new(),
    };
    Some(format!("{first}{valid}"))
}

/// Runs the command line `args` (the program name first, as `std::env::args_os` gives it) and
/// returns the exit status; errors are printed as one `error:` line on stderr.
pub fn main_with_args<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let Some(line) = clap_error_line(&e) else {
                let _ = e.print();
                return ExitCode::SUCCESS;
            };
            eprintln!("error: {line}");
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Plan(mut args) => scene::resolve(&mut args).and_then(|()| run::plan(&args)),
        Command::Scene(cmd) => scene::command(&cmd),
        Command::Tasks => {
            tasks::print_tasks();
            Ok(ExitCode::SUCCESS)
        }
        Command::Replay { dir } => run::replay(&dir),
        Command::Render(args) => render::render(&args),
        Command::Sweep(args) => sweep::command(&args),
        Command::Report(args) => report::report(&args),
    };
    match result {
        Ok(code) => code,
        Err(CliError::Input(msg)) => {
            eprintln!("error: {}", msg.replace('\n', " "));
            ExitCode::from(2)
        }
    }
}
