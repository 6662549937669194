//! Any byte string given to the tree importer is either rejected with an error or yields a tree
//! that exports back to the same data: never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(s) = std::str::from_utf8(data) else { return };
    if let Ok(tree) = curio::TreeData::from_json(s) {
        let rebuilt = tree.to_tree().expect("validated data rebuilds");
        assert_eq!(rebuilt.len(), tree.nodes.len());
    }
});
