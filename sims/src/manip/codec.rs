//! The action codec: how a raw action vector (the policy's output) decodes into a
//! macro-action, under the released layout or the paper's.

use super::TaskSpec;
use serde::{Deserialize, Serialize};

/// Where PickPlace may put an object (the released placement annulus): radii about the vertical
/// through the robot's base ([`TaskSpec::base_xy`]), heights above the world's z = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    /// Radius range [min, max) in metres from the base's vertical.
    pub radius: [f32; 2],
    /// Height range [min, max) in metres.
    pub height: [f32; 2],
    /// Heights above this are clipped to it (the released 1.0 m clip).
    pub z_clip: f32,
}

impl Reach {
    /// The released annulus r ∈ [0.45, 0.65), h ∈ [0.1, 0.8).
    pub const RELEASED: Reach = Reach { radius: [0.45, 0.65], height: [0.1, 0.8], z_clip: 1.0 };
}

/// The released modulo-wrap reparameterisation: any real maps into `[lo, hi)` and `x = 1` maps
/// to `lo`.
pub fn reparameterize(x: f32, lo: f32, hi: f32) -> f32 {
    let mut f = ((x + 1.0) * 0.5).rem_euclid(1.0);
    if f >= 1.0 {
        f = 0.0;
    }
    f * (hi - lo) + lo
}

/// How raw action vectors decode into macro-actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Codec {
    /// The released layout: `a[0..k]` object logits, `a[k..k+4]` = (θ, r, h, yaw); with linking
    /// the k² pair logits are read from `a[k..k+k²]` (overlapping the pose) and the macro is
    /// the argmax over `a[0..k+k²]`.
    Released,
    /// The paper's layout without overlaps: one logit per macro kind (only when there is more
    /// than one), then k object logits, the 4 pose parameters, then k² pair logits.
    Paper,
}

/// A decoded macro-action, as written into plans.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MacroAction {
    /// Move movable object `object` (and whatever is linked to it) to `position` with yaw
    /// `yaw`, keeping its roll and pitch, then let the world settle.
    PickPlace {
        /// Index into the task's movable objects.
        object: usize,
        /// Target position of the object's origin.
        position: [f32; 3],
        /// Target yaw in radians.
        yaw: f32,
    },
    /// Link objects `a` and `b` (AddLink: they must touch), or unlink them if they are linked
    /// (RemoveLink).
    Link {
        /// First movable object.
        a: usize,
        /// Second movable object.
        b: usize,
    },
    /// Untie knot `knot` (remove that scene joint: Launch-Block's anchor rope).
    Untie {
        /// Index into the task's knots.
        knot: usize,
    },
}

impl TaskSpec {
    pub(super) fn macro_kinds(&self) -> usize {
        1 + usize::from(self.linking) + usize::from(!self.knots.is_empty())
    }

    /// Length of the raw action vector.
    pub fn action_dim(&self) -> usize {
        let k = self.k();
        let pairs = if self.linking { k * k } else { 0 };
        match self.codec {
            Codec::Released => k + 4 + pairs,
            Codec::Paper => {
                let m = self.macro_kinds();
                (if m > 1 { m } else { 0 }) + k + 4 + pairs
            }
        }
    }

