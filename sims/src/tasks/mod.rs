//! The paper's task suite as engine-independent [`TaskSpec`]s, and the catalogue the CLI lists:
//! Block-Stack (2–5), Push-Away (cube, sphere, sticky), Bookshelf, Launch-Block, and the
//! 5-object transfer variants. Each is a scene file in `sims/tasks/` embedded in the crate
//! ([`crate::scene_file::BUILTIN`]), read by [`task_spec`].
//!
//! The Rust builders the files were written from (`stack`, `push`, `bookshelf`, `launch`) are the
//! test oracle: compiled for this crate's tests and with the `coded-tasks` feature, where a test
//! checks that every file loads to exactly the task its builder makes, under both profiles.

#[cfg(any(test, feature = "coded-tasks"))]
pub mod bookshelf;
#[cfg(any(test, feature = "coded-tasks"))]
pub mod launch;
#[cfg(any(test, feature = "coded-tasks"))]
pub mod push;
#[cfg(any(test, feature = "coded-tasks"))]
pub mod stack;

use crate::manip::{Carry, Codec, Orientation, Profile, Settle, TaskSpec};
use crate::physics::PhysicsError;
use crate::scene::{BodyDesc, Shape};
use crate::scene_file::{BUILTIN, SceneFileError};
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// How to build a task.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TaskOptions {
    /// Paper (default) or released-code behaviour.
    pub profile: Profile,
    /// Overrides the profile's settle rule (the paper profile settles with
    /// [`Settle::FAST`], the reference profile with [`Settle::REFERENCE`]).
    #[serde(skip)]
    pub settle: Option<Settle>,
}

impl TaskOptions {
    /// Options for a profile with its own settle rule.
    pub fn profile(profile: Profile) -> Self {
        Self { profile, settle: None }
    }
}

/// Why a task cannot be built or started.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskError {
    /// No task has this name.
    #[error("unknown task `{name}`; valid tasks: {valid}")]
    Unknown {
        /// The name asked for.
        name: String,
        /// Comma-separated valid names.
        valid: String,
    },
    /// The engine could not build the world.
    #[error("physics: {0}")]
    Physics(PhysicsError),
    /// Rejection sampling found no collision-free start state.
    #[error("no collision-free start state after {attempts} attempts")]
    NoStartState {
        /// Attempts made.
        attempts: usize,
    },
    /// The start state blew up while settling.
    #[error("the start state blew up while settling")]
    StartBlowUp,
    /// A list has the wrong length.
    #[error("expected {expected} values, got {got}")]
    Dimension {
        /// Required.
        expected: usize,
        /// Given.
        got: usize,
    },
    /// A pose is non-finite or outside the world.
    #[error("non-finite pose or pose outside the world")]
    NonFinite,
    /// A task with links has more movable objects than the state's link bits can hold.
    #[error("{objects} linkable objects; at most {max} fit the link bits")]
    TooManyLinkedObjects {
        /// Movable objects in the task.
        objects: usize,
        /// The most a linking task may have.
        max: usize,
    },
    /// More knots than the state's untied bits can hold.
    #[error("{knots} knots; at most {max}")]
    TooManyKnots {
        /// Knots in the task.
        knots: usize,
        /// The most a task may have.
        max: usize,
    },
    /// A task names a body or joint its scene does not have.
    #[error("{role} refers to {kind} {index}, but the scene has {count}")]
    UnknownHandle {
        /// Where the handle appears (`objects`, `observed`, `knots`, `hinge`, `goal`, …).
        role: &'static str,
        /// `body` or `joint`.
        kind: &'static str,
        /// The handle.
        index: usize,
        /// How many the scene has.
        count: usize,
    },
    /// A task has no movable object, so no macro-action can change it.
    #[error("the task has no movable objects")]
    NoObjects,
    /// The goal cannot be measured ([`crate::manip::Goal::check`]).
    #[error("goal: {0}")]
    Goal(crate::manip::GoalError),
    /// A per-object start ([`crate::manip::ObjectStart`]) is out of its domain.
    #[error("start: {0}")]
    Start(String),
    /// A built-in task's scene file does not load (a broken build; the tests load every one).
    #[error("{0}")]
    Scene(SceneFileError),
}

/// A catalogue entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskInfo {
    /// Name used on the command line.
    pub name: &'static str,
    /// One line for `curio tasks`.
    pub summary: &'static str,
    /// Number of movable objects.
    pub objects: usize,
}

impl TaskInfo {
    /// `(state dim, action dim)` under `profile`.
    pub fn dims(&self, profile: Profile) -> (usize, usize) {
        let spec = task_spec(self.name, &TaskOptions::profile(profile)).expect("catalogue names are valid");
        (spec.obs_dim(), spec.action_dim())
    }
}

