//! The expansion workers of one `solve` call: threads started once per call and woken per batch,
//! so a search on several threads allocates nothing per batch (spawning a thread allocates).
//!
//! Between batches the planner's thread owns the tree and the batch's rows; for a batch it moves
//! both into the pool (an O(1) swap of their vectors, no copy) and takes them back once every
//! worker is done. Workers claim chunks of rows in order, expand them into their own small
//! buffers and write the results back by row, so which worker expanded a row cannot change what
//! the row holds.

use super::expand::{CHUNK, Expanded, expand_one};
use crate::sim::Simulator;
use crate::tree::{NodeId, Tree};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex, MutexGuard, RwLock};

/// The rows of one batch, as the planner lays them out (row-major, `n` rows used).
pub(crate) struct Rows<St> {
    pub(crate) ids: Vec<NodeId>,
    pub(crate) actions: Vec<f32>,
    pub(crate) seeds: Vec<u64>,
    pub(crate) child_obs: Vec<f32>,
    pub(crate) results: Vec<Option<Expanded<St>>>,
}

impl<St> Rows<St> {
    /// Empty rows: no allocation.
    pub(crate) fn vacant() -> Self {
        Self { ids: Vec::new(), actions: Vec::new(), seeds: Vec::new(), child_obs: Vec::new(), results: Vec::new() }
    }

    fn swap(&mut self, other: &mut Self) {
        std::mem::swap(self, other);
    }
}

struct Job<St> {
    rows: Rows<St>,
    n: usize,
    /// First row no worker has claimed yet.
    next: usize,
    /// Batches started so far; a worker serves each once.
    epoch: u64,
    /// Helpers still working on the current batch.
    active: usize,
    shutdown: bool,
    /// A helper panicked: its panic surfaces when the scope joins; the search must not wait on it.
    failed: bool,
}

/// Shared state of the workers of one `solve` call.
pub(crate) struct Pool<St> {
    tree: RwLock<Tree<St>>,
    job: Mutex<Job<St>>,
    wake: Condvar,
    done: Condvar,
    halt: AtomicBool,
    helpers: usize,
    obs_dim: usize,
    action_dim: usize,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A poisoned lock means a helper panicked; that panic is re-raised when the scope joins, so
    // the data is used as it is rather than panicking a second time here.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Per-worker buffers for one chunk, sized once per `solve`.
pub(crate) struct Local<St> {
    ids: [NodeId; CHUNK],
    seeds: [u64; CHUNK],
    actions: Vec<f32>,
    obs: Vec<f32>,
    out: [Option<Expanded<St>>; CHUNK],
}

impl<St> Pool<St> {
    /// A pool for `helpers` helper threads (the planner's thread works too, besides them).
    pub(crate) fn new(vacant: Tree<St>, helpers: usize, obs_dim: usize, action_dim: usize) -> Self {
        Self {
            tree: RwLock::new(vacant),
            job: Mutex::new(Job { rows: Rows::vacant(), n: 0, next: 0, epoch: 0, active: 0, shutdown: false, failed: false }),
            wake: Condvar::new(),
            done: Condvar::new(),
            halt: AtomicBool::new(false),
            helpers,
            obs_dim,
            action_dim,
        }
    }

    /// Buffers for one worker.
    pub(crate) fn local(&self) -> Local<St> {
        Local {
            ids: [NodeId::ROOT; CHUNK],
            seeds: [0; CHUNK],
            actions: vec![0.0; CHUNK * self.action_dim],
            obs: vec![0.0; CHUNK * self.obs_dim],
            out: std::array::from_fn(|_| None),
        }
    }

