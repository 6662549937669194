//! The manipulation layer that turns "a task + a physics engine" into a [`curio::Simulator`]:
//! state encoding, the action codec, the macro-actions (PickPlace, link/unlink, untie),
//! settling until the world is at rest, goal evidence, and plan replay.
//!
//! Planning teleports objects, as the released code does; a feasibility step ([`Expander`])
//! sits between decoding and execution so an arm (IK + motion planning) can veto macro-actions
//! without changing anything else.

use crate::physics::{Physics, PhysicsError, StepParams, Velocity};
use crate::scene::{BodyId, JointId, Pose, Scene, body_shapes, parts_distance};
use crate::tasks::TaskError;
use curio::{Infeasible, Outcome, SimSpec, Simulator};
use glam::{EulerRot, Quat, Vec3};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Which description of a task to follow where the released code and the paper differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskProfile {
    /// What the paper describes (the default).
    #[default]
    Paper,
    /// What the released Python code does.
    Reference,
}

impl From<curio::Profile> for TaskProfile {
    fn from(p: curio::Profile) -> Self {
        match p {
            curio::Profile::Paper => TaskProfile::Paper,
            curio::Profile::Reference => TaskProfile::Reference,
        }
    }
}

impl From<TaskProfile> for curio::Profile {
    fn from(p: TaskProfile) -> Self {
        match p {
            TaskProfile::Paper => curio::Profile::Paper,
            TaskProfile::Reference => curio::Profile::Reference,
        }
    }
}

/// When settling stops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SettleRule {
    /// The released rule: step `chunk` steps at a time and stop when the L2 change of the state
    /// vector between chunks is below `tolerance`, or after `max_chunks` chunks.
    StateChange {
        /// Steps per chunk (5).
        chunk: u32,
        /// L2 tolerance on the state vector change (1e-4).
        tolerance: f32,
        /// Chunk cap (1002, i.e. 5010 steps).
        max_chunks: u32,
    },
    /// Stop when every dynamic body has moved slower than the thresholds for `window`
    /// consecutive steps (settle-costs.md rule B), or after `max_steps`.
    Rest {
        /// Linear speed threshold, m/s.
        linear: f32,
        /// Angular speed threshold, rad/s.
        angular: f32,
        /// Consecutive resting steps required.
        window: u32,
        /// Step cap.
        max_steps: u32,
    },
}

/// A settle rule with the integration settings it runs at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settle {
    /// The stopping rule.
    pub rule: SettleRule,
    /// Step size and solver iterations.
    pub params: StepParams,
}

impl Settle {
    /// The released rule at pybullet's 240 Hz: 5-step chunks, 1e-4, at most 5010 steps.
    pub const REFERENCE: Settle =
        Settle { rule: SettleRule::StateChange { chunk: 5, tolerance: 1e-4, max_chunks: 1002 }, params: StepParams::BULLET };

    /// The fast default: every body at rest (|v| < 1e-3 m/s, |ω| < 1e-2 rad/s) for 10
    /// consecutive steps at 60 Hz, capped at the same 20.9 s of simulated time as the released
    /// rule. settle-costs.md measured this at ~35 steps per 3-Stack sample with stacks intact.
    pub const FAST: Settle = Settle {
        rule: SettleRule::Rest { linear: 1e-3, angular: 1e-2, window: 10, max_steps: 1254 },
        params: StepParams { dt: 1.0 / 60.0, solver_iterations: 4 },
    };

    /// The cap in steps.
    pub fn max_steps(&self) -> u32 {
        match self.rule {
            SettleRule::StateChange { chunk, max_chunks, .. } => chunk * max_chunks,
            SettleRule::Rest { max_steps, .. } => max_steps,
        }
    }
}

/// Where PickPlace may put an object (the released placement annulus).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    /// Radius range [min, max) in metres.
    pub radius: [f32; 2],
    /// Height range [min, max) in metres.
    pub height: [f32; 2],
    /// Heights above this are clipped to it (the released 1.0 m clip).
    pub z_clip: f32,
}

impl Reach {
    /// The released annulus r ∈ [0.45, 0.65), h ∈ [0.1, 0.8).
    pub const RELEASED: Reach = Reach { radius: [0.45, 0.65], height: [0.1, 0.8], z_clip: 1.0 };
}

/// The released modulo-wrap reparameterisation: any real maps into `[lo, hi)` and `x = 1` maps
/// to `lo`.
pub fn reparameterize(x: f32, lo: f32, hi: f32) -> f32 {
    let mut f = ((x + 1.0) * 0.5).rem_euclid(1.0);
    if f >= 1.0 {
        f = 0.0;
    }
    f * (hi - lo) + lo
}

/// Which objects move with a picked object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Carry {
    /// Only objects linked directly to it (the released code).
    OneHop,
    /// Everything connected to it through links.
    Component,
}

/// How raw action vectors decode into macro-actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Codec {
    /// The released layout: `a[0..k]` object logits, `a[k..k+4]` = (θ, r, h, yaw); with linking
    /// the k² pair logits are read from `a[k..k+k²]` (overlapping the pose) and the macro is
    /// the argmax over `a[0..k+k²]`.
    Released,
    /// The paper's layout without overlaps: one logit per macro kind (only when there is more
    /// than one), then k object logits, the 4 pose parameters, then k² pair logits.
    Paper,
}

