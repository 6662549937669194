//! `blocks-K`: an analytic block world with sparse tower goals. K cubes on the released code's
//! placement annulus; PickPlace drops one (carrying nothing) at a decoded pose; it lands on the
//! clear block whose top face holds the drop point, or on the floor. The goal is the paper's
//! Block-Stack: some block at height level K − 1, i.e. all K in one tower.
//!
//! The dynamics are closed-form stand-ins for settling: a drop point inside a clear block's
//! footprint (in that block's yaw frame) stacks on it; one that clips a block's edge tumbles to the
//! floor beside it; a drop below the landing surface is pushed out the same way; removing a block
//! from a tower lets the blocks above it fall one level. As in the physical task (settle-costs.md),
//! about 1.6% of random drops land on a given block, so towers are rare for random search and a
//! good exploration signal matters.

use super::{argmax, reparameterize};
use curio::rng::{PlanRng, stream, uniform_f32};
use curio::{Outcome, SampleConfiguration, SimSpec, Simulator};
use serde::{Deserialize, Serialize};
use std::f32::consts::PI;

/// Most blocks a world can hold (the state is a fixed-size array so expansion never allocates).
pub const MAX_BLOCKS: usize = 8;
const FLOOR: u8 = u8::MAX;
const H: f32 = 0.1;
const R_MIN: f32 = 0.45;
const R_MAX: f32 = 0.65;
const Z_MIN: f32 = 0.1;
const Z_MAX: f32 = 0.8;

/// One block's pose: position on its support, yaw, height level, and what it rests on.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BlockPose {
    /// x of the centre (m).
    pub x: f32,
    /// y of the centre (m).
    pub y: f32,
    /// Rotation about z (rad).
    pub yaw: f32,
    /// 0 on the floor, 1 on one block, …
    pub level: u8,
    /// Index of the block underneath, or `u8::MAX` for the floor.
    pub on: u8,
}

impl BlockPose {
    /// Height of the centre: `(level + ½) · h`.
    pub fn z(&self) -> f32 {
        (self.level as f32 + 0.5) * H
    }
}

/// The state of a block world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlocksState {
    k: u8,
    blocks: [BlockPose; MAX_BLOCKS],
}

impl BlocksState {
    /// The blocks in object order.
    pub fn blocks(&self) -> &[BlockPose] {
        &self.blocks[..self.k as usize]
    }

    /// The highest level any block reaches.
    pub fn max_level(&self) -> u8 {
        self.blocks().iter().map(|b| b.level).max().unwrap_or(0)
    }

    fn clear(&self, i: usize) -> bool {
        self.blocks().iter().all(|b| b.on as usize != i)
    }
}

/// PickPlace with decoded parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BlocksAction {
    /// Which block.
    pub object: usize,
    /// Drop position x (m).
    pub x: f32,
    /// Drop position y (m).
    pub y: f32,
    /// Drop height of the block's centre (m).
    pub z: f32,
    /// New yaw (rad).
    pub yaw: f32,
}

/// A block world with `k` cubes of side 0.1 m.
#[derive(Debug, Clone, Copy)]
pub struct Blocks {
    k: usize,
}

impl Blocks {
    /// A world with `k` blocks; `None` unless `2 ≤ k ≤ 8`.
    pub fn new(k: usize) -> Option<Self> {
        (2..=MAX_BLOCKS).contains(&k).then_some(Self { k })
    }

    /// Number of blocks.
    pub fn k(&self) -> usize {
        self.k
    }

