//! Any byte string as a `--load-nets` weights file, loaded into each module with networks (RND,
//! FD, PPO): `Ok`, or a one-line weights/I-O error that leaves the module unchanged — never a
//! panic, never an allocation sized by a declared length rather than by the file.
#![no_main]

use curio::nn::{Nets, curiosity_by_name, policy_by_name};
use curio::{Error, Profile, SimSpec};
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

/// One temporary folder per fuzzing process: the loaders read files.
fn dir() -> &'static std::path::Path {
    static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("curio-fuzz-weights-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("create the fuzzing folder");
        d
    })
}

fuzz_target!(|data: &[u8]| {
    let spec = SimSpec::new(8, 5).with_predict_mask(vec![0, 1, 2, 5]);
    let path = dir().join("in.safetensors");
    std::fs::write(&path, data).expect("write the input");
    let modules: [Box<dyn Nets>; 3] = [
        Box::new(curiosity_by_name("rnd", &spec, Profile::Paper, 1).unwrap()),
        Box::new(curiosity_by_name("fd", &spec, Profile::Paper, 1).unwrap()),
        Box::new(policy_by_name("ppo", &spec, Profile::Paper, 1).unwrap()),
    ];
    for mut m in modules {
        let before = dir().join("before.safetensors");
        m.save(&before).unwrap();
        if let Err(Error::Weights(msg) | Error::Io(msg)) = m.load(&path) {
            assert!(!msg.contains('\n'), "{msg}");
            let after = dir().join("after.safetensors");
            m.save(&after).unwrap();
            assert_eq!(std::fs::read(&before).unwrap(), std::fs::read(&after).unwrap(), "a failed load changed the module");
        }
    }
});
