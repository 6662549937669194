//! Goals: the predicates a task is solved by, and the evidence (tower hold, launch height)
//! the world measures while it runs for the predicates that need more than final poses.

use super::{Expander, ManipSim, ManipState};
use crate::physics::Physics;
use crate::scene::BodyId;
use curio::Infeasible;
use glam::Vec3;
use serde::{Deserialize, Serialize};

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
    /// Object `slot`'s horizontal distance from the robot base's vertical
    /// ([`super::TaskSpec::base_xy`]) is at least `radius`.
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
    /// Every sub-goal holds (a scene file's `all-of`).
    AllOf(Vec<Goal>),
    /// At least one sub-goal holds (a scene file's `any-of`).
    AnyOf(Vec<Goal>),
}

/// How deeply `all-of`/`any-of` may nest: a combination of leaves is depth 1. Deeper trees say
/// nothing a flatter one cannot (∧ and ∨ over the same leaves), so a deep one is a typo.
pub const MAX_GOAL_DEPTH: usize = 4;

/// Why a goal cannot be measured as one [`Evidence`] holds it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GoalError {
    /// An `all-of`/`any-of` lists no sub-goal.
    #[error("an all-of/any-of goal needs at least one sub-goal")]
    Empty,
    /// Combinations nest deeper than [`MAX_GOAL_DEPTH`].
    #[error("all-of/any-of nest {depth} deep; at most {MAX_GOAL_DEPTH}")]
    TooDeep {
        /// The goal's depth.
        depth: usize,
    },
    /// Two leaves need evidence of the same kind (two `Tower` hold tests or two `Launched`
    /// peaks), which one [`Evidence`] measures for one leaf only.
    #[error("at most one {0} goal per goal (its evidence is measured once per settle)")]
    TwoEvidence(&'static str),
}

impl Goal {
    /// Calls `f` on every leaf (every goal that is not a combination), depth first.
    pub fn for_each_leaf<'a>(&'a self, f: &mut impl FnMut(&'a Goal)) {
        match self {
            Goal::AllOf(gs) | Goal::AnyOf(gs) => gs.iter().for_each(|g| g.for_each_leaf(f)),
            leaf => f(leaf),
        }
    }

    /// Nesting depth of combinations: 0 for a leaf.
    pub fn depth(&self) -> usize {
        match self {
            Goal::AllOf(gs) | Goal::AnyOf(gs) => 1 + gs.iter().map(Goal::depth).max().unwrap_or(0),
            _ => 0,
        }
    }

    /// The `Tower` leaf's height and hold time, if the goal has one: the hold test is run for it.
    pub fn tower(&self) -> Option<(f32, f32)> {
        let mut found = None;
        self.for_each_leaf(&mut |g| {
            if let (None, Goal::Tower { height, hold }) = (found, g) {
                found = Some((*height, *hold));
            }
        });
        found
    }

    /// The `Launched` leaf's target and surface, if the goal has one: the peak clearance is
    /// measured for it.
    pub fn launched(&self) -> Option<(BodyId, BodyId)> {
        let mut found = None;
        self.for_each_leaf(&mut |g| {
            if let (None, Goal::Launched { target, surface, .. }) = (found, g) {
                found = Some((*target, *surface));
            }
        });
        found
    }

