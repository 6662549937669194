//! `curio plan` and `curio replay` as library calls, for embedders that want the command's
//! behaviour without a process (the Python bindings): the same arguments, defaults, checks, run
//! folder and run record, because they run the same code.

use crate::run::PlanArgs;
use crate::{Cli, CliError, Command};
use clap::Parser;
use std::ffi::OsString;
use std::path::Path;

pub use curio_rapier::run::{RunFile, RunReplay};

/// Plans what `curio plan ARGS…` plans, `args` being what follows `curio plan` (the task name or
/// `--scene FILE`, then options), and returns the run record (`run.json`'s contents).
///
/// Unlike the command it writes a run folder only when `args` name one with `--out DIR` (an
/// embedder keeps the record in memory otherwise), draws no progress bar, prints nothing but the
/// command's warnings (on stderr) and installs no signal handler: a run stops early, with status `aborted`, when [`stop_flag`] is
/// raised. `--resume` is refused (resume with the command). Errors are the command's one-line
/// messages.
pub fn plan<I, T>(args: I) -> Result<RunFile, CliError>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let argv = [OsString::from("curio"), OsString::from("plan")].into_iter().chain(args.into_iter().map(Into::into));
    let cli = Cli::try_parse_from(argv).map_err(|e| CliError::Input(crate::clap_error_line(&e).unwrap_or_else(|| e.to_string())))?;
    let Command::Plan(mut args) = cli.command else { unreachable!("the argument list starts with `plan`") };
    if args.resume.is_some() {
        return Err(CliError::Input("--resume is not offered here: resume a run with `curio plan --resume DIR`".into()));
    }
    crate::scene::resolve(&mut args)?;
    plan_args(&args)
}

fn plan_args(args: &PlanArgs) -> Result<RunFile, CliError> {
    match &args.out {
        Some(out) => crate::run::execute_into(args, out, false, None, None),
        None => crate::run::execute(args, None, false),
    }
}

/// Re-simulates the plan saved in the run folder `dir` from its start state, as `curio replay DIR`
/// does, and returns the run record with what the replay found.
pub fn replay(dir: &Path) -> Result<(RunFile, RunReplay), CliError> {
    crate::run::replay_folder(dir)
}

/// The process's stop flag: raising it stops every [`plan`] in flight at its next sample
/// boundary, with status `aborted`. It stays raised until lowered: lower it before the next run.
pub fn stop_flag() -> curio::StopFlag {
    crate::interrupt::flag()
}
