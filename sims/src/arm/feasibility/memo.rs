//! A memo of IK's seeded attempts: the planner asks for the same pick pose from the same home
//! seed every time it samples a PickPlace of one object from one node, and the seeded attempt
//! draws no random numbers, so its outcome can be looked up instead of descended again.
//!
//! Keys are the bits of everything the attempt reads (target, seed, budgets), so a hit returns
//! exactly what the descent would; a miss (or a slot taken by another key) only costs the
//! descent. Direct-mapped and sized once: looking up and storing allocate nothing.

use crate::arm::chain::Frame;
use crate::arm::kinematics::{IkConfig, IkMode};

/// Slots in the table (a power of two).
const SLOTS: usize = 512;

/// What a seeded attempt gave: joint values, or the (position, rotation) error it stopped at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Seeded<'a> {
    Solved(&'a [f64]),
    Failed(f64, f64),
}

#[derive(Debug, Clone)]
pub(super) struct SeededMemo {
    dof: usize,
    key_len: usize,
    /// The key being looked up or stored ([`SeededMemo::key`] fills it).
    key: Vec<u64>,
    keys: Vec<u64>,
    /// Per slot: 0 empty, 1 solved, 2 failed.
    state: Vec<u8>,
    q: Vec<f64>,
    error: Vec<(f64, f64)>,
}

impl SeededMemo {
    pub(super) fn new(dof: usize) -> Self {
        // Target (translation, rotation), seed, five budgets, and frame with mode.
        let key_len = 7 + dof + 5 + 1;
        Self {
            dof,
            key_len,
            key: vec![0; key_len],
            keys: vec![0; SLOTS * key_len],
            state: vec![0; SLOTS],
            q: vec![0.0; SLOTS * dof],
            error: vec![(0.0, 0.0); SLOTS],
        }
    }

    /// Sets the key of the attempt for `target` from `seed` (`dof` long) under `cfg`, and
    /// returns its slot.
    pub(super) fn key(&mut self, target: &Frame, frame: usize, mode: IkMode, seed: &[f64], cfg: &IkConfig) -> usize {
        let t = target.translation;
        let r = target.rotation;
        let budgets = [cfg.max_iterations as f64, cfg.position_tolerance, cfg.rotation_tolerance, cfg.damping, cfg.max_step];
        let words = [t.x, t.y, t.z, r.x, r.y, r.z, r.w].into_iter().chain(seed.iter().copied()).chain(budgets).map(f64::to_bits);
        let mut h: u64 = 0;
        for (k, w) in self.key.iter_mut().zip(words) {
            *k = w;
            h = (h.rotate_left(5) ^ w).wrapping_mul(0x517c_c1b7_2722_0a95);
        }
        let last = (frame as u64) << 1 | (mode == IkMode::Position) as u64;
        self.key[self.key_len - 1] = last;
        h = (h.rotate_left(5) ^ last).wrapping_mul(0x517c_c1b7_2722_0a95);
        (h >> (64 - SLOTS.trailing_zeros())) as usize
    }

    /// The stored outcome of the current key in `slot`, if that slot holds it.
    pub(super) fn get(&self, slot: usize) -> Option<Seeded<'_>> {
        let held = &self.keys[slot * self.key_len..(slot + 1) * self.key_len];
        match self.state[slot] {
            1 if held == self.key.as_slice() => Some(Seeded::Solved(&self.q[slot * self.dof..(slot + 1) * self.dof])),
            2 if held == self.key.as_slice() => {
                let (p, r) = self.error[slot];
                Some(Seeded::Failed(p, r))
            }
            _ => None,
        }
    }

    /// Stores `outcome` for the current key in `slot`, replacing what the slot held.
    pub(super) fn put(&mut self, slot: usize, outcome: Seeded<'_>) {
        self.keys[slot * self.key_len..(slot + 1) * self.key_len].copy_from_slice(&self.key);
        match outcome {
            Seeded::Solved(q) => {
                self.q[slot * self.dof..(slot + 1) * self.dof].copy_from_slice(q);
                self.state[slot] = 1;
            }
            Seeded::Failed(p, r) => {
                self.error[slot] = (p, r);
                self.state[slot] = 2;
            }
        }
    }
}