    /// Checks what [`Evidence`] can measure: combinations non-empty and at most
    /// [`MAX_GOAL_DEPTH`] deep, at most one `Tower` and one `Launched` leaf.
    pub fn check(&self) -> Result<(), GoalError> {
        fn empty(g: &Goal) -> bool {
            match g {
                Goal::AllOf(gs) | Goal::AnyOf(gs) => gs.is_empty() || gs.iter().any(empty),
                _ => false,
            }
        }
        if empty(self) {
            return Err(GoalError::Empty);
        }
        let depth = self.depth();
        if depth > MAX_GOAL_DEPTH {
            return Err(GoalError::TooDeep { depth });
        }
        let (mut towers, mut launches) = (0, 0);
        self.for_each_leaf(&mut |g| match g {
            Goal::Tower { .. } => towers += 1,
            Goal::Launched { .. } => launches += 1,
            _ => {}
        });
        if towers > 1 {
            return Err(GoalError::TwoEvidence("above/tower"));
        }
        if launches > 1 {
            return Err(GoalError::TwoEvidence("launched"));
        }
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

impl<P: Physics, E: Expander> ManipSim<P, E> {
    pub(super) fn max_object_z(&self) -> f32 {
        self.task.objects.iter().map(|&b| self.world.pose(b).translation.z).fold(f32::NEG_INFINITY, f32::max)
    }

    /// Whether the highest movable object touches the robot at rest, at the live world's poses.
    pub(super) fn top_touches_robot(&mut self) -> bool {
        let task = &*self.task;
        let Some(&top) =
            task.objects.iter().max_by(|&&a, &&b| self.world.pose(a).translation.z.total_cmp(&self.world.pose(b).translation.z))
        else {
            return false;
        };
        self.poses.clear();
        for b in BodyId::all(self.world.body_count()) {
            self.poses.push(self.world.pose(b));
        }
        self.expander.touches_robot(&self.shapes, &self.poses, top)
    }

    /// Runs the tower hold test if the goal needs it and the tower is up.
    pub(super) fn measure_evidence(&mut self, mut evidence: Evidence) -> Result<(Evidence, u32), Infeasible> {
        let mut steps = 0;
        if let Some((height, hold)) = self.task.goal.tower() {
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

    /// Whether `state` satisfies the task's goal.
    pub fn goal_holds(&self, state: &ManipState<P::Snapshot>) -> bool {
        self.holds(&self.task.goal, state)
    }

    fn holds(&self, goal: &Goal, state: &ManipState<P::Snapshot>) -> bool {
        let o = &state.obs;
        let w = self.task.row_len();
        let z = |slot: usize| o[w * slot + 2];
        match goal {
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
            Goal::Outside { slot, radius } => {
                let [cx, cy] = self.task.base_xy();
                (o[w * slot] - cx).hypot(o[w * slot + 1] - cy) >= *radius
            }
            Goal::Below { slot, z: h } => z(*slot) < *h,
            Goal::AllNear { slots, point, radius } => {
                slots.iter().all(|&s| Vec3::new(o[w * s], o[w * s + 1], o[w * s + 2]).distance(*point) <= *radius)
            }
            Goal::Launched { gap, .. } => state.evidence.peak_gap >= *gap,
            Goal::AllOf(gs) => gs.iter().all(|g| self.holds(g, state)),
            Goal::AnyOf(gs) => gs.iter().any(|g| self.holds(g, state)),
        }
    }

    fn achieved(&self, goal: &Goal, state: &ManipState<P::Snapshot>, out: &mut [f32]) {
        let o = &state.obs;
        let w = self.task.row_len();
        let z = |slot: usize| o[w * slot + 2];
        match goal {
            Goal::SortedBands { bands } => {
                // The top `n` heights, ascending, by insertion into `out` (no scratch to sort).
                let n = bands.len();
                out[..n].fill(f32::NEG_INFINITY);
                for i in 0..self.task.k() {
                    let v = z(i);
                    if n == 0 || v.total_cmp(&out[0]).is_le() {
                        continue;
                    }
                    out[0] = v;
                    for r in 1..n {
                        if out[r - 1].total_cmp(&out[r]).is_gt() {
                            out.swap(r - 1, r);
                        }
                    }
                }
            }
            Goal::Tower { height, .. } => {
                let top = (0..self.task.k()).map(z).fold(f32::NEG_INFINITY, f32::max);
                let counts = state.evidence.held && !state.evidence.touches_robot;
                out[0] = if counts { top } else { top.min(*height) };
            }
            Goal::Outside { slot, .. } => {
                // `x - 0.0` is `x`: a base at the origin measures as before, bit for bit.
                let [cx, cy] = self.task.base_xy();
                out[0] = (o[w * slot] - cx).hypot(o[w * slot + 1] - cy);
            }
            Goal::Below { slot, .. } => out[0] = -z(*slot),
            Goal::AllNear { slots, .. } => {
                for (k, &s) in slots.iter().enumerate() {
                    out[3 * k..3 * k + 3].copy_from_slice(&o[w * s..w * s + 3]);
                }
            }
            Goal::Launched { .. } => out[0] = state.evidence.peak_gap,
            Goal::AllOf(gs) | Goal::AnyOf(gs) => {
                for (g, r) in slices(gs) {
                    self.achieved(g, state, &mut out[r]);
                }
            }
        }
    }
}

/// Length of `goal`'s goal vector: a combination's is its sub-goals' vectors one after another.
fn goal_dim(goal: &Goal) -> usize {
    match goal {
        Goal::SortedBands { bands } => bands.len(),
        Goal::AllNear { slots, .. } => 3 * slots.len(),
        Goal::Tower { .. } | Goal::Outside { .. } | Goal::Below { .. } | Goal::Launched { .. } => 1,
        Goal::AllOf(gs) | Goal::AnyOf(gs) => gs.iter().map(goal_dim).sum(),
    }
}

fn desired(goal: &Goal, out: &mut [f32]) {
    match goal {
        Goal::SortedBands { bands } => {
            for (g, &(lo, hi)) in out.iter_mut().zip(bands) {
                *g = band_anchor(lo.next_up(), hi.next_down());
            }
        }
        Goal::Tower { height, .. } => out[0] = height.next_up(),
        Goal::Outside { radius, .. } => out[0] = *radius,
        Goal::Below { z, .. } => out[0] = (-z).next_up(),
        Goal::AllNear { slots, point, .. } => {
            for k in 0..slots.len() {
                out[3 * k..3 * k + 3].copy_from_slice(&point.to_array());
            }
        }
        Goal::Launched { gap, .. } => out[0] = *gap,
        Goal::AllOf(gs) | Goal::AnyOf(gs) => {
            for (g, r) in slices(gs) {
                desired(g, &mut out[r]);
            }
        }
    }
}

/// A combination's sub-goals, each with the range of its slice of the goal vector.
fn slices(gs: &[Goal]) -> impl Iterator<Item = (&Goal, std::ops::Range<usize>)> {
    gs.iter().scan(0, |at, g| {
        let n = goal_dim(g);
        *at += n;
        Some((g, *at - n..*at))
    })
}

fn met(goal: &Goal, achieved: &[f32], desired: &[f32]) -> bool {
    match goal {
        Goal::SortedBands { bands } => bands.iter().zip(achieved.iter().zip(desired)).all(|(&(lo, hi), (&a, &d))| {
            // Closed bounds, so that a relabelled goal is met by the state that reached it.
            let (lo, hi) = (lo.next_up(), hi.next_down());
            let anchor = band_anchor(lo, hi);
            a >= d + (lo - anchor) && a <= d + (hi - anchor)
        }),
        Goal::AllNear { radius, .. } => {
            achieved.chunks_exact(3).zip(desired.chunks_exact(3)).all(|(a, d)| Vec3::from_slice(a).distance(Vec3::from_slice(d)) <= *radius)
        }
        Goal::Tower { .. } | Goal::Outside { .. } | Goal::Below { .. } | Goal::Launched { .. } => achieved[0] >= desired[0],
        Goal::AllOf(gs) => slices(gs).all(|(g, r)| met(g, &achieved[r.clone()], &desired[r])),
        Goal::AnyOf(gs) => slices(gs).any(|(g, r)| met(g, &achieved[r.clone()], &desired[r])),
    }
}

/// The goal space HER learns in is the goal predicate's own statistic, so that the task's goal
/// is one point of it and every state achieves another:
///
/// | goal | goal vector | met when |
/// |---|---|---|
/// | `Tower` | highest object's z, capped at the height unless the tower held clear of the robot | z ≥ the next float above the height |
/// | `SortedBands` | the highest `bands.len()` object heights, ascending | each within its band, bands shifted by the goal |
/// | `Outside` | the object's horizontal distance from the base | ≥ the radius |
/// | `Below` | minus the object's z | ≥ the next float above minus the height |
/// | `AllNear` | the listed objects' positions | each within the radius of its goal point |
/// | `Launched` | the peak clearance of the last settle | ≥ the gap |
/// | `AllOf` | the sub-goals' vectors, one after another | every sub-goal met on its slice |
/// | `AnyOf` | the sub-goals' vectors, one after another | some sub-goal met on its slice |
///
/// Why not every object's pose, as the HER paper's block tasks do: these goals name no pose
/// (any block may be the top one, anywhere), so no goal vector in pose space stands for the task's
/// goal. A threshold statistic does, and relabelling it teaches what the task asks, one height
/// (distance, clearance) at a time. `goal_met(achieved_goal(s), desired_goal())` is
/// `goal_holds(s)` (up to the rounding of a shifted band's upper edge, which no settled state
/// lands on), leaf by leaf and so for their conjunctions and disjunctions; and a goal vector meets
/// itself, for a combination because each of its slices does.
impl<P: Physics, E: Expander> curio::GoalConditioned for ManipSim<P, E>
where
    P::Snapshot: 'static,
{
    fn goal_dim(&self) -> usize {
        goal_dim(&self.task.goal)
    }

    fn achieved_goal(&self, state: &Self::State, out: &mut [f32]) {
        self.achieved(&self.task.goal, state, out);
    }

    fn desired_goal(&self, out: &mut [f32]) {
        desired(&self.task.goal, out);
    }

    fn goal_met(&self, achieved: &[f32], desired: &[f32]) -> bool {
        met(&self.task.goal, achieved, desired)
    }
}

/// The finite point a band's goal coordinate stands at, given the band's closed edges: its
/// lower edge, else its upper edge, else 0 (a band that admits every height).
fn band_anchor(lo: f32, hi: f32) -> f32 {
    if lo.is_finite() {
        lo
    } else if hi.is_finite() {
        hi
    } else {
        0.0
    }
}
