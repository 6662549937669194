//! The same pictures as [`super::Rasterizer`] by casting one parry ray per pixel against the
//! exact shapes: the reference the rasteriser's tests compare against, and the baseline
//! `bench/benches/render.rs` times it against.

use super::{CHANNELS, Camera, GROUND_EXTENT, Model, RenderError, SKY, ground_colour, image_bytes, shade};
use parry3d::math::Pose;
use parry3d::query::Ray;

/// Draws `model` with group `g` at `poses[g]` as `camera` sees it into `out` (HWC RGB,
/// `width × height × 3` bytes), one ray per pixel centre.
pub fn render(model: &Model, poses: &[Pose], camera: &Camera, width: usize, height: usize, out: &mut [u8]) -> Result<(), RenderError> {
    let n = image_bytes(width, height)?;
    if out.len() != n {
        return Err(RenderError::BufferSize { expected: n, got: out.len() });
    }
    if poses.len() != model.len() {
        return Err(RenderError::PoseCount { expected: model.len(), got: poses.len() });
    }
    // Every part placed once per frame, with its bounding sphere to skip most rays cheaply.
    let mut placed = Vec::new();
    for (g, (group, pose)) in model.groups().iter().zip(poses).enumerate() {
        if !pose.is_finite() {
            continue;
        }
        for part in &group.parts {
            let world = *pose * part.local;
            placed.push((g, part, world, world.transform_point(part.mesh.centre)));
        }
    }
    let eye = camera.eye();
    let pixel_angle = 2.0 * camera.tan_half_fov / height as f32;
    for y in 0..height {
        for x in 0..width {
            let dir = camera.ray_dir(x as f32 + 0.5, y as f32 + 0.5, width, height).normalize();
            let ray = Ray::new(eye, dir);
            let mut best: Option<(f32, usize, glam::Vec3)> = None;
            for &(g, part, world, centre) in &placed {
                // Ray against the bounding sphere: skip parts it misses or that lie beyond the
                // best hit so far.
                let oc = centre - eye;
                let along = oc.dot(dir);
                let r = part.mesh.radius;
                if oc.length_squared() - along * along > r * r || best.is_some_and(|(t, ..)| along - r > t) {
                    continue;
                }
                let max = best.map_or(f32::MAX, |(t, ..)| t);
                if let Some(hit) = part.shape.cast_ray_and_get_normal(&world, &ray, max, true)
                    && best.is_none_or(|(t, ..)| hit.time_of_impact < t)
                {
                    best = Some((hit.time_of_impact, g, hit.normal));
                }
            }
            let px = &mut out[(y * width + x) * CHANNELS..][..CHANNELS];
            let ground_hit = (dir.z < 0.0 && eye.z > 0.0).then(|| -eye.z / dir.z);
            match best {
                Some((t, g, normal)) => {
                    let group = &model.groups()[g];
                    let p = eye + dir * t;
                    if group.ground && normal.z > 0.999 && p.z.abs() < 1e-3 {
                        px.copy_from_slice(&ground_colour(p, t, pixel_angle));
                    } else {
                        px.copy_from_slice(&shade(group.colour, normal));
                    }
                }
                None => match ground_hit {
                    Some(t) if (eye + dir * t).truncate().abs().max_element() <= GROUND_EXTENT => {
                        px.copy_from_slice(&ground_colour(eye + dir * t, t, pixel_angle));
                    }
                    _ => px.copy_from_slice(&SKY),
                },
            }
        }
    }
    Ok(())
}
