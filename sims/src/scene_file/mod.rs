//! Tasks as data: the versioned TOML scene format (`curio-scene/1`) that describes a task — bodies,
//! joints, start sampler, placement region, macro-actions, goal, arm mount, profile differences —
//! so a user plans on their own world without writing Rust, and the built-in tasks, shipped as
//! such files in `sims/tasks/`, are read the same way.
//!
//! [`load_scene`] parses and validates a file into a [`TaskSpec`] under a profile, returning a
//! [`SceneFileError`] naming file, line, column and key for any bad input; [`to_toml`] writes a
//! task back. `docs/scene-files.md` describes the format.

mod convert;
mod emit;
mod error;
pub mod format;
pub mod mesh;
mod reach;

pub use convert::{MAX_START_OVERLAP, tower_height};
pub use emit::{NotExpressible, to_toml, to_toml_profiles};
pub use error::SceneFileError;
pub use format::{FORMAT_V1, SceneFile};
pub use reach::{PlacementReach, check_reach, placement_reach, start_reach};

use crate::manip::TaskSpec;
use crate::tasks::TaskOptions;
use error::Locator;
use std::collections::BTreeMap;
use std::path::Path;

/// The built-in tasks' files, by name, embedded in the binary.
pub const BUILTIN: &[(&str, &str)] = &[
    ("two-stack", include_str!("../../tasks/two-stack.toml")),
    ("three-stack", include_str!("../../tasks/three-stack.toml")),
    ("four-stack", include_str!("../../tasks/four-stack.toml")),
    ("five-stack", include_str!("../../tasks/five-stack.toml")),
    ("three-stack-5obj", include_str!("../../tasks/three-stack-5obj.toml")),
    ("push-away", include_str!("../../tasks/push-away.toml")),
    ("push-away-sphere", include_str!("../../tasks/push-away-sphere.toml")),
    ("push-away-sticky", include_str!("../../tasks/push-away-sticky.toml")),
    ("push-away-5obj", include_str!("../../tasks/push-away-5obj.toml")),
    ("bookshelf", include_str!("../../tasks/bookshelf.toml")),
    ("launch-block", include_str!("../../tasks/launch-block.toml")),
    ("launch-block-reference", include_str!("../../tasks/launch-block-reference.toml")),
];

/// The file of built-in task `name`.
pub fn builtin_file(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, text)| *text)
}

/// The file name errors in built-in task `name` are reported against.
pub fn builtin_origin(name: &str) -> String {
    format!("<builtin>/{name}.toml")
}

/// Parses `text` without checking what it means (names, sizes, goal): the tables as written.
/// `origin` names the file in errors.
pub fn parse_scene(text: &str, origin: &Path) -> Result<SceneFile, SceneFileError> {
    let file = origin.display().to_string();
    let loc = Locator::new(&file, text);
    toml::from_str::<SceneFile>(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        let key = key_at(text, span.start);
        let mut err = loc.at(span, key, e.message());
        if e.span().is_none() {
            err.line = 0;
        }
        err
    })
}

/// The key named on the line of `offset`, for toml errors whose message does not name it.
fn key_at(text: &str, offset: usize) -> String {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("");
    match line.split_once('=') {
        Some((k, _)) if !k.trim().is_empty() && !k.contains(['{', '[', '"']) => k.trim().to_string(),
        _ => String::new(),
    }
}

/// Loads the scene file `text` (read from `origin`, against which mesh and URDF paths resolve and
/// which errors name) as the task it describes under `options`.
pub fn load_scene(text: &str, origin: &Path, options: &TaskOptions) -> Result<TaskSpec, SceneFileError> {
    load_scene_with(text, origin, options, None)
}

/// [`load_scene`] with the text of the URDF file `[robot] urdf` names given (a run's record of it)
/// rather than read from its path.
pub fn load_scene_with(text: &str, origin: &Path, options: &TaskOptions, urdf: Option<&str>) -> Result<TaskSpec, SceneFileError> {
    load_scene_attached(text, origin, options, Attached { urdf, meshes: None })
}

/// The files a scene file names, as a run recorded them, to be used instead of reading the files
/// again (which may since have moved or changed). A file the record lacks is read from its path.
#[derive(Debug, Clone, Copy, Default)]
pub struct Attached<'a> {
    /// The text of the URDF file `[robot] urdf` names.
    pub urdf: Option<&'a str>,
    /// The vertices of mesh files (before the shape's `scale`), by the path as the scene file
    /// writes it (`mesh = "wedge.obj"`).
    pub meshes: Option<&'a BTreeMap<String, Vec<glam::Vec3>>>,
}

/// [`load_scene`] with the URDF text and mesh vertices of `attached` standing in for the files.
/// Recorded vertices must still make a hull (at least four finite, not all in one plane), or the
/// shape's line is named as for a bad file.
pub fn load_scene_attached(text: &str, origin: &Path, options: &TaskOptions, attached: Attached<'_>) -> Result<TaskSpec, SceneFileError> {
    let file = parse_scene(text, origin)?;
    let name = origin.display().to_string();
    convert::to_spec(&file, Locator::new(&name, text), origin, options, attached)
}

/// The mesh files the scene file `text` (read from `origin`) names, once each in file order: the
/// path as written and resolved against the scene file. Empty when it names none or does not
/// parse.
pub fn mesh_paths(text: &str, origin: &Path) -> Vec<(String, std::path::PathBuf)> {
    let Ok(file) = parse_scene(text, origin) else { return vec![] };
    let dir = origin.parent().unwrap_or(Path::new(""));
    let mut out: Vec<(String, std::path::PathBuf)> = vec![];
    for b in &file.bodies {
        let b = b.get_ref();
        let shapes = b.shape.iter().chain(b.parts.iter().map(|p| &p.get_ref().shape));
        for rel in shapes.filter_map(|s| s.get_ref().mesh.clone()) {
            if !out.iter().any(|(r, _)| *r == rel) {
                out.push((rel.clone(), dir.join(&rel)));
            }
        }
    }
    out
}

/// The path of the URDF file the scene file `text` (read from `origin`) names in `[robot] urdf`,
/// resolved against it; `None` when it names none or does not parse.
pub fn urdf_path(text: &str, origin: &Path) -> Option<std::path::PathBuf> {
    let file = parse_scene(text, origin).ok()?;
    let rel = file.robot?.into_inner().urdf?.into_inner();
    Some(origin.parent().unwrap_or(Path::new("")).join(rel))
}

/// Loads built-in task `name` from its embedded file.
pub fn load_builtin(name: &str, options: &TaskOptions) -> Option<Result<TaskSpec, SceneFileError>> {
    builtin_file(name).map(|text| load_scene(text, Path::new(&builtin_origin(name)), options))
}

#[cfg(test)]
mod tests;
