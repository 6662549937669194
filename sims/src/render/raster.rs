//! The renderer curio uses: a triangle rasteriser with a depth buffer, whose cost grows with the
//! scene's few hundred triangles and the pixels they cover rather than with pixels × parts, as a
//! ray per pixel's does.

use super::{CHANNELS, Camera, GROUND_EXTENT, Model, NEAR, RenderError, Rgb, SKY, ground_colour, image_bytes, shade};
use glam::{Vec2, Vec3};
use parry3d::math::Pose;

/// Per-pixel flag: the pixel shows a ground face (or nothing), so the grid pass colours it.
const GROUND_PIXEL: u8 = 1;

/// A vertex in camera coordinates: right, up, depth along the view direction.
type CamVertex = Vec3;

/// Draws a [`Model`] into RGB buffers of one size, reusing its depth buffer and scratch space
/// between frames (no allocation per frame once warm).
#[derive(Debug, Clone)]
pub struct Rasterizer {
    width: usize,
    height: usize,
    /// 1 / depth of the nearest surface drawn so far per pixel (0 = nothing).
    inv_depth: Vec<f32>,
    flags: Vec<u8>,
    /// Scratch: the current part's vertices in camera coordinates.
    cam: Vec<CamVertex>,
    /// The frame with only the ground groups ([`super::Group::ground`]: the floor and the other
    /// fixed bodies) drawn and the ground-and-sky pass done, and its inverse depths. Those
    /// groups stand still from frame to frame, so a frame starts as a copy of it and draws the
    /// moving groups over it: at 84×84 the floor covers every pixel, and drawing it and the
    /// ground under it was most of a frame's work.
    fixed: Vec<u8>,
    fixed_inv_depth: Vec<f32>,
    /// What `fixed` was drawn from: the model, the camera, the ground groups' poses in order.
    fixed_model: Option<(u64, Camera)>,
    fixed_poses: Vec<Pose>,
}

/// The ground plane z = 0 as one pixel's ray meets it.
#[derive(Debug, Clone, Copy, PartialEq)]
enum GroundTexel {
    /// The ray does not go down to z = 0.
    Miss,
    /// The ray meets z = 0 further than [`GROUND_EXTENT`] out along x or y: shown only where
    /// a ground face was drawn there.
    Beyond(Rgb),
    /// The ray meets z = 0 within [`GROUND_EXTENT`].
    Within(Rgb),
}

impl Rasterizer {
    /// A rasteriser for `width × height` images.
    pub fn new(width: usize, height: usize) -> Result<Rasterizer, RenderError> {
        let n = image_bytes(width, height)? / CHANNELS;
        Ok(Rasterizer {
            width,
            height,
            inv_depth: vec![0.0; n],
            flags: vec![0; n],
            cam: Vec::new(),
            fixed: vec![0; n * CHANNELS],
            fixed_inv_depth: vec![0.0; n],
            fixed_model: None,
            fixed_poses: Vec::new(),
        })
    }

    /// Image width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Bytes of one image (`width × height × 3`).
    pub fn image_len(&self) -> usize {
        self.width * self.height * CHANNELS
    }

    /// Draws `model` with group `g` at `poses[g]` as `camera` sees it into `out` (HWC RGB,
    /// [`Rasterizer::image_len`] bytes). Every byte of `out` is written: by a body, or from the
    /// frame of the ground groups alone, which is drawn again only when the model, the camera
    /// or one of those groups' poses differs from the last frame's. A ground group is drawn
    /// before every other group, so where two faces lie at exactly the same depth it is the one
    /// seen.
    pub fn render(&mut self, model: &Model, poses: &[Pose], camera: &Camera, out: &mut [u8]) -> Result<(), RenderError> {
        if out.len() != self.image_len() {
            return Err(RenderError::BufferSize { expected: self.image_len(), got: out.len() });
        }
        if poses.len() != model.len() {
            return Err(RenderError::PoseCount { expected: model.len(), got: poses.len() });
        }
        let (w, h) = (self.width as f32, self.height as f32);
        let f = h * 0.5 / camera.tan_half_fov;
        let view = View { camera: *camera, f, cx: w * 0.5, cy: h * 0.5, half_w: w * 0.5 / f, half_h: camera.tan_half_fov };
        if self.fixed_model != Some((model.id, *camera)) || !ground_poses(model, poses).eq(self.fixed_poses.iter()) {
            self.draw_fixed(model, poses, &view);
        }
        out.copy_from_slice(&self.fixed);
        self.inv_depth.copy_from_slice(&self.fixed_inv_depth);
        for (group, pose) in model.groups().iter().zip(poses) {
            if !group.ground {
                self.draw_group(&view, group, pose, out);
            }
        }
        Ok(())
    }

