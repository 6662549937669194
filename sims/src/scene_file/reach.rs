//! Whether the arm reaches the placement region and the objects' start regions, decided before
//! planning: a placement region out of the arm's reach makes every PickPlace sample infeasible,
//! and an object starting out of reach can never be picked, so the planner would spend its whole
//! budget to find nothing. Measured from the arm's own chain ([`Arm::reach`],
//! [`Arm::base_anchor`], both where the task's base stands), not a constant.

use super::error::{Locator, SceneFileError};
use super::format::SceneFile;
use crate::arm::Arm;
use crate::manip::{ObjectStart, Reach, StartRegion, TaskSpec};
use glam::{DVec2, DVec3};
use std::f64::consts::{PI, TAU};
use std::ops::Range;
use std::path::Path;

/// How far a region lies from the arm's shoulder (the pivot its reach is measured from), against
/// how far the arm reaches.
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
/// vertical through `centre` (the task's base, [`TaskSpec::base_xy`]) at any bearing, heights
/// `[h0, h1]` clipped to `z_clip` — against the reach bound `bound`. The region is an annulus
/// times an interval, so the nearest and farthest points combine the nearest (farthest)
/// horizontal and vertical distances.
pub fn placement_reach(reach: &Reach, centre: [f64; 2], anchor: DVec3, bound: f64) -> PlacementReach {
    let [r0, r1] = reach.radius.map(f64::from);
    let clip = f64::from(reach.z_clip);
    let [h0, h1] = reach.height.map(|h| f64::from(h).min(clip));
    let (near_h, far_h) = annulus_distances(anchor.truncate() - DVec2::from_array(centre), [r0, r1], [-PI, PI]);
    let near_v = if (h0..=h1).contains(&anchor.z) { 0.0 } else { (anchor.z - h0).abs().min((anchor.z - h1).abs()) };
    let far_v = (anchor.z - h0).abs().max((anchor.z - h1).abs());
    PlacementReach { reach: bound, nearest: near_h.hypot(near_v), farthest: far_h.hypot(far_v) }
}

/// The distances from `anchor` to the points object `i` of `spec` may start at — its region
/// (the placement annulus, an annulus sector about the base, or a box) at its start height, or
/// its fixed pose — against `bound`, the arm's reach plus the object's bounding radius (the tool
/// closes on the object's surface, not its centre, so an object is out of reach only when even
/// the nearest of its points is).
pub fn start_reach(spec: &TaskSpec, i: usize, anchor: DVec3, bound: f64) -> PlacementReach {
    let [cx, cy] = spec.base_xy().map(f64::from);
    let rel = anchor.truncate() - DVec2::new(cx, cy);
    let (near_h, far_h, z) = match spec.object_start(i) {
        ObjectStart::Fixed(p) => {
            let d = (p.translation.as_dvec3() - anchor).truncate().length();
            (d, d, f64::from(p.translation.z))
        }
        ObjectStart::Sampled { region, .. } => {
            let z = f64::from(spec.start_z[i]);
            let (near, far) = match region {
                StartRegion::Placement => annulus_distances(rel, spec.reach.radius.map(f64::from), [-PI, PI]),
                StartRegion::Annulus { radius, bearing } => annulus_distances(rel, radius.map(f64::from), bearing.map(f64::from)),
                StartRegion::Rect { min, max } => {
                    let (lo, hi) = (DVec2::new(min[0].into(), min[1].into()), DVec2::new(max[0].into(), max[1].into()));
                    let p = anchor.truncate();
                    let near = (lo - p).max(p - hi).max(DVec2::ZERO).length();
                    let far = (p - lo).abs().max((p - hi).abs()).length();
                    (near, far)
                }
            };
            (near, far, z)
        }
    };
    let dz = z - anchor.z;
    PlacementReach { reach: bound, nearest: near_h.hypot(dz), farthest: far_h.hypot(dz) }
}

/// Nearest and farthest distance from `p` (relative to the centre) to the annulus sector of radii
/// `[r0, r1]` and bearings `[b0, b1]` (rad; a span of 2π or more is the whole annulus). Exact: the
/// nearest point is straight out along `p`'s bearing when that bearing is in the sector, else on
/// one of the two straight edges; the farthest is on the outer arc opposite `p` when that bearing
/// is in the sector, else a corner (distance is convex, so its maximum is at an extreme point).
fn annulus_distances(p: DVec2, [r0, r1]: [f64; 2], [b0, b1]: [f64; 2]) -> (f64, f64) {
    let rho = p.length();
    let radial = (r0 - rho).max(rho - r1).max(0.0);
    if b1 - b0 >= TAU {
        return (radial, rho + r1);
    }
    if rho < 1e-12 {
        return (r0, r1);
    }
    let phi = p.y.atan2(p.x);
    let within = |theta: f64| (theta - b0).rem_euclid(TAU) <= b1 - b0;
    let dir = |b: f64| DVec2::new(b.cos(), b.sin());
    let to_edge = |b: f64| {
        let (a, e) = (dir(b) * r0, dir(b) * r1);
        let t = ((p - a).dot(e - a) / (e - a).length_squared().max(1e-300)).clamp(0.0, 1.0);
        (a + (e - a) * t - p).length()
    };
    let near = if within(phi) { radial } else { to_edge(b0).min(to_edge(b1)) };
    let corners = [dir(b0) * r0, dir(b1) * r0, dir(b0) * r1, dir(b1) * r1].map(|c| (c - p).length());
    let mut far = corners.into_iter().fold(0.0, f64::max);
    if within(phi + PI) {
        far = far.max(rho + r1);
    }
    (near, far)
}

