//! rapier3d behind curio-sims' physics trait: the default physics backend for curio's tasks.
//!
//! [`RapierWorld`] builds a [`Scene`] into rapier's sets and implements [`Physics`].
//! A snapshot is a clone of every rapier structure that carries simulation state (bodies,
//! colliders, impulse joints, islands, broad and narrow phase with their contact caches) plus
//! the adapter's link table; the multibody-joint and soft-body sets, always empty in curio's
//! scenes, are held once per world instead. Cloning those structures is what makes
//! restore-then-step bit-identical to having never left: contact warm-start impulses, sleep
//! timers and island layout all come back. A compact pose/velocity record restored into a
//! pristine world would be smaller, but it loses
//! the contact cache and sleep state, so a restored tower would be solved from a cold start
//! and a planned child would differ physically from "the same world continued"; and it would
//! still have to clone the pristine world's sets on every restore. The pipeline and CCD solver
//! are not part of a snapshot, but they are not pure workspaces either (they memoise joint
//! assembly under epoch counters that a restore rolls back), so a restore replaces them with
//! fresh ones, as rapier's own `snapshot_roundtrip` test restores into a fresh pipeline.
#![warn(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

use curio_sims::manip::ManipSim;
use curio_sims::physics::{Physics, PhysicsError, StepParams, Velocity};
use curio_sims::scene::{BodyId, BodyKind, FrictionCombine, JointId, JointKind, Pose, Scene};
use curio_sims::tasks::{TaskError, TaskOptions};
use rapier3d::prelude::*;
use std::sync::Arc;

pub use curio_sims;

pub mod run;

/// The state rapier needs to continue a simulation exactly (see the crate docs).
#[derive(Clone)]
pub struct Snapshot {
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    /// Run-time links: (body a, body b, joint), a < b.
    links: Vec<(u16, u16, ImpulseJointHandle)>,
    /// The scene's joints; `None` once removed.
    scene_joints: Vec<Option<ImpulseJointHandle>>,
}

/// A rapier world built from a [`Scene`].
pub struct RapierWorld {
    sets: Snapshot,
    /// The multibody-joint and soft-body sets a step needs, kept out of the snapshots: curio's
    /// scenes have neither (links are impulse joints), and what a step does to the empty sets
    /// (draining their wake-up, join and island-event queues) leaves them empty, so they carry
    /// nothing from one branch to another. Held once per world, they save every node of a tree
    /// ~4.8 KB of the ~24 KB a five-stack snapshot takes.
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    pipeline: PhysicsPipeline,
    ccd: CCDSolver,
    gravity: Vector,
    integration: IntegrationParameters,
    params: StepParams,
    handles: Arc<[RigidBodyHandle]>,
    dynamic: Arc<[bool]>,
}

impl Clone for RapierWorld {
    fn clone(&self) -> Self {
        Self {
            sets: self.sets.clone(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::default(),
            pipeline: PhysicsPipeline::new(),
            ccd: CCDSolver::new(),
            gravity: self.gravity,
            integration: self.integration,
            params: self.params,
            handles: Arc::clone(&self.handles),
            dynamic: Arc::clone(&self.dynamic),
        }
    }
}

impl RapierWorld {
    fn body(&self, b: BodyId) -> &RigidBody {
        &self.sets.bodies[self.handles[b.index()]]
    }

    fn body_mut(&mut self, b: BodyId) -> &mut RigidBody {
        &mut self.sets.bodies[self.handles[b.index()]]
    }

    /// Number of run-time links.
    pub fn link_count(&self) -> usize {
        self.sets.links.len()
    }

    /// The rapier body set (read-only, for renderers and tests).
    pub fn bodies(&self) -> &RigidBodySet {
        &self.sets.bodies
    }
}

/// The link table's key: `build` refuses scenes past `u16::MAX` bodies, so ids fit.
fn pair(a: BodyId, b: BodyId) -> (u16, u16) {
    let (a, b) = (a.0 as u16, b.0 as u16);
    if a < b { (a, b) } else { (b, a) }
}

impl Physics for RapierWorld {
    type Snapshot = Snapshot;

