//! The scene file as serde sees it: plain tables with every value spanned where a later check
//! (a negative mass, a name that names nothing) must point back into the file. Shapes, joints and
//! goals are flat tables with a `type` key or one shape key, not tagged enums, so toml reports
//! type errors with their own line and column.

use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

/// The `format` a version-1 file declares.
pub const FORMAT_V1: &str = "curio-scene/1";

/// A whole scene file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Must be [`FORMAT_V1`].
    pub format: Spanned<String>,
    /// Task name (what run folders and `curio tasks` call it).
    pub name: Spanned<String>,
    /// One line for `curio tasks`.
    #[serde(default)]
    pub summary: String,
    /// Gravity, m/s².
    #[serde(default = "gravity")]
    pub gravity: Spanned<[f64; 3]>,
    /// `multiply` (Bullet's rule, the default) or `average`.
    #[serde(default)]
    pub friction_combine: Option<Spanned<String>>,
    /// Bodies PickPlace may move, by name, in state order.
    pub objects: Spanned<Vec<Spanned<String>>>,
    /// Static bodies that are part of the state after the objects, by name.
    #[serde(default)]
    pub observed: Vec<Spanned<String>>,
    /// Bodies put back to their scene pose before every expansion, by name.
    #[serde(default)]
    pub reset_each_expand: Vec<Spanned<String>>,
    /// The goal.
    pub goal: Spanned<GoalFile>,
    /// The start-state sampler.
    pub start: Spanned<StartFile>,
    /// Where PickPlace may put an object.
    #[serde(default)]
    pub placement: Option<Spanned<PlacementFile>>,
    /// Which macro-actions exist beyond PickPlace.
    #[serde(default)]
    pub actions: Option<Spanned<ActionsFile>>,
    /// The built-in arm's mount.
    #[serde(default)]
    pub robot: Option<Spanned<RobotFile>>,
    /// A hinge angle appended to the state.
    #[serde(default)]
    pub hinge_observation: Option<Spanned<HingeObsFile>>,
    /// Per-profile differences.
    #[serde(default)]
    pub profiles: Option<Spanned<ProfilesFile>>,
    /// The bodies, in order.
    pub bodies: Vec<Spanned<BodyFile>>,
    /// The joints present at the start, in order.
    #[serde(default)]
    pub joints: Vec<Spanned<JointFile>>,
}

fn gravity() -> Spanned<[f64; 3]> {
    Spanned::new(0..0, [0.0, 0.0, -10.0])
}

/// `[start]`: by default each object's x, y uniform on the placement annulus, no rotation, at its
/// own height; `[start.objects.NAME]` gives one object its own region, yaw range or fixed pose.
/// Rejection-sampled until no two objects touch.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartFile {
    /// Height of each object's origin, one per entry of `objects`.
    pub z: Spanned<Vec<f64>>,
    /// Settle the start state before planning (default: the profile's choice — paper yes,
    /// reference no).
    #[serde(default)]
    pub settle: Option<bool>,
    /// Per-object starts, by object name.
    #[serde(default)]
    pub objects: BTreeMap<String, Spanned<ObjectStartFile>>,
}

/// `[start.objects.NAME]`: a region and yaw range, or a fixed pose.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectStartFile {
    /// Where x, y are drawn (default: the placement annulus).
    #[serde(default)]
    pub region: Option<Spanned<RegionFile>>,
    /// Yaw range `[lo, hi]`, rad (default: unrotated).
    #[serde(default)]
    pub yaw: Option<Spanned<[f64; 2]>>,
    /// A fixed start pose instead.
    #[serde(default)]
    pub pose: Option<Spanned<PoseFile>>,
}

/// A start region: a box `{ min = [x, y], max = [x, y] }` or an annulus
/// `{ radius = [min, max], bearing = [lo, hi] }` (either key may be left out: the placement
/// radius, every bearing).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionFile {
    /// Box: lower corner, m.
    pub min: Option<[f64; 2]>,
    /// Box: upper corner, m.
    pub max: Option<[f64; 2]>,
    /// Annulus: radius range from the base, m.
    pub radius: Option<[f64; 2]>,
    /// Annulus: bearing range, rad (0 = +x).
    pub bearing: Option<[f64; 2]>,
}

/// `[placement]`: PickPlace's targets (default: the released annulus).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlacementFile {
    /// Radius range [min, max) from the robot base, m.
    pub radius: Spanned<[f64; 2]>,
    /// Height range [min, max), m.
    pub height: Spanned<[f64; 2]>,
    /// Heights above this are clipped to it, m.
    pub z_clip: f64,
}

