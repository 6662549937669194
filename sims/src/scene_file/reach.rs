//! Whether the arm reaches the placement region, decided before planning: a region out of the
//! arm's reach makes every PickPlace sample infeasible, so the planner would spend its whole
//! budget to find nothing. Measured from the arm's own chain ([`Arm::reach`], [`Arm::base_anchor`]),
//! not a constant.

use super::error::{Locator, SceneFileError};
use crate::arm::Arm;
use crate::manip::{Reach, TaskSpec};
use glam::DVec3;
use std::path::Path;

/// How far the placement region lies from the arm's shoulder (the pivot its reach is measured
/// from), against how far the arm reaches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacementReach {
    /// The arm's reach bound, m ([`Arm::reach`]: the sum of its link offsets after the shoulder
    /// and the tool; nothing farther is reachable).
    pub reach: f64,
    /// Distance from the shoulder to the region's nearest point, m.
    pub nearest: f64,
    /// Distance from the shoulder to the region's farthest point, m.
    pub farthest: f64,
}

impl PlacementReach {
    /// No point of the region is within reach.
    pub fn none_reachable(&self) -> bool {
        self.nearest > self.reach
    }

    /// Some point of the region is out of reach.
    pub fn partly_unreachable(&self) -> bool {
        self.farthest > self.reach
    }
}

/// The distances from `anchor` to the placement region of `reach` — radius `[r0, r1]` about the
/// vertical through the origin at any bearing, heights `[h0, h1]` clipped to `z_clip` — against
/// the reach bound `bound`. The region is an annulus times an interval, so the nearest and
/// farthest points combine the nearest (farthest) horizontal and vertical distances.
pub fn placement_reach(reach: &Reach, anchor: DVec3, bound: f64) -> PlacementReach {
    let [r0, r1] = reach.radius.map(f64::from);
    let clip = f64::from(reach.z_clip);
    let [h0, h1] = reach.height.map(|h| f64::from(h).min(clip));
    let d = anchor.x.hypot(anchor.y);
    let near_h = (r0 - d).max(d - r1).max(0.0);
    let far_h = d + r1;
    let near_v = if (h0..=h1).contains(&anchor.z) { 0.0 } else { (anchor.z - h0).abs().min((anchor.z - h1).abs()) };
    let far_v = (anchor.z - h0).abs().max((anchor.z - h1).abs());
    PlacementReach { reach: bound, nearest: near_h.hypot(near_v), farthest: far_h.hypot(far_v) }
}

/// Checks that `arm` reaches the placement region of `spec`, loaded from the scene file `text`
/// (read from `origin`): an error naming `placement.radius` when no point of the region is within
/// the arm's reach (every PickPlace would be infeasible), `Ok(Some(warning))` when part of it is
/// out of reach (PickPlace samples there are infeasible, so planning is slower), `Ok(None)` when
/// all of it is within the bound. The bound is an upper one, so an error is certain; a region
/// within it may still hold poses IK cannot solve.
pub fn check_reach(text: &str, origin: &Path, spec: &TaskSpec, arm: &Arm) -> Result<Option<SceneFileError>, SceneFileError> {
    let file = super::parse_scene(text, origin)?;
    let name = origin.display().to_string();
    let loc = Locator::new(&name, text);
    let anchor = arm.base_anchor();
    let r = placement_reach(&spec.reach, anchor, arm.reach());
    let (span, key) = match (&file.placement, &file.robot) {
        (Some(p), _) => (p.get_ref().radius.span(), "placement.radius"),
        (None, Some(robot)) => (robot.span(), "placement"),
        (None, None) => (0..0, "placement"),
    };
    let region = format!(
        "the placement region (radius [{}, {}] m, height [{}, {}] m)",
        spec.reach.radius[0], spec.reach.radius[1], spec.reach.height[0], spec.reach.height[1]
    );
    let arm_says =
        format!("the arm reaches at most {:.3} m from its shoulder at [{:.3}, {:.3}, {:.3}]", r.reach, anchor.x, anchor.y, anchor.z);
    if r.none_reachable() {
        return Err(loc.at(span, key, format!("{arm_says}, but {region} is {:.3} m away at its nearest", r.nearest)));
    }
    if r.partly_unreachable() {
        return Ok(Some(loc.at(
            span,
            key,
            format!("{arm_says}; {region} extends to {:.3} m, so PickPlace targets beyond the reach are infeasible samples", r.farthest),
        )));
    }
    Ok(None)
}
