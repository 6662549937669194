//! When to stop: termination conditions as composable values (OMPL's
//! `PlannerTerminationCondition`). Running out is a [`crate::Status`], not an error.
//!
//! The planner asks [`Termination::check`] before every batch and again at sample boundaries
//! inside a batch (every few samples, with [`Progress::elapsed`] refreshed and every other
//! counter as of the batch's start), so a wall-time limit or a stop flag interrupts a batch of
//! slow arm samples instead of waiting for it. What happens to the interrupted batch is
//! described on [`crate::Planner::solve`].

use crate::progress::Progress;
use std::cell::{Cell, RefCell};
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
    /// The process's resident memory reached the [`MaxMemory`] limit.
    Memory,
}

impl StopReason {
    /// Kebab-case name for run files and logs (`samples`, `wall-time`, `tree-full`, …): a run
    /// record's status is `budget:` and this name.
    pub fn name(self) -> &'static str {
        match self {
            StopReason::Samples => "samples",
            StopReason::WallTime => "wall-time",
            StopReason::Nodes => "nodes",
            StopReason::External => "external",
            StopReason::Condition => "condition",
            StopReason::TreeFull => "tree-full",
            StopReason::Memory => "memory",
        }
    }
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

/// Stop once the process's resident memory (RSS, what the operating system's out-of-memory
/// killer looks at) reaches a limit, so that a long search ends as exhausted, with its results
/// written, instead of being killed with nothing written.
///
/// The whole process counts — tree, snapshots, networks, buffers and whatever else the caller
/// holds — because that is what runs a machine out of memory. Reading it costs a few
/// microseconds, so it is read at most once per [`MaxMemory::EVERY`] of planning time; a search
/// can overshoot the limit by what it allocates in that time (the tree and buffers are reserved
/// up front, so after warm-up that is mostly the states of inserted nodes). Like
/// [`MaxWallTime`], a run it stops is not reproducible.
#[derive(Debug, Clone)]
pub struct MaxMemory {
    limit: u64,
    /// When the last reading was taken, and whether it was at or over the limit.
    last: Cell<Option<(Duration, bool)>>,
}

impl MaxMemory {
    /// How often, in planning time, the resident memory is read.
    pub const EVERY: Duration = Duration::from_millis(20);

    /// A limit of `bytes` of resident memory, or an error where this platform gives no
    /// reading ([`resident_bytes`]).
    pub fn new(bytes: u64) -> Result<Self, crate::Error> {
        if resident_bytes().is_none() {
            return Err(crate::Error::InvalidConfig("a memory limit needs the resident set size from /proc/self/status (Linux)".into()));
        }
        Ok(Self { limit: bytes, last: Cell::new(None) })
    }

    /// The limit in bytes.
    pub fn limit(&self) -> u64 {
        self.limit
    }
}

impl Termination for MaxMemory {
    fn check(&self, p: &Progress) -> Option<StopReason> {
        let over = match self.last.get() {
            Some((at, over)) if over || p.elapsed < at + Self::EVERY => over,
            _ => {
                // A reading that fails after `new` succeeded (procfs unmounted mid-run) stops
                // nothing: the limit is a safety net, not a reason to end a healthy search.
                let over = resident_bytes().is_some_and(|b| b >= self.limit);
                self.last.set(Some((p.elapsed, over)));
                over
            }
        };
        over.then_some(StopReason::Memory)
    }
}

/// The process's resident set size in bytes (`VmRSS` of `/proc/self/status`), or `None` where
/// there is no such file (platforms other than Linux). Allocates nothing: the file is read into
/// a buffer on the stack.
pub fn resident_bytes() -> Option<u64> {
    use std::io::Read;
    let mut buf = [0u8; 4096];
    let mut file = std::fs::File::open("/proc/self/status").ok()?;
    let mut len = 0;
    while len < buf.len() {
        match file.read(&mut buf[len..]) {
            Ok(0) => break,
            Ok(n) => len += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(_) => return None,
        }
    }
    parse_vm_rss(&buf[..len])
}

