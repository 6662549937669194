//! When to stop: termination conditions as composable values (OMPL's
//! `PlannerTerminationCondition`). Running out is a [`crate::Status`], not an error.

use crate::planner::Progress;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Why a search stopped without a plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum StopReason {
    /// The sample budget is spent.
    Samples,
    /// The wall-time budget is spent.
    WallTime,
    /// The tree reached its node cap.
    Nodes,
    /// Someone raised the external stop flag.
    External,
}

/// A condition checked between planner batches (and, for the sample budget, per sample).
pub trait Termination {
    /// `Some(reason)` once the search should stop.
    fn check(&self, progress: &Progress) -> Option<StopReason>;

    /// How many more samples may run before [`Termination::check`] must be asked again. The
    /// planner cuts a batch short to honour it, so a sample cap is exact.
    fn sample_allowance(&self, progress: &Progress) -> u64 {
        let _ = progress;
        u64::MAX
    }
}

/// Stop after this many samples (macro-action attempts, feasible or not).
#[derive(Debug, Clone, Copy)]
pub struct MaxSamples(pub u64);

impl Termination for MaxSamples {
    fn check(&self, p: &Progress) -> Option<StopReason> {
        (p.samples >= self.0).then_some(StopReason::Samples)
    }
    fn sample_allowance(&self, p: &Progress) -> u64 {
        self.0.saturating_sub(p.samples)
    }
}

/// Stop once this much wall time has passed since `solve` was called.
#[derive(Debug, Clone, Copy)]
pub struct MaxWallTime(pub Duration);

impl Termination for MaxWallTime {
    fn check(&self, p: &Progress) -> Option<StopReason> {
        (p.elapsed >= self.0).then_some(StopReason::WallTime)
    }
}

/// Stop once the tree holds this many nodes.
#[derive(Debug, Clone, Copy)]
pub struct MaxNodes(pub usize);

impl Termination for MaxNodes {
    fn check(&self, p: &Progress) -> Option<StopReason> {
        (p.nodes >= self.0).then_some(StopReason::Nodes)
    }
}

/// Stop when another thread raises the flag (e.g. on Ctrl-C).
#[derive(Debug, Clone, Default)]
pub struct StopFlag(pub Arc<AtomicBool>);

impl StopFlag {
    /// A lowered flag.
    pub fn new() -> Self {
        Self::default()
    }
    /// Raises the flag; the planner stops at its next check.
    pub fn raise(&self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

impl Termination for StopFlag {
    fn check(&self, _p: &Progress) -> Option<StopReason> {
        self.0.load(Ordering::Relaxed).then_some(StopReason::External)
    }
}

/// Stops when either condition does.
#[derive(Debug, Clone, Copy)]
pub struct Or<A, B>(pub A, pub B);

impl<A: Termination, B: Termination> Termination for Or<A, B> {
    fn check(&self, p: &Progress) -> Option<StopReason> {
        self.0.check(p).or_else(|| self.1.check(p))
    }
    fn sample_allowance(&self, p: &Progress) -> u64 {
        self.0.sample_allowance(p).min(self.1.sample_allowance(p))
    }
}

/// Stops when both conditions do (the reason reported is the first's).
#[derive(Debug, Clone, Copy)]
pub struct And<A, B>(pub A, pub B);

impl<A: Termination, B: Termination> Termination for And<A, B> {
    fn check(&self, p: &Progress) -> Option<StopReason> {
        let a = self.0.check(p)?;
        self.1.check(p).map(|_| a)
    }
    fn sample_allowance(&self, p: &Progress) -> u64 {
        self.0.sample_allowance(p).max(self.1.sample_allowance(p))
    }
}

impl<T: Termination + ?Sized> Termination for &T {
    fn check(&self, p: &Progress) -> Option<StopReason> {
        (**self).check(p)
    }
    fn sample_allowance(&self, p: &Progress) -> u64 {
        (**self).sample_allowance(p)
    }
}

/// `.or()` and `.and()` on every condition.
pub trait TerminationExt: Termination + Sized {
    /// Stop when `self` or `other` does.
    fn or<B: Termination>(self, other: B) -> Or<Self, B> {
        Or(self, other)
    }
    /// Stop when `self` and `other` both do.
    fn and<B: Termination>(self, other: B) -> And<Self, B> {
        And(self, other)
    }
}

impl<T: Termination> TerminationExt for T {}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(samples: u64, nodes: usize, secs: u64) -> Progress {
        Progress { samples, nodes, elapsed: Duration::from_secs(secs), ..Progress::default() }
    }

    #[test]
    fn combinators_compose() {
        let t = MaxSamples(10).or(MaxNodes(5));
        assert_eq!(t.check(&at(3, 1, 0)), None);
        assert_eq!(t.check(&at(10, 1, 0)), Some(StopReason::Samples));
        assert_eq!(t.check(&at(3, 5, 0)), Some(StopReason::Nodes));
        assert_eq!(t.sample_allowance(&at(3, 1, 0)), 7);
        let both = MaxSamples(10).and(MaxWallTime(Duration::from_secs(2)));
        assert_eq!(both.check(&at(10, 1, 1)), None);
        assert_eq!(both.check(&at(10, 1, 2)), Some(StopReason::Samples));
        let flag = StopFlag::new();
        let t = MaxSamples(100).or(flag.clone());
        assert_eq!(t.check(&at(0, 0, 0)), None);
        flag.raise();
        assert_eq!(t.check(&at(0, 0, 0)), Some(StopReason::External));
    }
}
