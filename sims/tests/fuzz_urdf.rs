//! Hostile URDF files, as `curio plan --robot FILE` reads them: random bytes, random XML-ish
//! text and mangled versions of the built-in iiwa 14 (numbers swapped for NaN, 1e400, -1 or
//! huge integers, lines dropped or repeated, bytes flipped, the file cut short). Loading is an
//! `Ok` arm or a typed error with a one-line message, never a panic; an arm that loads also
//! builds its feasibility planner and the task's expander, as `--robot` does.

#[path = "../../kernel/tests/mangle/mod.rs"]
mod mangle;

use curio::Profile;
use curio_sims::TaskOptions;
use curio_sims::arm::{Arm, ArmExpander, ArmPlanner, Chain, FeasibilityConfig};
use proptest::prelude::*;

/// The link radius `curio plan --robot` gives every link (curio_rapier::run's URDF_LINK_RADIUS).
const LINK_RADIUS: f32 = 0.05;

fn iiwa_urdf() -> String {
    Chain::iiwa14(1.0).unwrap().to_urdf("iiwa14")
}

/// Loads `bytes` as `--robot` does; an error's message must be one line. Returns whether the
/// arm loaded.
fn load(bytes: &[u8]) -> bool {
    // `--robot` reads the file as UTF-8 text; other bytes are an I/O error before the parser.
    let Ok(xml) = std::str::from_utf8(bytes) else { return false };
    match Arm::from_serial_urdf(xml, LINK_RADIUS) {
        Ok(arm) => {
            let planner = match ArmPlanner::new(arm, FeasibilityConfig::default()) {
                Ok(p) => p,
                Err(e) => {
                    assert!(mangle::one_line(&e.to_string()), "{e}");
                    return false;
                }
            };
            let spec = curio_sims::task_spec("three-stack", &TaskOptions::profile(Profile::Paper)).unwrap();
            if let Err(e) = ArmExpander::new(planner, &spec) {
                assert!(mangle::one_line(&e.to_string()), "{e}");
            }
            true
        }
        Err(e) => {
            assert!(mangle::one_line(&e.to_string()), "{e}");
            false
        }
    }
}

#[test]
fn the_built_in_iiwa_urdf_loads() {
    assert!(load(iiwa_urdf().as_bytes()));
}

#[test]
fn every_number_of_the_iiwa_urdf_swapped_for_a_hostile_value_loads_or_is_a_one_line_error() {
    let text = iiwa_urdf();
    let mut refused = 0;
    let mut tried = 0;
    for mangled in mangle::each_number_swapped(&text) {
        tried += 1;
        if !load(mangled.as_bytes()) {
            refused += 1;
        }
    }
    // A NaN joint limit or origin cannot load: the check refuses something.
    assert!(tried > 100 && refused > 0, "{tried} tried, {refused} refused");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mangled_iiwa_urdf_never_panics(edits in mangle::edits()) {
        load(&mangle::apply(iiwa_urdf().as_bytes(), &edits));
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        load(&bytes);
    }

    #[test]
    fn random_urdf_like_text_never_panics(text in "<robot>(<link name=\"[ab]\"/>|<joint name=\"j\" type=\"(revolute|fixed|prismatic|continuous|x)\">(<parent link=\"[ab]\"/>|<child link=\"[ab]\"/>|<origin xyz=\"[-0-9e. ]{0,12}\" rpy=\"[-0-9e. ]{0,12}\"/>|<axis xyz=\"[-0-9e.na ]{0,12}\"/>|<limit lower=\"[-0-9e.]{0,6}\" upper=\"[-0-9e.]{0,6}\"/>){0,6}</joint>){0,6}</robot>") {
        load(text.as_bytes());
    }
}