    /// A start state: every block on the floor of the annulus r ∈ [0.45, 0.65), yaw 0, no two
    /// overlapping (rejection sampling, as the released code does), drawn from `seed`.
    pub fn start_state(&self, seed: u64) -> BlocksState {
        let mut rng = stream(seed, 0x5eed);
        let mut s = BlocksState { k: self.k as u8, blocks: [BlockPose::default(); MAX_BLOCKS] };
        let mut placed = 0;
        while placed < self.k {
            let th = uniform_f32(&mut rng, -PI, PI);
            let r = uniform_f32(&mut rng, R_MIN, R_MAX);
            let (x, y) = (r * th.cos(), r * th.sin());
            // Axis-aligned cubes overlap unless separated by a side on some axis; keep a margin.
            if s.blocks[..placed].iter().all(|b| (b.x - x).abs() > H * 1.5 || (b.y - y).abs() > H * 1.5) {
                s.blocks[placed] = BlockPose { x, y, yaw: 0.0, level: 0, on: FLOOR };
                placed += 1;
            }
        }
        s
    }

    /// A state built from explicit poses (for tests and scripted plans); `None` if the supports
    /// are inconsistent.
    pub fn state_from(&self, blocks: &[BlockPose]) -> Option<BlocksState> {
        if blocks.len() != self.k {
            return None;
        }
        let mut s = BlocksState { k: self.k as u8, blocks: [BlockPose::default(); MAX_BLOCKS] };
        s.blocks[..self.k].copy_from_slice(blocks);
        for (i, b) in blocks.iter().enumerate() {
            let ok = if b.on == FLOOR {
                b.level == 0
            } else {
                (b.on as usize) < self.k && b.on as usize != i && blocks[b.on as usize].level + 1 == b.level
            };
            if !ok {
                return None;
            }
        }
        Some(s)
    }

    /// Where a block dropped at (x, y, z) comes to rest, ignoring block `skip` (the one moving).
    fn land(&self, s: &BlocksState, skip: usize, mut x: f32, mut y: f32, z: f32) -> (f32, f32, u8, u8) {
        // A clear block whose top holds the drop point takes it, if the drop is above its top.
        for (j, b) in s.blocks().iter().enumerate() {
            if j == skip || !s.clear(j) {
                continue;
            }
            let (u, v) = to_frame(b, x, y);
            if u.abs() < H * 0.5 && v.abs() < H * 0.5 && z >= (b.level as f32 + 1.5) * H - 1e-6 {
                return (x, y, b.level + 1, j as u8);
            }
        }
        // Otherwise it comes down on the floor, tumbling off any block it clips (a few bounces
        // at most; after that it rests where it is, as settling would leave it).
        for _ in 0..4 {
            let hit = s.blocks().iter().enumerate().find(|&(j, b)| {
                let (u, v) = to_frame(b, x, y);
                j != skip && u.abs() < H && v.abs() < H
            });
            let Some((_, b)) = hit else { break };
            let (dx, dy) = (x - b.x, y - b.y);
            let d = (dx * dx + dy * dy).sqrt();
            let (ux, uy) = if d > 1e-6 { (dx / d, dy / d) } else { (b.x.signum().max(0.0) * 2.0 - 1.0, 0.0) };
            x = b.x + ux * H * 1.5;
            y = b.y + uy * H * 1.5;
        }
        (x, y, 0, FLOOR)
    }
}

fn to_frame(b: &BlockPose, x: f32, y: f32) -> (f32, f32) {
    let (s, c) = b.yaw.sin_cos();
    let (dx, dy) = (x - b.x, y - b.y);
    (c * dx + s * dy, -s * dx + c * dy)
}

impl Simulator for Blocks {
    type State = BlocksState;
    type MacroAction = BlocksAction;

    fn spec(&self) -> SimSpec {
        // Same layout as the physical stack tasks: [x, y, z, roll, pitch, yaw] per block; the
        // curiosity target is the positions.
        let mask = (0..self.k).flat_map(|i| [6 * i, 6 * i + 1, 6 * i + 2]).collect();
        SimSpec::new(6 * self.k, self.k + 4).with_predict_mask(mask)
    }

    fn observe(&self, s: &BlocksState, obs: &mut [f32]) {
        for (i, b) in s.blocks().iter().enumerate() {
            obs[6 * i..6 * i + 6].copy_from_slice(&[b.x, b.y, b.z(), 0.0, 0.0, b.yaw]);
        }
    }