    /// Expands rows `..n` of `rows` from `tree`, on the helpers and `sim`, asking `poll` between
    /// the planner thread's chunks whether to stop (then every worker stops at its next row).
    /// Returns `false` if a helper panicked. `tree` and `rows` are back in place on return.
    pub(crate) fn run_batch<S: Simulator<State = St>>(
        &self,
        tree: &mut Tree<St>,
        rows: &mut Rows<St>,
        n: usize,
        sim: &mut S,
        local: &mut Local<St>,
        poll: &mut dyn FnMut() -> bool,
    ) -> bool {
        std::mem::swap(tree, &mut *self.tree.write().unwrap_or_else(|e| e.into_inner()));
        self.halt.store(false, Ordering::Relaxed);
        {
            let mut job = lock(&self.job);
            job.rows.swap(rows);
            job.n = n;
            job.next = 0;
            job.epoch += 1;
            job.active = self.helpers;
            self.wake.notify_all();
        }
        self.work(sim, local, poll);
        let ok = {
            let mut job = lock(&self.job);
            while job.active > 0 && !job.failed {
                job = self.done.wait(job).unwrap_or_else(|e| e.into_inner());
            }
            if job.failed {
                // A helper may still hold rows it claimed; stop everyone and give up the batch.
                self.halt.store(true, Ordering::Relaxed);
                job.shutdown = true;
                self.wake.notify_all();
            }
            job.rows.swap(rows);
            !job.failed
        };
        std::mem::swap(tree, &mut *self.tree.write().unwrap_or_else(|e| e.into_inner()));
        ok
    }

    /// A helper thread's loop: serve every batch until [`Pool::shutdown`].
    pub(crate) fn serve<S: Simulator<State = St>>(&self, sim: &mut S) {
        let mut local = self.local();
        let mut seen = 0;
        loop {
            {
                let mut job = lock(&self.job);
                while job.epoch == seen && !job.shutdown {
                    job = self.wake.wait(job).unwrap_or_else(|e| e.into_inner());
                }
                if job.shutdown {
                    return;
                }
                seen = job.epoch;
            }
            let leave = Leave(self);
            self.work(sim, &mut local, &mut || false);
            drop(leave);
        }
    }

    /// Tells the helpers to return once the current batch (if any) is done.
    pub(crate) fn shutdown(&self) {
        lock(&self.job).shutdown = true;
        self.wake.notify_all();
    }

    fn work<S: Simulator<State = St>>(&self, sim: &mut S, local: &mut Local<St>, poll: &mut dyn FnMut() -> bool) {
        let (d, a) = (self.obs_dim, self.action_dim);
        let tree = self.tree.read().unwrap_or_else(|e| e.into_inner());
        loop {
            let (start, len) = {
                let mut job = lock(&self.job);
                if self.halt.load(Ordering::Relaxed) || job.next >= job.n {
                    return;
                }
                let start = job.next;
                let len = CHUNK.min(job.n - start);
                job.next = start + len;
                local.ids[..len].copy_from_slice(&job.rows.ids[start..start + len]);
                local.seeds[..len].copy_from_slice(&job.rows.seeds[start..start + len]);
                local.actions[..len * a].copy_from_slice(&job.rows.actions[start * a..(start + len) * a]);
                (start, len)
            };
            let mut expanded = 0;
            for k in 0..len {
                if self.halt.load(Ordering::Relaxed) {
                    break;
                }
                let state = tree.state_at(local.ids[k]);
                local.out[k] =
                    Some(expand_one(sim, state, &local.actions[k * a..(k + 1) * a], local.seeds[k], &mut local.obs[k * d..(k + 1) * d]));
                expanded += 1;
            }
            {
                let mut job = lock(&self.job);
                for k in 0..expanded {
                    let row = start + k;
                    job.rows.results[row] = local.out[k].take();
                    job.rows.child_obs[row * d..(row + 1) * d].copy_from_slice(&local.obs[k * d..(k + 1) * d]);
                }
            }
            if poll() {
                self.halt.store(true, Ordering::Relaxed);
            }
        }
    }
}

/// Marks a helper done with the current batch, also when its simulator panics (so the
/// planner's thread is never left waiting for it).
struct Leave<'a, St>(&'a Pool<St>);

impl<St> Drop for Leave<'_, St> {
    fn drop(&mut self) {
        let mut job = lock(&self.0.job);
        job.active = job.active.saturating_sub(1);
        if std::thread::panicking() {
            job.failed = true;
            self.0.halt.store(true, Ordering::Relaxed);
        }
        self.0.done.notify_all();
    }
}