/// A decoded macro-action, as written into plans.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MacroAction {
    /// Move movable object `object` (and whatever is linked to it) to `position` with yaw
    /// `yaw`, keeping its roll and pitch, then let the world settle.
    PickPlace {
        /// Index into the task's movable objects.
        object: usize,
        /// Target position of the object's origin.
        position: [f32; 3],
        /// Target yaw in radians.
        yaw: f32,
    },
    /// Link objects `a` and `b` (AddLink: they must touch), or unlink them if they are linked
    /// (RemoveLink).
    Link {
        /// First movable object.
        a: usize,
        /// Second movable object.
        b: usize,
    },
    /// Untie knot `knot` (remove that scene joint: Launch-Block's anchor rope).
    Untie {
        /// Index into the task's knots.
        knot: usize,
    },
}

/// A goal predicate. Object indices (`slot`) index the state's objects: the movable objects
/// first, then the observed static ones.
#[derive(Debug, Clone, PartialEq)]
pub enum Goal {
    /// The released stack test: sort the movable objects' z ascending and require the highest
    /// `bands.len()` of them to lie in the bands `(lo, hi)` from the lowest band up.
    SortedBands {
        /// `(lo, hi)` per rank, lowest first.
        bands: Vec<(f32, f32)>,
    },
    /// The paper's stack goal: some movable object above `height` that stays above it for
    /// `hold` seconds of simulated time, with the highest object clear of the robot at rest
    /// ([`Expander::touches_robot`]: the tower stands on its own, not against the arm).
    Tower {
        /// Height of the object's centre, m.
        height: f32,
        /// Hold time, s.
        hold: f32,
    },
    /// Object `slot`'s horizontal distance from the robot base is at least `radius`.
    Outside {
        /// Object slot.
        slot: usize,
        /// Radius, m.
        radius: f32,
    },
    /// Object `slot`'s z is below `z`.
    Below {
        /// Object slot.
        slot: usize,
        /// Height, m.
        z: f32,
    },
    /// Every listed object is within `radius` (3-D) of `point`.
    AllNear {
        /// Object slots.
        slots: Vec<usize>,
        /// The point.
        point: Vec3,
        /// Radius, m.
        radius: f32,
    },
    /// During the last settle, body `target` rose at least `gap` clear of body `surface` while
    /// above it (the target launched into the air above the seesaw).
    Launched {
        /// The launched body.
        target: BodyId,
        /// The surface it sat on.
        surface: BodyId,
        /// Required clearance, m.
        gap: f32,
    },
}

/// An extra observation: the angle of a hinged body about its axis relative to its scene pose
/// (the seesaw angle), wrapped to (−π, π].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HingeObs {
    /// The hinged body.
    pub body: BodyId,
    /// The hinge axis (world frame).
    pub axis: Vec3,
}

/// How a body's orientation appears in the state vector, after its position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Orientation {
    /// Roll, pitch, yaw as pybullet reports them: the released state vector. Discontinuous: at
    /// pitch ±π/2 roll and yaw trade off freely (gimbal lock) and ±π wrap, so one orientation
    /// has several encodings and neighbouring ones can be far apart.
    Euler,
    /// The first two columns of the rotation matrix (the continuous 6-D encoding of Zhou et
    /// al., CVPR 2019): one vector per orientation, close for close orientations.
    Matrix,
    /// Not in the state: positions only.
    Omitted,
}

impl Orientation {
    /// Values per body: position plus orientation.
    pub const fn row_len(self) -> usize {
        3 + match self {
            Orientation::Euler => 3,
            Orientation::Matrix => 6,
            Orientation::Omitted => 0,
        }
    }

    /// Writes `p`'s row (position, then orientation) into `out[..self.row_len()]`.
    pub fn write(self, p: &Pose, out: &mut [f32]) {
        let t = p.translation;
        out[..3].copy_from_slice(&[t.x, t.y, t.z]);
        match self {
            Orientation::Euler => {
                let (yaw, pitch, roll) = p.rotation.to_euler(EulerRot::ZYX);
                out[3..6].copy_from_slice(&[roll, pitch, yaw]);
            }
            Orientation::Matrix => {
                let m = glam::Mat3::from_quat(p.rotation);
                out[3..6].copy_from_slice(&m.x_axis.to_array());
                out[6..9].copy_from_slice(&m.y_axis.to_array());
            }
            Orientation::Omitted => {}
        }
    }
}

/// Everything that defines a task, independent of the engine.
#[derive(Debug, Clone)]
pub struct TaskSpec {
    /// Catalogue name.
    pub name: &'static str,
    /// Which description it follows.
    pub profile: TaskProfile,
    /// The world.
    pub scene: Scene,
    /// Bodies PickPlace can move, in state order.
    pub objects: Vec<BodyId>,
    /// Static bodies that are part of the state after the objects.
    pub observed: Vec<BodyId>,
    /// Whether link/unlink macro-actions exist (adds k² link bits to the state).
    pub linking: bool,
    /// Scene joints the robot can untie (each adds an untied bit to the state).
    pub knots: Vec<JointId>,
    /// Hinge angle appended to the state.
    pub hinge: Option<HingeObs>,
    /// How each body's orientation is encoded in the state.
    pub orientation: Orientation,
    /// Start height of each object's origin.
    pub start_z: Vec<f32>,
    /// Whether the start state is settled before it becomes the root (the released code does
    /// not).
    pub settle_start: bool,
    /// Placement ranges.
    pub reach: Reach,
    /// The goal.
    pub goal: Goal,
    /// Settling.
    pub settle: Settle,
    /// What moves with a picked object.
    pub carry: Carry,
    /// Action layout.
    pub codec: Codec,
    /// Bodies put back to their scene pose before every expansion (the released Bookshelf
    /// resets the book in every `set_state`).
    pub reset_each_expand: Vec<BodyId>,
}

impl TaskSpec {
    /// Number of movable objects.
    pub fn k(&self) -> usize {
        self.objects.len()
    }