    fn decode(&self, _state: &Self::State, raw: &[f32]) -> Option<BlocksAction> {
        let k = self.k;
        if raw.len() != k + 4 || raw.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let object = argmax(&raw[..k])?;
        let th = reparameterize(raw[k], -PI, PI);
        let r = reparameterize(raw[k + 1], R_MIN, R_MAX);
        let z = reparameterize(raw[k + 2], Z_MIN, Z_MAX).min(1.0);
        let yaw = reparameterize(raw[k + 3], -PI, PI);
        Some(BlocksAction { object, x: r * th.cos(), y: r * th.sin(), z, yaw })
    }

    fn expand(&mut self, s: &BlocksState, m: &BlocksAction, _seed: u64) -> Outcome<BlocksState> {
        if m.object >= self.k || ![m.x, m.y, m.z, m.yaw].iter().all(|v| v.is_finite()) {
            return Outcome::Infeasible(curio::Infeasible::BadAction);
        }
        let mut c = *s;
        let i = m.object;
        // Lift the block: everything resting on it falls one level onto what it rested on.
        let below = c.blocks[i].on;
        let mut above = c.blocks().iter().position(|b| b.on as usize == i);
        let mut support = below;
        while let Some(j) = above {
            c.blocks[j].on = support;
            c.blocks[j].level = if support == FLOOR { 0 } else { c.blocks[support as usize].level + 1 };
            support = j as u8;
            above = c.blocks().iter().position(|b| b.on as usize == j);
        }
        c.blocks[i].on = FLOOR;
        c.blocks[i].level = 0;
        let (x, y, level, on) = self.land(&c, i, m.x, m.y, m.z);
        c.blocks[i] = BlockPose { x, y, yaw: m.yaw, level, on };
        Outcome::Child(c)
    }

    fn is_goal(&self, s: &BlocksState) -> bool {
        s.max_level() as usize + 1 >= self.k
    }
}

impl SampleConfiguration for Blocks {
    /// Every block at a uniform PickPlace target: bearing, radius and drop height uniform over
    /// the codec's ranges, a uniform yaw (the physical tasks' distribution on this layout).
    fn sample_configuration(&self, _reference: &BlocksState, rng: &mut PlanRng, obs: &mut [f32]) {
        for row in obs[..6 * self.k].chunks_exact_mut(6) {
            let th = uniform_f32(rng, -PI, PI);
            let r = uniform_f32(rng, R_MIN, R_MAX);
            let z = uniform_f32(rng, Z_MIN, Z_MAX).min(1.0);
            let yaw = uniform_f32(rng, -PI, PI);
            row.copy_from_slice(&[r * th.cos(), r * th.sin(), z, 0.0, 0.0, yaw]);
        }
    }
}

impl curio::GoalConditioned for Blocks {
    /// The height of the highest block's centre, the statistic the tower goal thresholds.
    fn goal_dim(&self) -> usize {
        1
    }

    fn achieved_goal(&self, state: &BlocksState, out: &mut [f32]) {
        out[0] = (state.max_level() as f32 + 0.5) * H;
    }

    /// The centre height of a block at level K − 1.
    fn desired_goal(&self, out: &mut [f32]) {
        out[0] = (self.k as f32 - 0.5) * H;
    }

    /// At least as high, with half a level of tolerance: heights come in whole levels.
    fn goal_met(&self, achieved: &[f32], desired: &[f32]) -> bool {
        achieved[0] >= desired[0] - 0.5 * H
    }
}

/// Per block x, y, yaw by their bits, then level and support: 14 bytes a block.
impl curio::StateCodec for Blocks {
    fn state_storage(&self) -> curio::StateStorage {
        curio::StateStorage::Encoded
    }

    fn encode_state(&self, state: &BlocksState, out: &mut Vec<u8>) -> Result<(), curio::CheckpointError> {
        for b in state.blocks() {
            for v in [b.x, b.y, b.yaw] {
                out.extend_from_slice(&v.to_bits().to_le_bytes());
            }
            out.extend_from_slice(&[b.level, b.on]);
        }
        Ok(())
    }

