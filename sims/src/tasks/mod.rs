//! The paper's task suite as engine-independent [`TaskSpec`]s, and the catalogue the CLI lists:
//! Block-Stack (2–5), Push-Away (cube, sphere, sticky), Bookshelf, Launch-Block, and the
//! 5-object transfer variants.

pub mod bookshelf;
pub mod launch;
pub mod push;
pub mod stack;

use crate::manip::{Carry, Codec, Orientation, Profile, Settle, TaskSpec};
use crate::physics::PhysicsError;
use crate::scene::{BodyDesc, Pose, Shape};
use serde::{Deserialize, Serialize};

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

const TASKS: &[TaskInfo] = &[
    TaskInfo { name: "two-stack", summary: "stack 2 cubes (0.1 m) so one rests above 0.1 m", objects: 2 },
    TaskInfo { name: "three-stack", summary: "stack 3 cubes into a tower above 0.2 m", objects: 3 },
    TaskInfo { name: "four-stack", summary: "stack 4 cubes into a tower above 0.3 m", objects: 4 },
    TaskInfo { name: "five-stack", summary: "stack 5 cubes into a tower above 0.4 m", objects: 5 },
    TaskInfo { name: "three-stack-5obj", summary: "3-Stack with 5 cubes in the world (transfer variant)", objects: 5 },
    TaskInfo { name: "push-away", summary: "push a 0.05 m cube beyond 0.95 m using cubes and a plank", objects: 4 },
    TaskInfo { name: "push-away-sphere", summary: "Push-Away with a low-friction sphere as the target", objects: 4 },
    TaskInfo { name: "push-away-sticky", summary: "Push-Away with a high-friction cube as the target", objects: 4 },
    TaskInfo { name: "push-away-5obj", summary: "Push-Away with a third large cube (transfer variant)", objects: 5 },
    TaskInfo { name: "bookshelf", summary: "knock a book off a far shelf with two linkable rods", objects: 2 },
    TaskInfo {
        name: "launch-block",
        summary: "fill a hanging bucket with 5 cubes and untie it to launch a block off a seesaw",
        objects: 5,
    },
    TaskInfo { name: "launch-block-reference", summary: "the released world: put all 5 cubes into a fixed cup", objects: 5 },
];

/// Every task in the catalogue.
pub fn tasks() -> &'static [TaskInfo] {
    TASKS
}

/// The task named `name` under `options`.
pub fn task_spec(name: &str, options: &TaskOptions) -> Result<TaskSpec, TaskError> {
    use push::Target;
    Ok(match name {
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
        _ => {
            return Err(TaskError::Unknown { name: name.to_string(), valid: TASKS.iter().map(|t| t.name).collect::<Vec<_>>().join(", ") });
        }
    })
}

/// A dynamic cube with Bullet's default surface.
pub(crate) fn cube(name: &str, side: f32, mass: f32, pose: Pose) -> BodyDesc {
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
