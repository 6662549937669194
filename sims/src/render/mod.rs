//! Pictures of a scene on the CPU, with no GPU and no system library: people judge a plan by
//! looking at it (`curio render`), and state-estimation curiosity learns from images.
//!
//! A [`Model`] holds the triangle meshes of a scene's bodies (and of an arm's links, [`ArmModel`]),
//! built once; a [`Rasterizer`] draws it from a [`Camera`] for one set of poses into a
//! caller-provided RGB buffer (row-major, `height × width × 3`, HWC): a flat colour per body with
//! Lambert shading from one light, on a ground with a grid. The same model, poses and camera give
//! the same bytes every time.
//!
//! [`ray::render`] draws the same pictures by casting one parry ray per pixel. It is kept as the
//! rasteriser's reference (the tests compare the two) and as its baseline in
//! `bench/benches/render.rs`, which times both at 84×84 and 640×480.
//!
//! Frames: z up, metres. The camera looks along `target − eye`; image x grows to the right, image
//! y downwards.

mod arm;
mod mesh;
mod raster;
pub mod ray;
mod se;

pub use arm::{ARM, ArmModel, FINGER};
pub use mesh::Mesh;
pub use raster::Rasterizer;
pub use se::{SE_SIDE, SeFrames};

use crate::scene::{BodyKind, Scene};
use glam::Vec3;
use parry3d::math::Pose;
use parry3d::shape::SharedShape;

/// An sRGB colour, one byte per channel.
pub type Rgb = [u8; 3];

/// A colour given as three channels in [0, 1] (a scene file's `colour`) as bytes, each rounded
/// to the nearest of 0–255 (clamped; NaN is 0).
pub fn rgb_bytes(c: [f32; 3]) -> Rgb {
    c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// Bytes per pixel of a rendered image (RGB).
pub const CHANNELS: usize = 3;

/// Why a picture cannot be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// Width or height is zero or too large to address.
    #[error("bad image size {width}×{height}")]
    BadSize {
        /// Requested width.
        width: usize,
        /// Requested height.
        height: usize,
    },
    /// The output buffer is not `width × height × 3` bytes.
    #[error("the output buffer holds {got} bytes, the image needs {expected}")]
    BufferSize {
        /// Bytes needed.
        expected: usize,
        /// Bytes given.
        got: usize,
    },
    /// Not one pose per model group.
    #[error("{got} poses for a model of {expected} groups")]
    PoseCount {
        /// Groups in the model.
        expected: usize,
        /// Poses given.
        got: usize,
    },
    /// A camera whose eye, target and up do not define a view, or whose field of view is not in
    /// (0°, 180°).
    #[error("bad camera: {0}")]
    BadCamera(&'static str),
    /// A body's part has a degenerate shape.
    #[error("body {0} has a degenerate shape")]
    BadShape(usize),
}

/// A pinhole camera: where it is, where it looks, which way is up in the image, its vertical field
/// of view. Square pixels; the horizontal field follows from the image's aspect ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    eye: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// tan(fov_y / 2).
    tan_half_fov: f32,
}

/// Nearest depth drawn (m): what the released camera clips at.
pub const NEAR: f32 = 0.01;

