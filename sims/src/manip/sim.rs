//! [`ManipSim`]: a task on a physics engine as a [`curio::Simulator`] — start states, the
//! observation vector, and executing macro-actions (teleport, links, untie).

use super::{Carry, Evidence, Expander, FeasibilityQuery, MacroAction, ManipState, TaskSpec, Teleport};
use crate::physics::{Physics, PhysicsError, Velocity};
use crate::scene::{BodyId, BodyParts, Pose, contact_point, parts_distance};
use crate::tasks::TaskError;
use curio::{Infeasible, Outcome, SimSpec, Simulator};
use glam::{EulerRot, Quat, Vec3};
use std::sync::Arc;

/// Bodies whose position grows beyond this (or becomes non-finite) count as a physics blow-up.
pub const WORLD_LIMIT: f32 = 50.0;

/// Bodies moving faster than this (m/s) count as a physics blow-up: ten times what a fall from
/// the workspace's 3 m ceiling reaches (7.7 m/s), far beyond anything a macro-action sets off.
pub const MAX_SPEED: f32 = 75.0;

/// Bodies spinning faster than this (rad/s, ~160 turns a second) count as a physics blow-up.
pub const MAX_SPIN: f32 = 1000.0;

/// The deepest a teleported object may overlap another body (m) — what the solver pushes out of
/// a resting contact, as a scene file's start overlap (`scene_file::MAX_START_OVERLAP`). Deeper
/// is a teleport *into* a body: the engine would eject it at whatever speed its penetration
/// recovery allows, and the child would be the solver's artefact rather than a placement, so
/// [`Teleport`] refuses it as [`Infeasible::OutOfWorld`] (the pose is inside an obstacle). With
/// an arm, the arm's own checks of the carried object decide (`arm::feasibility`).
pub const MAX_TELEPORT_OVERLAP: f32 = 0.015;

pub(super) fn sane(p: &Pose) -> bool {
    p.is_finite() && p.translation.abs().max_element() < WORLD_LIMIT
}

/// A velocity within [`MAX_SPEED`] and [`MAX_SPIN`] (and finite: NaN fails every comparison).
pub(super) fn sane_velocity(v: &Velocity) -> bool {
    v.linear.length_squared() < MAX_SPEED * MAX_SPEED && v.angular.length_squared() < MAX_SPIN * MAX_SPIN
}

/// A task running on physics engine `P`, with feasibility from `E`. Implements
/// [`curio::Simulator`]; a clone is an independent world.
pub struct ManipSim<P: Physics, E: Expander = Teleport> {
    pub(super) task: Arc<TaskSpec>,
    pub(super) world: P,
    pub(super) pristine: Arc<P::Snapshot>,
    pub(super) expander: E,
    pub(super) dynamic: Arc<[BodyId]>,
    pub(super) shapes: Arc<[BodyParts]>,
    pub(super) initial: Arc<[Pose]>,
    pub(super) obs: Vec<f32>,
    /// The observation marked before the last settle ([`ManipState::obs_before_settle`]).
    pub(super) before: Vec<f32>,
    pub(super) prev: Vec<f32>,
    pub(super) poses: Vec<Pose>,
    pub(super) moved: Vec<BodyId>,
    /// Scratch: object indices carried by the current PickPlace.
    pub(super) carried: Vec<usize>,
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
            before: self.before.clone(),
            prev: self.prev.clone(),
            poses: self.poses.clone(),
            moved: self.moved.clone(),
            carried: self.carried.clone(),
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
        task.validate()?;
        let world = P::build(&task.scene, task.settle.params).map_err(TaskError::Physics)?;
        let shapes = task.scene.shapes().map_err(|_| TaskError::Physics(PhysicsError::BadParams("degenerate shape")))?;
        let dynamic: Vec<BodyId> = BodyId::all(world.body_count()).filter(|&b| world.is_dynamic(b)).collect();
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
            before: vec![0.0; obs_dim],
            prev: vec![0.0; obs_dim],
            poses: Vec::with_capacity(n),
            moved: Vec::with_capacity(k),
            carried: Vec::with_capacity(k),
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

