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
///
/// Why not every object's pose, as the HER paper's block tasks do: these goals name no pose
/// (any block may be the top one, anywhere), so no goal vector in pose space stands for the task's
/// goal. A threshold statistic does, and relabelling it teaches what the task asks, one height
/// (distance, clearance) at a time. `goal_met(achieved_goal(s), desired_goal())` is
/// `goal_holds(s)` (up to the rounding of a shifted band's upper edge, which no settled state
/// lands on).
impl<P: Physics, E: Expander> curio::GoalConditioned for ManipSim<P, E>
where
    P::Snapshot: 'static,
{
    fn goal_dim(&self) -> usize {
        match &self.task.goal {
            Goal::SortedBands { bands } => bands.len(),
            Goal::AllNear { slots, .. } => 3 * slots.len(),
            Goal::Tower { .. } | Goal::Outside { .. } | Goal::Below { .. } | Goal::Launched { .. } => 1,
        }
    }

    fn achieved_goal(&self, state: &Self::State, out: &mut [f32]) {
        let o = &state.obs;
        let w = self.task.row_len();
        let z = |slot: usize| o[w * slot + 2];
        match &self.task.goal {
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
            Goal::Outside { slot, .. } => out[0] = o[w * slot].hypot(o[w * slot + 1]),
            Goal::Below { slot, .. } => out[0] = -z(*slot),
            Goal::AllNear { slots, .. } => {
                for (k, &s) in slots.iter().enumerate() {
                    out[3 * k..3 * k + 3].copy_from_slice(&o[w * s..w * s + 3]);
                }
            }
            Goal::Launched { .. } => out[0] = state.evidence.peak_gap,
        }
    }

    fn desired_goal(&self, out: &mut [f32]) {
        match &self.task.goal {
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
        }
    }

    fn goal_met(&self, achieved: &[f32], desired: &[f32]) -> bool {
        match &self.task.goal {
            Goal::SortedBands { bands } => bands.iter().zip(achieved.iter().zip(desired)).all(|(&(lo, hi), (&a, &d))| {
                // Closed bounds, so that a relabelled goal is met by the state that reached it.
                let (lo, hi) = (lo.next_up(), hi.next_down());
                let anchor = band_anchor(lo, hi);
                a >= d + (lo - anchor) && a <= d + (hi - anchor)
            }),
            Goal::AllNear { radius, .. } => achieved
                .chunks_exact(3)
                .zip(desired.chunks_exact(3))
                .all(|(a, d)| Vec3::from_slice(a).distance(Vec3::from_slice(d)) <= *radius),
            Goal::Tower { .. } | Goal::Outside { .. } | Goal::Below { .. } | Goal::Launched { .. } => achieved[0] >= desired[0],
        }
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