    /// Draws [`Rasterizer::fixed`]: the ground groups, then the ground and the sky on the
    /// pixels they leave to it.
    fn draw_fixed(&mut self, model: &Model, poses: &[Pose], view: &View) {
        self.inv_depth.fill(0.0);
        self.flags.fill(GROUND_PIXEL);
        let mut fixed = std::mem::take(&mut self.fixed);
        for (group, pose) in model.groups().iter().zip(poses) {
            if group.ground {
                self.draw_group(view, group, pose, &mut fixed);
            }
        }
        self.ground_pass(view, &mut fixed);
        self.fixed = fixed;
        self.fixed_inv_depth.copy_from_slice(&self.inv_depth);
        self.fixed_model = Some((model.id, view.camera));
        self.fixed_poses.clear();
        self.fixed_poses.extend(ground_poses(model, poses).copied());
    }

    /// Draws one group at `pose` into `out`, depth-tested against what is drawn.
    fn draw_group(&mut self, view: &View, group: &super::Group, pose: &Pose, out: &mut [u8]) {
        if !pose.is_finite() {
            // A blown-up body is not drawn rather than drawn anywhere.
            return;
        }
        let camera = &view.camera;
        for part in &group.parts {
            let world = *pose * part.local;
            let centre = view.to_cam(world.transform_point(part.mesh.centre));
            if !view.sphere_visible(centre, part.mesh.radius) {
                continue;
            }
            self.cam.clear();
            self.cam.extend(part.mesh.vertices.iter().map(|&v| view.to_cam(world.transform_point(v))));
            for (tri, &n_local) in part.mesh.triangles.iter().zip(&part.mesh.normals) {
                let n = world.rotation * n_local;
                let [a, b, c] = tri.map(|i| self.cam[i as usize]);
                // Back faces of a closed mesh are hidden by its front faces.
                let n_cam = Vec3::new(n.dot(camera.right), n.dot(camera.up), n.dot(camera.forward));
                if n_cam.dot(a) >= 0.0 {
                    continue;
                }
                let colour = shade(group.colour, n);
                // A ground face: an upward face of a grid group lying on z = 0.
                let ground = group.ground && n.z > 0.999 && world.transform_point(part.mesh.vertices[tri[0] as usize]).z.abs() < 1e-3;
                self.clipped_triangle(view, [a, b, c], colour, ground, out);
            }
        }
    }

    /// Clips a camera-space triangle against the near plane and draws what is left.
    fn clipped_triangle(&mut self, view: &View, tri: [CamVertex; 3], colour: Rgb, ground: bool, out: &mut [u8]) {
        let inside = tri.map(|v| v.z >= NEAR);
        if inside.iter().all(|&i| i) {
            self.triangle(view, tri, colour, ground, out);
            return;
        }
        if !inside.iter().any(|&i| i) {
            return;
        }
        // Sutherland–Hodgman against z = NEAR: at most four vertices remain.
        let mut poly = [Vec3::ZERO; 4];
        let mut n = 0;
        for i in 0..3 {
            let (p, q) = (tri[i], tri[(i + 1) % 3]);
            let (pin, qin) = (inside[i], inside[(i + 1) % 3]);
            if pin {
                poly[n] = p;
                n += 1;
            }
            if pin != qin {
                let t = (NEAR - p.z) / (q.z - p.z);
                poly[n] = p + (q - p) * t;
                n += 1;
            }
        }
        for k in 1..n.saturating_sub(1) {
            self.triangle(view, [poly[0], poly[k], poly[k + 1]], colour, ground, out);
        }
    }