    fn decode_state(&self, bytes: &[u8]) -> Result<BlocksState, curio::CheckpointError> {
        let bad = |m: String| curio::CheckpointError::Corrupt(format!("blocks state: {m}"));
        if bytes.len() != self.k * 14 {
            return Err(bad(format!("{} bytes for {} blocks", bytes.len(), self.k)));
        }
        let mut s = BlocksState { k: self.k as u8, blocks: [BlockPose::default(); MAX_BLOCKS] };
        for (b, c) in s.blocks.iter_mut().zip(bytes.chunks_exact(14)) {
            let f = |i: usize| f32::from_bits(u32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]));
            *b = BlockPose { x: f(0), y: f(4), yaw: f(8), level: c[12], on: c[13] };
            if !(b.x.is_finite() && b.y.is_finite() && b.yaw.is_finite())
                || (b.on != u8::MAX && b.on as usize >= self.k)
                || b.level as usize >= self.k
            {
                return Err(bad("a block out of range".into()));
            }
        }
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw_for(w: &Blocks, object: usize, x: f32, y: f32, z: f32) -> Vec<f32> {
        // Invert the codec: value v in [min, max) comes from raw 2·(v − min)/(max − min) − 1.
        let inv = |v: f32, lo: f32, hi: f32| 2.0 * (v - lo) / (hi - lo) - 1.0;
        let mut a = vec![0.0; w.k + 4];
        a[object] = 1.0;
        a[w.k] = inv(y.atan2(x), -PI, PI);
        a[w.k + 1] = inv((x * x + y * y).sqrt(), R_MIN, R_MAX);
        a[w.k + 2] = inv(z, Z_MIN, Z_MAX);
        a[w.k + 3] = inv(0.0, -PI, PI);
        a
    }

    fn place(w: &mut Blocks, s: &BlocksState, object: usize, onto: usize, z: f32) -> BlocksState {
        let t = s.blocks[onto];
        let m = w.decode(s, &raw_for(w, object, t.x, t.y, z)).unwrap();
        match w.expand(s, &m, 0) {
            Outcome::Child(c) => c,
            Outcome::Infeasible(_) => panic!("infeasible"),
        }
    }

    #[test]
    fn scripted_tower_reaches_the_goal() {
        let mut w = Blocks::new(3).unwrap();
        let s0 = w.start_state(4);
        assert!(!w.is_goal(&s0));
        let s1 = place(&mut w, &s0, 1, 0, 0.3);
        assert_eq!(s1.blocks[1].level, 1);
        assert!(!w.is_goal(&s1));
        let s2 = place(&mut w, &s1, 2, 1, 0.5);
        assert_eq!(s2.blocks[2].level, 2);
        assert!(w.is_goal(&s2));
        let mut obs = vec![0.0; 18];
        w.observe(&s2, &mut obs);
        assert!((obs[14] - 0.25).abs() < 1e-6, "top block centre at 0.25 m");
    }

    #[test]
    fn the_goal_vector_meets_the_desired_goal_exactly_when_the_state_is_a_goal() {
        use curio::GoalConditioned;
        let mut w = Blocks::new(3).unwrap();
        let s0 = w.start_state(4);
        let s1 = place(&mut w, &s0, 1, 0, 0.3);
        let s2 = place(&mut w, &s1, 2, 1, 0.5);
        let mut desired = [0.0];
        w.desired_goal(&mut desired);
        let mut rng = stream(7, 0);
        let mut s = s0;
        let mut states = vec![s0, s1, s2];
        for _ in 0..300 {
            let raw: Vec<f32> = (0..w.k + 4).map(|_| uniform_f32(&mut rng, -1.0, 1.0)).collect();
            if let Outcome::Child(c) = w.expand(&s, &w.decode(&s, &raw).unwrap(), 0) {
                s = c;
                states.push(c);
            }
        }
        for s in &states {
            let mut g = [0.0];
            w.achieved_goal(s, &mut g);
            assert_eq!(w.goal_met(&g, &desired), w.is_goal(s), "achieved {g:?}");
            assert!(w.goal_met(&g, &g), "a state meets the goal it achieved");
        }
        let mut g1 = [0.0];
        w.achieved_goal(&s1, &mut g1);
        let mut g0 = [0.0];
        w.achieved_goal(&s0, &mut g0);
        assert!(w.goal_met(&g1, &g0) && !w.goal_met(&g0, &g1), "higher meets lower, not the reverse");
    }

    #[test]
    fn lifting_a_middle_block_lowers_the_ones_above() {
        let mut w = Blocks::new(3).unwrap();
        let s0 = w.start_state(4);
        let s = place(&mut w, &s0, 1, 0, 0.3);
        let s = place(&mut w, &s, 2, 1, 0.5);
        // Move block 1 (the middle) onto the floor far away: block 2 falls onto block 0.
        let m = w.decode(&s, &raw_for(&w, 1, -0.5, -0.3, 0.2)).unwrap();
        let Outcome::Child(c) = w.expand(&s, &m, 0) else { panic!() };
        assert_eq!((c.blocks[2].on, c.blocks[2].level), (0, 1));
        assert_eq!(c.blocks[1].level, 0);
    }

    #[test]
    fn a_drop_below_the_top_face_does_not_stack() {
        let mut w = Blocks::new(2).unwrap();
        let s = w.start_state(1);
        let c = place(&mut w, &s, 1, 0, 0.1);
        assert_eq!(c.blocks[1].level, 0, "a centre at 0.1 m is inside the block below");
        let d = (c.blocks[1].x - c.blocks[0].x).hypot(c.blocks[1].y - c.blocks[0].y);
        assert!(d >= H, "it tumbles clear of the block it clipped");
    }

    #[test]
    fn non_finite_actions_do_not_decode() {
        let w = Blocks::new(3).unwrap();
        let s = w.start_state(0);
        assert!(w.decode(&s, &[f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).is_none());
        assert!(w.decode(&s, &[0.0, 1.0, 0.0, f32::INFINITY, 0.0, 0.0, 0.0]).is_none());
        assert!(w.decode(&s, &[0.0; 3]).is_none());
        assert!(Blocks::new(1).is_none() && Blocks::new(9).is_none());
    }

    #[test]
    fn random_configurations_cover_the_placement_region_only() {
        let w = Blocks::new(3).unwrap();
        let s = w.start_state(0);
        let (mut rng, mut obs) = (stream(1, 2), vec![0.0; 18]);
        let mut heights = (f32::INFINITY, f32::NEG_INFINITY);
        for _ in 0..2_000 {
            w.sample_configuration(&s, &mut rng, &mut obs);
            for row in obs.chunks_exact(6) {
                let r = row[0].hypot(row[1]);
                assert!((R_MIN - 1e-5..R_MAX + 1e-5).contains(&r), "radius {r}");
                assert!((Z_MIN..Z_MAX).contains(&row[2]) && row[5].abs() <= PI, "{row:?}");
                heights = (heights.0.min(row[2]), heights.1.max(row[2]));
            }
        }
        assert!(heights.0 < Z_MIN + 0.01 && heights.1 > Z_MAX - 0.01, "the whole height range is drawn: {heights:?}");
    }

    #[test]
    fn start_states_do_not_overlap_and_are_seeded() {
        let w = Blocks::new(5).unwrap();
        assert_eq!(w.start_state(3), w.start_state(3));
        assert_ne!(w.start_state(3), w.start_state(4));
        let s = w.start_state(11);
        for (i, a) in s.blocks().iter().enumerate() {
            let r = a.x.hypot(a.y);
            assert!((R_MIN..R_MAX).contains(&r));
            for b in &s.blocks()[i + 1..] {
                assert!((a.x - b.x).abs() > H || (a.y - b.y).abs() > H);
            }
        }
    }
}