    fn slots(&self) -> impl Iterator<Item = BodyId> + '_ {
        self.objects.iter().chain(self.observed.iter()).copied()
    }

    fn macro_kinds(&self) -> usize {
        1 + usize::from(self.linking) + usize::from(!self.knots.is_empty())
    }

    /// Values per body row of the state vector (position, then orientation).
    pub fn row_len(&self) -> usize {
        self.orientation.row_len()
    }

    /// Offset of the link bits in the state vector.
    pub fn link_offset(&self) -> usize {
        self.row_len() * (self.objects.len() + self.observed.len())
    }

    /// Length of the state (observation) vector.
    pub fn obs_dim(&self) -> usize {
        let k = self.k();
        self.link_offset() + if self.linking { k * k } else { 0 } + usize::from(self.hinge.is_some()) + self.knots.len()
    }

    /// Length of the raw action vector.
    pub fn action_dim(&self) -> usize {
        let k = self.k();
        let pairs = if self.linking { k * k } else { 0 };
        match self.codec {
            Codec::Released => k + 4 + pairs,
            Codec::Paper => {
                let m = self.macro_kinds();
                (if m > 1 { m } else { 0 }) + k + 4 + pairs
            }
        }
    }

    /// The curiosity target dimensions: movable objects' positions, link bits, and in the paper
    /// profile the observed objects' positions and the extra observations too.
    pub fn predict_mask(&self) -> Vec<usize> {
        let (k, w) = (self.k(), self.row_len());
        let mut m: Vec<usize> = (0..k).flat_map(|i| [w * i, w * i + 1, w * i + 2]).collect();
        if self.profile == TaskProfile::Paper {
            m.extend((k..k + self.observed.len()).flat_map(|i| [w * i, w * i + 1, w * i + 2]));
        }
        let lo = self.link_offset();
        if self.linking {
            m.extend(lo..lo + k * k);
        }
        if self.profile == TaskProfile::Paper {
            m.extend(lo + if self.linking { k * k } else { 0 }..self.obs_dim());
        }
        m
    }

    /// The kernel's view of the dimensions.
    pub fn sim_spec(&self) -> SimSpec {
        SimSpec::new(self.obs_dim(), self.action_dim()).with_predict_mask(self.predict_mask())
    }

    /// Decodes a raw action; `None` if it has the wrong length or a non-finite value.
    pub fn decode(&self, raw: &[f32]) -> Option<MacroAction> {
        if raw.len() != self.action_dim() || raw.iter().any(|x| !x.is_finite()) {
            return None;
        }
        let k = self.k();
        let argmax = |s: &[f32]| {
            let mut best = 0;
            for (i, v) in s.iter().enumerate() {
                if *v > s[best] {
                    best = i;
                }
            }
            best
        };
        let pose_at = |o: usize, object: usize| {
            let th = reparameterize(raw[o], -std::f32::consts::PI, std::f32::consts::PI);
            let r = reparameterize(raw[o + 1], self.reach.radius[0], self.reach.radius[1]);
            let h = reparameterize(raw[o + 2], self.reach.height[0], self.reach.height[1]);
            let yaw = reparameterize(raw[o + 3], -std::f32::consts::PI, std::f32::consts::PI);
            MacroAction::PickPlace { object, position: [r * th.cos(), r * th.sin(), h.min(self.reach.z_clip)], yaw }
        };
        let pair = |p: usize| MacroAction::Link { a: p / k, b: p % k };
        match self.codec {
            Codec::Released => {
                let pairs = if self.linking { k * k } else { 0 };
                let i = argmax(&raw[..k + pairs]);
                if i < k { Some(pose_at(k, i)) } else { Some(pair(i - k)) }
            }
            Codec::Paper => {
                let m = self.macro_kinds();
                let base = if m > 1 { m } else { 0 };
                let kind = if m > 1 { argmax(&raw[..m]) } else { 0 };
                let object = argmax(&raw[base..base + k]);
                let pose = base + k;
                match kind {
                    0 => Some(pose_at(pose, object)),
                    1 if self.linking => Some(pair(argmax(&raw[pose + 4..pose + 4 + k * k]))),
                    _ => Some(MacroAction::Untie { knot: 0 }),
                }
            }
        }
    }
}

/// What a feasibility check sees: the world before the macro-action executes.
#[derive(Debug)]
pub struct FeasibilityQuery<'a> {
    /// The task.
    pub task: &'a TaskSpec,
    /// Every body's current pose, indexed by [`BodyId`].
    pub poses: &'a [Pose],
    /// The macro-action.
    pub action: &'a MacroAction,
    /// For PickPlace: the picked body and its target pose.
    pub target: Option<(BodyId, Pose)>,
    /// For PickPlace: every body that moves (the picked one and what is carried with it).
    pub moved: &'a [BodyId],
}

/// Turns a macro-action into motion or rejects it — the slot an arm (IK, RRT-Connect) fills.
/// Executing the motion itself is the teleport plus settle of [`ManipSim`].
pub trait Expander: Clone + Send {
    /// `Ok` if the macro-action can be executed; `seed` feeds any randomness (IK restarts).
    fn check(&mut self, query: &FeasibilityQuery<'_>, seed: u64) -> Result<(), Infeasible>;

    /// Whether body `body` at `poses[body]` (every body's pose, indexed by [`BodyId`]) touches
    /// the robot where it rests between macro-actions (an arm at its home configuration). The
    /// paper's Block-Stack goal does not count a tower whose top block leans on the robot.
    /// Without a robot nothing touches it.
    fn touches_robot(&mut self, _poses: &[Pose], _body: BodyId) -> bool {
        false
    }
}

/// No robot: every PickPlace is feasible (the released planning path, `detailed_gmp = False`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Teleport;

impl Expander for Teleport {
    fn check(&mut self, _query: &FeasibilityQuery<'_>, _seed: u64) -> Result<(), Infeasible> {
        Ok(())
    }
}

/// What the goal needs beyond the final poses, measured while the world ran.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Evidence {
    /// [`Goal::Tower`]: the tower stayed above the height for the whole hold time.
    pub held: bool,
    /// [`Goal::Launched`]: the largest clearance of the target above the surface.
    pub peak_gap: f32,
    /// [`Goal::Tower`]: after the hold, the highest object touched the robot at rest
    /// ([`Expander::touches_robot`]), so the tower does not count.
    #[serde(default)]
    pub touches_robot: bool,
}