    /// Fills the pixels whose centres lie in the projected triangle and are nearer than what the
    /// depth buffer holds.
    fn triangle(&mut self, view: &View, tri: [CamVertex; 3], colour: Rgb, ground: bool, out: &mut [u8]) {
        let s = tri.map(|v| view.project(v));
        let iz = tri.map(|v| 1.0 / v.z);
        let area = edge(s[0], s[1], s[2]);
        if area.is_nan() || area.abs() <= 1e-12 {
            return;
        }
        let (w, h) = (self.width as f32, self.height as f32);
        let lo = s[0].min(s[1]).min(s[2]);
        let hi = s[0].max(s[1]).max(s[2]);
        // Pixel centres sit at +0.5: columns x0..=x1 are those with a centre in [lo, hi].
        let x0 = (lo.x - 0.5).ceil().max(0.0);
        let x1 = (hi.x - 0.5).floor().min(w - 1.0);
        let y0 = (lo.y - 0.5).ceil().max(0.0);
        let y1 = (hi.y - 0.5).floor().min(h - 1.0);
        if x0 > x1 || y0 > y1 {
            return;
        }
        let inv_area = 1.0 / area;
        // Barycentric weights are affine in the pixel position: values at (x0, y) and steps.
        // Each is evaluated directly at a pixel's offset from x0 (not accumulated step by step),
        // so a row can be entered anywhere.
        let p0 = Vec2::new(x0 + 0.5, y0 + 0.5);
        let e = [edge(s[1], s[2], p0) * inv_area, edge(s[2], s[0], p0) * inv_area, edge(s[0], s[1], p0) * inv_area];
        let dx = [(s[1].y - s[2].y) * inv_area, (s[2].y - s[0].y) * inv_area, (s[0].y - s[1].y) * inv_area];
        let dy = [(s[2].x - s[1].x) * inv_area, (s[0].x - s[2].x) * inv_area, (s[1].x - s[0].x) * inv_area];
        let (x0, x1, y0, y1) = (x0 as usize, x1 as usize, y0 as usize, y1 as usize);
        let flag = if ground { GROUND_PIXEL } else { 0 };
        // Inverse depth is affine in the pixel position too.
        let dz = dx[0] * iz[0] + dx[1] * iz[1] + dx[2] * iz[2];
        for y in y0..=y1 {
            let o = (y - y0) as f32;
            let row = [e[0] + o * dy[0], e[1] + o * dy[1], e[2] + o * dy[2]];
            let at = |o: f32| [row[0] + o * dx[0], row[1] + o * dx[1], row[2] + o * dx[2]];
            let inside = |o: f32| {
                let b = at(o);
                b[0] >= 0.0 && b[1] >= 0.0 && b[2] >= 0.0
            };
            // Offsets from x0 are counted exactly (integers below 2^24), not converted per pixel.
            // Each weight is monotone along the row, so the pixels inside form one run: find
            // where it starts and ends, then fill it.
            let mut start = Self::row_entry(x0, x1, &row, &dx, at) - x0;
            let mut o = start as f32;
            let width = x1 - x0 + 1;
            while start < width && !inside(o) {
                start += 1;
                o += 1.0;
            }
            if start == width {
                continue;
            }
            let mut end = Self::run_end(start, width, &row, &dx, inside);
            while end < width && inside(end as f32) {
                end += 1;
            }
            let zr = row[0] * iz[0] + row[1] * iz[1] + row[2] * iz[2];
            let (lo, hi) = (y * self.width + x0 + start, y * self.width + x0 + end);
            let depth = &mut self.inv_depth[lo..hi];
            let flags = &mut self.flags[lo..hi];
            let pixels = out[lo * CHANNELS..hi * CHANNELS].chunks_exact_mut(CHANNELS);
            for ((d, f), px) in depth.iter_mut().zip(flags.iter_mut()).zip(pixels) {
                let z = zr + o * dz;
                o += 1.0;
                if z > *d {
                    *d = z;
                    *f = flag;
                    px.copy_from_slice(&colour);
                }
            }
        }
    }

    /// Where to start scanning a row of a triangle's bounding box: a column before which no pixel
    /// is inside, so the scan skips the row's empty lead (half the box for a triangle that
    /// halves it). A guess from the rising edges' zero crossings, one column early, is taken
    /// only if `at` proves it: a rising weight (`dx > 0`) negative just before the guess is
    /// negative at every column before it too. Otherwise the row is scanned from `x0`.
    #[inline]
    fn row_entry(x0: usize, x1: usize, row: &[f32; 3], dx: &[f32; 3], at: impl Fn(f32) -> [f32; 3]) -> usize {
        let mut lead = 0.0f32;
        for k in 0..3 {
            if dx[k] > 0.0 && row[k] < 0.0 {
                lead = lead.max(-row[k] / dx[k]);
            }
        }
        // `lead` is finite and non-negative here; `as` saturates anything absurd to the box.
        let guess = x0.saturating_add((lead as usize).saturating_sub(1)).min(x1);
        if guess == x0 {
            return x0;
        }
        let b = at((guess - 1 - x0) as f32);
        if (0..3).any(|k| dx[k] > 0.0 && b[k] < 0.0) { guess } else { x0 }
    }