    fn build(scene: &Scene, params: StepParams) -> Result<Self, PhysicsError> {
        scene.validate()?;
        if !(params.dt.is_finite() && params.dt > 0.0 && params.dt <= 0.1) {
            return Err(PhysicsError::BadParams("dt must be in (0, 0.1] s"));
        }
        if params.solver_iterations == 0 || params.solver_iterations > 64 {
            return Err(PhysicsError::BadParams("solver iterations must be in 1..=64"));
        }
        if scene.bodies.len() > u16::MAX as usize {
            return Err(PhysicsError::BadParams("too many bodies"));
        }
        let combine = match scene.friction_combine {
            FrictionCombine::Multiply => CoefficientCombineRule::Multiply,
            FrictionCombine::Average => CoefficientCombineRule::Average,
        };
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut handles = Vec::with_capacity(scene.bodies.len());
        let mut dynamic = Vec::with_capacity(scene.bodies.len());
        for desc in &scene.bodies {
            let builder = match desc.kind {
                BodyKind::Fixed => RigidBodyBuilder::fixed(),
                BodyKind::Dynamic => RigidBodyBuilder::dynamic().linear_damping(desc.damping).angular_damping(desc.damping),
            };
            let h = bodies.insert(builder.pose(desc.pose));
            let volume: f32 = desc.parts.iter().map(|p| p.shape.volume()).sum();
            for part in &desc.parts {
                let shape = part.shape.to_parry().ok_or(PhysicsError::BadParams("degenerate shape"))?;
                let mut c = ColliderBuilder::new(shape)
                    .position(part.engine_local())
                    .friction(desc.material.friction)
                    .friction_combine_rule(combine)
                    .restitution(desc.material.restitution);
                if desc.kind == BodyKind::Dynamic {
                    c = c.density(desc.mass / volume.max(1e-12));
                }
                colliders.insert_with_parent(c, h, &mut bodies);
            }
            handles.push(h);
            dynamic.push(desc.kind == BodyKind::Dynamic);
        }
        let mut impulse_joints = ImpulseJointSet::new();
        let mut scene_joints = Vec::with_capacity(scene.joints.len());
        for j in &scene.joints {
            let (ha, hb) = (handles[j.a.index()], handles[j.b.index()]);
            let data: GenericJoint = match j.kind {
                JointKind::Hinge { axis, anchor_a, anchor_b, limits, friction_torque } => {
                    let mut r =
                        RevoluteJointBuilder::new(axis.normalize()).local_anchor1(anchor_a).local_anchor2(anchor_b).contacts_enabled(false);
                    if let Some(l) = limits {
                        r = r.limits(l);
                    }
                    if friction_torque > 0.0 {
                        // A velocity motor towards zero whose torque is capped acts as Coulomb
                        // friction in the pivot.
                        r = r.motor_velocity(0.0, 1.0e3).motor_max_force(friction_torque);
                    }
                    r.build().into()
                }
                JointKind::Rope { anchor_a, anchor_b, length } => {
                    RopeJointBuilder::new(length).local_anchor1(anchor_a).local_anchor2(anchor_b).build().into()
                }
                JointKind::Fixed { frame_a, frame_b } => {
                    FixedJointBuilder::new().local_frame1(frame_a).local_frame2(frame_b).build().into()
                }
            };
            scene_joints.push(Some(impulse_joints.insert(ha, hb, data, true)));
        }
        let integration =
            IntegrationParameters { dt: params.dt, num_solver_iterations: params.solver_iterations, ..IntegrationParameters::default() };
        Ok(Self {
            sets: Snapshot {
                islands: IslandManager::new(),
                broad_phase: DefaultBroadPhase::default(),
                narrow_phase: NarrowPhase::new(),
                bodies,
                colliders,
                impulse_joints,
                links: Vec::new(),
                scene_joints,
            },
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::default(),
            pipeline: PhysicsPipeline::new(),
            ccd: CCDSolver::new(),
            gravity: scene.gravity,
            integration,
            params,
            handles: handles.into(),
            dynamic: dynamic.into(),
        })
    }

    fn params(&self) -> StepParams {
        self.params
    }

    fn body_count(&self) -> usize {
        self.handles.len()
    }

    fn is_dynamic(&self, body: BodyId) -> bool {
        self.dynamic[body.index()]
    }

    fn pose(&self, body: BodyId) -> Pose {
        *self.body(body).position()
    }

    fn set_pose(&mut self, body: BodyId, pose: Pose) {
        self.body_mut(body).set_position(pose, true);
    }

    fn velocity(&self, body: BodyId) -> Velocity {
        let b = self.body(body);
        Velocity { linear: b.linvel(), angular: b.angvel() }
    }

    fn set_velocity(&mut self, body: BodyId, v: Velocity) {
        let b = self.body_mut(body);
        b.set_linvel(v.linear, true);
        b.set_angvel(v.angular, true);
    }

    fn wake_all(&mut self) {
        for i in 0..self.handles.len() {
            if self.dynamic[i] {
                self.sets.bodies[self.handles[i]].wake_up(true);
            }
        }
    }

    fn add_link(&mut self, a: BodyId, b: BodyId) -> Result<(), PhysicsError> {
        let n = self.handles.len();
        if a.index() >= n || b.index() >= n || a == b || !self.dynamic[a.index()] || !self.dynamic[b.index()] || self.has_link(a, b) {
            return Err(PhysicsError::BadLink(a, b));
        }
        let (pa, pb) = (self.pose(a), self.pose(b));
        let joint = FixedJointBuilder::new().local_frame1(pa.inv_mul(&pb)).local_frame2(Pose::IDENTITY).contacts_enabled(false);
        let h = self.sets.impulse_joints.insert(self.handles[a.index()], self.handles[b.index()], joint, true);
        let (x, y) = pair(a, b);
        self.sets.links.push((x, y, h));
        Ok(())
    }