    /// Decodes a raw action; `None` if it has the wrong length or a non-finite value.
    pub fn decode(&self, raw: &[f32]) -> Option<MacroAction> {
        if raw.len() != self.action_dim() || raw.iter().any(|x| !x.is_finite()) {
            return None;
        }
        let k = self.k();
        let argmax = |s: &[f32]| {
            let mut best = 0;
            for (i, v) in s.iter().enumerate() {
                if *v > s[best] {
                    best = i;
                }
            }
            best
        };
        // The annulus is about the base's vertical; `0.0 + v` is `v` for a base at the origin.
        let [cx, cy] = self.base_xy();
        let pose_at = |o: usize, object: usize| {
            let th = reparameterize(raw[o], -std::f32::consts::PI, std::f32::consts::PI);
            let r = reparameterize(raw[o + 1], self.reach.radius[0], self.reach.radius[1]);
            let h = reparameterize(raw[o + 2], self.reach.height[0], self.reach.height[1]);
            let yaw = reparameterize(raw[o + 3], -std::f32::consts::PI, std::f32::consts::PI);
            MacroAction::PickPlace { object, position: [cx + r * th.cos(), cy + r * th.sin(), h.min(self.reach.z_clip)], yaw }
        };
        let pair = |p: usize| MacroAction::Link { a: p / k, b: p % k };
        match self.codec {
            Codec::Released => {
                let pairs = if self.linking { k * k } else { 0 };
                let i = argmax(&raw[..k + pairs]);
                if i < k { Some(pose_at(k, i)) } else { Some(pair(i - k)) }
            }
            Codec::Paper => {
                let m = self.macro_kinds();
                let base = if m > 1 { m } else { 0 };
                let kind = if m > 1 { argmax(&raw[..m]) } else { 0 };
                let object = argmax(&raw[base..base + k]);
                let pose = base + k;
                match kind {
                    0 => Some(pose_at(pose, object)),
                    1 if self.linking => Some(pair(argmax(&raw[pose + 4..pose + 4 + k * k]))),
                    _ => Some(MacroAction::Untie { knot: 0 }),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manip::Profile;
    use crate::tasks::{TaskOptions, task_spec};

    #[test]
    fn reparameterize_wraps_like_the_released_code() {
        assert_eq!(reparameterize(-1.0, 0.45, 0.65), 0.45);
        assert_eq!(reparameterize(1.0, 0.45, 0.65), 0.45);
        assert!((reparameterize(0.0, 0.45, 0.65) - 0.55).abs() < 1e-6);
        assert!((reparameterize(2.5, 0.0, 1.0) - reparameterize(0.5, 0.0, 1.0)).abs() < 1e-6);
        for x in [-1e30f32, -3.7, -1e-9, 0.999_999_9, 7.0, 1e30] {
            let v = reparameterize(x, -1.0, 2.0);
            assert!((-1.0..2.0).contains(&v), "{x} -> {v}");
        }
    }

    #[test]
    fn released_codec_overlaps_pair_logits_with_the_pose() {
        let spec = task_spec("bookshelf", &TaskOptions::profile(Profile::Reference)).unwrap();
        assert_eq!(spec.action_dim(), 10);
        // Object logits win: PickPlace of rod 1 with the pose read at offset k = 2.
        let a = spec.decode(&[0.0, 0.9, 0.0, 0.0, 0.0, 0.0, 5.0, 5.0, 5.0, 5.0]).unwrap();
        match a {
            MacroAction::PickPlace { object, position, .. } => {
                assert_eq!(object, 1);
                let r = position[0].hypot(position[1]);
                assert!((r - 0.55).abs() < 1e-5, "r = {r}");
            }
            other => panic!("{other:?}"),
        }
        // a[k + 1] is the largest of a[0..k + k²]: pair 1 = (0, 1). a[6..10] is never read.
        let a = spec.decode(&[0.0, 0.0, 0.0, 0.9, 0.0, 0.0, 9.0, 9.0, 9.0, 9.0]).unwrap();
        assert_eq!(a, MacroAction::Link { a: 0, b: 1 });
    }

    #[test]
    fn paper_codec_has_separate_macro_object_pose_and_pair_blocks() {
        let spec = task_spec("bookshelf", &TaskOptions::profile(Profile::Paper)).unwrap();
        assert_eq!(spec.action_dim(), 2 + 2 + 4 + 4);
        let mut raw = [0.0f32; 12];
        raw[1] = 1.0; // link macro
        raw[8 + 2] = 1.0; // pair 2 = (1, 0)
        assert_eq!(spec.decode(&raw).unwrap(), MacroAction::Link { a: 1, b: 0 });
        raw[0] = 2.0; // pick-place macro, object argmax = 0
        assert!(matches!(spec.decode(&raw).unwrap(), MacroAction::PickPlace { object: 0, .. }));
        let launch = task_spec("launch-block", &TaskOptions::profile(Profile::Paper)).unwrap();
        let mut raw = [0.0f32; 11];
        raw[1] = 1.0;
        assert_eq!(launch.decode(&raw).unwrap(), MacroAction::Untie { knot: 0 });
    }

    #[test]
    fn heights_above_the_clip_are_clipped() {
        let spec = task_spec("launch-block-reference", &TaskOptions::profile(Profile::Reference)).unwrap();
        // h = reparameterize(0.9, 0.1, 1.2) = 1.145 > 1.0.
        let mut raw = [0.0f32; 9];
        raw[0] = 1.0;
        raw[7] = 0.9;
        match spec.decode(&raw).unwrap() {
            MacroAction::PickPlace { position, .. } => assert_eq!(position[2], 1.0),
            other => panic!("{other:?}"),
        }
    }
}
