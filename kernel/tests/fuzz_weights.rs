//! Hostile network weight files, as `curio plan --load-nets DIR` reads them: random bytes,
//! mangled safetensors headers (numbers swapped for NaN, 1e400, -1 or huge integers, keys
//! dropped or repeated: wrong shapes, wrong dtypes, data offsets past the end), length prefixes
//! that declare huge headers, and flipped or cut bytes of valid files for every module with
//! networks. A load is `Ok` or a typed weights/I-O error with a one-line message that leaves the
//! module as it was, and no input makes the loader allocate more than the file it read.

#[path = "mangle/mod.rs"]
mod mangle;

use curio::nn::{Nets, curiosity_by_name, policy_by_name};
use curio::{Error, Profile, SimSpec};
use proptest::prelude::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::BTreeMap;
use std::path::Path;

thread_local! {
    /// The largest single allocation of this thread since [`largest_allocation_during`] started
    /// (`None` while not measuring). Const-initialised, so the allocator never recurses into it.
    static LARGEST: Cell<Option<usize>> = const { Cell::new(None) };
}

/// The system allocator, recording the largest request of a measuring thread: a header that
/// declares a terabyte tensor must not turn into a terabyte request.
struct LargestAllocation;

// SAFETY: forwards every call to the system allocator unchanged; the bookkeeping touches only a
// const-initialised thread-local cell.
unsafe impl GlobalAlloc for LargestAllocation {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = LARGEST.try_with(|c| c.set(c.get().map(|n| n.max(layout.size()))));
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = LARGEST.try_with(|c| c.set(c.get().map(|n| n.max(new_size))));
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: LargestAllocation = LargestAllocation;

fn largest_allocation_during<R>(f: impl FnOnce() -> R) -> (R, usize) {
    LARGEST.with(|c| c.set(Some(0)));
    let r = f();
    let n = LARGEST.with(|c| c.replace(None)).unwrap_or(0);
    (r, n)
}

fn spec() -> SimSpec {
    SimSpec::new(8, 5).with_predict_mask(vec![0, 1, 2, 5])
}

/// A fresh module by name (`c:` curiosity, `p:` policy) for [`spec`].
fn module(name: &str, seed: u64) -> Box<dyn Nets> {
    let s = spec();
    match name.split_once(':') {
        Some(("c", n)) => Box::new(curiosity_by_name(n, &s, Profile::Paper, seed).unwrap()),
        Some(("p", n)) => Box::new(policy_by_name(n, &s, Profile::Paper, seed).unwrap()),
        _ => unreachable!("module names are c:NAME or p:NAME"),
    }
}

/// Every module with networks.
const MODULES: [&str; 5] = ["c:rnd", "c:rnd-mlp", "c:fd", "p:ppo", "p:a2c"];

fn saved(m: &dyn Nets, path: &Path) -> Vec<u8> {
    m.save(path).unwrap();
    std::fs::read(path).unwrap()
}

/// A saved file's tensors (name → dtype, shape, bytes) and metadata, in name order: what two
/// saves of the same networks agree on (the header's key order follows a hash map's).
type Contents = (BTreeMap<String, (String, Vec<usize>, Vec<u8>)>, BTreeMap<String, String>);

fn contents(bytes: &[u8]) -> Contents {
    let st = safetensors::SafeTensors::deserialize(bytes).unwrap();
    let tensors = st.tensors().into_iter().map(|(n, t)| (n, (format!("{:?}", t.dtype()), t.shape().to_vec(), t.data().to_vec()))).collect();
    let (_, md) = safetensors::SafeTensors::read_metadata(bytes).unwrap();
    (tensors, md.metadata().clone().unwrap_or_default().into_iter().collect())
}

/// The valid file of each module (saved from seed 1).
fn valid_files() -> &'static [Vec<u8>] {
    static FILES: std::sync::OnceLock<Vec<Vec<u8>>> = std::sync::OnceLock::new();
    FILES.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        MODULES.iter().map(|name| saved(&*module(name, 1), &dir.path().join("w.safetensors"))).collect()
    })
}

/// Loads `bytes` into a fresh `name` module: an error must be a one-line weights or I/O error
/// that leaves the module's networks byte for byte as they were, and the load may allocate at
/// most a few times the file's size (plus the module's own buffers).
fn check_load(name: &str, bytes: &[u8]) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("in.safetensors");
    std::fs::write(&file, bytes).unwrap();
    let mut m = module(name, 2);
    let before = saved(&*m, &dir.path().join("before.safetensors"));
    let (r, largest) = largest_allocation_during(|| m.load(&file));
    // The biggest legitimate buffer is the file itself or one of the module's tensors, which a
    // valid file of the same module bounds.
    let bound = 4 * (bytes.len() + before.len()) + (1 << 16);
    if largest > bound {
        return Err(format!("{name}: a load of {} bytes allocated {largest} bytes at once", bytes.len()));
    }
    match r {
        Ok(()) => Ok(()),
        Err(Error::Weights(msg) | Error::Io(msg)) => {
            if !mangle::one_line(&msg) {
                return Err(format!("{name}: message is not one line: {msg:?}"));
            }
            let after = saved(&*m, &dir.path().join("after.safetensors"));
            if contents(&after) != contents(&before) {
                return Err(format!("{name}: a failed load ({msg}) changed the module"));
            }
            Ok(())
        }
        Err(other) => Err(format!("{name}: not a weights error: {other:?}")),
    }
}

