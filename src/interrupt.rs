//! Ctrl-C and SIGTERM: the first one raises the process's [`StopFlag`], which every search of
//! this process checks at its sample boundaries, so `curio plan` writes its run folder with status
//! `aborted` and `curio sweep` keeps every finished trial; both then exit with
//! [`INTERRUPTED`]. A second signal, for a user who does not want to wait for the sample in
//! flight (an arm sample can take seconds), ends the process at once with the same status.

use crate::CliError;
use curio::StopFlag;
use std::sync::OnceLock;

/// Exit status of a run stopped by a signal: 128 + SIGINT, what a shell reports for Ctrl-C.
pub const INTERRUPTED: u8 = 130;

static STOP: OnceLock<StopFlag> = OnceLock::new();
static INSTALLED: OnceLock<()> = OnceLock::new();

/// Installs the handlers (once per process) and returns the flag they raise.
pub fn install() -> Result<StopFlag, CliError> {
    let flag = flag();
    if INSTALLED.get().is_some() {
        return Ok(flag);
    }
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let fail = |e: std::io::Error| CliError::Input(format!("cannot install the signal handler: {e}"));
        // Registered first, so it sees the flag as the previous signal left it: lowered on the
        // first signal (no exit), raised on the second (exit now).
        signal_hook::flag::register_conditional_shutdown(signal, i32::from(INTERRUPTED), flag.0.clone()).map_err(fail)?;
        signal_hook::flag::register(signal, flag.0.clone()).map_err(fail)?;
    }
    let _ = INSTALLED.set(());
    Ok(flag)
}

/// The process's stop flag, which the handlers raise once installed. An embedder that installs
/// none (the Python bindings, which leave SIGINT to Python) raises it itself
/// ([`crate::embed::stop_flag`]).
pub fn flag() -> StopFlag {
    STOP.get_or_init(StopFlag::new).clone()
}

/// Whether a signal (or an embedder) asked this process to stop.
pub fn raised() -> bool {
    STOP.get().is_some_and(|f| f.0.load(std::sync::atomic::Ordering::Relaxed))
}
