//! The arm as a [`crate::Expander`]: plugs [`ArmPlanner`]'s PickPlace and link feasibility into
//! [`crate::ManipSim`] (`ManipSim::with_expander(task, ArmExpander::new(planner, &task)?)`).
//!
//! Every scene body becomes obstacle shapes (its parts through [`crate::scene::body_shapes`]).
//! A picked body is held as one [`HeldShape`]: exactly, when it is a single box, ball or
//! cylinder part; otherwise as the box bounding its parts in the body frame (an approximation
//! for grasping only — compound objects are rare in the tasks). Bodies carried along with the
//! picked one (linked objects) are left out of the obstacles but are not checked as held.

use super::collision::ArmWorld;
use super::feasibility::ArmPlanner;
use super::grasp::HeldShape;
use crate::manip::{Expander, FeasibilityQuery, MacroAction, TaskSpec};
use crate::scene::{Shape, body_shapes};
use curio::Infeasible;
use glam::{Quat, Vec3};
use parry3d::math::Pose;
use parry3d::shape::SharedShape;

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
    /// Per body: its parry parts and their body-frame poses.
    parts: Vec<Vec<(SharedShape, Pose)>>,
    /// Per body: how it is held (`None` for bodies the arm never picks).
    held: Vec<Option<Graspable>>,
    world: ArmWorld,
}

/// Why a task cannot be given an arm.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ExpanderError {
    /// A body has a degenerate shape.
    #[error("body {0} has a degenerate shape")]
    BadShape(usize),
}

impl ArmExpander {
    /// An expander for `task` that checks feasibility with `planner`.
    pub fn new(planner: ArmPlanner, task: &TaskSpec) -> Result<Self, ExpanderError> {
        let bodies = &task.scene.bodies;
        let mut parts = Vec::with_capacity(bodies.len());
        let mut held = vec![None; bodies.len()];
        for (i, b) in bodies.iter().enumerate() {
            parts.push(body_shapes(b).ok_or(ExpanderError::BadShape(i))?);
        }
        for &o in &task.objects {
            let body = &bodies[o];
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
                    for (s, local) in &parts[o] {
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
            held[o] = Some(g);
        }
        Ok(Self { planner, parts, held, world: ArmWorld::new() })
    }

    /// The planner (for its arm, budgets, and the last plan).
    pub fn planner(&mut self) -> &mut ArmPlanner {
        &mut self.planner
    }

    /// Fills `self.world` with every body except those in `skip`, at `poses`.
    fn fill_world(&mut self, poses: &[Pose], skip: &[usize]) {
        self.world.clear();
        for (b, parts) in self.parts.iter().enumerate() {
            if skip.contains(&b) {
                continue;
            }
            let Some(pose) = poses.get(b) else { continue };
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
                let (Some(g), Some(&from)) = (self.held.get(body).copied().flatten(), query.poses.get(body)) else {
                    return Err(Infeasible::BadAction);
                };
                self.fill_world(query.poses, query.moved);
                let world = std::mem::take(&mut self.world);
                let r = self
                    .planner
                    .plan_pick_place(&world, &g.shape, from * g.local, goal * g.local, seed)
                    .map(|_| ())
                    .map_err(Infeasible::from);
                self.world = world;
                r
            }
            MacroAction::Link { a, b } => {
                let (Some(&ba), Some(&bb)) = (query.task.objects.get(a), query.task.objects.get(b)) else {
                    return Err(Infeasible::BadAction);
                };
                let (Some(&pa), Some(&pb)) = (query.poses.get(ba), query.poses.get(bb)) else { return Err(Infeasible::BadAction) };
                // The closest pair of parts gives the contact point the arm must reach.
                let tol = self.planner.config().touch_tolerance;
                let mut best: Option<(f32, Vec3)> = None;
                for (sa, la) in &self.parts[ba] {
                    for (sb, lb) in &self.parts[bb] {
                        let (wa, wb) = (pa * *la, pb * *lb);
                        if let Ok(Some(c)) = parry3d::query::contact(&wa, &**sa, &wb, &**sb, tol)
                            && best.is_none_or(|(d, _)| c.dist < d)
                        {
                            best = Some((c.dist, (c.point1 + c.point2) * 0.5));
                        }
                    }
                }
                let Some((_, contact)) = best else { return Err(Infeasible::NotTouching) };
                self.fill_world(query.poses, &[ba, bb]);
                let world = std::mem::take(&mut self.world);
                let r = self.planner.can_reach(&world, contact, seed).map(|_| ()).map_err(Infeasible::from);
                self.world = world;
                r
            }
            // Untying a knot is not modelled as arm motion.
            MacroAction::Untie { .. } => Ok(()),
        }
    }
}
