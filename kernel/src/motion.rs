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

/// A piecewise-linear path in configuration space: waypoints stored flat.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    dim: usize,
    points: Vec<f32>,
}

impl Path {
    /// An empty path of configurations of length `dim`.
    pub fn new(dim: usize) -> Self {
        Self { dim, points: Vec::new() }
    }

    /// An empty path with room for `waypoints` waypoints (so filling it never allocates).
    pub fn with_capacity(dim: usize, waypoints: usize) -> Self {
        Self { dim, points: Vec::with_capacity(dim * waypoints) }
    }

    /// The dimension of each waypoint.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of waypoints.
    pub fn len(&self) -> usize {
        self.points.len().checked_div(self.dim).unwrap_or(0)
    }

    /// Whether the path has no waypoints.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Waypoint `i` (panics if `i >= len()`, like slice indexing).
    pub fn waypoint(&self, i: usize) -> &[f32] {
        &self.points[i * self.dim..(i + 1) * self.dim]
    }

    /// All waypoints in order.
    pub fn waypoints(&self) -> impl ExactSizeIterator<Item = &[f32]> + '_ {
        self.points.chunks_exact(self.dim.max(1))
    }

    /// The flat waypoint storage (`len() * dim()` values).
    pub fn as_flat(&self) -> &[f32] {
        &self.points
    }

    /// Removes every waypoint, keeping the storage.
    pub fn clear(&mut self) {
        self.points.clear();
    }

    /// Removes every waypoint and sets a new dimension.
    pub fn reset(&mut self, dim: usize) {
        self.points.clear();
        self.dim = dim;
    }

    /// Appends a waypoint (must be `dim()` long).
    pub fn push(&mut self, q: &[f32]) -> Result<(), MotionError> {
        if q.len() != self.dim {
            return Err(MotionError::Dimension { expected: self.dim, got: q.len() });
        }
        self.points.extend_from_slice(q);
        Ok(())
    }

    /// Appends the waypoints of `other`, skipping its first one when it equals this path's last.
    pub fn append(&mut self, other: &Path) -> Result<(), MotionError> {
        if other.dim != self.dim {
            return Err(MotionError::Dimension { expected: self.dim, got: other.dim });
        }
        let skip = !self.is_empty() && !other.is_empty() && self.waypoint(self.len() - 1) == other.waypoint(0);
        let from = if skip { self.dim } else { 0 };
        self.points.extend_from_slice(&other.points[from..]);
        Ok(())
    }

    /// Euclidean length of the path.
    pub fn length(&self) -> f32 {
        self.points.chunks_exact(self.dim.max(1)).zip(self.points.chunks_exact(self.dim.max(1)).skip(1)).map(|(a, b)| dist(a, b)).sum()
    }

    fn reserve(&mut self, waypoints: usize) {
        let need = waypoints * self.dim;
        if self.points.capacity() < need {
            self.points.reserve(need - self.points.len());
        }
    }
}

/// What a successful query did (for budgets and benchmarks).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PlanStats {
    /// Sample-extend-connect rounds run (0 when start and goal connect directly).
    pub iterations: u32,
    /// Nodes in both trees at the end.
    pub nodes: usize,
    /// Validity checks made, including those of shortcutting.
    pub checks: u64,
}

#[derive(Debug, Clone)]
struct Tree {
    points: Vec<f32>,
    parents: Vec<u32>,
}

impl Tree {
    fn new() -> Self {
        Self { points: Vec::new(), parents: Vec::new() }
    }

    fn reserve(&mut self, dim: usize, nodes: usize) {
        self.points.reserve(nodes * dim);
        self.parents.reserve(nodes);
    }

    fn clear(&mut self) {
        self.points.clear();
        self.parents.clear();
    }

    fn len(&self) -> usize {
        self.parents.len()
    }

    fn push(&mut self, q: &[f32], parent: u32) -> u32 {
        self.points.extend_from_slice(q);
        self.parents.push(parent);
        (self.parents.len() - 1) as u32
    }

    fn point(&self, dim: usize, i: u32) -> &[f32] {
        let i = i as usize;
        &self.points[i * dim..(i + 1) * dim]
    }

