//! Node selection: P(V) = softmax(novelty / temperature) kept in a sum-tree, so drawing a node
//! and changing one weight are O(log n) however large the tree grows.

use crate::rng::{PlanRng, unit_f64};
use serde::{Deserialize, Serialize};

/// How novelty becomes selection probability.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// Softmax temperature (> 0). Small values concentrate on the most novel nodes; the released
    /// code's effective value is 1e4 on z-scores, i.e. uniform.
    pub temperature: f64,
    /// Z-score novelty over the live nodes before the softmax, so the temperature is in units of
    /// standard deviations whatever the curiosity module's loss scale.
    pub standardize: bool,
    /// Multiply each node's softmax term by the feasible fraction of its expansions so far
    /// ([`Expansions::feasible_fraction`]): 1 for a node never expanded or whose expansions all
    /// succeeded, so where every macro-action is feasible selection is the plain softmax. A
    /// novel node from which the arm can do nothing fades from the selection without the
    /// curiosity module having to learn it (a curio departure from the paper; see
    /// `WorldConfig::train_infeasible`). So that it can, a node's standardised novelty then counts
    /// at most 10σ above the mean (see `FEASIBILITY_LEAD_CAP`). Absent from trees exported before it
    /// existed: off.
    #[serde(default)]
    pub by_feasibility: bool,
}

impl Selection {
    /// The paper's softmax on z-scored novelty at temperature 1: a node 3 standard deviations
    /// above the mean is e^3 ≈ 20 times likelier than an average one.
    pub const PAPER: Selection = Selection { temperature: 1.0, standardize: true, by_feasibility: true };
    /// The released code: softmax(1e-4 · z-score), which is uniform to within 3e-4.
    pub const REFERENCE: Selection = Selection { temperature: 1e4, standardize: true, by_feasibility: false };
}

/// How often a node has been expanded and how many of those expansions were feasible.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Expansions {
    /// Samples drawn from the node.
    pub tried: u32,
    /// Of those, the feasible ones.
    pub feasible: u32,
}

impl Expansions {
    /// `(feasible + 1) / (tried + 1)`: optimistic before the first expansion, 1 while every
    /// expansion succeeds, and 1/(k + 1) after k failures in a row from the start.
    pub fn feasible_fraction(self) -> f64 {
        (self.feasible as f64 + 1.0) / (self.tried as f64 + 1.0)
    }

    /// Counts one more expansion (saturating: a node drawn 2^32 times keeps its fraction).
    pub fn record(&mut self, feasible: bool) {
        if self.tried < u32::MAX {
            self.tried += 1;
            self.feasible += feasible as u32;
        }
    }
}

/// Where selection is by feasibility, the most standard deviations a node's novelty counts above
/// the mean. The feasible fraction fades a node by 1/(k + 1) after k failures, which can only
/// outweigh a bounded lead: an untrained corner of the state space can put a node 20σ above the
/// rest (e^20 ≈ 5·10^8, so no number of failures would fade it), and on launch-block seed 10 two
/// such nodes, whose 27,000 expansions all failed, held 99 % of the selection from sample 12,000
/// to the end. The cap is where nothing healthy reaches: the four-block towers of five-stack, the
/// most novel nodes a search keeps, sit at 8.8σ (the curiosity input's clip saturates them), and
/// runs that never pass 10σ are the same bit for bit as without the cap.
const FEASIBILITY_LEAD_CAP: f64 = 10.0;

/// Largest exponent kept before the reference point is moved; e^600 leaves f64 room for 10^47
/// such weights before the sum overflows.
const MAX_EXPONENT: f64 = 600.0;

/// A sum-tree over per-node weights `exp((z(novelty) − z_ref) / T)` (times the feasible
/// fraction where [`Selection::by_feasibility`]), where `z_ref` is the largest z seen at the
/// last rebuild. Weights are f64 and always finite; pruned nodes weigh 0.
#[derive(Debug, Clone)]
pub(crate) struct NoveltySampler {
    selection: Selection,
    /// Leaves start at `cap`; node `i` has children `2i`, `2i + 1`; `sums[1]` is the total.
    sums: Vec<f64>,
    cap: usize,
    len: usize,
    /// Standardisation (mean, 1/std) fixed at the last rebuild.
    mean: f64,
    inv_std: f64,
    z_ref: f64,
}

impl NoveltySampler {
    pub(crate) fn new(selection: Selection, capacity: usize) -> Self {
        let cap = capacity.max(1).next_power_of_two();
        Self { selection, sums: vec![0.0; 2 * cap], cap, len: 0, mean: 0.0, inv_std: 0.0, z_ref: 0.0 }
    }

