//! The committed C header `include/curio.h` matches the crate, so it cannot silently drift from
//! the functions it declares.
//!
//! Two checks. Always: every exported function, every `#[repr(C)]` type with its fields or
//! variants, and every exported constant of the source appears in the header, and the header
//! declares no function the source lacks (a reader of the source, not cbindgen: cbindgen as a
//! dev-dependency would unify new features into the workspace's shared dependencies and rebuild
//! rapier). Where the `cbindgen` binary is installed (`cargo install cbindgen`), also: the header
//! is byte for byte what `cbindgen --config cbindgen.toml` generates; `scripts/ffi-header.sh`
//! regenerates it.

use std::path::{Path, PathBuf};
use std::process::Command;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn header() -> String {
    std::fs::read_to_string(dir().join("include/curio.h")).expect("include/curio.h is committed")
}

fn sources() -> String {
    ["src/lib.rs", "src/world.rs"].iter().map(|f| std::fs::read_to_string(dir().join(f)).unwrap()).collect::<Vec<_>>().join("\n")
}

/// The identifier after `prefix` on each line that has it.
fn names_after<'a>(text: &'a str, prefix: &str) -> Vec<&'a str> {
    text.lines()
        .filter_map(|l| l.trim_start().strip_prefix(prefix))
        .map(|rest| rest.split(|c: char| !(c.is_alphanumeric() || c == '_')).next().unwrap_or_default())
        .filter(|n| !n.is_empty())
        .collect()
}

#[test]
fn every_exported_item_of_the_source_is_in_the_header_and_no_other_function() {
    let (src, h) = (sources(), header());
    let functions = names_after(&src, "pub unsafe extern \"C\" fn ");
    assert!(functions.len() >= 10, "found {functions:?}");
    for f in &functions {
        assert!(h.contains(&format!(" {f}(")), "function {f} is missing from the header: regenerate it");
    }
    // Each declaration in the header ends `NAME(` on a line of its own prototype.
    let declared: Vec<&str> = h
        .lines()
        .filter(|l| l.starts_with("enum curio_status ") && l.contains('('))
        .map(|l| l["enum curio_status ".len()..].split('(').next().unwrap())
        .collect();
    for f in &declared {
        assert!(functions.contains(f), "the header declares {f}, which the source no longer exports");
    }
    assert_eq!(declared.len(), functions.len(), "header {declared:?} vs source {functions:?}");
    for c in names_after(&src, "pub const ") {
        assert!(h.contains(&format!("#define {c} ")), "constant {c} is missing from the header");
    }
    // Struct fields and enum variants, with the enums' values.
    for item in src.split("#[repr(C").skip(1) {
        let body = item.split_once('{').map(|(_, b)| b.split_once("\n}").map_or(b, |(b, _)| b)).unwrap_or_default();
        for line in body.lines().map(str::trim).filter(|l| !l.starts_with("//") && !l.is_empty()) {
            if let Some(field) = line.strip_prefix("pub ").and_then(|l| l.split(':').next()) {
                assert!(h.contains(&format!("{field};")) || h.contains(&format!("(*{field})")), "field {field} is missing from the header");
            } else if let Some((variant, value)) = line.trim_end_matches(',').split_once(" = ") {
                assert!(h.contains(&format!("{variant} = {value},")), "variant {variant} = {value} is missing from the header");
            }
        }
    }
    assert!(h.contains("typedef struct curio_planner curio_planner;"), "the planner is opaque");
}

#[test]
fn the_header_is_what_cbindgen_generates_where_cbindgen_is_installed() {
    let Ok(out) = Command::new("cbindgen").arg("--version").output() else {
        eprintln!("cbindgen is not installed: only the structural check ran");
        return;
    };
    assert!(out.status.success());
    let generated = Command::new("cbindgen")
        .current_dir(dir())
        .args(["--config", "cbindgen.toml", "--lang", "c", "src/lib.rs"])
        .output()
        .expect("run cbindgen");
    assert!(generated.status.success(), "{}", String::from_utf8_lossy(&generated.stderr));
    let generated = String::from_utf8(generated.stdout).unwrap();
    assert!(
        generated == header(),
        "{} is stale: run scripts/ffi-header.sh and commit it",
        Path::new("adapters/ffi/include/curio.h").display()
    );
}