    fn remove_link(&mut self, a: BodyId, b: BodyId) -> bool {
        let key = pair(a, b);
        match self.sets.links.iter().position(|&(x, y, _)| (x, y) == key) {
            Some(i) => {
                let (_, _, h) = self.sets.links.remove(i);
                self.sets.impulse_joints.remove(h, true);
                true
            }
            None => false,
        }
    }

    fn has_link(&self, a: BodyId, b: BodyId) -> bool {
        let key = pair(a, b);
        self.sets.links.iter().any(|&(x, y, _)| (x, y) == key)
    }

    fn remove_joint(&mut self, joint: JointId) -> bool {
        match self.sets.scene_joints.get_mut(joint.index()).and_then(Option::take) {
            Some(h) => {
                self.sets.impulse_joints.remove(h, true);
                true
            }
            None => false,
        }
    }

    fn has_joint(&self, joint: JointId) -> bool {
        self.sets.scene_joints.get(joint.index()).is_some_and(Option::is_some)
    }

    fn step(&mut self) {
        let s = &mut self.sets;
        self.pipeline.step(
            self.gravity,
            &self.integration,
            &mut s.islands,
            &mut s.broad_phase,
            &mut s.narrow_phase,
            &mut s.bodies,
            &mut s.colliders,
            &mut s.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
    }

    fn snapshot(&self) -> Snapshot {
        self.sets.clone()
    }

    fn restore(&mut self, snapshot: &Snapshot) {
        self.sets.clone_from(snapshot);
        // The pipeline is not a pure workspace: it memoises the joint selection and the
        // solver's joint assembly (builders holding copies of each joint's frames) under the
        // islands' active-set epoch and the joint set's assembly epoch. Those counters live in
        // the sets and go back with them, so after a restore they repeat values the pipeline
        // cached for another branch, and a link made there would be solved in place of this
        // state's link (Bookshelf plans failed to replay: `ReplayDiverged`). rapier has no
        // public way to drop those memos, so the pipeline starts fresh, as a cloned world's
        // does; the CCD solver's cache is keyed on a flag in the sets too.
        self.pipeline = PhysicsPipeline::new();
        self.ccd = CCDSolver::new();
    }

    fn distance(&self, a: BodyId, b: BodyId) -> f32 {
        let (ba, bb) = (self.body(a), self.body(b));
        let mut best = f32::INFINITY;
        for &ca in ba.colliders() {
            let ca = &self.sets.colliders[ca];
            let pa = *ba.position() * ca.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
            for &cb in bb.colliders() {
                let cb = &self.sets.colliders[cb];
                let pb = *bb.position() * cb.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
                if let Ok(d) = rapier3d::parry::query::distance(&pa, ca.shape(), &pb, cb.shape()) {
                    best = best.min(d.distance);
                }
            }
        }
        best
    }
}

/// A task on rapier with no robot: implements [`curio::Simulator`] and `Clone`.
pub type RapierSim = ManipSim<RapierWorld>;

/// Builds task `task` (a name from [`curio_sims::tasks()`]) on rapier.
pub fn build(task: &str, options: &TaskOptions) -> Result<RapierSim, TaskError> {
    RapierSim::new(curio_sims::task_spec(task, options)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use curio::{Outcome, Simulator};

    impl RapierWorld {
        fn kept_sets_are_empty(&self) -> bool {
            self.multibody_joints.iter().next().is_none() && self.soft_bodies.is_empty()
        }
    }

    /// What keeping the multibody-joint and soft-body sets out of the snapshots rests on: no
    /// scene puts anything into them, links and ties included, on any branch of a search.
    #[test]
    fn the_sets_kept_out_of_snapshots_stay_empty_through_links_unties_and_restores() {
        for task in ["bookshelf", "launch-block", "push-away"] {
            let mut sim = build(task, &TaskOptions::default()).expect("the task builds");
            let a = sim.spec().action_dim;
            let mut rng = curio::rng::stream(5, 5);
            let mut states = vec![sim.start_state(5).expect("a start state")];
            for i in 0..300u64 {
                let parent = states[(i as usize * 7) % states.len()].clone();
                let raw: Vec<f32> = (0..a).map(|_| curio::rng::uniform_f32(&mut rng, -2.0, 2.0)).collect();
                let m = sim.decode(&parent, &raw).expect("a finite raw action decodes");
                if let Outcome::Child(c) = sim.expand(&parent, &m, i) {
                    states.push(c);
                }
                assert!(sim.world().kept_sets_are_empty(), "{task}, sample {i}");
            }
            assert!(states.len() > 10, "{task}: {} children", states.len() - 1);
        }
    }
}