/// The farthest any point of body `id`'s parts is from its origin, m.
fn bounding_radius(spec: &TaskSpec, id: crate::scene::BodyId) -> f64 {
    spec.scene.bodies[id.index()]
        .parts
        .iter()
        .filter_map(|p| {
            let s = p.shape.to_parry()?;
            let sphere = s.compute_bounding_sphere(&p.engine_local());
            Some(f64::from(sphere.center.length() + sphere.radius))
        })
        .fold(0.0, f64::max)
}

/// Checks that `arm` reaches the placement region of `spec` and every object's start region,
/// `spec` loaded from the scene file `text` (read from `origin`): an error naming
/// `placement.radius` when no point of the placement region is within the arm's reach (every
/// PickPlace would be infeasible), an error naming the object's `start.objects.NAME` key (or
/// `start.z` for an object on the default placement annulus) when no point it may start at is
/// (it could never be picked); the warnings, one per region part of which is out of reach
/// (samples there are infeasible, so planning is slower), when all is reachable somewhere. The
/// bound is an upper one, so an error is certain; a region within it may still hold poses IK
/// cannot solve.
pub fn check_reach(text: &str, origin: &Path, spec: &TaskSpec, arm: &Arm) -> Result<Vec<SceneFileError>, SceneFileError> {
    let file = super::parse_scene(text, origin)?;
    let name = origin.display().to_string();
    let loc = Locator::new(&name, text);
    let anchor = arm.base_anchor();
    let centre = spec.base_xy().map(f64::from);
    let r = placement_reach(&spec.reach, centre, anchor, arm.reach());
    let (span, key) = match (&file.placement, &file.robot) {
        (Some(p), _) => (p.get_ref().radius.span(), "placement.radius".to_string()),
        (None, Some(robot)) => (robot.span(), "placement".to_string()),
        (None, None) => (0..0, "placement".to_string()),
    };
    let region = format!(
        "the placement region (radius [{}, {}] m about the base at [{}, {}], height [{}, {}] m)",
        spec.reach.radius[0], spec.reach.radius[1], centre[0], centre[1], spec.reach.height[0], spec.reach.height[1]
    );
    let arm_says =
        format!("the arm reaches at most {:.3} m from its shoulder at [{:.3}, {:.3}, {:.3}]", r.reach, anchor.x, anchor.y, anchor.z);
    if r.none_reachable() {
        return Err(loc.at(span, key, format!("{arm_says}, but {region} is {:.3} m away at its nearest", r.nearest)));
    }
    let mut warnings = vec![];
    // Objects starting on the placement annulus that is itself partly out of reach: said once, in
    // the annulus's warning, rather than once more per object.
    let mut on_annulus = vec![];
    for (i, &id) in spec.objects.iter().enumerate() {
        let object = &spec.scene.bodies[id.index()].name;
        let radius = bounding_radius(spec, id);
        let s = start_reach(spec, i, anchor, arm.reach() + radius);
        let (span, key, what) = start_place(&file, spec, i, object);
        let arm_says = format!(
            "the arm reaches at most {:.3} m from its shoulder at [{:.3}, {:.3}, {:.3}] (with the object's {:.3} m radius)",
            s.reach, anchor.x, anchor.y, anchor.z, radius
        );
        if s.none_reachable() {
            return Err(loc.at(
                span,
                key,
                format!("{arm_says}, but '{object}' starts {what}, {:.3} m away at its nearest, so it can never be picked", s.nearest),
            ));
        }
        let placement_start = matches!(spec.object_start(i), ObjectStart::Sampled { region: StartRegion::Placement, .. });
        if s.partly_unreachable() && placement_start && r.partly_unreachable() {
            on_annulus.push(format!("'{object}'"));
        } else if s.partly_unreachable() {
            warnings.push(loc.at(
                span,
                key,
                format!("{arm_says}; '{object}' starts {what}, up to {:.3} m away, so some start states leave it out of reach", s.farthest),
            ));
        }
    }
    if r.partly_unreachable() {
        let starts = if on_annulus.is_empty() {
            String::new()
        } else {
            format!(", and {} start on it, so some start states leave them out of reach", on_annulus.join(", "))
        };
        let message = format!(
            "{arm_says}; {region} extends to {:.3} m, so PickPlace targets beyond the reach are infeasible samples{starts}",
            r.farthest
        );
        warnings.insert(0, loc.at(span, key, message));
    }
    Ok(warnings)
}

/// Where object `i`'s start is written in the file (span and key) and how it is described.
fn start_place(file: &SceneFile, spec: &TaskSpec, i: usize, object: &str) -> (Range<usize>, String, String) {
    let at_z = format!("at z = {} m", spec.start_z[i]);
    let Some(entry) = file.start.get_ref().objects.get(object) else {
        return (file.start.get_ref().z.span(), "start.z".into(), format!("on the placement annulus {at_z}"));
    };
    let key = format!("start.objects.{object}");
    let e = entry.get_ref();
    match (&e.pose, &e.region) {
        (Some(p), _) => (p.span(), format!("{key}.pose"), "at its fixed pose".into()),
        (None, Some(r)) => (r.span(), format!("{key}.region"), format!("in its region {at_z}")),
        (None, None) => (entry.span(), key, format!("on the placement annulus {at_z}")),
    }
}
