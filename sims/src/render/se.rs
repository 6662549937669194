//! The frames SE curiosity learns from in the manipulation worlds: a task's scene drawn from its
//! state vector through the released SE camera ([`Camera::se`], 84×84 RGB, CHW bytes), as
//! [`curio::nn::ImageSource`] asks.
//!
//! The state vector holds each object's (and observed static body's) position and, unless the
//! task omits it, its orientation; every other body is drawn where the scene starts it. With
//! orientations omitted an object is drawn in its start orientation, so the frame carries what
//! the state carries and no more. The arm is not drawn: it is not part of the state, and the
//! released SE frames are of the objects.

use super::{CHANNELS, Camera, Model, Rasterizer, RenderError};
use crate::manip::{Orientation, TaskSpec};
use glam::{EulerRot, Mat3, Quat, Vec3};
use parry3d::math::Pose;

/// Side of the SE frame in pixels (the released 84×84).
pub const SE_SIDE: usize = 84;

/// Draws SE frames of a task's states (see the module docs).
#[derive(Debug, Clone)]
pub struct SeFrames {
    model: Model,
    raster: Rasterizer,
    camera: Camera,
    start: Vec<Pose>,
    poses: Vec<Pose>,
    slots: Vec<usize>,
    orientation: Orientation,
    hwc: Vec<u8>,
}

impl SeFrames {
    /// Frames of `task`'s states from [`Camera::se`].
    pub fn new(task: &TaskSpec) -> Result<SeFrames, RenderError> {
        let model = Model::from_scene(&task.scene)?;
        let start: Vec<Pose> = task.scene.bodies.iter().map(|b| b.pose).collect();
        let raster = Rasterizer::new(SE_SIDE, SE_SIDE)?;
        let slots = task.objects.iter().chain(&task.observed).map(|b| b.index()).collect();
        Ok(SeFrames {
            model,
            raster,
            camera: Camera::se(),
            poses: start.clone(),
            start,
            slots,
            orientation: task.orientation,
            hwc: vec![0; SE_SIDE * SE_SIDE * CHANNELS],
        })
    }

    /// The body poses a state vector describes.
    fn place(&mut self, obs: &[f32]) {
        let row = self.orientation.row_len();
        self.poses.copy_from_slice(&self.start);
        for (k, &b) in self.slots.iter().enumerate() {
            let r = &obs[k * row..(k + 1) * row];
            let rotation = match self.orientation {
                Orientation::Euler => Quat::from_euler(EulerRot::ZYX, r[5], r[4], r[3]),
                Orientation::Matrix => {
                    let (x, y) = (Vec3::new(r[3], r[4], r[5]), Vec3::new(r[6], r[7], r[8]));
                    Quat::from_mat3(&Mat3::from_cols(x, y, x.cross(y))).normalize()
                }
                Orientation::Omitted => self.start[b].rotation,
            };
            self.poses[b] = Pose::from_parts(Vec3::new(r[0], r[1], r[2]), rotation);
        }
    }
}

impl curio::nn::ImageSource for SeFrames {
    fn shape(&self) -> [usize; 3] {
        [CHANNELS, SE_SIDE, SE_SIDE]
    }

    fn render(&mut self, obs: &[f32], frame: &mut [u8]) {
        self.place(obs);
        if self.raster.render(&self.model, &self.poses, &self.camera, &mut self.hwc).is_err() {
            // Only a buffer of the wrong size fails, and both are sized here.
            frame.fill(0);
            return;
        }
        let plane = SE_SIDE * SE_SIDE;
        for (i, px) in self.hwc.chunks_exact(CHANNELS).enumerate() {
            for (c, &v) in px.iter().enumerate() {
                frame[c * plane + i] = v;
            }
        }
    }
}
