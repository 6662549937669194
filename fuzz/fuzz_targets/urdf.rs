//! Any byte string as a `--robot` URDF file: an arm whose feasibility planner builds, or a typed
//! error with a one-line message — never a panic.
#![no_main]

use curio_sims::arm::{Arm, ArmPlanner, FeasibilityConfig};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(xml) = std::str::from_utf8(data) else { return };
    // The link radius `curio plan --robot` gives every link.
    match Arm::from_serial_urdf(xml, 0.05) {
        Ok(arm) => {
            if let Err(e) = ArmPlanner::new(arm, FeasibilityConfig::default()) {
                assert!(!e.to_string().contains('\n'));
            }
        }
        Err(e) => assert!(!e.to_string().contains('\n'), "{e}"),
    }
});