/// `file` with its JSON header edited and the length prefix rewritten to match, so the edit
/// reaches the header's parser and checks rather than failing the length check.
fn with_header_edits(file: &[u8], edits: &[mangle::Edit]) -> Vec<u8> {
    let n = u64::from_le_bytes(file[..8].try_into().unwrap()) as usize;
    let header = mangle::apply(&file[8..8 + n], edits);
    let mut out = (header.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(&header);
    out.extend_from_slice(&file[8 + n..]);
    out
}

#[test]
fn valid_files_load_into_a_module_of_the_same_kind() {
    for (name, file) in MODULES.iter().zip(valid_files()) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.safetensors");
        std::fs::write(&path, file).unwrap();
        module(name, 2).load(&path).unwrap();
    }
}

#[test]
fn every_module_refuses_every_other_modules_file() {
    for (i, file) in valid_files().iter().enumerate() {
        for (j, name) in MODULES.iter().enumerate() {
            check_load(name, file).unwrap();
            if i != j {
                let dir = tempfile::tempdir().unwrap();
                let path = dir.path().join("w.safetensors");
                std::fs::write(&path, file).unwrap();
                assert!(module(name, 2).load(&path).is_err(), "{name} loaded {}'s file", MODULES[i]);
            }
        }
    }
}

#[test]
fn huge_declared_header_lengths_are_refused_without_allocating_them() {
    let file = &valid_files()[0];
    let n = u64::from_le_bytes(file[..8].try_into().unwrap());
    for declared in [u64::MAX, u64::MAX / 2, 1 << 40, 1 << 32, 100_000_001, n + 1, n.saturating_sub(1), 0] {
        let mut bad = file.clone();
        bad[..8].copy_from_slice(&declared.to_le_bytes());
        check_load("c:rnd", &bad).unwrap();
    }
}

#[test]
fn huge_declared_shapes_and_offsets_are_refused() {
    let file = &valid_files()[3];
    let n = u64::from_le_bytes(file[..8].try_into().unwrap()) as usize;
    let header = std::str::from_utf8(&file[8..8 + n]).unwrap();
    // Every number of the header (shapes, data offsets, metadata) swapped for each hostile value.
    for text in mangle::each_number_swapped(header) {
        let mut out = (text.len() as u64).to_le_bytes().to_vec();
        out.extend_from_slice(text.as_bytes());
        out.extend_from_slice(&file[8 + n..]);
        check_load("p:ppo", &out).unwrap();
    }
}

#[test]
fn empty_and_missing_files_are_one_line_errors() {
    check_load("c:rnd", &[]).unwrap();
    check_load("p:ppo", &[0; 7]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    match module("c:fd", 1).load(&dir.path().join("absent.safetensors")) {
        Err(Error::Io(msg)) => assert!(mangle::one_line(&msg), "{msg}"),
        other => panic!("expected an I/O error, got {other:?}"),
    }
}

#[test]
fn regression_an_endless_or_huge_weights_file_is_refused_without_reading_it_all() {
    // `--load-nets` read the whole file: /dev/zero read until memory ran out. Now a file is read
    // to one byte past `MAX_WEIGHTS_FILE`. A sparse file stands in for a huge one (no disk used).
    let dir = tempfile::tempdir().unwrap();
    let huge = dir.path().join("huge.safetensors");
    std::fs::File::create(&huge).unwrap().set_len(64 << 30).unwrap();
    let endless = Path::new("/dev/zero");
    for path in [huge.as_path(), endless].into_iter().filter(|p| p.exists()) {
        // Both loaders (curiosity, policy) read through the one function.
        for name in ["c:rnd", "p:ppo"] {
            let mut m = module(name, 1);
            let (result, largest) = largest_allocation_during(|| m.load(path));
            match result {
                Err(Error::Weights(msg)) => assert!(mangle::one_line(&msg) && msg.contains("MiB"), "{name} {}: {msg}", path.display()),
                other => panic!("{name} {}: expected a weights error, got {other:?}", path.display()),
            }
            assert!(largest as u64 <= 2 * curio::nn::io::MAX_WEIGHTS_FILE + 4096, "{name}: allocated {largest} bytes");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_are_refused_cleanly(module_ix in 0..MODULES.len(), bytes in prop::collection::vec(any::<u8>(), 0..256)) {
        check_load(MODULES[module_ix], &bytes).map_err(TestCaseError::fail)?;
    }

    #[test]
    fn mangled_headers_are_refused_cleanly(module_ix in 0..MODULES.len(), edits in mangle::edits()) {
        let file = with_header_edits(&valid_files()[module_ix], &edits);
        check_load(MODULES[module_ix], &file).map_err(TestCaseError::fail)?;
    }

    #[test]
    fn mangled_files_are_refused_cleanly(module_ix in 0..MODULES.len(), edits in mangle::edits()) {
        let file = mangle::apply(&valid_files()[module_ix], &edits);
        check_load(MODULES[module_ix], &file).map_err(TestCaseError::fail)?;
    }
}
