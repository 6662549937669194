//! A piecewise-linear path in configuration space, the result of a motion query.

use super::{MotionError, dist};

/// A piecewise-linear path in configuration space: waypoints stored flat.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    pub(super) dim: usize,
    pub(super) points: Vec<f32>,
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

    pub(super) fn reserve(&mut self, waypoints: usize) {
        let need = waypoints * self.dim;
        if self.points.capacity() < need {
            self.points.reserve(need - self.points.len());
        }
    }
}
