//! `simple-2d`: the released code's debugging world (original-code.md §3.5) — a point that moves
//! 0.1 per step in a chosen direction inside [−1, 1]², with the goal x > 0.5 and y > 0.5.

use curio::rng::{PlanRng, uniform_f32};
use curio::{Outcome, SampleConfiguration, SimSpec, Simulator};
use serde::{Deserialize, Serialize};

/// The 2-D point world. State `[x, y]`, start `(0, 0)`; action `[angle, unused]`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Simple2d;

/// Move 0.1 in direction (sin, cos) of `angle`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Move {
    /// Direction in radians (raw action × π).
    pub angle: f32,
}

impl Simple2d {
    /// Step length of one macro-action.
    pub const STEP: f32 = 0.1;

    /// The start state `(0, 0)`.
    pub fn start_state(&self) -> [f32; 2] {
        [0.0, 0.0]
    }
}

impl Simulator for Simple2d {
    type State = [f32; 2];
    type MacroAction = Move;

    fn spec(&self) -> SimSpec {
        SimSpec::new(2, 2)
    }

    fn observe(&self, state: &[f32; 2], obs: &mut [f32]) {
        obs.copy_from_slice(state);
    }

    fn decode(&self, _state: &Self::State, raw: &[f32]) -> Option<Move> {
        // Only the first value steers, but a raw action of another length, or with a
        // non-finite value anywhere, is not one this world's policy produced.
        match *raw {
            [a, b] if a.is_finite() && b.is_finite() => Some(Move { angle: a * std::f32::consts::PI }),
            _ => None,
        }
    }

    fn expand(&mut self, s: &[f32; 2], m: &Move, _seed: u64) -> Outcome<[f32; 2]> {
        // A hand-built Move with a non-finite angle would clamp NaN into the state.
        if !m.angle.is_finite() {
            return Outcome::Infeasible(curio::Infeasible::BadAction);
        }
        let (sin, cos) = m.angle.sin_cos();
        Outcome::Child([(s[0] + Self::STEP * sin).clamp(-1.0, 1.0), (s[1] + Self::STEP * cos).clamp(-1.0, 1.0)])
    }

    fn is_goal(&self, s: &[f32; 2]) -> bool {
        s[0] > 0.5 && s[1] > 0.5
    }
}

impl SampleConfiguration for Simple2d {
    /// A point uniform over the square [−1, 1)² the world is clamped to.
    fn sample_configuration(&self, _reference: &[f32; 2], rng: &mut PlanRng, obs: &mut [f32]) {
        for v in &mut obs[..2] {
            *v = uniform_f32(rng, -1.0, 1.0);
        }
    }
}

impl curio::GoalConditioned for Simple2d {
    /// The point itself: the goal quadrant is its lower corner, met componentwise.
    fn goal_dim(&self) -> usize {
        2
    }

    fn achieved_goal(&self, state: &[f32; 2], out: &mut [f32]) {
        out[..2].copy_from_slice(state);
    }

    /// The corner just inside the open quadrant x > 0.5, y > 0.5.
    fn desired_goal(&self, out: &mut [f32]) {
        out[..2].fill(0.5f32.next_up());
    }

    fn goal_met(&self, achieved: &[f32], desired: &[f32]) -> bool {
        achieved[0] >= desired[0] && achieved[1] >= desired[1]
    }
}

/// A point's two coordinates by their bits: the state is its own encoding.
impl curio::StateCodec for Simple2d {
    fn state_storage(&self) -> curio::StateStorage {
        curio::StateStorage::Encoded
    }

    fn encode_state(&self, state: &[f32; 2], out: &mut Vec<u8>) -> Result<(), curio::CheckpointError> {
        for v in state {
            out.extend_from_slice(&v.to_bits().to_le_bytes());
        }
        Ok(())
    }

    fn decode_state(&self, bytes: &[u8]) -> Result<[f32; 2], curio::CheckpointError> {
        match bytes {
            [a @ .., b0, b1, b2, b3] if a.len() == 4 => {
                let x = f32::from_bits(u32::from_le_bytes([a[0], a[1], a[2], a[3]]));
                let y = f32::from_bits(u32::from_le_bytes([*b0, *b1, *b2, *b3]));
                Ok([x, y])
            }
            _ => Err(curio::CheckpointError::Corrupt(format!("a simple-2d state is 8 bytes, got {}", bytes.len()))),
        }
    }
}
