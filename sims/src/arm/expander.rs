//! The arm as a [`crate::Expander`]: plugs [`ArmPlanner`]'s PickPlace and link feasibility into
//! [`crate::ManipSim`] (`ManipSim::with_expander(task, ArmExpander::new(planner, &task)?)`).
//!
//! Every scene body is an obstacle through the collision parts the simulator built once
//! ([`crate::FeasibilityQuery::shapes`]); AddLink reaches for the contact point the simulator
//! found ([`crate::scene::contact_point`]).
//! A picked body is held as one [`HeldShape`]: exactly, when it is a single box, ball or
//! cylinder part; otherwise as the box bounding its parts in the body frame (an approximation
//! for grasping only — compound objects are rare in the tasks). Bodies carried along with the
//! picked one (linked objects) are left out of the obstacles but are not checked as held.
//!
//! The planner only needs a yes or no; [`plan_trajectories`] re-runs a found plan's checks with
//! their seeds to recover the joint motions for output (the checks are deterministic in the
//! seed, so these are the motions that made each step feasible).

use super::collision::{ArmWorld, WorldCapsule};
use super::feasibility::{ArmPlanner, PickPlacePlan};
use super::grasp::HeldShape;
use super::kinematics::Fk;
use crate::manip::{Expander, FeasibilityQuery, MacroAction, ManipSim, ManipState, TaskSpec};
use crate::physics::Physics;
use crate::scene::{BodyId, BodyParts, Shape, TOUCH_DISTANCE, body_shapes};
use curio::Infeasible;
use curio::{ReplayError, StepRecord};
use glam::{Quat, Vec3};
use parry3d::math::Pose;
use parry3d::shape::Capsule;
use serde::{Deserialize, Serialize};

/// A movable object as the gripper sees it: its shape and where that shape sits in the body.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Graspable {
    shape: HeldShape,
    local: Pose,
}

/// [`ArmPlanner`] behind the [`Expander`] interface, with the task's shapes prepared once.
#[derive(Debug, Clone)]
pub struct ArmExpander {
    planner: ArmPlanner,
    /// Per body: how it is held (`None` for bodies the arm never picks).
    held: Vec<Option<Graspable>>,
    world: ArmWorld,
    /// The arm's capsules at its home configuration, in the world frame.
    home_capsules: Vec<WorldCapsule>,
    /// Whether `check` keeps the motion it found in `last` (only while re-deriving a plan's
    /// trajectories: planning itself needs no copies).
    record: bool,
    last: Option<StepMotion>,
}

/// The arm motion that makes one plan step feasible, in joint space (radians, one value per
/// joint, [`super::Arm::dof`] long). Every motion starts and ends at the arm's home
/// configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum StepMotion {
    /// A PickPlace: home → pre-pick → pick, pick → … → place holding the object, place → …
    /// → home.
    PickPlace {
        /// Home to the pick configuration (empty-handed).
        approach: Vec<Vec<f32>>,
        /// Pick to place (holding the object).
        carry: Vec<Vec<f32>>,
        /// Place back to home (empty-handed).
        retreat: Vec<Vec<f32>>,
    },
    /// An AddLink: the configuration touching the objects' contact point, tool pointing down.
    Link {
        /// The contact point in the world.
        contact: [f32; 3],
        /// Joint values at the contact.
        q: Vec<f32>,
    },
}

impl StepMotion {
    fn from_pick_place(p: &PickPlacePlan) -> Self {
        let rows = |path: &curio::motion::Path| path.waypoints().map(<[f32]>::to_vec).collect();
        StepMotion::PickPlace { approach: rows(&p.approach), carry: rows(&p.carry), retreat: rows(&p.retreat) }
    }
}

/// Why a task cannot be given an arm.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ExpanderError {
    /// A body has a degenerate shape.
    #[error("body {0} has a degenerate shape")]
    BadShape(BodyId),
}

impl ArmExpander {
    /// An expander for `task` that checks feasibility with `planner`.
    pub fn new(planner: ArmPlanner, task: &TaskSpec) -> Result<Self, ExpanderError> {
        let bodies = &task.scene.bodies;
        let mut held = vec![None; bodies.len()];
        for &o in &task.objects {
            let body = &bodies[o.index()];
            let g = match body.parts.as_slice() {
                [p] if p.local == Pose::IDENTITY => match p.shape {
                    Shape::Cuboid { half_extents } => {
                        Some(Graspable { shape: HeldShape::Cuboid { half_extents }, local: p.engine_local() })
                    }
                    Shape::Ball { radius } => Some(Graspable { shape: HeldShape::Ball { radius }, local: p.engine_local() }),
                    Shape::Cylinder { half_height, radius } => {
                        Some(Graspable { shape: HeldShape::Cylinder { half_height, radius }, local: p.engine_local() })
                    }
                    _ => None,
                },
                _ => None,
            };
            let g = match g {
                Some(g) => g,
                None => {
                    // Box bounding every part, in the body frame.
                    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
                    for (s, local) in &body_shapes(body).ok_or(ExpanderError::BadShape(o))? {
                        let bb = s.compute_aabb(local);
                        lo = lo.min(bb.mins);
                        hi = hi.max(bb.maxs);
                    }
                    let half = (hi - lo) * 0.5;
                    if !(half.is_finite() && half.min_element() > 0.0) {
                        return Err(ExpanderError::BadShape(o));
                    }
                    Graspable { shape: HeldShape::Cuboid { half_extents: half }, local: Pose::from_parts((hi + lo) * 0.5, Quat::IDENTITY) }
                }
            };
            held[o.index()] = Some(g);
        }
        let arm = planner.arm();
        let mut fk = Fk::new(arm.chain());
        arm.chain().forward(arm.home(), &mut fk);
        let mut home_capsules = Vec::with_capacity(arm.collision().capsules().len());
        arm.collision().place_all(&fk, &mut home_capsules);
        Ok(Self { planner, held, world: ArmWorld::new(), home_capsules, record: false, last: None })
    }