/// Every task in the catalogue: the built-in scene files, in [`BUILTIN`] order, each with the
/// summary and object count its file gives.
pub fn tasks() -> &'static [TaskInfo] {
    static CATALOGUE: OnceLock<Vec<TaskInfo>> = OnceLock::new();
    CATALOGUE.get_or_init(|| {
        BUILTIN
            .iter()
            .map(|&(name, text)| {
                let origin = crate::scene_file::builtin_origin(name);
                let (summary, objects): (&'static str, usize) = match crate::scene_file::parse_scene(text, origin.as_ref()) {
                    // Once per built-in task per process: the catalogue lives as long as the program.
                    Ok(f) => (String::leak(f.summary), f.objects.get_ref().len()),
                    Err(_) => ("(its built-in scene file does not parse)", 0),
                };
                TaskInfo { name, summary, objects }
            })
            .collect()
    })
}

/// The task named `name` under `options`, from its built-in scene file.
pub fn task_spec(name: &str, options: &TaskOptions) -> Result<TaskSpec, TaskError> {
    match crate::scene_file::load_builtin(name, options) {
        Some(r) => r.map_err(TaskError::Scene),
        None => Err(TaskError::Unknown { name: name.to_string(), valid: BUILTIN.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ") }),
    }
}

/// The task named `name` built by its Rust builder: the oracle the scene files are tested against.
#[cfg(any(test, feature = "coded-tasks"))]
pub fn coded_task_spec(name: &str, options: &TaskOptions) -> Option<TaskSpec> {
    use push::Target;
    Some(match name {
        "two-stack" => stack::stack("two-stack", 2, 2, options),
        "three-stack" => stack::stack("three-stack", 3, 3, options),
        "four-stack" => stack::stack("four-stack", 4, 4, options),
        "five-stack" => stack::stack("five-stack", 5, 5, options),
        "three-stack-5obj" => stack::stack("three-stack-5obj", 3, 5, options),
        "push-away" => push::push_away("push-away", Target::Cube, 4, options),
        "push-away-sphere" => push::push_away("push-away-sphere", Target::Sphere, 4, options),
        "push-away-sticky" => push::push_away("push-away-sticky", Target::Sticky, 4, options),
        "push-away-5obj" => push::push_away("push-away-5obj", Target::Cube, 5, options),
        "bookshelf" => bookshelf::bookshelf("bookshelf", options),
        "launch-block" => launch::launch_block("launch-block", options),
        "launch-block-reference" => launch::launch_block_reference("launch-block-reference", options),
        _ => return None,
    })
}

/// A dynamic cube with Bullet's default surface.
#[cfg(any(test, feature = "coded-tasks"))]
pub(crate) fn cube(name: &str, side: f32, mass: f32, pose: crate::scene::Pose) -> BodyDesc {
    BodyDesc::dynamic(name, Shape::cuboid(side, side, side), mass, pose)
}

/// The paper profile's orientation encoding: none where every body in the state is a centred
/// cube or ball, the continuous matrix encoding otherwise. The curiosity target is positions; as
/// inputs, orientations tell apart states that differ physically (a tilted plank, a rod's
/// heading) but also the 24 resting orientations of a cube, which are one physical state, so with
/// them a tipped cube looks novel. Euler angles are worse still: they jump at gimbal lock and ±π.
/// Medians over dev seeds (docs/search-efficiency.md): three-stack (cubes only) Euler 5,232,
/// matrix 4,272, omitted 1,440; push-away (a plank among cubes) Euler 7,930, omitted 3,958,
/// matrix 2,879.
pub fn paper_orientation(spec: &TaskSpec) -> Orientation {
    let free = |b: &BodyDesc| match b.parts.as_slice() {
        [p] if p.local.translation.length() < 1e-6 => match p.shape {
            Shape::Ball { .. } => true,
            Shape::Cuboid { half_extents: h } => h.max_element() - h.min_element() <= 1e-6 * h.max_element(),
            _ => false,
        },
        _ => false,
    };
    if spec.objects.iter().chain(&spec.observed).all(|&b| free(&spec.scene.bodies[b.index()])) {
        Orientation::Omitted
    } else {
        Orientation::Matrix
    }
}

/// The profile's settle rule, start settling, carrying, codec and orientation encoding.
pub(crate) fn apply_profile(mut spec: TaskSpec, options: &TaskOptions) -> TaskSpec {
    match options.profile {
        Profile::Paper => {
            spec.settle = Settle::FAST;
            spec.settle_start = true;
            spec.carry = Carry::Component;
            spec.codec = Codec::Paper;
            spec.orientation = paper_orientation(&spec);
        }
        Profile::Reference => {
            spec.settle = Settle::REFERENCE;
            spec.settle_start = false;
            spec.carry = Carry::OneHop;
            spec.codec = Codec::Released;
            spec.orientation = Orientation::Euler;
        }
    }
    if let Some(s) = options.settle {
        spec.settle = s;
    }
    spec
}
