//! The feasibility slot between decoding and execution: an [`Expander`] (the arm, or
//! [`Teleport`]) may veto a macro-action without changing anything else.

use super::{MacroAction, TaskSpec};
use crate::scene::{BodyId, BodyParts, Pose, penetration_depth};
use curio::Infeasible;
use glam::Vec3;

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
    /// For AddLink: where the two objects touch ([`crate::scene::contact_point`]).
    pub contact: Option<Vec3>,
    /// Every body's collision parts in its frame, indexed by [`BodyId`] (computed once per
    /// simulator, shared with the expander so no shape is built twice).
    pub shapes: &'a [BodyParts],
}

/// Turns a macro-action into motion or rejects it — the slot an arm (IK, RRT-Connect) fills.
/// Executing the motion itself is the teleport plus settle of [`ManipSim`].
pub trait Expander: Clone + Send {
    /// `Ok` if the macro-action can be executed; `seed` feeds any randomness (IK restarts).
    fn check(&mut self, query: &FeasibilityQuery<'_>, seed: u64) -> Result<(), Infeasible>;

    /// Whether body `body` (collision parts `shapes[body]`, at `poses[body]`; both indexed by
    /// [`BodyId`]) touches the robot where it rests between macro-actions (an arm at its home
    /// configuration). The paper's Block-Stack goal does not count a tower whose top block leans
    /// on the robot. Without a robot nothing touches it.
    fn touches_robot(&mut self, _shapes: &[BodyParts], _poses: &[Pose], _body: BodyId) -> bool {
        false
    }
}

/// No robot: every PickPlace is feasible (the released planning path, `detailed_gmp = False`)
/// except one into another body.
#[derive(Debug, Clone, Copy, Default)]
pub struct Teleport;

impl Expander for Teleport {
    /// A teleport has no motion that could be blocked; its one physical requirement is that no
    /// moved body lands more than [`super::MAX_TELEPORT_OVERLAP`] inside a body that stays.
    fn check(&mut self, q: &FeasibilityQuery<'_>, _seed: u64) -> Result<(), Infeasible> {
        let Some((body, goal)) = q.target else { return Ok(()) };
        let delta = goal * q.poses[body.index()].inverse();
        for &m in q.moved {
            let to = if m == body { goal } else { delta * q.poses[m.index()] };
            let inside = BodyId::all(q.poses.len()).filter(|b| !q.moved.contains(b)).any(|b| {
                penetration_depth(&q.shapes[m.index()], &to, &q.shapes[b.index()], &q.poses[b.index()]) > super::MAX_TELEPORT_OVERLAP
            });
            if inside {
                return Err(Infeasible::OutOfWorld);
            }
        }
        Ok(())
    }
}