/// A node's state: a snapshot of the world plus its observation and bookkeeping.
pub struct ManipState<S> {
    snapshot: Arc<S>,
    obs: Arc<[f32]>,
    links: u64,
    untied: u32,
    evidence: Evidence,
    settle_steps: u32,
}

impl<S> std::fmt::Debug for ManipState<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ManipState")
            .field("obs", &&*self.obs)
            .field("links", &self.links)
            .field("untied", &self.untied)
            .field("evidence", &self.evidence)
            .field("settle_steps", &self.settle_steps)
            .finish_non_exhaustive()
    }
}

impl<S> Clone for ManipState<S> {
    fn clone(&self) -> Self {
        Self {
            snapshot: Arc::clone(&self.snapshot),
            obs: Arc::clone(&self.obs),
            links: self.links,
            untied: self.untied,
            evidence: self.evidence,
            settle_steps: self.settle_steps,
        }
    }
}

impl<S> ManipState<S> {
    /// The observation vector.
    pub fn obs(&self) -> &[f32] {
        &self.obs
    }
    /// The engine snapshot.
    pub fn snapshot(&self) -> &S {
        &self.snapshot
    }
    /// Whether movable objects `a` and `b` are linked.
    pub fn linked(&self, k: usize, a: usize, b: usize) -> bool {
        self.links >> (a * k + b) & 1 == 1
    }
    /// Whether knot `i` is untied.
    pub fn untied(&self, i: usize) -> bool {
        self.untied >> i & 1 == 1
    }
    /// Goal evidence from the expansion that made this state.
    pub fn evidence(&self) -> Evidence {
        self.evidence
    }
    /// Physics steps the expansion that made this state took (settle plus any hold test).
    pub fn settle_steps(&self) -> u32 {
        self.settle_steps
    }
}

/// Bodies whose position grows beyond this (or becomes non-finite) count as a physics blow-up.
pub const WORLD_LIMIT: f32 = 50.0;

fn sane(p: &Pose) -> bool {
    p.is_finite() && p.translation.abs().max_element() < WORLD_LIMIT
}

/// A task running on physics engine `P`, with feasibility from `E`. Implements
/// [`curio::Simulator`]; a clone is an independent world.
pub struct ManipSim<P: Physics, E: Expander = Teleport> {
    task: Arc<TaskSpec>,
    world: P,
    pristine: Arc<P::Snapshot>,
    expander: E,
    dynamic: Arc<[BodyId]>,
    shapes: Arc<[Vec<(parry3d::shape::SharedShape, Pose)>]>,
    initial: Arc<[Pose]>,
    obs: Vec<f32>,
    prev: Vec<f32>,
    poses: Vec<Pose>,
    moved: Vec<BodyId>,
}

impl<P: Physics, E: Expander> Clone for ManipSim<P, E> {
    fn clone(&self) -> Self {
        Self {
            task: Arc::clone(&self.task),
            world: self.world.clone(),
            pristine: Arc::clone(&self.pristine),
            expander: self.expander.clone(),
            dynamic: Arc::clone(&self.dynamic),
            shapes: Arc::clone(&self.shapes),
            initial: Arc::clone(&self.initial),
            obs: self.obs.clone(),
            prev: self.prev.clone(),
            poses: self.poses.clone(),
            moved: self.moved.clone(),
        }
    }
}

impl<P: Physics> ManipSim<P, Teleport> {
    /// Builds the task's world on engine `P` with no robot.
    pub fn new(task: TaskSpec) -> Result<Self, TaskError> {
        Self::with_expander(task, Teleport)
    }
}

impl<P: Physics, E: Expander> ManipSim<P, E> {
    /// Builds the task's world on engine `P` with feasibility from `expander`.
    pub fn with_expander(task: TaskSpec, expander: E) -> Result<Self, TaskError> {
        let world = P::build(&task.scene, task.settle.params).map_err(TaskError::Physics)?;
        let shapes: Vec<_> = task
            .scene
            .bodies
            .iter()
            .map(|b| body_shapes(b).ok_or(TaskError::Physics(PhysicsError::BadParams("degenerate shape"))))
            .collect::<Result<_, _>>()?;
        let dynamic: Vec<BodyId> = (0..world.body_count()).filter(|&b| world.is_dynamic(b)).collect();
        let initial: Vec<Pose> = task.scene.bodies.iter().map(|b| b.pose).collect();
        let n = world.body_count();
        let obs_dim = task.obs_dim();
        let k = task.k();
        Ok(Self {
            pristine: Arc::new(world.snapshot()),
            world,
            expander,
            dynamic: dynamic.into(),
            shapes: shapes.into(),
            initial: initial.into(),
            obs: vec![0.0; obs_dim],
            prev: vec![0.0; obs_dim],
            poses: Vec::with_capacity(n),
            moved: Vec::with_capacity(k),
            task: Arc::new(task),
        })
    }

    /// The task.
    pub fn task(&self) -> &TaskSpec {
        &self.task
    }

    /// The live world (its contents after the last call are unspecified between calls).
    pub fn world(&self) -> &P {
        &self.world
    }

    /// The expander.
    pub fn expander_mut(&mut self) -> &mut E {
        &mut self.expander
    }

