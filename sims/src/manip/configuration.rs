//! Random configurations of a manipulation task, the RRT baseline's sampling distribution: the
//! released code's random configuration on the task's own state layout.

use super::{Expander, ManipSim, Orientation};
use crate::physics::Physics;
use curio::rng::{PlanRng, below, uniform_f32};
use curio::{SampleConfiguration, Simulator};
use std::f32::consts::PI;

impl<P: Physics, E: Expander> SampleConfiguration for ManipSim<P, E>
where
    P::Snapshot: 'static,
{
    /// Each movable object at a uniform PickPlace pose (bearing, radius about the base and height
    /// uniform over the task's placement ranges, the height clipped as the codec clips it) with a uniform turn
    /// about the vertical (roll and pitch as in `reference`, as a PickPlace keeps them); every
    /// link and untied bit a fair coin; fixed bodies and the hinge angle as in `reference`.
    fn sample_configuration(&self, reference: &Self::State, rng: &mut PlanRng, obs: &mut [f32]) {
        self.observe(reference, obs);
        let task = &*self.task;
        let (k, w, reach) = (task.k(), task.row_len(), task.reach);
        let [cx, cy] = task.base_xy();
        for row in obs[..k * w].chunks_exact_mut(w) {
            let th = uniform_f32(rng, -PI, PI);
            let r = uniform_f32(rng, reach.radius[0], reach.radius[1]);
            let h = uniform_f32(rng, reach.height[0], reach.height[1]).min(reach.z_clip);
            row[..3].copy_from_slice(&[cx + r * th.cos(), cy + r * th.sin(), h]);
            let turn = uniform_f32(rng, -PI, PI);
            match task.orientation {
                // ZYX Euler angles: yaw is the outermost rotation, so a turn about the vertical
                // replaces it alone and a uniform yaw is a uniform turn.
                Orientation::Euler => row[5] = turn,
                Orientation::Matrix => {
                    let (s, c) = turn.sin_cos();
                    for col in [3, 6] {
                        let (x, y) = (row[col], row[col + 1]);
                        row[col] = c * x - s * y;
                        row[col + 1] = s * x + c * y;
                    }
                }
                Orientation::Omitted => {}
            }
        }
        let mut o = task.link_offset();
        if task.linking {
            for v in &mut obs[o..o + k * k] {
                *v = below(rng, 2) as f32;
            }
            o += k * k;
        }
        o += usize::from(task.hinge.is_some());
        for v in &mut obs[o..o + task.knots.len()] {
            *v = below(rng, 2) as f32;
        }
    }
}