impl Camera {
    /// A camera at `eye` looking at `target`, with `up` pointing up in the image as far as it is
    /// perpendicular to the view direction, and a vertical field of view of `fov_y_deg` degrees.
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3, fov_y_deg: f32) -> Result<Camera, RenderError> {
        if !(eye.is_finite() && target.is_finite() && up.is_finite()) {
            return Err(RenderError::BadCamera("non-finite eye, target or up"));
        }
        if !(fov_y_deg.is_finite() && fov_y_deg > 0.0 && fov_y_deg < 180.0) {
            return Err(RenderError::BadCamera("the field of view must be in (0, 180) degrees"));
        }
        let forward = (target - eye).try_normalize().ok_or(RenderError::BadCamera("eye and target coincide"))?;
        let right = forward.cross(up).try_normalize().ok_or(RenderError::BadCamera("up is parallel to the view direction"))?;
        let up = right.cross(forward);
        Ok(Camera { eye, forward, right, up, tan_half_fov: (fov_y_deg.to_radians() * 0.5).tan() })
    }

    /// Looking straight down at `target` from `distance` above it, world +x to the right of the
    /// image and +y up it.
    pub fn top_down(target: Vec3, distance: f32, fov_y_deg: f32) -> Result<Camera, RenderError> {
        if !(distance.is_finite() && distance > 0.0) {
            return Err(RenderError::BadCamera("the distance must be positive"));
        }
        Camera::look_at(target + Vec3::Z * distance, target, Vec3::Y, fov_y_deg)
    }

    /// The released state-estimation camera: top-down (pitch −90°, yaw 0) onto the origin from
    /// 3 m with a 60° field of view (rendered at 84×84 for the networks).
    pub fn se() -> Camera {
        Camera {
            eye: Vec3::new(0.0, 0.0, 3.0),
            forward: Vec3::NEG_Z,
            right: Vec3::X,
            up: Vec3::Y,
            tan_half_fov: (30.0f32).to_radians().tan(),
        }
    }

    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        self.eye
    }

    /// The unit view direction.
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// The focal length in pixels for an image `height` pixels tall.
    fn focal(&self, height: usize) -> f32 {
        height as f32 * 0.5 / self.tan_half_fov
    }

    /// The (unnormalised) direction of the ray through pixel centre (`px`, `py`) of a
    /// `width × height` image.
    pub fn ray_dir(&self, px: f32, py: f32, width: usize, height: usize) -> Vec3 {
        let f = self.focal(height);
        let x = (px - width as f32 * 0.5) / f;
        let y = (height as f32 * 0.5 - py) / f;
        self.forward + self.right * x + self.up * y
    }
}

/// Where the light comes from (towards the light, unit): the released camera's (1, 1, 1).
pub fn light_dir() -> Vec3 {
    Vec3::ONE.normalize()
}

/// Light reaching a surface facing away from [`light_dir`], so hidden sides stay readable.
const AMBIENT: f32 = 0.45;

/// `base` lit by the light on a surface of unit normal `n`: ambient plus Lambert's cosine term.
#[inline]
pub fn shade(base: Rgb, n: Vec3) -> Rgb {
    let k = AMBIENT + (1.0 - AMBIENT) * n.dot(light_dir()).max(0.0);
    base.map(|c| (c as f32 * k + 0.5).min(255.0) as u8)
}

/// Colour of pixels that see neither a body nor the ground.
pub const SKY: Rgb = [222, 232, 242];
/// Colour of the ground plane z = 0 and of fixed bodies' upward faces lying on it (the floor).
pub const GROUND: Rgb = [200, 200, 196];
/// Colour of the ground grid's lines.
pub const GRID: Rgb = [150, 150, 146];
/// Spacing of the ground grid (m).
pub const GRID_SPACING: f32 = 0.5;
/// How far from the origin the ground plane is drawn where no body covers it (m).
pub const GROUND_EXTENT: f32 = 20.0;
/// Colour of fixed bodies other than the floor (shelves, walls, pulleys).
pub const FIXED: Rgb = [150, 150, 160];
/// Colours of the dynamic bodies, in body order (repeating): distinct at a glance, none grey.
pub const PALETTE: [Rgb; 8] =
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75], [227, 119, 194], [23, 190, 207]];

/// The ground's colour at world point `p` on z = 0 seen from `distance` away, where one pixel
/// spans `pixel_angle` radians: the grid lines are about one pixel wide at any distance.
#[inline]
fn ground_colour(p: Vec3, distance: f32, pixel_angle: f32) -> Rgb {
    let half_width = 0.5 * distance * pixel_angle;
    let off = |v: f32| {
        let r = (v / GRID_SPACING).round() * GRID_SPACING;
        (v - r).abs()
    };
    if off(p.x) <= half_width || off(p.y) <= half_width { GRID } else { shade(GROUND, Vec3::Z) }
}

/// One part of a [`Group`]: its mesh (for the rasteriser), its parry shape (for the ray caster),
/// and its pose in the group's frame.
#[derive(Debug, Clone)]
pub struct ModelPart {
    /// Triangles in the part's frame.
    pub mesh: Mesh,
    /// The same solid as a parry shape.
    pub shape: SharedShape,
    /// The part's pose in its group's frame.
    pub local: Pose,
}