    /// Where the run of inside pixels that starts at offset `start` (inside) of a `width`-pixel
    /// row ends, or a column before its end from which to scan on: a guess from the falling
    /// edges' zero crossings is taken when `inside` holds just before it, since the run is one
    /// interval; otherwise `start + 1`.
    #[inline]
    fn run_end(start: usize, width: usize, row: &[f32; 3], dx: &[f32; 3], inside: impl Fn(f32) -> bool) -> usize {
        let mut run = f32::INFINITY;
        for k in 0..3 {
            if dx[k] < 0.0 {
                run = run.min(row[k] / -dx[k]);
            }
        }
        // `run` is the last inside offset up to rounding; `as` saturates ∞ and the absurd.
        let guess = ((run.max(0.0) as usize).saturating_add(1)).clamp(start + 1, width);
        if inside((guess - 1) as f32) { guess } else { start + 1 }
    }

    /// Colours what no body covers: the ground, on pixels showing a ground face and on pixels
    /// showing nothing whose ray meets z = 0 within [`GROUND_EXTENT`] of the origin, and the
    /// sky on the other empty pixels. (A ground face whose pixel ray misses z = 0, at grazing
    /// angles, keeps the colour it was drawn in.)
    fn ground_pass(&mut self, view: &View, out: &mut [u8]) {
        let pixels = self.flags.iter().zip(&self.inv_depth).zip(out.chunks_exact_mut(CHANNELS)).enumerate();
        for (i, ((&flag, &inv_depth), px)) in pixels {
            if flag != GROUND_PIXEL {
                continue;
            }
            let empty = inv_depth == 0.0;
            let colour = match view.ground_at(i % self.width, i / self.width) {
                GroundTexel::Within(c) => c,
                GroundTexel::Beyond(c) if !empty => c,
                _ if empty => SKY,
                GroundTexel::Miss | GroundTexel::Beyond(_) => continue,
            };
            px.copy_from_slice(&colour);
        }
    }
}

/// The poses of `model`'s ground groups, in group order.
fn ground_poses<'a>(model: &'a Model, poses: &'a [Pose]) -> impl Iterator<Item = &'a Pose> {
    model.groups().iter().zip(poses).filter(|(g, _)| g.ground).map(|(_, p)| p)
}

/// A camera and image size, as the rasteriser projects with them.
struct View {
    camera: Camera,
    /// Focal length in pixels.
    f: f32,
    cx: f32,
    cy: f32,
    /// Half the image's width and height over the focal length (the frustum's side slopes).
    half_w: f32,
    half_h: f32,
}

impl View {
    /// What the ground plane shows at pixel `(x, y)`.
    fn ground_at(&self, x: usize, y: usize) -> GroundTexel {
        let cam = &self.camera;
        let eye = cam.eye;
        let dir = cam.forward + cam.up * ((self.cy - (y as f32 + 0.5)) / self.f) + cam.right * ((x as f32 + 0.5 - self.cx) / self.f);
        if dir.z >= 0.0 || eye.z <= 0.0 {
            return GroundTexel::Miss;
        }
        let t = -eye.z / dir.z;
        let p = eye + dir * t;
        // `t` is in units of the forward component of `dir`; the distance along the ray sets
        // how wide one pixel is on the ground.
        let colour = ground_colour(p, t * dir.length(), 1.0 / self.f);
        if p.x.abs() > GROUND_EXTENT || p.y.abs() > GROUND_EXTENT { GroundTexel::Beyond(colour) } else { GroundTexel::Within(colour) }
    }

    #[inline]
    fn to_cam(&self, p: Vec3) -> CamVertex {
        let d = p - self.camera.eye;
        Vec3::new(d.dot(self.camera.right), d.dot(self.camera.up), d.dot(self.camera.forward))
    }

    #[inline]
    fn project(&self, v: CamVertex) -> Vec2 {
        Vec2::new(self.cx + self.f * v.x / v.z, self.cy - self.f * v.y / v.z)
    }

    /// Whether a sphere (camera coordinates) may reach into the view frustum.
    fn sphere_visible(&self, c: CamVertex, r: f32) -> bool {
        if c.z + r < NEAR {
            return false;
        }
        // Distance to each side plane through the eye, whose inward normal is (∓1, 0, s) or
        // (0, ∓1, s) normalised.
        let side = |v: f32, s: f32| (v.abs() - s * c.z) / (1.0 + s * s).sqrt() <= r;
        side(c.x, self.half_w) && side(c.y, self.half_h)
    }
}

/// Twice the signed area of triangle (a, b, p).
#[inline]
fn edge(a: Vec2, b: Vec2, p: Vec2) -> f32 {
    (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
}