    /// A seeded start state: the objects uniformly on the placement annulus (rejection sampling
    /// until no two objects are within 1 mm), zero rotation; settled first in the paper profile.
    pub fn start_state(&mut self, seed: u64) -> Result<ManipState<P::Snapshot>, TaskError> {
        const ATTEMPTS: usize = 100_000;
        let mut rng = curio::rng::stream(seed, 0x5741_5254);
        let k = self.task.k();
        let mut poses = vec![Pose::IDENTITY; k];
        let mut found = false;
        for _ in 0..ATTEMPTS {
            for (i, p) in poses.iter_mut().enumerate() {
                let u: [f32; 4] = std::array::from_fn(|_| curio::rng::uniform_f32(&mut rng, -1.0, 1.0));
                let th = reparameterize(u[0], -std::f32::consts::PI, std::f32::consts::PI);
                let r = reparameterize(u[1], self.task.reach.radius[0], self.task.reach.radius[1]);
                *p = Pose::from_translation(Vec3::new(r * th.cos(), r * th.sin(), self.task.start_z[i]));
            }
            let clear = (0..k).all(|i| {
                (i + 1..k).all(|j| {
                    let (bi, bj) = (self.task.objects[i], self.task.objects[j]);
                    parts_distance(&self.shapes[bi], &poses[i], &self.shapes[bj], &poses[j]) > crate::scene::TOUCH_DISTANCE
                })
            });
            if clear {
                found = true;
                break;
            }
        }
        if !found {
            return Err(TaskError::NoStartState { attempts: ATTEMPTS });
        }
        self.world.restore(&self.pristine);
        for (i, p) in poses.iter().enumerate() {
            let b = self.task.objects[i];
            self.world.set_pose(b, *p);
            self.world.set_velocity(b, Velocity::default());
        }
        let mut steps = 0;
        if self.task.settle_start {
            steps = self.settle().map_err(|_| TaskError::StartBlowUp)?;
        }
        Ok(self.capture(0, 0, Evidence::default(), steps))
    }

    /// A hand-built state: the movable objects at `poses` (at rest, unlinked, knots tied), the
    /// rest as in the scene. Not settled; goal evidence (the tower hold test) is measured from
    /// here, so a toppling tower fails it.
    pub fn state_from_poses(&mut self, poses: &[Pose]) -> Result<ManipState<P::Snapshot>, TaskError> {
        if poses.len() != self.task.k() {
            return Err(TaskError::Dimension { expected: self.task.k(), got: poses.len() });
        }
        if !poses.iter().all(sane) {
            return Err(TaskError::NonFinite);
        }
        self.world.restore(&self.pristine);
        for (i, p) in poses.iter().enumerate() {
            self.world.set_pose(self.task.objects[i], *p);
            self.world.set_velocity(self.task.objects[i], Velocity::default());
        }
        let (evidence, steps) = self.measure_evidence(Evidence::default()).map_err(|_| TaskError::StartBlowUp)?;
        Ok(self.capture(0, 0, evidence, steps))
    }

    /// Restores `state` into the live world (for inspection or rendering).
    pub fn load(&mut self, state: &ManipState<P::Snapshot>) {
        self.world.restore(&state.snapshot);
    }

    fn write_obs(&mut self, links: u64, untied: u32) {
        let task = &*self.task;
        let (mut o, w) = (0, task.row_len());
        for b in task.slots() {
            task.orientation.write(&self.world.pose(b), &mut self.obs[o..o + w]);
            o += w;
        }
        let k = task.k();
        if task.linking {
            for i in 0..k * k {
                self.obs[o + i] = (links >> i & 1) as f32;
            }
            o += k * k;
        }
        if let Some(h) = task.hinge {
            let rest = self.initial[h.body].rotation;
            let rel: Quat = self.world.pose(h.body).rotation * rest.inverse();
            let (axis, angle) = rel.to_axis_angle();
            self.obs[o] = if axis.dot(h.axis) < 0.0 { -angle } else { angle };
            self.obs[o] = wrap_angle(self.obs[o]);
            o += 1;
        }
        for i in 0..task.knots.len() {
            self.obs[o + i] = (untied >> i & 1) as f32;
        }
    }

    fn capture(&mut self, links: u64, untied: u32, evidence: Evidence, settle_steps: u32) -> ManipState<P::Snapshot> {
        self.write_obs(links, untied);
        ManipState { snapshot: Arc::new(self.world.snapshot()), obs: self.obs.as_slice().into(), links, untied, evidence, settle_steps }
    }

    fn world_sane(&self) -> bool {
        self.dynamic.iter().all(|&b| sane(&self.world.pose(b)))
    }

    /// Steps until the settle rule fires; `Err` on a blow-up. Returns the step count.
    fn settle(&mut self) -> Result<u32, Infeasible> {
        self.settle_with(&mut |_| {}, 0, 0)
    }

