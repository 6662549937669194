//! Triangle meshes of the scene's shapes, built once per scene so a frame only transforms
//! vertices: parry's tessellations, re-wound outward so back faces can be culled.

use glam::Vec3;
use parry3d::shape::{Shape as ParryShape, SharedShape};

/// Segments around a ball, capsule or cylinder. 16 keeps a 640×480 ball round to the eye while
/// an 84×84 frame of a handful of bodies stays within its time budget.
const ROUND_SEGMENTS: u32 = 16;
/// Rings from pole to pole of a ball or a capsule's two caps.
const ROUND_RINGS: u32 = 8;

/// A closed convex triangle mesh in its part's frame, with one outward unit normal per triangle.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub vertices: Vec<Vec3>,
    /// Triangles as vertex indices, wound counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Outward unit normal of each triangle.
    pub normals: Vec<Vec3>,
    /// Centre of the bounding sphere.
    pub centre: Vec3,
    /// Radius of the bounding sphere.
    pub radius: f32,
}

impl Mesh {
    /// The mesh of a parry shape (cuboid, ball, capsule, cylinder, convex polyhedron); `None`
    /// for any other shape or a tessellation with no triangle.
    pub fn of_parry(shape: &SharedShape) -> Option<Mesh> {
        let s: &dyn ParryShape = &**shape;
        let (vertices, triangles) = if let Some(c) = s.as_cuboid() {
            c.to_trimesh()
        } else if let Some(b) = s.as_ball() {
            b.to_trimesh(ROUND_SEGMENTS, ROUND_RINGS)
        } else if let Some(c) = s.as_capsule() {
            c.to_trimesh(ROUND_SEGMENTS, ROUND_RINGS)
        } else if let Some(c) = s.as_cylinder() {
            c.to_trimesh(ROUND_SEGMENTS)
        } else if let Some(c) = s.as_convex_polyhedron() {
            c.to_trimesh()
        } else {
            return None;
        };
        Mesh::convex(vertices, triangles)
    }

    /// A mesh of a convex solid from any triangle soup of its surface: each triangle is turned to
    /// face away from the vertices' centroid (inside a convex solid), and degenerate triangles are
    /// dropped. `None` when no triangle is left or a vertex is not finite.
    pub fn convex(vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Option<Mesh> {
        if vertices.is_empty() || vertices.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let centroid = vertices.iter().copied().sum::<Vec3>() / vertices.len() as f32;
        let mut kept = Vec::with_capacity(triangles.len());
        let mut normals = Vec::with_capacity(triangles.len());
        for t in triangles {
            let get = |i: u32| vertices.get(i as usize).copied();
            let (Some(a), Some(b), Some(c)) = (get(t[0]), get(t[1]), get(t[2])) else { return None };
            let n = (b - a).cross(c - a);
            let len = n.length();
            // Pole triangles of parry's spheres collapse to zero area; they cover no pixel.
            if len.is_nan() || len <= 1e-12 {
                continue;
            }
            let n = n / len;
            if n.dot((a + b + c) / 3.0 - centroid) < 0.0 {
                kept.push([t[0], t[2], t[1]]);
                normals.push(-n);
            } else {
                kept.push(t);
                normals.push(n);
            }
        }
        if kept.is_empty() {
            return None;
        }
        let radius = vertices.iter().map(|v| v.distance(centroid)).fold(0.0f32, f32::max);
        Some(Mesh { vertices, triangles: kept, normals, centre: centroid, radius })
    }
}
