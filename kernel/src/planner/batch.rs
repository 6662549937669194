//! One batch step of the planner, kept apart from the loop that repeats it: selecting and
//! expanding a batch (on the pool's threads), then buffering, training, scoring, rewarding and
//! inserting — the per-sample hot path, where nothing may allocate.

use super::expand::{CHUNK, count, expand_one};
use super::pool::{Local, Pool};
use super::{Insertion, Planner, RewardKind};
use crate::curiosity::{Curiosity, Samples};
use crate::error::Error;
use crate::observer::{BatchReport, Observer, SampleOutcome};
use crate::plan::Plan;
use crate::policy::{Feedback, Policy};
use crate::replay::{Edge, plan_from_edges};
use crate::sim::{InfeasibleCounts, Simulator};
use crate::termination::StopReason;
use crate::tree::NodeId;
use rand::Rng;

/// The helper threads of one `solve` call and the planner thread's own chunk buffers.
pub(super) struct Workers<'p, St> {
    pub(super) pool: &'p Pool<St>,
    pub(super) local: Local<St>,
}

/// Shuts the pool down when dropped.
pub(super) struct StopPool<'p, St>(pub(super) &'p Pool<St>);

impl<St> Drop for StopPool<'_, St> {
    fn drop(&mut self) {
        self.0.shutdown();
    }
}

/// How the expansion of a batch ended.
pub(super) enum BatchEnd {
    /// Every row was expanded and none is a goal.
    Complete,
    /// Row `row` is the first goal child; rows `..expanded` were expanded.
    Goal { row: usize, expanded: usize },
    /// A stop cut the batch short before any goal.
    Interrupted(StopReason),
}