    fn settle_with(&mut self, monitor: &mut dyn FnMut(&P), links: u64, untied: u32) -> Result<u32, Infeasible> {
        let mut steps = 0u32;
        match self.task.settle.rule {
            SettleRule::StateChange { chunk, tolerance, max_chunks } => {
                self.write_obs(links, untied);
                self.prev.copy_from_slice(&self.obs);
                for _ in 0..max_chunks {
                    for _ in 0..chunk {
                        self.world.step();
                        monitor(&self.world);
                    }
                    steps += chunk;
                    if !self.world_sane() {
                        return Err(Infeasible::PhysicsBlowUp);
                    }
                    self.write_obs(links, untied);
                    let d2: f32 = self.obs.iter().zip(&self.prev).map(|(a, b)| (a - b) * (a - b)).sum();
                    if d2.sqrt() < tolerance {
                        break;
                    }
                    std::mem::swap(&mut self.obs, &mut self.prev);
                }
            }
            SettleRule::Rest { linear, angular, window, max_steps } => {
                let mut calm = 0;
                while steps < max_steps {
                    self.world.step();
                    monitor(&self.world);
                    steps += 1;
                    let still = self.dynamic.iter().all(|&b| {
                        let v = self.world.velocity(b);
                        v.linear.length_squared() < linear * linear && v.angular.length_squared() < angular * angular
                    });
                    calm = if still { calm + 1 } else { 0 };
                    if calm >= window {
                        break;
                    }
                    if steps.is_multiple_of(32) && !self.world_sane() {
                        return Err(Infeasible::PhysicsBlowUp);
                    }
                }
                if !self.world_sane() {
                    return Err(Infeasible::PhysicsBlowUp);
                }
            }
        }
        Ok(steps)
    }

    fn max_object_z(&self) -> f32 {
        self.task.objects.iter().map(|&b| self.world.pose(b).translation.z).fold(f32::NEG_INFINITY, f32::max)
    }

    /// Whether the highest movable object touches the robot at rest, at the live world's poses.
    fn top_touches_robot(&mut self) -> bool {
        let task = &*self.task;
        let Some(&top) =
            task.objects.iter().max_by(|&&a, &&b| self.world.pose(a).translation.z.total_cmp(&self.world.pose(b).translation.z))
        else {
            return false;
        };
        self.poses.clear();
        for b in 0..self.world.body_count() {
            self.poses.push(self.world.pose(b));
        }
        self.expander.touches_robot(&self.poses, top)
    }

    /// Runs the tower hold test if the goal needs it and the tower is up.
    fn measure_evidence(&mut self, mut evidence: Evidence) -> Result<(Evidence, u32), Infeasible> {
        let mut steps = 0;
        if let Goal::Tower { height, hold } = self.task.goal {
            evidence.held = false;
            if self.max_object_z() > height {
                let n = (hold / self.task.settle.params.dt).ceil() as u32;
                let mut held = true;
                for _ in 0..n {
                    self.world.step();
                    steps += 1;
                    if self.max_object_z() <= height {
                        held = false;
                        break;
                    }
                }
                if !self.world_sane() {
                    return Err(Infeasible::PhysicsBlowUp);
                }
                evidence.held = held;
                if held {
                    evidence.touches_robot = self.top_touches_robot();
                }
                if !held {
                    // The tower is falling: let it come to rest so the child is a settled state.
                    steps += self.settle()?;
                }
            }
        }
        Ok((evidence, steps))
    }

    fn execute(&mut self, state: &ManipState<P::Snapshot>, action: &MacroAction, seed: u64) -> Result<ManipState<P::Snapshot>, Infeasible> {
        let task = Arc::clone(&self.task);
        let k = task.k();
        self.world.restore(&state.snapshot);
        for &b in &task.reset_each_expand {
            self.world.set_pose(b, self.initial[b]);
            self.world.set_velocity(b, Velocity::default());
        }
        self.poses.clear();
        for b in 0..self.world.body_count() {
            self.poses.push(self.world.pose(b));
        }
        let mut links = state.links;
        let mut untied = state.untied;
        match *action {
            MacroAction::PickPlace { object, position, yaw } => {
                if object >= k || !yaw.is_finite() {
                    return Err(Infeasible::BadAction);
                }
                let p = Vec3::from_array(position);
                if !p.is_finite() || p.truncate().length() > 5.0 || p.z < 0.0 || p.z > 3.0 {
                    return Err(Infeasible::OutOfWorld);
                }
                let body = task.objects[object];
                let current = self.poses[body];
                let (_, pitch, roll) = current.rotation.to_euler(EulerRot::ZYX);
                let goal = Pose::from_parts(p, Quat::from_euler(EulerRot::ZYX, yaw, pitch, roll));
                self.moved.clear();
                self.moved.push(object);
                let mut i = 0;
                while i < self.moved.len() {
                    let o = self.moved[i];
                    for j in 0..k {
                        if links >> (o * k + j) & 1 == 1 && !self.moved.contains(&j) && (task.carry == Carry::Component || o == object) {
                            self.moved.push(j);
                        }
                    }
                    i += 1;
                }
                for m in self.moved.iter_mut() {
                    *m = task.objects[*m];
                }
                let query = FeasibilityQuery { task: &task, poses: &self.poses, action, target: Some((body, goal)), moved: &self.moved };
                self.expander.check(&query, seed)?;
                let delta = goal * current.inverse();
                for idx in 0..self.moved.len() {
                    let m = self.moved[idx];
                    let to = if m == body { goal } else { delta * self.poses[m] };
                    self.world.set_pose(m, to);
                    self.world.set_velocity(m, Velocity::default());
                }
            }
            MacroAction::Link { a, b } => {
                if a >= k || b >= k {
                    return Err(Infeasible::BadAction);
                }
                if a == b {
                    return Err(Infeasible::NotTouching);
                }
                let bits = 1u64 << (a * k + b) | 1u64 << (b * k + a);
                if links & bits != 0 {
                    self.world.remove_link(task.objects[a], task.objects[b]);
                    links &= !bits;
                } else {
                    if !self.world.touching(task.objects[a], task.objects[b]) {
                        return Err(Infeasible::NotTouching);
                    }
                    let query = FeasibilityQuery { task: &task, poses: &self.poses, action, target: None, moved: &[] };
                    self.expander.check(&query, seed)?;
                    self.world.add_link(task.objects[a], task.objects[b]).map_err(|_| Infeasible::NotApplicable)?;
                    links |= bits;
                }
            }
            MacroAction::Untie { knot } => {
                if knot >= task.knots.len() {
                    return Err(Infeasible::BadAction);
                }
                if untied >> knot & 1 == 1 || !self.world.remove_joint(task.knots[knot]) {
                    return Err(Infeasible::NotApplicable);
                }
                untied |= 1 << knot;
            }
        }
        let mut evidence = Evidence::default();
        let mut steps = if let Goal::Launched { target, surface, .. } = task.goal {
            let mut peak = 0.0f32;
            let r = self.settle_with(
                &mut |w: &P| {
                    if w.pose(target).translation.z > w.pose(surface).translation.z {
                        peak = peak.max(w.distance(target, surface));
                    }
                },
                links,
                untied,
            );
            evidence.peak_gap = peak;
            r?
        } else {
            self.settle_with(&mut |_| {}, links, untied)?
        };
        let (evidence, hold_steps) = self.measure_evidence(evidence)?;
        steps += hold_steps;
        Ok(self.capture(links, untied, evidence, steps))
    }

