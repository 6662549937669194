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
    /// than one), then k object logits, the 4 pose parameters, then one logit per unordered pair
    /// of objects, (0, 1), (0, 2), …, (1, 2), …: k(k − 1)/2 of them. The macro kind is the
    /// argmax over the kinds that can apply in the state (Untie only while a knot is tied).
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
        match self.codec {
            Codec::Released => k + 4 + if self.linking { k * k } else { 0 },
            Codec::Paper => {
                let m = self.macro_kinds();
                (if m > 1 { m } else { 0 }) + k + 4 + if self.linking { k * k.saturating_sub(1) / 2 } else { 0 }
            }
        }
    }

    /// Decodes a raw action for a state whose untied knots are the bits of `untied` (bit i for
    /// knot i; 0 in a start state); `None` if it has the wrong length or a non-finite value.
    ///
    /// Under the paper's codec a kind that cannot apply in the state is left out of the argmax
    /// over the kind logits, so the sample goes to the best of the others, and an Untie releases
    /// the first knot still tied ("in action order"). A self-pair is not a link, so the pair
    /// logits name unordered pairs of two objects. Under the released codec every raw action
    /// decodes as the released code decodes it.
    pub fn decode(&self, raw: &[f32], untied: u32) -> Option<MacroAction> {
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
        match self.codec {
            Codec::Released => {
                let pairs = if self.linking { k * k } else { 0 };
                let i = argmax(&raw[..k + pairs]);
                if i < k { Some(pose_at(k, i)) } else { Some(MacroAction::Link { a: (i - k) / k, b: (i - k) % k }) }
            }
            Codec::Paper => {
                let m = self.macro_kinds();
                let base = if m > 1 { m } else { 0 };
                let object = argmax(&raw[base..base + k]);
                let pose = base + k;
                let link = usize::from(self.linking);
                let tied = (0..self.knots.len()).find(|&i| untied >> i & 1 == 0);
                // Kind logits: [pick-place, link (with linking), untie (with knots)].
                let applies = |i: usize| i == 0 || (i == link && k >= 2) || (i == link + 1 && tied.is_some());
                let mut kind = 0;
                for i in 1..base {
                    if applies(i) && raw[i] > raw[kind] {
                        kind = i;
                    }
                }
                match (kind, tied) {
                    (0, _) => Some(pose_at(pose, object)),
                    (i, _) if i == link => {
                        let p = argmax(&raw[pose + 4..pose + 4 + k * (k - 1) / 2]);
                        let (a, b) = unordered_pair(k, p);
                        Some(MacroAction::Link { a, b })
                    }
                    (_, Some(knot)) => Some(MacroAction::Untie { knot }),
                    (_, None) => unreachable!("an untie is chosen only while a knot is tied"),
                }
            }
        }
    }
}