impl<S, C, P> Planner<S, C, P>
where
    S: Simulator,
    C: Curiosity,
    P: Policy,
{
    /// Selects `n` nodes, acts, expands and goal-checks, asking `poll` between chunks of samples
    /// whether to stop. Counts the samples it keeps (see [`Planner::solve`] for an interrupted
    /// batch) and reports each to the observer.
    pub(super) fn expand_batch<O: Observer<S>>(
        &mut self,
        n: usize,
        mut poll: impl FnMut() -> Option<StopReason>,
        observer: &mut O,
        workers: Option<&mut Workers<'_, S::State>>,
    ) -> BatchEnd {
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let r = &mut self.round;
        r.rows.ids.clear();
        for _ in 0..n {
            r.rows.ids.push(self.tree.sample(&mut self.rng));
        }
        for (i, id) in r.rows.ids.iter().enumerate() {
            r.obs[i * d..(i + 1) * d].copy_from_slice(self.tree.obs_at(*id));
        }
        self.policy.act(&r.obs[..n * d], &mut r.rows.actions[..n * a], &mut self.policy_rng);
        for s in &mut r.rows.seeds[..n] {
            *s = self.rng.next_u64();
        }
        let mut stop = None;
        match workers {
            Some(w) if n > CHUNK => {
                // The planner's thread works too, and is the only one that asks `poll` (the
                // termination need not be `Sync`); the pool tells the others to stop.
                let mut poll = || {
                    stop = poll();
                    stop.is_some()
                };
                if !w.pool.run_batch(&mut self.tree, &mut r.rows, n, &mut self.sim, &mut w.local, &mut poll) {
                    // A helper panicked; the scope re-raises its panic once `solve` unwinds.
                    for e in &mut r.rows.results[..n] {
                        *e = None;
                    }
                    return BatchEnd::Interrupted(StopReason::External);
                }
            }
            _ => {
                let (tree, rows) = (&self.tree, &mut r.rows);
                let chunks = rows.ids[..n]
                    .chunks(CHUNK)
                    .zip(rows.actions[..n * a].chunks(CHUNK * a))
                    .zip(rows.seeds[..n].chunks(CHUNK))
                    .zip(rows.child_obs[..n * d].chunks_mut(CHUNK * d))
                    .zip(rows.results[..n].chunks_mut(CHUNK));
                for (k, ((((ids, actions), seeds), obs), out)) in chunks.enumerate() {
                    if k > 0 {
                        stop = poll();
                        if stop.is_some() {
                            break;
                        }
                    }
                    for (i, id) in ids.iter().enumerate() {
                        let raw = &actions[i * a..(i + 1) * a];
                        out[i] = Some(expand_one(&mut self.sim, tree.state_at(*id), raw, seeds[i], &mut obs[i * d..(i + 1) * d]));
                    }
                }
            }
        }
        // Rows expanded past the first unexpanded one are the scheduler's accident, not the
        // batch's: only the prefix is kept, so an interrupted batch keeps what a single thread
        // would have.
        let kept = r.rows.results[..n].iter().position(Option::is_none).unwrap_or(n);
        r.infeasible = InfeasibleCounts::default();
        let mut goal = None;
        for i in 0..kept {
            let e = r.rows.results[i].as_ref().expect("rows before `kept` are expanded");
            r.feasible[i] = e.infeasible.is_none();
            if goal.is_some() {
                // Rows after the goal are expanded and the policy hears of them, but the
                // search ended at the goal: they are not counted.
                continue;
            }
            let outcome = e.outcome();
            count(&mut self.progress, outcome);
            if let SampleOutcome::Infeasible(why) = outcome {
                r.infeasible.add(why);
            }
            observer.sample_expanded(r.rows.ids[i], outcome);
            if e.goal {
                goal = Some(i);
            }
        }
        if let Some(row) = goal {
            return BatchEnd::Goal { row, expanded: kept };
        }
        if kept < n {
            for e in &mut r.rows.results[..n] {
                *e = None;
            }
            // `kept < n` only happens when a worker stopped early, which only `poll` causes.
            return BatchEnd::Interrupted(stop.unwrap_or(StopReason::External));
        }
        BatchEnd::Complete
    }

    /// Rewards the policy for every row of the batch that reached the goal, so that each `act`
    /// gets its feedback: the batch's own novelty scores (nothing is trained), or the
    /// environment reward with the goal reward on goal rows.
    pub(super) fn reward_solving_batch(&mut self, n: usize) {
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        if let RewardKind::Novelty = self.config.reward {
            self.observe_before_settle(n);
        }
        let r = &mut self.round;
        if let RewardKind::Novelty = self.config.reward {
            let samples = Samples {
                obs_dim: d,
                action_dim: a,
                parent_obs: &r.obs[..n * d],
                actions: &r.rows.actions[..n * a],
                child_obs: &r.rows.child_obs[..n * d],
                before_obs: &r.before[..n * d],
                feasible: &r.feasible[..n],
            };
            self.curiosity.score(samples, &mut r.novelty[..n], &mut self.curiosity_rng);
        }
        for i in 0..n {
            let goal = r.rows.results[i].as_ref().is_some_and(|e| e.goal);
            r.rewards[i] = match self.config.reward {
                RewardKind::Novelty => {
                    let v = r.novelty[i];
                    if !v.is_finite() || (self.config.zero_infeasible && !r.feasible[i]) { 0.0 } else { v }
                }
                RewardKind::Environment { goal: g, .. } if goal => g,
                RewardKind::Environment { step, .. } => step,
            };
        }
        self.policy.feedback(
            Feedback { obs_dim: d, rewards: &r.rewards[..n], next_obs: &r.rows.child_obs[..n * d], feasible: &r.feasible[..n] },
            &mut self.policy_rng,
        );
    }

    /// Writes each of the batch's first `n` rows' observation before settling into
    /// `round.before`: the simulator's for a child, else (an infeasible sample, a world without
    /// a settle phase) the parent's.
    fn observe_before_settle(&mut self, n: usize) {
        let d = self.spec.obs_dim;
        let r = &mut self.round;
        for i in 0..n {
            let row = &mut r.before[i * d..(i + 1) * d];
            let child = r.rows.results[i].as_ref().and_then(|e| e.child.as_ref());
            if !child.is_some_and(|c| self.sim.observe_before_settle(c, row)) {
                row.copy_from_slice(&r.obs[i * d..(i + 1) * d]);
            }
        }
    }

    /// Buffers the batch, trains and scores curiosity, rewards the policy, and inserts the most
    /// novel children once the adaptive gate passes.
    pub(super) fn batch_step<O: Observer<S>>(&mut self, n: usize, observer: &mut O) {
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let start = self.buffer.len();
        self.observe_before_settle(n);
        let r = &mut self.round;
        let mut feasible_in_batch = 0usize;
        for i in 0..n {
            let e = r.rows.results[i].take().expect("every row was expanded");
            let feasible = e.infeasible.is_none();
            feasible_in_batch += feasible as usize;
            // The row's id was drawn from this tree.
            let _ = self.tree.record_expansion(r.rows.ids[i], feasible);
            let b = &mut self.buffer;
            b.parent.push(r.rows.ids[i]);
            b.seed.push(r.rows.seeds[i]);
            b.state.push(e.child);
            b.parent_obs.extend_from_slice(&r.obs[i * d..(i + 1) * d]);
            b.actions.extend_from_slice(&r.rows.actions[i * a..(i + 1) * a]);
            b.child_obs.extend_from_slice(&r.rows.child_obs[i * d..(i + 1) * d]);
            b.before_obs.extend_from_slice(&r.before[i * d..(i + 1) * d]);
            b.feasible.push(feasible);
        }
        let len = self.buffer.len();
        self.buffer.novelty.resize(len, 0.0);
        let train_loss = self.curiosity.train(self.buffer.samples(d, a), &mut self.curiosity_rng);
        {
            let b = &mut self.buffer;
            let samples = Samples {
                obs_dim: d,
                action_dim: a,
                parent_obs: &b.parent_obs,
                actions: &b.actions,
                child_obs: &b.child_obs,
                before_obs: &b.before_obs,
                feasible: &b.feasible,
            };
            self.curiosity.score(samples, &mut b.novelty, &mut self.curiosity_rng);
            for (v, &f) in b.novelty.iter_mut().zip(&b.feasible) {
                if !v.is_finite() || (self.config.zero_infeasible && !f) {
                    *v = 0.0;
                }
            }
        }
        let b = &self.buffer;
        let (mut sum, mut count) = (0.0f64, 0usize);
        for (v, &f) in b.novelty.iter().zip(&b.feasible) {
            // The paper's infeasible samples score 0 and say nothing about how well H has
            // learned; the released code averages over every sample.
            if f || !self.config.zero_infeasible {
                sum += *v as f64;
                count += 1;
            }
        }
        let mean_novelty = if count > 0 { (sum / count as f64) as f32 } else { 0.0 };

        for i in 0..n {
            r.rewards[i] = match self.config.reward {
                RewardKind::Novelty => b.novelty[start + i],
                RewardKind::Environment { step, .. } => step,
            };
        }
        self.policy.feedback(
            Feedback {
                obs_dim: d,
                rewards: &r.rewards[..n],
                next_obs: &b.child_obs[start * d..len * d],
                feasible: &b.feasible[start..len],
            },
            &mut self.policy_rng,
        );

        let full = len + self.config.batch_size > self.config.buffer_cap;
        let gate = !self.config.adaptive || mean_novelty <= self.curiosity.loss_threshold() || full;
        let mut inserted = 0;
        if gate {
            let before = self.tree.len();
            inserted = self.insert_best(observer);
            // P(V) (novelty and, where selection is by feasibility, the expansion counts) is
            // recomputed when the gate passes, whether or not anything joined the tree:
            // recomputing it only on insertion froze selection on a novel node whose every
            // expansion failed (nothing inserted, so P never moved off it). Recomputing it
            // after every batch instead, gate closed or not, measured worse (three-stack,
            // 40 seeds: median 1,512 against 819), so the gate is where P changes.
            if self.curiosity.learns() {
                self.rescore(0);
            } else {
                if inserted > 0 {
                    self.rescore(before);
                }
                if self.tree.selection().by_feasibility {
                    // Novelty stands still; only the nodes expanded since the last gate have new
                    // counts, so they alone are re-weighed, O(log n) each (a full refresh per
                    // gate cost the no-curiosity search 5× its speed at 40,000 nodes).
                    for &id in &self.buffer.parent {
                        let v = self.tree.novelty(id).unwrap_or(0.0);
                        let _ = self.tree.set_novelty(id, v);
                    }
                }
            }
            self.buffer.clear();
            if inserted > 0
                && let Some(mass) = self.config.prune_mass
            {
                self.tree.prune_low_probability(mass, &mut self.round.prune_order);
            }
        }
        self.progress.batches += 1;
        self.progress.nodes = self.tree.len();
        self.progress.train_loss = train_loss;
        self.progress.mean_novelty = mean_novelty;
        self.progress.feasible_fraction = feasible_in_batch as f32 / n.max(1) as f32;
        observer.batch_trained(&BatchReport {
            batch: self.progress.batches - 1,
            samples: self.progress.samples,
            nodes: self.tree.len(),
            buffered: self.buffer.len(),
            train_loss,
            mean_novelty,
            feasible_fraction: self.progress.feasible_fraction,
            inserted,
            infeasible: self.round.infeasible,
        });
    }

    /// Moves the most novel feasible candidates into the tree, most novel first.
    fn insert_best<O: Observer<S>>(&mut self, observer: &mut O) -> usize {
        let b = &mut self.buffer;
        b.order.clear();
        b.order.extend((0..b.len() as u32).filter(|&i| b.feasible[i as usize] && b.state[i as usize].is_some()));
        let k = match self.config.insertion {
            Insertion::TopK(k) => k,
            Insertion::TopFraction(f) => ((b.len() as f64 * f as f64).round() as usize).max(1),
        }
        .min(b.order.len());
        let novelty = &b.novelty;
        b.order.sort_unstable_by(|&x, &y| novelty[y as usize].total_cmp(&novelty[x as usize]).then(x.cmp(&y)));
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let batch = self.progress.batches as u32 + 1;
        let mut inserted = 0;
        for j in 0..k {
            let i = b.order[j] as usize;
            let Some(state) = b.state[i].take() else { continue };
            match self.tree.push(
                b.parent[i],
                state,
                &b.child_obs[i * d..(i + 1) * d],
                &b.actions[i * a..(i + 1) * a],
                b.seed[i],
                b.novelty[i],
                batch,
            ) {
                Ok(id) => {
                    inserted += 1;
                    observer.node_added(&self.tree, id);
                }
                // Only a full tree refuses a push: the rest are dropped, and `solve` stops with
                // `StopReason::TreeFull` before the next batch.
                Err(_) => break,
            }
        }
        inserted
    }

    /// Rescores nodes `from..` with the current curiosity module in batched passes of B rows. A
    /// full pass recomputes the selection distribution; a partial one (new nodes of a module
    /// that does not learn) updates their weights in O(log n) each.
    fn rescore(&mut self, from: usize) {
        let (d, a, b) = (self.spec.obs_dim, self.spec.action_dim, self.config.batch_size);
        let n = self.tree.len();
        let r = &mut self.round;
        let mut lo = from;
        while lo < n {
            let hi = (lo + b).min(n);
            let m = hi - lo;
            for (k, i) in (lo..hi).enumerate() {
                let id = NodeId(i as u32);
                let p = self.tree.parent(id).unwrap_or(id);
                r.rescore_parent[k * d..(k + 1) * d].copy_from_slice(self.tree.obs_at(p));
                let before = &mut r.rescore_before[k * d..(k + 1) * d];
                if !self.sim.observe_before_settle(self.tree.state_at(id), before) {
                    before.copy_from_slice(self.tree.obs_at(p));
                }
            }
            let samples = Samples {
                obs_dim: d,
                action_dim: a,
                parent_obs: &r.rescore_parent[..m * d],
                actions: &self.tree.all_actions()[lo * a..hi * a],
                child_obs: &self.tree.all_obs()[lo * d..hi * d],
                before_obs: &r.rescore_before[..m * d],
                feasible: &r.rescore_feasible[..m],
            };
            self.curiosity.rescore(samples, &mut r.rescore_novelty[..m], &mut self.curiosity_rng);
            if from == 0 {
                self.tree.novelty_mut()[lo..hi].copy_from_slice(&r.rescore_novelty[..m]);
            } else {
                for (k, i) in (lo..hi).enumerate() {
                    // Rows `from..n` are this tree's nodes, so the id is always known.
                    let _ = self.tree.set_novelty(NodeId(i as u32), r.rescore_novelty[k]);
                }
            }
            lo = hi;
        }
        if from == 0 {
            self.tree.refresh_selection();
        }
    }

    /// The path to the goal child in row `row` of the last batch, re-simulated from the root.
    pub(super) fn extract_plan(&mut self, row: usize) -> Result<Plan<S>, Error> {
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let r = &mut self.round;
        let parent = r.rows.ids[row];
        let mut edges = Edge::path_to(&self.tree, parent)?;
        edges.push(Edge {
            node: None,
            raw_action: r.rows.actions[row * a..(row + 1) * a].to_vec(),
            seed: r.rows.seeds[row],
            obs: r.rows.child_obs[row * d..(row + 1) * d].to_vec(),
        });
        for e in r.rows.results.iter_mut() {
            *e = None;
        }
        let root = self.tree.root_state().clone();
        plan_from_edges(&mut self.sim, root, self.tree.root_obs(), edges, self.progress.samples)
    }
}
