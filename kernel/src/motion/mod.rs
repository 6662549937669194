//! Motion planning over joint configurations: RRT-Connect and path shortcutting, so that a
//! simulator's macro-action expander can turn "move the arm from here to there" into a
//! collision-free path without the kernel knowing what a robot or an obstacle is.
//!
//! Configurations are plain `&[f32]` of a fixed dimension; the caller supplies the box the
//! samples are drawn from and a [`Validity`] check (a closure works). A motion between two
//! configurations is valid when every point on the straight segment, sampled at
//! [`RrtConfig::resolution`], is valid.
//!
//! Storage: an [`RrtConnect`] owns its two trees as flat `Vec`s reserved once for
//! [`RrtConfig::max_nodes`] nodes each, plus its scratch configurations, and clears (never frees)
//! them at the start of every query; the result is written into a caller-owned [`Path`] that is
//! likewise cleared and refilled. After the first query of a given dimension no query allocates.
//! (A `bumpalo` arena would give the same property; flat `Vec`s keep the trees contiguous for
//! the nearest-neighbour scan, which dominates the planner's own cost.)
//!
//! ```
//! use curio::motion::{Bounds, Path, RrtConfig, RrtConnect};
//! let bounds = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
//! let mut rrt = RrtConnect::new(2, RrtConfig::default()).unwrap();
//! let mut path = Path::new(2);
//! let mut rng = curio::rng::stream(7, 0);
//! // A wall at x = 0.5 with a gap above y = 0.8.
//! let mut valid = |q: &[f32]| !((0.45..0.55).contains(&q[0]) && q[1] < 0.8);
//! rrt.plan(&bounds, &[0.1, 0.1], &[0.9, 0.1], &mut valid, &mut rng, &mut path).unwrap();
//! assert_eq!(path.waypoint(0), &[0.1, 0.1]);
//! assert_eq!(path.waypoint(path.len() - 1), &[0.9, 0.1]);
//! ```

mod path;
mod rrt;

pub use path::Path;
pub use rrt::{PlanStats, RrtConnect};

use crate::rng::{PlanRng, unit_f32};

/// A configuration-space validity check: `true` when the configuration is allowed (in limits,
/// collision-free, whatever the caller means). Implemented for every `FnMut(&[f32]) -> bool`.
pub trait Validity {
    /// Whether `q` is a valid configuration.
    fn is_valid(&mut self, q: &[f32]) -> bool;
}

impl<F: FnMut(&[f32]) -> bool> Validity for F {
    #[inline]
    fn is_valid(&mut self, q: &[f32]) -> bool {
        self(q)
    }
}

/// Why a motion query failed. Bad input is reported here rather than by a panic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MotionError {
    /// A configuration or bound has the wrong length.
    #[error("dimension mismatch: expected {expected}, got {got}")]
    Dimension {
        /// The planner's dimension.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A configuration or bound contains NaN or an infinity.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// A lower bound exceeds its upper bound, or a configuration value is out of range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(&'static str),
    /// The start configuration is outside the bounds or fails the validity check.
    #[error("the start configuration is invalid")]
    InvalidStart,
    /// The goal configuration is outside the bounds or fails the validity check.
    #[error("the goal configuration is invalid")]
    InvalidGoal,
    /// No path was found within the iteration or node budget.
    #[error("no path found in {iterations} iterations")]
    NoPath {
        /// Iterations run before giving up.
        iterations: u32,
    },
}

/// The box configurations are sampled from (joint limits, usually).
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    lower: Vec<f32>,
    upper: Vec<f32>,
}

impl Bounds {
    /// Bounds from per-dimension lower and upper limits (finite, same length, `lower <= upper`).
    pub fn new(lower: Vec<f32>, upper: Vec<f32>) -> Result<Self, MotionError> {
        if lower.len() != upper.len() {
            return Err(MotionError::Dimension { expected: lower.len(), got: upper.len() });
        }
        if lower.iter().chain(&upper).any(|v| !v.is_finite()) {
            return Err(MotionError::NonFinite("bounds"));
        }
        if lower.iter().zip(&upper).any(|(l, u)| l > u) {
            return Err(MotionError::InvalidParameter("a lower bound exceeds its upper bound"));
        }
        Ok(Self { lower, upper })
    }

    /// The number of dimensions.
    pub fn dim(&self) -> usize {
        self.lower.len()
    }

    /// Lower limits.
    pub fn lower(&self) -> &[f32] {
        &self.lower
    }

    /// Upper limits.
    pub fn upper(&self) -> &[f32] {
        &self.upper
    }

    /// Whether `q` lies inside the box (inclusive).
    pub fn contains(&self, q: &[f32]) -> bool {
        q.len() == self.dim() && q.iter().zip(self.lower.iter().zip(&self.upper)).all(|(v, (l, u))| (*l..=*u).contains(v))
    }

    fn sample(&self, rng: &mut PlanRng, out: &mut [f32]) {
        for ((o, l), u) in out.iter_mut().zip(&self.lower).zip(&self.upper) {
            *o = l + (u - l) * unit_f32(rng);
        }
    }
}

/// RRT-Connect's budgets and resolutions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrtConfig {
    /// The largest step a tree grows by in one extension (Euclidean, configuration units).
    pub step: f32,
    /// The spacing at which motions are checked (Euclidean, configuration units).
    pub resolution: f32,
    /// Sample-extend-connect rounds before reporting [`MotionError::NoPath`].
    pub max_iterations: u32,
    /// Capacity of each tree; a full tree ends the query with [`MotionError::NoPath`].
    pub max_nodes: usize,
    /// Shortcutting attempts applied to a found path (0 = return the raw tree path).
    pub shortcut_iterations: u32,
}

impl Default for RrtConfig {
    /// Values suited to a 7-joint arm in radians: 0.3 rad steps checked every 0.05 rad.
    fn default() -> Self {
        Self { step: 0.3, resolution: 0.05, max_iterations: 500, max_nodes: 2048, shortcut_iterations: 32 }
    }
}

impl RrtConfig {
    fn validate(&self) -> Result<(), MotionError> {
        if !(self.step.is_finite() && self.step > 0.0) {
            return Err(MotionError::InvalidParameter("step must be positive and finite"));
        }
        if !(self.resolution.is_finite() && self.resolution > 0.0) {
            return Err(MotionError::InvalidParameter("resolution must be positive and finite"));
        }
        if self.max_nodes < 2 {
            return Err(MotionError::InvalidParameter("max_nodes must be at least 2"));
        }
        Ok(())
    }
}

fn dist2(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

fn dist(a: &[f32], b: &[f32]) -> f32 {
    dist2(a, b).sqrt()
}