/// `VmRSS` in bytes from the text of a `/proc/<pid>/status` file (reported there in kB).
fn parse_vm_rss(status: &[u8]) -> Option<u64> {
    let line = status.split(|&b| b == b'\n').find(|l| l.starts_with(b"VmRSS:"))?;
    let text = std::str::from_utf8(&line[b"VmRSS:".len()..]).ok()?.trim();
    let kib = text.strip_suffix("kB")?.trim().parse::<u64>().ok()?;
    kib.checked_mul(1024)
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

/// The first failure of a simulator whose [`crate::Simulator`] methods cannot return one (a
/// world behind a C or Python boundary), kept for whoever ran the search, with a [`StopFlag`]
/// the search's termination condition reads so that it stops within the sample in hand. Later
/// failures are the first one's echoes (other threads, or the stopping search itself) and are
/// dropped.
#[derive(Debug)]
pub struct Fault<E> {
    /// Raised with the first failure.
    pub stop: StopFlag,
    first: std::sync::Mutex<Option<E>>,
}

impl<E> Default for Fault<E> {
    fn default() -> Self {
        Self { stop: StopFlag::new(), first: std::sync::Mutex::new(None) }
    }
}

impl<E> Fault<E> {
    /// Records `e` unless a failure is recorded already, and raises the stop flag.
    pub fn raise(&self, e: E) {
        let mut first = self.first.lock().unwrap_or_else(|p| p.into_inner());
        if first.is_none() {
            *first = Some(e);
        }
        self.stop.raise();
    }

    /// Whether a failure was raised (the simulator should call its world no more).
    pub fn raised(&self) -> bool {
        self.stop.0.load(Ordering::Relaxed)
    }

    /// The first failure, taken out.
    pub fn take(&self) -> Option<E> {
        self.first.lock().unwrap_or_else(|p| p.into_inner()).take()
    }

    /// A copy of the first failure, left in place.
    pub fn first(&self) -> Option<E>
    where
        E: Clone,
    {
        self.first.lock().unwrap_or_else(|p| p.into_inner()).clone()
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

/// A condition that may be absent: `None` never stops and allows every sample, so an optional
/// limit (a flag the user may leave out) composes like the others.
impl<T: Termination> Termination for Option<T> {
    fn check(&self, p: &Progress) -> Option<StopReason> {
        self.as_ref().and_then(|t| t.check(p))
    }
    fn sample_allowance(&self, p: &Progress) -> u64 {
        self.as_ref().map_or(u64::MAX, |t| t.sample_allowance(p))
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
    fn vm_rss_is_read_in_bytes_and_garbage_is_none() {
        let status = b"Name:\tcurio\nVmPeak:\t  99999 kB\nVmRSS:\t   12345 kB\nThreads:\t2\n";
        assert_eq!(parse_vm_rss(status), Some(12345 * 1024));
        assert_eq!(parse_vm_rss(b"Name:\tcurio\n"), None);
        assert_eq!(parse_vm_rss(b"VmRSS:\t lots kB\n"), None);
        assert_eq!(parse_vm_rss(b"VmRSS:\t 12 MB\n"), None, "an unknown unit is not guessed");
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_memory_limit_below_the_resident_set_stops_and_one_above_does_not() {
        let rss = resident_bytes().expect("Linux has /proc/self/status");
        assert!(rss > 1 << 20, "a test process holds more than 1 MiB ({rss} bytes)");
        let low = MaxMemory::new(rss / 2).unwrap();
        assert_eq!(low.check(&at(0, 0, 0)), Some(StopReason::Memory));
        assert_eq!(low.check(&at(0, 0, 0)), Some(StopReason::Memory), "once over, it stays over");
        let high = MaxMemory::new(u64::MAX).unwrap();
        assert_eq!(high.check(&at(0, 0, 0)), None);
        assert_eq!(high.check(&at(5, 0, 1)), None);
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
    fn a_fault_keeps_its_first_failure_and_stops_the_search() {
        let fault = Fault::<String>::default();
        assert!(!fault.raised() && fault.first().is_none());
        assert_eq!(fault.stop.check(&at(0, 0, 0)), None);
        fault.raise("the expand callback returned -1".into());
        fault.raise("an echo".into());
        assert!(fault.raised());
        assert_eq!(fault.stop.check(&at(0, 0, 0)), Some(StopReason::External));
        assert_eq!(fault.first().as_deref(), Some("the expand callback returned -1"));
        assert_eq!(fault.take().as_deref(), Some("the expand callback returned -1"));
        assert!(fault.take().is_none() && fault.raised());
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