    /// A sampler with no room, allocating nothing (see `Tree::vacant`).
    pub(crate) fn vacant(selection: Selection) -> Self {
        Self { selection, sums: Vec::new(), cap: 0, len: 0, mean: 0.0, inv_std: 0.0, z_ref: 0.0 }
    }

    pub(crate) fn selection(&self) -> Selection {
        self.selection
    }

    fn z(&self, novelty: f32) -> f64 {
        if !self.selection.standardize {
            return novelty as f64;
        }
        let z = (novelty as f64 - self.mean) * self.inv_std;
        if self.selection.by_feasibility { z.min(FEASIBILITY_LEAD_CAP) } else { z }
    }

    fn exponent(&self, novelty: f32) -> f64 {
        (self.z(novelty) - self.z_ref) / self.selection.temperature
    }

    fn factor(&self, expansions: Expansions) -> f64 {
        if self.selection.by_feasibility { expansions.feasible_fraction() } else { 1.0 }
    }

    /// Recomputes every weight from `novelty` and `expansions` (live nodes only), fixing a new
    /// standardisation and reference point so that the most novel node's exponential is exactly
    /// 1. `novelty` holds at most the capacity's nodes (the tree's room is the sampler's).
    pub(crate) fn rebuild(&mut self, novelty: &[f32], live: &[bool], expansions: &[Expansions]) {
        debug_assert!(novelty.len() <= self.cap, "the tree never outgrows its sampler");
        self.len = novelty.len().min(self.cap);
        // Two passes so equal novelties give exactly zero spread (uniform selection).
        let (mut n, mut sum) = (0usize, 0.0f64);
        for (&v, &l) in novelty.iter().zip(live) {
            if l {
                n += 1;
                sum += v as f64;
            }
        }
        self.mean = if n > 0 { sum / n as f64 } else { 0.0 };
        let mut dev2 = 0.0f64;
        for (&v, &l) in novelty.iter().zip(live) {
            if l {
                dev2 += (v as f64 - self.mean).powi(2);
            }
        }
        let std = if n > 0 { (dev2 / n as f64).sqrt() } else { 0.0 };
        self.inv_std = if std > 0.0 && std.is_finite() { 1.0 / std } else { 0.0 };
        self.z_ref = 0.0;
        let z_max = novelty.iter().zip(live).filter(|(_, l)| **l).map(|(&v, _)| self.z(v)).fold(f64::NEG_INFINITY, f64::max);
        self.z_ref = if z_max.is_finite() { z_max } else { 0.0 };
        for i in 0..self.len {
            let w = if live[i] { self.exponent(novelty[i]).exp() * self.factor(expansions[i]) } else { 0.0 };
            self.sums[self.cap + i] = w;
        }
        // Leaves from `len` on are 0 and so is every sum over them alone, whatever the capacity:
        // only the sums above the first `len` leaves change, so a rebuild costs O(len), not
        // O(capacity), and adds the same numbers in the same order as a full pass would.
        let (mut lo, mut hi) = (self.cap, self.cap + self.len);
        while lo > 1 {
            lo /= 2;
            hi = hi.div_ceil(2);
            for i in lo..hi.max(lo + 1) {
                self.sums[i] = self.sums[2 * i] + self.sums[2 * i + 1];
            }
        }
    }

    /// What [`NoveltySampler::restore`] needs to rebuild this sampler exactly: the first `len`
    /// leaf weights and the standardisation they were computed under.
    pub(crate) fn write(&self, w: &mut crate::checkpoint::Writer) {
        w.f64s(&self.sums[self.cap..self.cap + self.len]);
        w.f64(self.mean);
        w.f64(self.inv_std);
        w.f64(self.z_ref);
    }