/// The `p`-th unordered pair `(a, b)`, `a < b < k`, in the order (0, 1), (0, 2), …, (1, 2), ….
fn unordered_pair(k: usize, mut p: usize) -> (usize, usize) {
    for a in 0..k {
        let after = k - 1 - a;
        if p < after {
            return (a, a + 1 + p);
        }
        p -= after;
    }
    unreachable!("pair index within k(k - 1)/2")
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
        let a = spec.decode(&[0.0, 0.9, 0.0, 0.0, 0.0, 0.0, 5.0, 5.0, 5.0, 5.0], 0).unwrap();
        match a {
            MacroAction::PickPlace { object, position, .. } => {
                assert_eq!(object, 1);
                let r = position[0].hypot(position[1]);
                assert!((r - 0.55).abs() < 1e-5, "r = {r}");
            }
            other => panic!("{other:?}"),
        }
        // a[k + 1] is the largest of a[0..k + k²]: pair 1 = (0, 1). a[6..10] is never read.
        let a = spec.decode(&[0.0, 0.0, 0.0, 0.9, 0.0, 0.0, 9.0, 9.0, 9.0, 9.0], 0).unwrap();
        assert_eq!(a, MacroAction::Link { a: 0, b: 1 });
    }

    #[test]
    fn paper_codec_has_separate_macro_object_pose_and_pair_blocks() {
        let spec = task_spec("bookshelf", &TaskOptions::profile(Profile::Paper)).unwrap();
        assert_eq!(spec.action_dim(), 2 + 2 + 4 + 1, "two rods make one unordered pair");
        let mut raw = [0.0f32; 9];
        raw[1] = 1.0; // link macro
        assert_eq!(spec.decode(&raw, 0).unwrap(), MacroAction::Link { a: 0, b: 1 });
        raw[0] = 2.0; // pick-place macro
        raw[3] = 0.5; // object argmax = 1
        assert!(matches!(spec.decode(&raw, 0).unwrap(), MacroAction::PickPlace { object: 1, .. }));
    }

    #[test]
    fn unordered_pairs_cover_each_pair_of_two_objects_once() {
        for k in 2..=8 {
            let pairs: Vec<_> = (0..k * (k - 1) / 2).map(|p| unordered_pair(k, p)).collect();
            assert!(pairs.iter().all(|&(a, b)| a < b && b < k), "{pairs:?}");
            let mut sorted = pairs.clone();
            sorted.dedup();
            assert_eq!(sorted.len(), k * (k - 1) / 2, "distinct and in order: {pairs:?}");
        }
        assert_eq!(unordered_pair(4, 0), (0, 1));
        assert_eq!(unordered_pair(4, 3), (1, 2));
        assert_eq!(unordered_pair(4, 5), (2, 3));
    }

    // Regression: a launch-block sample whose untie logit won on a node whose knot was already
    // untied was spent on an Infeasible `not_applicable` (9–33 % of samples).
    #[test]
    fn untie_is_left_out_once_every_knot_is_untied() {
        let launch = task_spec("launch-block", &TaskOptions::profile(Profile::Paper)).unwrap();
        let mut raw = [0.0f32; 11];
        raw[1] = 1.0; // untie logit wins
        assert_eq!(launch.decode(&raw, 0).unwrap(), MacroAction::Untie { knot: 0 });
        assert!(matches!(launch.decode(&raw, 1).unwrap(), MacroAction::PickPlace { .. }), "untied: the next best kind");
    }

    // Regression: the codec always released knot 0, so a scene with two knots never released
    // the second.
    #[test]
    fn untie_releases_knots_in_order() {
        let mut spec = task_spec("launch-block", &TaskOptions::profile(Profile::Paper)).unwrap();
        spec.knots.push(spec.knots[0]);
        let mut raw = [0.0f32; 11];
        raw[1] = 1.0;
        assert_eq!(spec.decode(&raw, 0b00).unwrap(), MacroAction::Untie { knot: 0 });
        assert_eq!(spec.decode(&raw, 0b01).unwrap(), MacroAction::Untie { knot: 1 });
        assert!(matches!(spec.decode(&raw, 0b11).unwrap(), MacroAction::PickPlace { .. }));
    }

    #[test]
    fn the_paper_codec_never_links_an_object_to_itself() {
        let spec = task_spec("bookshelf", &TaskOptions::profile(Profile::Paper)).unwrap();
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..2000 {
            let raw: Vec<f32> = (0..spec.action_dim())
                .map(|_| {
                    rng ^= rng << 13;
                    rng ^= rng >> 7;
                    rng ^= rng << 17;
                    (rng >> 40) as f32 / (1u64 << 23) as f32 - 1.0
                })
                .collect();
            if let MacroAction::Link { a, b } = spec.decode(&raw, 0).unwrap() {
                assert_ne!(a, b);
            }
        }
    }

    #[test]
    fn heights_above_the_clip_are_clipped() {
        let spec = task_spec("launch-block-reference", &TaskOptions::profile(Profile::Reference)).unwrap();
        // h = reparameterize(0.9, 0.1, 1.2) = 1.145 > 1.0.
        let mut raw = [0.0f32; 9];
        raw[0] = 1.0;
        raw[7] = 0.9;
        match spec.decode(&raw, 0).unwrap() {
            MacroAction::PickPlace { position, .. } => assert_eq!(position[2], 1.0),
            other => panic!("{other:?}"),
        }
    }
}