    /// The planner (for its arm, budgets, and the last plan).
    pub fn planner(&mut self) -> &mut ArmPlanner {
        &mut self.planner
    }

    /// Fills `self.world` with every body's parts except those in `skip`, at `poses`.
    fn fill_world(&mut self, shapes: &[BodyParts], poses: &[Pose], skip: &[BodyId]) {
        self.world.clear();
        for ((b, parts), pose) in shapes.iter().enumerate().zip(poses) {
            if skip.contains(&BodyId(b as u32)) {
                continue;
            }
            for (s, local) in parts {
                // Poses come from the physics engine and are finite; a non-finite one is skipped
                // here and rejected by the planner's own input checks where it matters.
                let _ = self.world.push(s.clone(), *pose * *local);
            }
        }
    }
}

impl Expander for ArmExpander {
    fn check(&mut self, query: &FeasibilityQuery<'_>, seed: u64) -> Result<(), Infeasible> {
        match *query.action {
            MacroAction::PickPlace { .. } => {
                let Some((body, goal)) = query.target else { return Err(Infeasible::BadAction) };
                let (Some(g), Some(&from)) = (self.held.get(body.index()).copied().flatten(), query.poses.get(body.index())) else {
                    return Err(Infeasible::BadAction);
                };
                self.fill_world(query.shapes, query.poses, query.moved);
                let world = std::mem::take(&mut self.world);
                let record = self.record;
                let (from, goal) = (from * g.local, goal * g.local);
                let r = if record {
                    self.planner.plan_pick_place(&world, &g.shape, from, goal, seed).map(|plan| {
                        self.last = Some(StepMotion::from_pick_place(plan));
                    })
                } else {
                    self.planner.check_pick_place(&world, &g.shape, from, goal, seed)
                }
                .map_err(Infeasible::from);
                self.world = world;
                r
            }
            MacroAction::Link { a, b } => {
                let (Some(&ba), Some(&bb)) = (query.task.objects.get(a), query.task.objects.get(b)) else {
                    return Err(Infeasible::BadAction);
                };
                let Some(contact) = query.contact else { return Err(Infeasible::NotTouching) };
                self.fill_world(query.shapes, query.poses, &[ba, bb]);
                let world = std::mem::take(&mut self.world);
                let record = self.record;
                let r = match self.planner.can_reach(&world, contact, seed) {
                    Ok(q) => {
                        if record {
                            self.last = Some(StepMotion::Link { contact: contact.to_array(), q: q.to_vec() });
                        }
                        Ok(())
                    }
                    Err(e) => Err(Infeasible::from(e)),
                };
                self.world = world;
                r
            }
            // Untying a knot is not modelled as arm motion.
            MacroAction::Untie { .. } => Ok(()),
        }
    }

    /// Whether any of the arm's capsules at home is within [`TOUCH_DISTANCE`] of `body`.
    fn touches_robot(&mut self, shapes: &[BodyParts], poses: &[Pose], body: BodyId) -> bool {
        let (Some(parts), Some(&pose)) = (shapes.get(body.index()), poses.get(body.index())) else { return false };
        self.home_capsules.iter().any(|c| {
            let cap = Capsule::new(c.a, c.b, c.radius);
            parts.iter().any(|(s, local)| {
                // A shape pair parry cannot measure counts as touching: the goal must not pass
                // on an unchecked tower.
                parry3d::query::distance(&Pose::IDENTITY, &cap, &(pose * *local), &**s).map_or(true, |d| d.distance <= TOUCH_DISTANCE)
            })
        })
    }
}

/// Re-derives the arm motion of every step of a plan found on `sim` from `root`: each step's
/// raw action is decoded and expanded from its parent state with its seed, as the planner did
/// (the recorded macro-actions and states are checked on the way), and the motion the
/// feasibility check found is kept. Per step: the PickPlace or AddLink motion, or `None` where
/// the arm is not consulted (Untie, and RemoveLink of linked objects).
///
/// Deterministic: the same arguments give the same motions. What `sim` plans afterwards is
/// unchanged (recording is switched off again, also on error).
pub fn plan_trajectories<P: Physics>(
    sim: &mut ManipSim<P, ArmExpander>,
    root: &ManipState<P::Snapshot>,
    steps: &[StepRecord],
) -> Result<Vec<Option<StepMotion>>, ReplayError>
where
    P::Snapshot: 'static,
{
    sim.expander_mut().record = true;
    sim.expander_mut().last = None;
    let mut motions = Vec::with_capacity(steps.len());
    let replayed = curio::replay_records(sim, root.clone(), steps, |sim, _| motions.push(sim.expander_mut().last.take()));
    let ex = sim.expander_mut();
    ex.record = false;
    ex.last = None;
    replayed?;
    Ok(motions)
}