/// `[actions]`: the macro-actions beyond PickPlace.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionsFile {
    /// AddLink / RemoveLink between touching objects.
    #[serde(default)]
    pub link: bool,
    /// Joints (by name) that Untie releases, in action order.
    #[serde(default)]
    pub untie: Vec<Spanned<String>>,
}

/// `[robot]`: the arm (built-in or a URDF file), where its base stands and how it waits.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Where the base stands (default: the world origin, unturned).
    #[serde(default)]
    pub base: Option<Spanned<BaseFile>>,
    /// The built-in arm: `iiwa14` (the default when `urdf` is absent).
    #[serde(default)]
    pub arm: Option<Spanned<String>>,
    /// A serial arm's URDF file, relative to the scene file (`curio plan --robot` overrides it).
    #[serde(default)]
    pub urdf: Option<Spanned<String>>,
    /// Scale of the arm (1.0 = the arm as built or described).
    #[serde(default = "one")]
    pub scale: f64,
    /// Bearing of the home pose about the vertical, rad (0 faces +x), added to the first joint.
    #[serde(default)]
    pub home_bearing: f64,
    /// Home configuration, one value per moving joint (default: the arm's own).
    #[serde(default)]
    pub home: Option<Spanned<Vec<f64>>>,
}

/// `base = { at = [x, y, z], yaw = rad }`: the robot base's position and turn about the
/// vertical (no roll or pitch: the placement region is about the base's vertical).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseFile {
    /// Position of the base link's origin, m.
    #[serde(default)]
    pub at: [f64; 3],
    /// Turn about the vertical, rad.
    #[serde(default)]
    pub yaw: f64,
}

fn one() -> f64 {
    1.0
}

/// `[hinge_observation]`: the angle of a hinged body about an axis.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HingeObsFile {
    /// The hinged body.
    pub body: Spanned<String>,
    /// The axis (world frame).
    pub axis: [f64; 3],
}

/// `[profiles]`: what differs under one profile.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfilesFile {
    /// Under the paper profile.
    #[serde(default)]
    pub paper: Option<OverrideFile>,
    /// Under the reference profile.
    #[serde(default)]
    pub reference: Option<OverrideFile>,
}

/// One profile's differences from the file's top level.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OverrideFile {
    /// Another goal.
    #[serde(default)]
    pub goal: Option<Spanned<GoalFile>>,
    /// Other start heights.
    #[serde(default)]
    pub start_z: Option<Spanned<Vec<f64>>>,
    /// Other bodies reset before every expansion.
    #[serde(default)]
    pub reset_each_expand: Option<Vec<Spanned<String>>>,
    /// The action codec whatever the profile's own (`paper` or `released`).
    #[serde(default)]
    pub codec: Option<Spanned<String>>,
    /// The settle rule whatever the profile's own (`fast`: the paper profile's rest rule at
    /// 60 Hz, or `reference`: the released state-change rule at 240 Hz).
    #[serde(default)]
    pub settle: Option<Spanned<String>>,
}

/// A goal: `type` is `above`, `tower`, `sorted-bands`, `beyond`, `below`, `near` or `launched`;
/// or, with no `type`, `all-of` or `any-of`, a list of goals.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalFile {
    /// The kind (absent for a combination).
    #[serde(rename = "type")]
    pub kind: Option<Spanned<String>>,
    /// Every listed goal holds.
    #[serde(rename = "all-of")]
    pub all_of: Option<Vec<Spanned<GoalFile>>>,
    /// At least one listed goal holds.
    #[serde(rename = "any-of")]
    pub any_of: Option<Vec<Spanned<GoalFile>>>,
    /// `above`: the height some movable object's centre must exceed.
    pub height: Option<Spanned<f64>>,
    /// `above`/`tower`: seconds of simulated time the object must stay above it.
    pub hold: Option<Spanned<f64>>,
    /// `tower`: how many objects the tower has.
    pub count: Option<Spanned<i64>>,
    /// `sorted-bands`: (lo, hi) per rank of the objects' sorted heights, lowest first.
    pub bands: Option<Vec<[f64; 2]>>,
    /// `beyond`, `below`, `launched`: the object.
    pub object: Option<Spanned<String>>,
    /// `near`: the objects.
    pub objects: Option<Vec<Spanned<String>>>,
    /// `beyond`: horizontal distance from the robot base, m.
    pub distance: Option<Spanned<f64>>,
    /// `near`: the point.
    pub point: Option<[f64; 3]>,
    /// `near`: radius, m.
    pub radius: Option<Spanned<f64>>,
    /// `launched`: the surface the object leaves.
    pub surface: Option<Spanned<String>>,
    /// `launched`: required clearance, m.
    pub gap: Option<Spanned<f64>>,
}