    /// Whether `state` satisfies the task's goal.
    pub fn goal_holds(&self, state: &ManipState<P::Snapshot>) -> bool {
        let o = &state.obs;
        let w = self.task.row_len();
        let z = |slot: usize| o[w * slot + 2];
        match &self.task.goal {
            Goal::SortedBands { bands } => {
                let k = self.task.k();
                let mut zs: Vec<f32> = (0..k).map(z).collect();
                zs.sort_by(f32::total_cmp);
                let top = &zs[k.saturating_sub(bands.len())..];
                top.len() == bands.len() && top.iter().zip(bands).all(|(v, (lo, hi))| v > lo && v < hi)
            }
            Goal::Tower { height, .. } => {
                state.evidence.held && !state.evidence.touches_robot && (0..self.task.k()).any(|i| z(i) > *height)
            }
            Goal::Outside { slot, radius } => o[w * slot].hypot(o[w * slot + 1]) >= *radius,
            Goal::Below { slot, z: h } => z(*slot) < *h,
            Goal::AllNear { slots, point, radius } => {
                slots.iter().all(|&s| Vec3::new(o[w * s], o[w * s + 1], o[w * s + 2]).distance(*point) <= *radius)
            }
            Goal::Launched { gap, .. } => state.evidence.peak_gap >= *gap,
        }
    }
}

fn wrap_angle(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    let mut a = a.rem_euclid(tau);
    if a > std::f32::consts::PI {
        a -= tau;
    }
    a
}

impl<P: Physics, E: Expander> Simulator for ManipSim<P, E>
where
    P::Snapshot: 'static,
{
    type State = ManipState<P::Snapshot>;
    type MacroAction = MacroAction;

    fn spec(&self) -> SimSpec {
        self.task.sim_spec()
    }

    fn observe(&self, state: &Self::State, obs: &mut [f32]) {
        obs.copy_from_slice(&state.obs);
    }

    fn decode(&self, raw: &[f32]) -> Option<MacroAction> {
        self.task.decode(raw)
    }

    fn expand(&mut self, state: &Self::State, action: &MacroAction, seed: u64) -> Outcome<Self::State> {
        match self.execute(state, action, seed) {
            Ok(child) => Outcome::Child(child),
            Err(why) => Outcome::Infeasible(why),
        }
    }

    fn is_goal(&self, state: &Self::State) -> bool {
        self.goal_holds(state)
    }
}

/// One step of a saved plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayStep {
    /// The raw action the policy produced.
    pub raw_action: Vec<f32>,
    /// The per-sample expansion seed.
    pub seed: u64,
    /// The macro-action the planner decoded, if saved (checked against a fresh decode).
    #[serde(default)]
    pub macro_action: Option<MacroAction>,
}

/// Why a saved plan does not replay.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// The task cannot be built or has no start state.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// The saved macro-action differs from what the raw action decodes to.
    #[error("step {step}: saved macro-action {saved:?} but the raw action decodes to {decoded:?}")]
    MacroMismatch {
        /// Plan step.
        step: usize,
        /// In the file.
        saved: MacroAction,
        /// Decoded now.
        decoded: MacroAction,
    },
    /// The plan does not re-simulate (dimensions, non-finite or infeasible steps).
    #[error(transparent)]
    Replay(#[from] curio::ReplayError),
}

/// The result of re-simulating a plan.
#[derive(Debug, Clone)]
pub struct ReplayReport<S> {
    /// The start state, then the state after each step.
    pub states: Vec<ManipState<S>>,
    /// The decoded macro-actions.
    pub actions: Vec<MacroAction>,
    /// Whether the final state satisfies the goal.
    pub goal_reached: bool,
}

