//! RRT-Connect over `&[f32]` configurations, with path shortcutting.

use super::{Bounds, MotionError, Path, RrtConfig, Validity, dist, dist2};
use crate::rng::PlanRng;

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
        let mut stats = self.plan_raw(bounds, start, goal, valid, rng, out)?;
        if stats.iterations > 0 {
            self.shortcut_in_place(out, valid, self.config.shortcut_iterations, rng);
            stats.checks = self.checks;
        }
        Ok(stats)
    }

    /// [`RrtConnect::plan`] without the shortcutting: the raw path of the two trees. Whether a
    /// path exists is the same answer either way, so a caller that only needs that answer,
    /// and no longer needs `rng`, skips the shortcutting's validity checks; with the same RNG
    /// state, `plan` leaves `rng` further on than this does.
    pub fn plan_raw<V: Validity + ?Sized>(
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
///
/// The order is that of OMPL's discrete motion validator: the end first (a tree extension that
/// fails mostly fails there), then the interior by bisection — the midpoint, then the quarter
/// points, and so on — so a collision anywhere on the segment is met after few checks instead
/// of after every check before it. The verdict is the same as checking in sequence; only the
/// number of checks of an invalid motion changes.
fn motion_valid<V: Validity + ?Sized>(resolution: f32, q: &mut [f32], checks: &mut u64, valid: &mut V, a: &[f32], b: &[f32]) -> bool {
    let d = dist(a, b);
    let n = (d / resolution).ceil().max(1.0) as usize;
    q.copy_from_slice(b);
    *checks += 1;
    if !valid.is_valid(q) {
        return false;
    }
    // Every k in 1..n is an odd multiple of exactly one power of two h: visiting the odd
    // multiples of h for h = p/2, p/4, …, 1 (p the power of two ≥ n) sees each once, coarse
    // to fine, without a queue.
    let mut h = n.next_power_of_two() / 2;
    while h >= 1 {
        let mut k = h;
        while k < n {
            let t = k as f32 / n as f32;
            for ((o, x), y) in q.iter_mut().zip(a).zip(b) {
                *o = x + (y - x) * t;
            }
            *checks += 1;
            if !valid.is_valid(q) {
                return false;
            }
            k += 2 * h;
        }
        h /= 2;
    }
    true
}