/// A pose: translation and either a quaternion `[x, y, z, w]` or roll-pitch-yaw (rad, applied
/// yaw outermost).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseFile {
    /// Translation, m.
    #[serde(default)]
    pub at: [f64; 3],
    /// Rotation as a unit quaternion `[x, y, z, w]`.
    pub quat: Option<[f64; 4]>,
    /// Rotation as roll, pitch, yaw in radians.
    pub rpy: Option<[f64; 3]>,
}

/// A shape: exactly one key.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeFile {
    /// A box by its half extents.
    #[serde(rename = "box")]
    pub cuboid: Option<[f64; 3]>,
    /// A sphere by its radius.
    pub sphere: Option<f64>,
    /// A capsule along local z: `[half_height, radius]`.
    pub capsule: Option<[f64; 2]>,
    /// A cylinder along local z: `[half_height, radius]`.
    pub cylinder: Option<[f64; 2]>,
    /// The convex hull of these points.
    pub hull: Option<Vec<[f64; 3]>>,
    /// The convex hull of an OBJ or STL file's vertices (path relative to the scene file).
    pub mesh: Option<String>,
    /// Scale applied to a mesh's vertices.
    pub scale: Option<f64>,
}

/// One collision shape of a body, placed in the body frame.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartFile {
    /// The shape.
    pub shape: Spanned<ShapeFile>,
    /// Its pose in the body frame.
    #[serde(default)]
    pub pose: Option<Spanned<PoseFile>>,
}

/// `[[bodies]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyFile {
    /// A unique name; objects, joints and goals refer to bodies by it.
    pub name: Spanned<String>,
    /// Never moves.
    #[serde(default)]
    pub fixed: bool,
    /// Mass, kg (dynamic bodies: `mass` or `density`).
    pub mass: Option<Spanned<f64>>,
    /// Density, kg/m³ (mass = density × volume).
    pub density: Option<Spanned<f64>>,
    /// Coulomb friction (default 0.5, Bullet's).
    #[serde(default)]
    pub friction: Option<Spanned<f64>>,
    /// Restitution in [0, 1] (default 0).
    #[serde(default)]
    pub restitution: Option<Spanned<f64>>,
    /// Linear and angular damping (default 0).
    #[serde(default)]
    pub damping: Option<Spanned<f64>>,
    /// Initial pose (objects are placed by the start sampler instead).
    #[serde(default)]
    pub pose: Option<Spanned<PoseFile>>,
    /// A single shape at the body origin …
    #[serde(default)]
    pub shape: Option<Spanned<ShapeFile>>,
    /// … or several placed parts.
    #[serde(default)]
    pub parts: Vec<Spanned<PartFile>>,
    /// Display colour: `[r, g, b]` in [0, 1] or `"#rrggbb"` (default: the renderer's palette).
    #[serde(default)]
    pub colour: Option<Spanned<ColourFile>>,
}

/// A colour as the file writes it.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum ColourFile {
    /// `[r, g, b]`, each in [0, 1].
    Channels([f64; 3]),
    /// `"#rrggbb"`.
    Hex(String),
}

/// `[[joints]]`: `type` is `hinge`, `rope` or `fixed`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFile {
    /// A unique name (`actions.untie` refers to it).
    pub name: Spanned<String>,
    /// The kind.
    #[serde(rename = "type")]
    pub kind: Spanned<String>,
    /// First body.
    pub a: Spanned<String>,
    /// Second body.
    pub b: Spanned<String>,
    /// `hinge`: rotation axis in a's frame.
    pub axis: Option<Spanned<[f64; 3]>>,
    /// `hinge`, `rope`: anchor in a's frame.
    pub anchor_a: Option<[f64; 3]>,
    /// `hinge`, `rope`: anchor in b's frame.
    pub anchor_b: Option<[f64; 3]>,
    /// `hinge`: angle limits, rad.
    pub limits: Option<Spanned<[f64; 2]>>,
    /// `hinge`: friction torque, N·m.
    pub friction_torque: Option<Spanned<f64>>,
    /// `rope`: maximum anchor distance, m.
    pub length: Option<Spanned<f64>>,
    /// `fixed`: frame in a.
    pub frame_a: Option<PoseFile>,
    /// `fixed`: frame in b.
    pub frame_b: Option<PoseFile>,
}
