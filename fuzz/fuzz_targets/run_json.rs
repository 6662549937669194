//! Any byte string as a run folder's run.json, read and re-simulated as `curio replay` does
//! (`curio_rapier::run::replay_run`): a parse error, a typed replay error with a one-line
//! message, or a replay — never a panic.
#![no_main]

use curio_rapier::run::{RunFile, replay_run};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(run) = serde_json::from_str::<RunFile>(text) else { return };
    if let Err(e) = replay_run(&run) {
        let msg = e.to_string();
        assert!(!msg.contains('\n'), "{msg}");
    }
});