    /// A seeded start state: each object drawn as its [`super::ObjectStart`] says (by default
    /// uniformly on the placement annulus, unrotated), rejection-sampled until no two objects are
    /// within 1 mm; settled first in the paper profile.
    pub fn start_state(&mut self, seed: u64) -> Result<ManipState<P::Snapshot>, TaskError> {
        const ATTEMPTS: usize = 100_000;
        let mut rng = curio::rng::stream(seed, 0x5741_5254);
        let k = self.task.k();
        let mut poses = vec![Pose::IDENTITY; k];
        let mut found = false;
        for _ in 0..ATTEMPTS {
            for (i, p) in poses.iter_mut().enumerate() {
                let u: [f32; 4] = std::array::from_fn(|_| curio::rng::uniform_f32(&mut rng, -1.0, 1.0));
                *p = self.task.start_pose(i, &u);
            }
            let clear = (0..k).all(|i| {
                (i + 1..k).all(|j| {
                    let (bi, bj) = (self.task.objects[i], self.task.objects[j]);
                    parts_distance(&self.shapes[bi.index()], &poses[i], &self.shapes[bj.index()], &poses[j]) > crate::scene::TOUCH_DISTANCE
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
        Ok(self.capture_unmoved(0, 0, Evidence::default(), steps))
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
        Ok(self.capture_unmoved(0, 0, evidence, steps))
    }

    /// Restores `state` into the live world (for inspection or rendering).
    pub fn load(&mut self, state: &ManipState<P::Snapshot>) {
        self.world.restore(&state.snapshot);
    }

    pub(super) fn write_obs(&mut self, links: u64, untied: u32) {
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
            let rest = self.initial[h.body.index()].rotation;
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

    /// The state of the live world, whose observation before settling is what
    /// [`ManipSim::mark_before_settle`] last recorded.
    pub(super) fn capture(&mut self, links: u64, untied: u32, evidence: Evidence, settle_steps: u32) -> ManipState<P::Snapshot> {
        self.write_obs(links, untied);
        // One allocation, as for the observation alone (a chain of slices has an exact length).
        let obs = self.obs.iter().chain(&self.before).copied().collect();
        ManipState { snapshot: Arc::new(self.world.snapshot()), obs, links, untied, evidence, settle_steps }
    }

    /// A state no macro-action made (a start, a hand-built one): its observation before
    /// settling is its own.
    fn capture_unmoved(&mut self, links: u64, untied: u32, evidence: Evidence, settle_steps: u32) -> ManipState<P::Snapshot> {
        self.mark_before_settle(links, untied);
        self.capture(links, untied, evidence, settle_steps)
    }

    /// Records the live world's observation as the next captured state's observation before
    /// settling.
    fn mark_before_settle(&mut self, links: u64, untied: u32) {
        self.write_obs(links, untied);
        self.before.copy_from_slice(&self.obs);
    }

    fn execute(&mut self, state: &ManipState<P::Snapshot>, action: &MacroAction, seed: u64) -> Result<ManipState<P::Snapshot>, Infeasible> {
        let task = Arc::clone(&self.task);
        let k = task.k();
        self.world.restore(&state.snapshot);
        for &b in &task.reset_each_expand {
            self.world.set_pose(b, self.initial[b.index()]);
            self.world.set_velocity(b, Velocity::default());
        }
        self.poses.clear();
        for b in BodyId::all(self.world.body_count()) {
            self.poses.push(self.world.pose(b));
        }
        let mut links = state.links;
        let mut untied = state.untied;
        match *action {
            MacroAction::PickPlace { object, position, yaw } => {
                // A non-finite parameter is a bad action, not a pose outside the world: no pose
                // was asked for (the raw action's reasons count them apart).
                if object >= k || !yaw.is_finite() || !position.iter().all(|c| c.is_finite()) {
                    return Err(Infeasible::BadAction);
                }
                let p = Vec3::from_array(position);
                if !p.is_finite() || p.truncate().length() > 5.0 || p.z < 0.0 || p.z > 3.0 {
                    return Err(Infeasible::OutOfWorld);
                }
                let body = task.objects[object];
                let current = self.poses[body.index()];
                let (_, pitch, roll) = current.rotation.to_euler(EulerRot::ZYX);
                let goal = Pose::from_parts(p, Quat::from_euler(EulerRot::ZYX, yaw, pitch, roll));
                // The objects that move with the picked one (by object index), then their bodies.
                self.carried.clear();
                self.carried.push(object);
                let mut i = 0;
                while i < self.carried.len() {
                    let o = self.carried[i];
                    for j in 0..k {
                        if links >> (o * k + j) & 1 == 1 && !self.carried.contains(&j) && (task.carry == Carry::Component || o == object) {
                            self.carried.push(j);
                        }
                    }
                    i += 1;
                }
                self.moved.clear();
                self.moved.extend(self.carried.iter().map(|&o| task.objects[o]));
                let delta = goal * current.inverse();
                let query = FeasibilityQuery {
                    task: &task,
                    poses: &self.poses,
                    action,
                    target: Some((body, goal)),
                    moved: &self.moved,
                    contact: None,
                    shapes: &self.shapes,
                };
                self.expander.check(&query, seed)?;
                for idx in 0..self.moved.len() {
                    let m = self.moved[idx];
                    let to = if m == body { goal } else { delta * self.poses[m.index()] };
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
                    let (ba, bb) = (task.objects[a], task.objects[b]);
                    let contact =
                        contact_point(&self.shapes[ba.index()], &self.poses[ba.index()], &self.shapes[bb.index()], &self.poses[bb.index()]);
                    let Some(contact) = contact else { return Err(Infeasible::NotTouching) };
                    let query = FeasibilityQuery {
                        task: &task,
                        poses: &self.poses,
                        action,
                        target: None,
                        moved: &[],
                        contact: Some(contact),
                        shapes: &self.shapes,
                    };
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
        self.mark_before_settle(links, untied);
        let mut evidence = Evidence::default();
        let mut steps = if let Some((target, surface)) = task.goal.launched() {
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
        obs.copy_from_slice(state.obs());
    }

    fn observe_before_settle(&self, state: &Self::State, obs: &mut [f32]) -> bool {
        obs.copy_from_slice(state.obs_before_settle());
        true
    }

    fn decode(&self, state: &Self::State, raw: &[f32]) -> Option<MacroAction> {
        self.task.decode(raw, state.untied)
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

/// A manipulation state is an engine snapshot (rapier's contact caches, islands, sleep timers),
/// which no stable encoding captures; a checkpoint rebuilds it instead by re-expanding each
/// node's action and seed from its parent, exact by the determinism the planner's plan replay
/// already relies on (`curio::checkpoint`).
impl<P: Physics, E: Expander> curio::StateCodec for ManipSim<P, E>
where
    P::Snapshot: 'static,
{
    fn state_storage(&self) -> curio::StateStorage {
        curio::StateStorage::Replayed
    }
}
