//! When to stop: termination conditions as composable values (OMPL's
//! `PlannerTerminationCondition`). Running out is a [`crate::Status`], not an error.
//!
//! The planner asks [`Termination::check`] before every batch and again at sample boundaries
//! inside a batch (every few samples, with [`Progress::elapsed`] refreshed and every other
//! counter as of the batch's start), so a wall-time limit or a stop flag interrupts a batch of
//! slow arm samples instead of waiting for it. What happens to the interrupted batch is
//! described on [`crate::Planner::solve`].

use crate::progress::Progress;
use std::cell::RefCell;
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
    /// A condition built with [`from_fn`] said stop.
    Condition,
    /// The tree holds [`crate::PlannerConfig::node_capacity`] nodes: it never grows past the
    /// room reserved for it (growing would allocate on the search path).
    TreeFull,
}

/// A condition checked before every planner batch and at sample boundaries inside one (see the
/// module docs); the sample budget is honoured exactly through [`Termination::sample_allowance`].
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

/// Stop once the planner has spent this much wall time in `solve`, summed over every call (as
/// [`MaxSamples`] counts samples over every call): a search resumed by another `solve` call runs
/// against what is left of the same budget, and one already past it stops at once. For a
/// per-call limit, pass `MaxWallTime(planner.progress().elapsed + limit)`.
///
/// It interrupts a batch at a sample boundary, so a run it stops is not reproducible.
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

/// A condition from a closure over the counters (see [`from_fn`]). Its reason is
/// [`StopReason::Condition`].
pub struct FromFn<F>(RefCell<F>);

/// A termination condition that stops once `f` returns `true`, e.g.
/// `from_fn(|p| p.feasible > 100)`. `f` may keep state (`FnMut`): the planner calls it from its
/// own thread only. Inside a batch it sees [`Progress::elapsed`] refreshed and the other counters
/// as of the batch's start, so a condition on counters stops at a batch boundary.
pub fn from_fn<F: FnMut(&Progress) -> bool>(f: F) -> FromFn<F> {
    FromFn(RefCell::new(f))
}

impl<F: FnMut(&Progress) -> bool> Termination for FromFn<F> {
    fn check(&self, p: &Progress) -> Option<StopReason> {
        // `check` is never re-entered, so the borrow cannot fail; a failed one just says go on.
        let mut f = self.0.try_borrow_mut().ok()?;
        f(p).then_some(StopReason::Condition)
    }
}

impl<F> std::fmt::Debug for FromFn<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("FromFn")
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

    #[test]
    fn closures_are_conditions_and_may_keep_state() {
        let mut calls = 0;
        let t = from_fn(|p: &Progress| {
            calls += 1;
            p.nodes >= 3 || calls > 3
        })
        .or(MaxSamples(50));
        assert_eq!(t.check(&at(0, 1, 0)), None);
        assert_eq!(t.check(&at(0, 3, 0)), Some(StopReason::Condition));
        assert_eq!(t.sample_allowance(&at(20, 1, 0)), 30, "a closure leaves the sample allowance alone");
        assert_eq!(t.check(&at(0, 1, 0)), None);
        assert_eq!(t.check(&at(0, 1, 0)), Some(StopReason::Condition), "the fourth call stops on the closure's own state");
    }
}