/// Re-simulates a plan from the seeded start state: decode each raw action, expand it with its
/// seed, and check the goal at the end.
pub fn replay<P: Physics, E: Expander>(
    sim: &mut ManipSim<P, E>,
    start_seed: u64,
    steps: &[ReplayStep],
) -> Result<ReplayReport<P::Snapshot>, ReplayError>
where
    P::Snapshot: 'static,
{
    let root = sim.start_state(start_seed)?;
    // A saved macro-action is checked before anything runs: decoding is pure, and a file whose
    // actions decode differently was written by another codec.
    for (step, s) in steps.iter().enumerate() {
        if let Some(saved) = &s.macro_action
            && let Some(decoded) = (s.raw_action.len() == sim.task.action_dim()).then(|| sim.task.decode(&s.raw_action)).flatten()
            && *saved != decoded
        {
            return Err(ReplayError::MacroMismatch { step, saved: saved.clone(), decoded });
        }
    }
    let recorded = steps.iter().map(|s| curio::RecordedStep { raw_action: &s.raw_action, seed: s.seed, obs: None });
    let replayed = curio::replay(sim, root.clone(), recorded, |_, _| ())?;
    let mut states = vec![root];
    let mut actions = Vec::with_capacity(replayed.steps.len());
    for s in replayed.steps {
        states.push(s.state);
        actions.push(s.macro_action);
    }
    Ok(ReplayReport { states, actions, goal_reached: replayed.goal_reached })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tasks::{TaskOptions, task_spec};

    #[test]
    fn reparameterize_wraps_like_the_released_code() {
        assert_eq!(reparameterize(-1.0, 0.45, 0.65), 0.45);
        assert_eq!(reparameterize(1.0, 0.45, 0.65), 0.45);
        assert!((reparameterize(0.0, 0.45, 0.65) - 0.55).abs() < 1e-6);
        assert!((reparameterize(2.5, 0.0, 1.0) - reparameterize(0.5, 0.0, 1.0)).abs() < 1e-6);
        for x in [-1e30f32, -3.7, -1e-9, 0.999_999_9, 7.0, 1e30] {
            let v = reparameterize(x, -1.0, 2.0);
            assert!((-1.0..2.0).contains(&v), "{x} -> {v}");
        }
    }

    #[test]
    fn released_codec_overlaps_pair_logits_with_the_pose() {
        let spec = task_spec("bookshelf", &TaskOptions::profile(TaskProfile::Reference)).unwrap();
        assert_eq!(spec.action_dim(), 10);
        // Object logits win: PickPlace of rod 1 with the pose read at offset k = 2.
        let a = spec.decode(&[0.0, 0.9, 0.0, 0.0, 0.0, 0.0, 5.0, 5.0, 5.0, 5.0]).unwrap();
        match a {
            MacroAction::PickPlace { object, position, .. } => {
                assert_eq!(object, 1);
                let r = position[0].hypot(position[1]);
                assert!((r - 0.55).abs() < 1e-5, "r = {r}");
            }
            other => panic!("{other:?}"),
        }
        // a[k + 1] is the largest of a[0..k + k²]: pair 1 = (0, 1). a[6..10] is never read.
        let a = spec.decode(&[0.0, 0.0, 0.0, 0.9, 0.0, 0.0, 9.0, 9.0, 9.0, 9.0]).unwrap();
        assert_eq!(a, MacroAction::Link { a: 0, b: 1 });
    }

    #[test]
    fn paper_codec_has_separate_macro_object_pose_and_pair_blocks() {
        let spec = task_spec("bookshelf", &TaskOptions::profile(TaskProfile::Paper)).unwrap();
        assert_eq!(spec.action_dim(), 2 + 2 + 4 + 4);
        let mut raw = [0.0f32; 12];
        raw[1] = 1.0; // link macro
        raw[8 + 2] = 1.0; // pair 2 = (1, 0)
        assert_eq!(spec.decode(&raw).unwrap(), MacroAction::Link { a: 1, b: 0 });
        raw[0] = 2.0; // pick-place macro, object argmax = 0
        assert!(matches!(spec.decode(&raw).unwrap(), MacroAction::PickPlace { object: 0, .. }));
        let launch = task_spec("launch-block", &TaskOptions::profile(TaskProfile::Paper)).unwrap();
        let mut raw = [0.0f32; 11];
        raw[1] = 1.0;
        assert_eq!(launch.decode(&raw).unwrap(), MacroAction::Untie { knot: 0 });
    }

    #[test]
    fn euler_rows_follow_pybullet_order() {
        let q = Quat::from_euler(EulerRot::ZYX, 0.3, -0.2, 0.1);
        let mut row = [0.0; 6];
        Orientation::Euler.write(&Pose::from_parts(Vec3::new(1.0, 2.0, 3.0), q), &mut row);
        let want = [1.0, 2.0, 3.0, 0.1, -0.2, 0.3];
        for (a, b) in row.iter().zip(want) {
            assert!((a - b).abs() < 1e-5, "{row:?}");
        }
    }

    #[test]
    fn matrix_rows_are_continuous_through_gimbal_lock() {
        // Two orientations 0.02 rad apart on either side of pitch = π/2: their Euler rows jump
        // (roll and yaw are arbitrary at the lock), their matrix rows stay close.
        let half_pi = std::f32::consts::FRAC_PI_2;
        let a = Pose::from_parts(Vec3::ZERO, Quat::from_euler(EulerRot::ZYX, 0.0, half_pi - 0.01, 0.0));
        let b = Pose::from_parts(Vec3::ZERO, Quat::from_rotation_y(half_pi + 0.01));
        let rows = |o: Orientation| {
            let (mut ra, mut rb) = ([0.0; 9], [0.0; 9]);
            o.write(&a, &mut ra);
            o.write(&b, &mut rb);
            ra.iter().zip(&rb).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt()
        };
        assert!(rows(Orientation::Euler) > 3.0, "Euler rows should jump across the lock");
        assert!(rows(Orientation::Matrix) < 0.05, "matrix rows should stay close");
        let mut r = [0.0; 9];
        Orientation::Matrix.write(&Pose::from_translation(Vec3::new(1.0, 2.0, 3.0)), &mut r);
        assert_eq!(r, [1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    }

    #[test]
    fn heights_above_the_clip_are_clipped() {
        let spec = task_spec("launch-block-reference", &TaskOptions::profile(TaskProfile::Reference)).unwrap();
        // h = reparameterize(0.9, 0.1, 1.2) = 1.145 > 1.0.
        let mut raw = [0.0f32; 9];
        raw[0] = 1.0;
        raw[7] = 0.9;
        match spec.decode(&raw).unwrap() {
            MacroAction::PickPlace { position, .. } => assert_eq!(position[2], 1.0),
            other => panic!("{other:?}"),
        }
    }
}