impl ModelPart {
    /// A part from a parry shape; `None` for a shape [`Mesh::of_parry`] cannot triangulate.
    pub fn new(shape: SharedShape, local: Pose) -> Option<ModelPart> {
        Some(ModelPart { mesh: Mesh::of_parry(&shape)?, shape, local })
    }
}

/// Parts that move together and share a colour: a body, or one link of an arm.
#[derive(Debug, Clone)]
pub struct Group {
    /// The parts.
    pub parts: Vec<ModelPart>,
    /// Base colour before shading.
    pub colour: Rgb,
    /// Whether upward faces of this group lying on z = 0 show the ground grid (the floor).
    pub ground: bool,
}

/// What a renderer draws: groups of parts, each placed by one pose per frame.
#[derive(Debug, Clone)]
pub struct Model {
    groups: Vec<Group>,
    /// Names the model's contents: new for every model and after every change (a clone keeps
    /// it), so a rasteriser can tell whether what it cached was drawn from this model.
    id: u64,
}

impl Default for Model {
    fn default() -> Model {
        Model { groups: Vec::new(), id: fresh_model_id() }
    }
}

fn fresh_model_id() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

impl Model {
    /// An empty model.
    pub fn new() -> Model {
        Model::default()
    }

    /// One group per body of `scene`, in body order (so a frame's poses are the bodies' poses):
    /// a body with a [`crate::scene::BodyDesc::colour`] in that colour, other dynamic bodies in
    /// [`PALETTE`] colours by their order among the dynamic bodies, fixed ones in [`FIXED`], and
    /// fixed bodies whose top lies on z = 0 ([`Scene::add_floor`]) show the ground grid.
    pub fn from_scene(scene: &Scene) -> Result<Model, RenderError> {
        let mut model = Model::new();
        let mut dynamic = 0;
        for (index, body) in scene.bodies.iter().enumerate() {
            let mut parts = Vec::with_capacity(body.parts.len());
            for p in &body.parts {
                let shape = p.shape.to_parry().ok_or(RenderError::BadShape(index))?;
                parts.push(ModelPart::new(shape, p.engine_local()).ok_or(RenderError::BadShape(index))?);
            }
            let (colour, ground) = match body.kind {
                BodyKind::Dynamic => {
                    dynamic += 1;
                    (PALETTE[(dynamic - 1) % PALETTE.len()], false)
                }
                BodyKind::Fixed => (FIXED, true),
            };
            // The scene's own colour wins; the palette still counts the body, so the bodies
            // after it keep the colours they have in a scene without colours.
            let colour = body.colour.map_or(colour, rgb_bytes);
            model.push(Group { parts, colour, ground });
        }
        Ok(model)
    }

    /// Adds a group and returns its index (the position of its pose in a frame's poses).
    pub fn push(&mut self, group: Group) -> usize {
        self.groups.push(group);
        self.id = fresh_model_id();
        self.groups.len() - 1
    }

    /// The groups, in pose order.
    pub fn groups(&self) -> &[Group] {
        &self.groups
    }

    /// Number of groups (of poses a frame needs).
    pub fn len(&self) -> usize {
        self.groups.len()
    }

    /// Whether the model has no group.
    pub fn is_empty(&self) -> bool {
        self.groups.is_empty()
    }
}

/// Checks an image size and returns its byte count.
fn image_bytes(width: usize, height: usize) -> Result<usize, RenderError> {
    // 1 << 14 on a side is far beyond any picture curio draws and keeps every pixel index in u32.
    if width == 0 || height == 0 || width > 1 << 14 || height > 1 << 14 {
        return Err(RenderError::BadSize { width, height });
    }
    Ok(width * height * CHANNELS)
}

/// An HWC image (`height × width × 3` bytes, as the renderers write) as CHW `f32` values in 0–255,
/// the layout and range the released state-estimation network reads.
pub fn to_chw(hwc: &[u8], width: usize, height: usize, chw: &mut [f32]) -> Result<(), RenderError> {
    let n = image_bytes(width, height)?;
    for (len, expected) in [(hwc.len(), n), (chw.len(), n)] {
        if len != expected {
            return Err(RenderError::BufferSize { expected, got: len });
        }
    }
    let plane = width * height;
    for (i, px) in hwc.chunks_exact(CHANNELS).enumerate() {
        for (c, &v) in px.iter().enumerate() {
            chw[c * plane + i] = v as f32;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