    /// The sampler [`NoveltySampler::write`] saved, for a tree of `capacity` nodes. Leaf weights
    /// are kept as saved (they were fixed under the standardisation of their time, which a
    /// rebuild would change) and every inner sum is recomputed from them, which gives the very
    /// sums the saved sampler held: each is always the sum of its two children.
    pub(crate) fn read(
        selection: Selection,
        capacity: usize,
        r: &mut crate::checkpoint::Reader<'_>,
    ) -> Result<Self, crate::checkpoint::CheckpointError> {
        use crate::checkpoint::CheckpointError;
        let leaves = r.f64s("selection weights")?;
        let (mean, inv_std, z_ref) = (r.f64("selection mean")?, r.f64("selection spread")?, r.f64("selection reference")?);
        if leaves.len() > capacity || leaves.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(CheckpointError::Corrupt("selection weights out of range".into()));
        }
        if !(mean.is_finite() && inv_std.is_finite() && z_ref.is_finite()) {
            return Err(CheckpointError::Corrupt("selection standardisation is not finite".into()));
        }
        let mut s = Self::new(selection, capacity);
        s.len = leaves.len();
        s.sums[s.cap..s.cap + s.len].copy_from_slice(&leaves);
        for i in (1..s.cap).rev() {
            s.sums[i] = s.sums[2 * i] + s.sums[2 * i + 1];
        }
        (s.mean, s.inv_std, s.z_ref) = (mean, inv_std, z_ref);
        Ok(s)
    }

    /// Makes room for `n` nodes (a reallocation: only [`crate::Tree::reserve`] calls it).
    pub(crate) fn grow_to(&mut self, n: usize) {
        if n > self.cap {
            let cap = n.next_power_of_two();
            let mut sums = vec![0.0; 2 * cap];
            sums[cap..cap + self.cap].copy_from_slice(&self.sums[self.cap..]);
            self.sums = sums;
            self.cap = cap;
            for i in (1..self.cap).rev() {
                self.sums[i] = self.sums[2 * i] + self.sums[2 * i + 1];
            }
        }
    }

    /// Adds node `len` (the next id, not yet expanded) with `novelty`. Returns `true` when its
    /// weight would have exceeded the overflow guard; the caller must then
    /// [`NoveltySampler::rebuild`].
    pub(crate) fn push(&mut self, novelty: f32) -> bool {
        debug_assert!(self.len < self.cap, "the tree checks its room before pushing");
        let i = self.len;
        self.len += 1;
        let e = self.exponent(novelty);
        if e > MAX_EXPONENT {
            return true;
        }
        self.set_leaf(i, e.exp() * self.factor(Expansions::default()));
        false
    }

    /// Re-weights existing node `i` for `novelty` and `expansions` under the current
    /// standardisation. Returns `true` (and leaves the weight alone) when a rebuild is needed to
    /// avoid overflow.
    pub(crate) fn set(&mut self, i: usize, novelty: f32, expansions: Expansions) -> bool {
        let e = self.exponent(novelty);
        if e > MAX_EXPONENT {
            return true;
        }
        self.set_leaf(i, e.exp() * self.factor(expansions));
        false
    }

    /// Sets node `i`'s weight to 0: it is never drawn again.
    pub(crate) fn remove(&mut self, i: usize) {
        self.set_leaf(i, 0.0);
    }

    fn set_leaf(&mut self, i: usize, w: f64) {
        let mut k = self.cap + i;
        self.sums[k] = w;
        while k > 1 {
            k /= 2;
            self.sums[k] = self.sums[2 * k] + self.sums[2 * k + 1];
        }
    }

    /// Nodes weighed.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// Heap bytes held by the sum-tree.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.sums.capacity() * std::mem::size_of::<f64>()
    }

    /// Total weight.
    pub(crate) fn total(&self) -> f64 {
        self.sums[1]
    }

    /// Weight of node `i`.
    pub(crate) fn weight(&self, i: usize) -> f64 {
        self.sums[self.cap + i]
    }

    /// Draws a node index with probability weight / total; never a zero-weight node. `None` only
    /// when every weight is zero.
    pub(crate) fn sample(&self, rng: &mut PlanRng) -> Option<usize> {
        if !(self.total() > 0.0) {
            return None;
        }
        let mut u = unit_f64(rng) * self.total();
        let mut k = 1;
        while k < self.cap {
            let (l, r) = (self.sums[2 * k], self.sums[2 * k + 1]);
            // Rounding can leave u just past the left mass: step into whichever side has weight.
            if (u < l && l > 0.0) || r <= 0.0 {
                k *= 2;
            } else {
                u = (u - l).max(0.0);
                k = 2 * k + 1;
            }
        }
        Some(k - self.cap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    #[test]
    fn extreme_novelty_never_overflows() {
        for sel in [Selection { temperature: 1e-30, standardize: false, by_feasibility: false }, Selection::PAPER, Selection::REFERENCE] {
            let mut s = NoveltySampler::new(sel, 5);
            let nov = [f32::MAX, -f32::MAX, 0.0, 1e-30, 3.0];
            s.rebuild(&nov, &[true; 5], &[Expansions::default(); 5]);
            assert!(s.total().is_finite() && s.total() > 0.0);
            for i in 0..5 {
                assert!(s.weight(i).is_finite());
            }
            let mut rng = stream(1, 1);
            for _ in 0..100 {
                assert!(s.sample(&mut rng).unwrap() < 5);
            }
            // A much larger novelty arriving later asks for a rebuild instead of overflowing.
            let mut s = NoveltySampler::new(Selection { temperature: 1e-3, standardize: false, by_feasibility: false }, 2);
            s.rebuild(&[0.0], &[true], &[Expansions::default()]);
            assert!(s.push(1.0));
        }
    }

    #[test]
    fn a_rebuild_costs_the_nodes_not_the_capacity_and_sums_the_same() {
        // The O(len) rebuild must leave exactly the sums a full pass over the capacity leaves.
        let nov: Vec<f32> = (0..37).map(|i| (i as f32 * 0.71).sin() * 3.0).collect();
        let live: Vec<bool> = (0..37).map(|i| i % 5 != 2).collect();
        for cap in [37, 64, 1 << 12] {
            let mut s = NoveltySampler::new(Selection::PAPER, cap);
            let ex: Vec<Expansions> = (0..37).map(|i| Expansions { tried: i % 4, feasible: i % 3 % (i % 4 + 1) }).collect();
            s.rebuild(&nov[..10], &live[..10], &ex[..10]);
            s.rebuild(&nov, &live, &ex);
            let mut full = s.clone();
            for i in (1..full.cap).rev() {
                full.sums[i] = full.sums[2 * i] + full.sums[2 * i + 1];
            }
            assert_eq!(s.sums, full.sums, "capacity {cap}");
        }
    }

    #[test]
    fn zero_weights_are_never_drawn() {
        let mut s = NoveltySampler::new(Selection::PAPER, 8);
        s.rebuild(&[1.0, 2.0, 3.0, 4.0], &[true, false, true, false], &[Expansions::default(); 4]);
        let mut rng = stream(2, 2);
        for _ in 0..10_000 {
            let i = s.sample(&mut rng).unwrap();
            assert!(i == 0 || i == 2);
        }
    }

    #[test]
    fn a_node_weighs_its_feasible_fraction_where_selection_is_by_feasibility() {
        // Equal novelty: a node with 1 of 3 expansions feasible weighs (1+1)/(3+1) of a fresh
        // one, and a node whose expansions all succeeded weighs as much as a fresh one.
        let ex = [Expansions::default(), Expansions { tried: 3, feasible: 1 }, Expansions { tried: 5, feasible: 5 }];
        let mut s = NoveltySampler::new(Selection::PAPER, 4);
        s.rebuild(&[0.5; 3], &[true; 3], &ex);
        assert_eq!(s.weight(0), 1.0);
        assert_eq!(s.weight(1), 0.5);
        assert_eq!(s.weight(2), 1.0);
        let mut s = NoveltySampler::new(Selection { by_feasibility: false, ..Selection::PAPER }, 4);
        s.rebuild(&[0.5; 3], &[true; 3], &ex);
        assert_eq!((s.weight(0), s.weight(1), s.weight(2)), (1.0, 1.0, 1.0));
    }

    #[test]
    fn regression_launch_block_a_node_far_above_the_rest_fades_when_its_expansions_fail() {
        // Launch-block seed 10: two nodes 20σ above the rest kept 99 % of the selection through
        // 27,000 failed expansions. Here one outlier sits √999 ≈ 32σ above 999 equal nodes.
        let n = 1000;
        let mut nov = vec![0.0f32; n];
        nov[0] = 1.0;
        let live = vec![true; n];
        let share = |ex: &[Expansions], selection| {
            let mut s = NoveltySampler::new(selection, 1024);
            s.rebuild(&nov, &live, ex);
            s.weight(0) / s.total()
        };
        let mut ex = vec![Expansions::default(); n];
        // Fresh, the outlier leads by e^10 over each of the others: most of the selection.
        assert!(share(&ex, Selection::PAPER) > 0.9);
        ex[0] = Expansions { tried: 1000, feasible: 0 };
        let faded = share(&ex, Selection::PAPER);
        assert!(faded < 0.05, "the dead outlier keeps {faded} of the selection");
        // Uncapped (selection not by feasibility, and so not faded either) it keeps everything.
        assert!(share(&ex, Selection { by_feasibility: false, ..Selection::PAPER }) > 0.999);
        // A lead under the cap is the plain z-score's: 3σ above a crowd of equal nodes.
        let mut s = NoveltySampler::new(Selection::PAPER, 16);
        let (nov, ex) = ([1.0f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], [Expansions::default(); 10]);
        s.rebuild(&nov, &[true; 10], &ex);
        assert!(((s.weight(0) / s.weight(1)).ln() - 10.0 / 3.0).abs() < 1e-9);
    }

    #[test]
    fn expansion_counts_saturate_instead_of_wrapping() {
        let mut e = Expansions { tried: u32::MAX, feasible: 7 };
        e.record(true);
        assert_eq!(e, Expansions { tried: u32::MAX, feasible: 7 });
        let mut e = Expansions::default();
        e.record(false);
        e.record(true);
        assert_eq!(e, Expansions { tried: 2, feasible: 1 });
        assert!((e.feasible_fraction() - 2.0 / 3.0).abs() < 1e-12);
    }
}