    /// Index of the node closest to `q` (ties go to the older node, so results are stable).
    fn nearest(&self, dim: usize, q: &[f32]) -> u32 {
        let mut best = 0;
        let mut best_d = f32::INFINITY;
        for (i, p) in self.points.chunks_exact(dim).enumerate() {
            let d = dist2(p, q);
            if d < best_d {
                best_d = d;
                best = i;
            }
        }
        best as u32
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Extend {
    Trapped,
    Advanced(u32),
    Reached(u32),
}

/// RRT-Connect (Kuffner & LaValle, 2000): two trees grown from start and goal, each extension
/// of one followed by a greedy connect of the other. Reusable across queries of one dimension.
#[derive(Debug, Clone)]
pub struct RrtConnect {
    dim: usize,
    config: RrtConfig,
    trees: [Tree; 2],
    sample: Vec<f32>,
    target: Vec<f32>,
    near: Vec<f32>,
    q_new: Vec<f32>,
    interp: Vec<f32>,
    checks: u64,
}

impl RrtConnect {
    /// A planner for `dim`-dimensional configurations with its storage reserved up front.
    pub fn new(dim: usize, config: RrtConfig) -> Result<Self, MotionError> {
        config.validate()?;
        if dim == 0 {
            return Err(MotionError::InvalidParameter("dimension must be positive"));
        }
        let mut trees = [Tree::new(), Tree::new()];
        for t in &mut trees {
            t.reserve(dim, config.max_nodes);
        }
        let z = vec![0.0; dim];
        Ok(Self { dim, config, trees, sample: z.clone(), target: z.clone(), near: z.clone(), q_new: z.clone(), interp: z, checks: 0 })
    }

    /// The configuration dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The budgets in use.
    pub fn config(&self) -> &RrtConfig {
        &self.config
    }

    /// Replaces the budgets (storage grows once if `max_nodes` grew).
    pub fn set_config(&mut self, config: RrtConfig) -> Result<(), MotionError> {
        config.validate()?;
        for t in &mut self.trees {
            t.clear();
            t.reserve(self.dim, config.max_nodes);
        }
        self.config = config;
        Ok(())
    }

    /// Plans a collision-free path from `start` to `goal` inside `bounds`, writes it (start
    /// first, goal last, shortcut per [`RrtConfig::shortcut_iterations`]) into `out`, and
    /// reports what it did. All randomness comes from `rng`; the same inputs and RNG state give
    /// the same path.
    pub fn plan<V: Validity + ?Sized>(
        &mut self,
        bounds: &Bounds,
        start: &[f32],
        goal: &[f32],
        valid: &mut V,
        rng: &mut PlanRng,
        out: &mut Path,
    ) -> Result<PlanStats, MotionError> {
        let dim = self.dim;
        for len in [bounds.dim(), start.len(), goal.len()] {
            if len != dim {
                return Err(MotionError::Dimension { expected: dim, got: len });
            }
        }
        if start.iter().any(|v| !v.is_finite()) {
            return Err(MotionError::NonFinite("start"));
        }
        if goal.iter().any(|v| !v.is_finite()) {
            return Err(MotionError::NonFinite("goal"));
        }
        self.checks = 0;
        out.reset(dim);
        out.reserve(2);
        if !bounds.contains(start) || !self.check(valid, start) {
            return Err(MotionError::InvalidStart);
        }
        if !bounds.contains(goal) || !self.check(valid, goal) {
            return Err(MotionError::InvalidGoal);
        }
        for t in &mut self.trees {
            t.clear();
        }
        if motion_valid(self.config.resolution, &mut self.interp, &mut self.checks, valid, start, goal) {
            out.points.extend_from_slice(start);
            out.points.extend_from_slice(goal);
            return Ok(PlanStats { iterations: 0, nodes: 2, checks: self.checks });
        }
        self.trees[0].push(start, u32::MAX);
        self.trees[1].push(goal, u32::MAX);
        // `a` is the tree that extends towards the sample this round; the trees swap roles.
        let mut a = 0usize;
        let mut iterations = 0;
        while iterations < self.config.max_iterations {
            iterations += 1;
            bounds.sample(rng, &mut self.sample);
            let new_a = match self.extend(a, Goal::Sample, valid) {
                Extend::Trapped => {
                    a = 1 - a;
                    continue;
                }
                Extend::Advanced(i) | Extend::Reached(i) => i,
            };
            let b = 1 - a;
            self.target.copy_from_slice(self.trees[a].point(dim, new_a));
            let reached = loop {
                match self.extend(b, Goal::Target, valid) {
                    Extend::Trapped => break None,
                    Extend::Advanced(_) => continue,
                    Extend::Reached(j) => break Some(j),
                }
            };
            if let Some(new_b) = reached {
                let (node_start, node_goal) = if a == 0 { (new_a, new_b) } else { (new_b, new_a) };
                self.write_path(node_start, node_goal, out);
                let nodes = self.trees[0].len() + self.trees[1].len();
                self.shortcut_in_place(out, valid, self.config.shortcut_iterations, rng);
                return Ok(PlanStats { iterations, nodes, checks: self.checks });
            }
            if self.trees[0].len() >= self.config.max_nodes || self.trees[1].len() >= self.config.max_nodes {
                break;
            }
            a = 1 - a;
        }
        Err(MotionError::NoPath { iterations })
    }

    /// Shortcuts `path` in place: `iterations` times, picks two waypoints at random and, when
    /// the straight motion between them is valid, drops the waypoints in between. Endpoints are
    /// kept. Returns the number of validity checks made.
    pub fn shortcut<V: Validity + ?Sized>(
        &mut self,
        path: &mut Path,
        valid: &mut V,
        iterations: u32,
        rng: &mut PlanRng,
    ) -> Result<u64, MotionError> {
        if path.dim != self.dim {
            return Err(MotionError::Dimension { expected: self.dim, got: path.dim });
        }
        if path.points.iter().any(|v| !v.is_finite()) {
            return Err(MotionError::NonFinite("path"));
        }
        let before = self.checks;
        self.shortcut_in_place(path, valid, iterations, rng);
        Ok(self.checks - before)
    }

    /// Whether the straight motion from `a` to `b` is valid at the planner's resolution (both
    /// endpoints included).
    pub fn check_motion<V: Validity + ?Sized>(&mut self, valid: &mut V, a: &[f32], b: &[f32]) -> Result<bool, MotionError> {
        for q in [a, b] {
            if q.len() != self.dim {
                return Err(MotionError::Dimension { expected: self.dim, got: q.len() });
            }
            if q.iter().any(|v| !v.is_finite()) {
                return Err(MotionError::NonFinite("motion endpoint"));
            }
        }
        Ok(self.check(valid, a) && motion_valid(self.config.resolution, &mut self.interp, &mut self.checks, valid, a, b))
    }

    fn shortcut_in_place<V: Validity + ?Sized>(&mut self, path: &mut Path, valid: &mut V, iterations: u32, rng: &mut PlanRng) {
        let dim = self.dim;
        for _ in 0..iterations {
            let n = path.len();
            if n < 3 {
                break;
            }
            let i = crate::rng::below(rng, n);
            let j = crate::rng::below(rng, n);
            let (i, j) = if i < j { (i, j) } else { (j, i) };
            if j < i + 2 {
                continue;
            }
            self.near.copy_from_slice(path.waypoint(i));
            self.q_new.copy_from_slice(path.waypoint(j));
            if motion_valid(self.config.resolution, &mut self.interp, &mut self.checks, valid, &self.near, &self.q_new) {
                path.points.drain((i + 1) * dim..j * dim);
            }
        }
    }

    fn check<V: Validity + ?Sized>(&mut self, valid: &mut V, q: &[f32]) -> bool {
        self.checks += 1;
        valid.is_valid(q)
    }

    /// Grows `tree` by at most one step towards the sample or the connect target.
    fn extend<V: Validity + ?Sized>(&mut self, tree: usize, goal: Goal, valid: &mut V) -> Extend {
        let dim = self.dim;
        if self.trees[tree].len() >= self.config.max_nodes {
            return Extend::Trapped;
        }
        let target: &[f32] = match goal {
            Goal::Sample => &self.sample,
            Goal::Target => &self.target,
        };
        let near = self.trees[tree].nearest(dim, target);
        self.near.copy_from_slice(self.trees[tree].point(dim, near));
        let d = dist(&self.near, target);
        let reached = d <= self.config.step;
        if reached {
            self.q_new.copy_from_slice(target);
        } else {
            let s = self.config.step / d;
            for ((o, x), y) in self.q_new.iter_mut().zip(&self.near).zip(target) {
                *o = x + (y - x) * s;
            }
        }
        if !motion_valid(self.config.resolution, &mut self.interp, &mut self.checks, valid, &self.near, &self.q_new) {
            return Extend::Trapped;
        }
        let i = self.trees[tree].push(&self.q_new, near);
        if reached { Extend::Reached(i) } else { Extend::Advanced(i) }
    }

    fn write_path(&mut self, node_start: u32, node_goal: u32, out: &mut Path) {
        let dim = self.dim;
        out.reset(dim);
        // Start-tree branch: walk from the meeting node up to the root, then reverse in place.
        let mut i = node_start;
        let mut count = 0;
        loop {
            out.points.extend_from_slice(self.trees[0].point(dim, i));
            count += 1;
            match self.trees[0].parents[i as usize] {
                u32::MAX => break,
                p => i = p,
            }
        }
        for k in 0..count / 2 {
            for c in 0..dim {
                out.points.swap(k * dim + c, (count - 1 - k) * dim + c);
            }
        }
        // Goal-tree branch after the meeting node (which duplicates the start tree's) to the goal.
        let mut j = self.trees[1].parents[node_goal as usize];
        while j != u32::MAX {
            out.points.extend_from_slice(self.trees[1].point(dim, j));
            j = self.trees[1].parents[j as usize];
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Goal {
    Sample,
    Target,
}

/// Checks the interior points and the end `b` of the segment `a → b` (`a` is assumed valid).
fn motion_valid<V: Validity + ?Sized>(resolution: f32, q: &mut [f32], checks: &mut u64, valid: &mut V, a: &[f32], b: &[f32]) -> bool {
    let d = dist(a, b);
    let n = (d / resolution).ceil().max(1.0) as usize;
    for k in 1..=n {
        if k == n {
            q.copy_from_slice(b);
        } else {
            let t = k as f32 / n as f32;
            for ((o, x), y) in q.iter_mut().zip(a).zip(b) {
                *o = x + (y - x) * t;
            }
        }
        *checks += 1;
        if !valid.is_valid(q) {
            return false;
        }
    }
    true
}

fn dist2(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

fn dist(a: &[f32], b: &[f32]) -> f32 {
    dist2(a, b).sqrt()
}
