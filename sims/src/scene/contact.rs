//! Distances and touching between bodies' parts: the one test of "these two objects touch"
//! (AddLink's feasibility, start-state rejection, the arm's contact point), kept apart from the
//! scene description it measures.

use super::BodyDesc;
use glam::Vec3;
use parry3d::math::Pose;
use parry3d::shape::SharedShape;

/// Distance at or below which two bodies count as touching (the released `getClosestPoints`
/// threshold, used for link feasibility and start-state rejection).
pub const TOUCH_DISTANCE: f32 = 1e-3;

/// The smallest distance between two bodies' parts at the given body poses (0 when they touch
/// or overlap; `f32::INFINITY` when no pair of shapes is supported by parry).
pub fn parts_distance(a: &[(SharedShape, Pose)], pose_a: &Pose, b: &[(SharedShape, Pose)], pose_b: &Pose) -> f32 {
    let mut best = f32::INFINITY;
    for (sa, la) in a {
        let pa = *pose_a * *la;
        for (sb, lb) in b {
            let pb = *pose_b * *lb;
            if let Ok(d) = parry3d::query::distance(&pa, sa.as_ref(), &pb, sb.as_ref()) {
                best = best.min(d.distance);
            }
        }
    }
    best
}

/// Where two shapes touch: the distance (≤ [`TOUCH_DISTANCE`]; negative when they overlap) and
/// the midpoint of their closest points, or `None` when they are farther apart or parry cannot
/// measure the pair. The one touching test of the crate: AddLink needs the objects to touch,
/// and the arm reaches for the point.
pub fn touch(pose_a: &Pose, a: &dyn parry3d::shape::Shape, pose_b: &Pose, b: &dyn parry3d::shape::Shape) -> Option<(f32, Vec3)> {
    match parry3d::query::contact(pose_a, a, pose_b, b, TOUCH_DISTANCE) {
        Ok(Some(c)) if c.dist <= TOUCH_DISTANCE => Some((c.dist, (c.point1 + c.point2) * 0.5)),
        _ => None,
    }
}

/// Where two bodies touch ([`touch`] over their closest pair of parts).
pub fn contact_point(a: &[(SharedShape, Pose)], pose_a: &Pose, b: &[(SharedShape, Pose)], pose_b: &Pose) -> Option<Vec3> {
    let mut best: Option<(f32, Vec3)> = None;
    for (sa, la) in a {
        for (sb, lb) in b {
            if let Some((d, p)) = touch(&(*pose_a * *la), sa.as_ref(), &(*pose_b * *lb), sb.as_ref())
                && best.is_none_or(|(bd, _)| d < bd)
            {
                best = Some((d, p));
            }
        }
    }
    best.map(|(_, p)| p)
}

/// A body's collision parts as parry shapes with their poses in the body frame.
pub type BodyParts = Vec<(SharedShape, Pose)>;

/// The parry shapes of a body with their engine-local poses (`None` if a part is degenerate).
pub fn body_shapes(body: &BodyDesc) -> Option<Vec<(SharedShape, Pose)>> {
    body.parts.iter().map(|p| p.shape.to_parry().map(|s| (s, p.engine_local()))).collect()
}

/// How deep two bodies' parts overlap at the given body poses (m; 0 when they do not overlap,
/// and for pairs of shapes parry cannot measure). A part whose centre (of its bounding box) lies
/// inside a part of the other body counts as infinitely deep: parry's contact query can fail on
/// nearly coincident shapes (two equal boxes a rounding error apart report no contact at all),
/// and a centre inside another body is the overlap this measures in any case.
pub fn penetration_depth(a: &[(SharedShape, Pose)], pose_a: &Pose, b: &[(SharedShape, Pose)], pose_b: &Pose) -> f32 {
    let mut deepest = 0.0f32;
    for (sa, la) in a {
        let pa = *pose_a * *la;
        for (sb, lb) in b {
            let pb = *pose_b * *lb;
            // The middle of each part's bounding box, not its frame's origin: a mesh may have
            // its origin on a face (a wedge's on its base, which rests on the floor).
            let (ca, cb) = (pa.transform_point(sa.compute_local_aabb().center()), pb.transform_point(sb.compute_local_aabb().center()));
            if sb.as_ref().contains_point(&pb, ca) || sa.as_ref().contains_point(&pa, cb) {
                return f32::INFINITY;
            }
            if let Ok(Some(c)) = parry3d::query::contact(&pa, sa.as_ref(), &pb, sb.as_ref(), 0.0) {
                deepest = deepest.max(-c.dist);
            }
        }
    }
    deepest
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Part, Shape};

    #[test]
    fn cylinder_axis_is_z() {
        let p = Part::new(Shape::Cylinder { half_height: 0.5, radius: 0.1 });
        let shapes = vec![(p.shape.to_parry().unwrap(), p.engine_local())];
        let ball = vec![(SharedShape::ball(0.01), Pose::IDENTITY)];
        // A point 0.45 m up the axis is inside; 0.45 m along y is outside.
        let inside = parts_distance(&shapes, &Pose::IDENTITY, &ball, &Pose::from_translation(Vec3::new(0.0, 0.0, 0.45)));
        let outside = parts_distance(&shapes, &Pose::IDENTITY, &ball, &Pose::from_translation(Vec3::new(0.0, 0.45, 0.0)));
        assert_eq!(inside, 0.0);
        assert!(outside > 0.3);
    }
}
