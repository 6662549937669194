//! The search tree: an arena of nodes addressed by typed [`NodeId`]s, with parent links, the
//! observation and edge-action rows stored contiguously, and the novelty-weighted sampler.

use crate::error::Error;
use crate::rng::PlanRng;
use crate::sampler::{Expansions, NoveltySampler, Selection};
use serde::{Deserialize, Serialize};

/// Index of a node in its [`Tree`]. Ids are dense and never reused: node `k` was the `k`-th
/// inserted, and a parent's id is always smaller than its children's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[repr(transparent)]
pub struct NodeId(pub u32);

impl NodeId {
    /// The root (the start state).
    pub const ROOT: NodeId = NodeId(0);

    /// The id as an index.
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

const NO_PARENT: u32 = u32::MAX;

/// A tree over states of type `St`. Per node: parent, depth, novelty, the expansion seed and
/// batch that produced it, whether it may still be sampled, its observation row, the raw action
/// on the edge from its parent (zeros for the root) and the state payload.
#[derive(Debug, Clone)]
pub struct Tree<St> {
    obs_dim: usize,
    action_dim: usize,
    parent: Vec<u32>,
    depth: Vec<u32>,
    novelty: Vec<f32>,
    seed: Vec<u64>,
    batch: Vec<u32>,
    live: Vec<bool>,
    expansions: Vec<Expansions>,
    obs: Vec<f32>,
    actions: Vec<f32>,
    states: Vec<St>,
    sampler: NoveltySampler,
    /// Nodes the columns and the sampler have room for; [`Tree::push`] never goes past it.
    capacity: usize,
}

impl<St> Tree<St> {
    /// A tree holding only the root, with room for `capacity` nodes (at least 1, at most
    /// 2^32 − 1). The tree never grows by itself: [`Tree::push`] on a full tree is
    /// [`Error::TreeFull`], and [`Tree::reserve`] is the one call that makes room (and allocates).
    pub fn new(root: St, root_obs: &[f32], action_dim: usize, selection: Selection, capacity: usize) -> Result<Self, Error> {
        if !(selection.temperature > 0.0 && selection.temperature.is_finite()) {
            return Err(Error::InvalidConfig(format!("selection temperature must be finite and > 0, got {}", selection.temperature)));
        }
        if root_obs.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("root observation"));
        }
        let obs_dim = root_obs.len();
        let capacity = capacity.clamp(1, NO_PARENT as usize);
        let mut t = Self {
            obs_dim,
            action_dim,
            parent: Vec::with_capacity(capacity),
            depth: Vec::with_capacity(capacity),
            novelty: Vec::with_capacity(capacity),
            seed: Vec::with_capacity(capacity),
            batch: Vec::with_capacity(capacity),
            live: Vec::with_capacity(capacity),
            expansions: Vec::with_capacity(capacity),
            obs: Vec::with_capacity(capacity * obs_dim),
            actions: Vec::with_capacity(capacity * action_dim),
            states: Vec::with_capacity(capacity),
            sampler: NoveltySampler::new(selection, capacity),
            capacity,
        };
        t.parent.push(NO_PARENT);
        t.depth.push(0);
        t.novelty.push(0.0);
        t.seed.push(0);
        t.batch.push(0);
        t.live.push(true);
        t.expansions.push(Expansions::default());
        t.obs.extend_from_slice(root_obs);
        t.actions.resize(action_dim, 0.0);
        t.states.push(root);
        t.sampler.rebuild(&t.novelty, &t.live, &t.expansions);
        Ok(t)
    }

    /// A tree with no node and no room, allocating nothing: a stand-in while the real tree is
    /// lent to the expansion workers.
    pub(crate) fn vacant(obs_dim: usize, action_dim: usize, selection: Selection) -> Self {
        Self {
            obs_dim,
            action_dim,
            parent: Vec::new(),
            depth: Vec::new(),
            novelty: Vec::new(),
            seed: Vec::new(),
            batch: Vec::new(),
            live: Vec::new(),
            expansions: Vec::new(),
            obs: Vec::new(),
            actions: Vec::new(),
            states: Vec::new(),
            sampler: NoveltySampler::vacant(selection),
            capacity: 0,
        }
    }

    /// Number of nodes (live or pruned).
    #[inline]
    pub fn len(&self) -> usize {
        self.parent.len()
    }

    /// Always false: a tree has at least its root.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Nodes the tree has room for without allocating.
    #[inline]
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Whether [`Tree::push`] would fail for want of room.
    #[inline]
    pub fn is_full(&self) -> bool {
        self.len() >= self.capacity
    }

    /// Number of nodes that can still be sampled.
    pub fn live_count(&self) -> usize {
        self.live.iter().filter(|&&l| l).count()
    }

    /// Observation length.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Raw action length.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// The selection rule in force.
    pub fn selection(&self) -> Selection {
        self.sampler.selection()
    }

    /// Every id, in insertion order.
    pub fn ids(&self) -> impl ExactSizeIterator<Item = NodeId> + use<St> {
        (0..self.len() as u32).map(NodeId)
    }

    fn check(&self, id: NodeId) -> Result<usize, Error> {
        let i = id.index();
        if i < self.len() { Ok(i) } else { Err(Error::NoSuchNode { id: id.0, nodes: self.len() }) }
    }

    /// Appends a child of `parent` in O(log n), without allocating: a full tree is
    /// [`Error::TreeFull`] (see [`Tree::reserve`]). Its selection weight uses the standardisation
    /// (mean, spread) fixed at the last [`Tree::refresh_selection`]; after a refresh every
    /// probability is exactly the softmax of the current novelty column.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        parent: NodeId,
        state: St,
        obs: &[f32],
        action: &[f32],
        seed: u64,
        novelty: f32,
        batch: u32,
    ) -> Result<NodeId, Error> {
        let p = self.check(parent)?;
        if obs.len() != self.obs_dim {
            return Err(Error::Dimension { what: "node observation", expected: self.obs_dim, got: obs.len() });
        }
        if action.len() != self.action_dim {
            return Err(Error::Dimension { what: "node action", expected: self.action_dim, got: action.len() });
        }
        if !novelty.is_finite() {
            return Err(Error::NonFinite("node novelty"));
        }
        if self.is_full() {
            return Err(Error::TreeFull { capacity: self.capacity });
        }
        let id = NodeId(self.len() as u32);
        self.parent.push(p as u32);
        self.depth.push(self.depth[p] + 1);
        self.novelty.push(novelty);
        self.seed.push(seed);
        self.batch.push(batch);
        self.live.push(true);
        self.expansions.push(Expansions::default());
        self.obs.extend_from_slice(obs);
        self.actions.extend_from_slice(action);
        self.states.push(state);
        if self.sampler.push(novelty) {
            self.sampler.rebuild(&self.novelty, &self.live, &self.expansions);
        }
        Ok(id)
    }

    /// Whether `id` names a node of this tree. Ids are plain indices: one from another tree (or
    /// made up) is answered with `None` or an error by every accessor, never a panic.
    #[inline]
    pub fn contains(&self, id: NodeId) -> bool {
        id.index() < self.len()
    }

    /// Parent of `id`: `None` for the root, and for an id not in this tree.
    #[inline]
    pub fn parent(&self, id: NodeId) -> Option<NodeId> {
        let p = *self.parent.get(id.index())?;
        (p != NO_PARENT).then_some(NodeId(p))
    }

    /// Number of edges from the root (`None` for an id not in this tree).
    #[inline]
    pub fn depth(&self, id: NodeId) -> Option<u32> {
        self.depth.get(id.index()).copied()
    }

    /// Novelty last assigned to `id`.
    #[inline]
    pub fn novelty(&self, id: NodeId) -> Option<f32> {
        self.novelty.get(id.index()).copied()
    }

    /// The expansion seed of the edge into `id` (0 for the root).
    #[inline]
    pub fn seed(&self, id: NodeId) -> Option<u64> {
        self.seed.get(id.index()).copied()
    }

    /// The batch step that inserted `id` (0 for the root).
    #[inline]
    pub fn batch(&self, id: NodeId) -> Option<u32> {
        self.batch.get(id.index()).copied()
    }

    /// Whether `id` can still be sampled (`false` for an id not in this tree).
    #[inline]
    pub fn is_live(&self, id: NodeId) -> bool {
        self.live.get(id.index()).copied().unwrap_or(false)
    }

    /// Observation row of `id`.
    #[inline]
    pub fn obs(&self, id: NodeId) -> Option<&[f32]> {
        self.contains(id).then(|| self.obs_at(id))
    }

    /// Every observation row, node-major.
    pub fn all_obs(&self) -> &[f32] {
        &self.obs
    }

    /// Every edge-action row, node-major (the root's is zeros).
    pub fn all_actions(&self) -> &[f32] {
        &self.actions
    }

    /// Raw action on the edge into `id` (zeros for the root).
    #[inline]
    pub fn action(&self, id: NodeId) -> Option<&[f32]> {
        self.contains(id).then(|| self.action_at(id))
    }

    /// State payload of `id`.
    #[inline]
    pub fn state(&self, id: NodeId) -> Option<&St> {
        self.states.get(id.index())
    }

    /// The start state: every tree has its root.
    #[inline]
    pub fn root_state(&self) -> &St {
        &self.states[0]
    }

    /// The start state's observation.
    #[inline]
    pub fn root_obs(&self) -> &[f32] {
        self.obs_at(NodeId::ROOT)
    }

    // The kernel's own accessors for ids it took from this tree (`sample`, `push`, `ids`).
    #[inline]
    pub(crate) fn obs_at(&self, id: NodeId) -> &[f32] {
        let i = id.index();
        &self.obs[i * self.obs_dim..(i + 1) * self.obs_dim]
    }

    #[inline]
    pub(crate) fn action_at(&self, id: NodeId) -> &[f32] {
        let i = id.index();
        &self.actions[i * self.action_dim..(i + 1) * self.action_dim]
    }

    #[inline]
    pub(crate) fn state_at(&self, id: NodeId) -> &St {
        &self.states[id.index()]
    }

    #[inline]
    pub(crate) fn seed_at(&self, id: NodeId) -> u64 {
        self.seed[id.index()]
    }

    /// Ids from the root to `id`, root first, written into `out` (cleared first).
    pub fn path_into(&self, id: NodeId, out: &mut Vec<NodeId>) -> Result<(), Error> {
        self.check(id)?;
        out.clear();
        let mut k = id.0;
        while k != NO_PARENT {
            out.push(NodeId(k));
            k = self.parent[k as usize];
        }
        out.reverse();
        Ok(())
    }

    /// Ids from the root to `id`, root first (`None` for an id not in this tree).
    pub fn path(&self, id: NodeId) -> Option<Vec<NodeId>> {
        let mut v = Vec::with_capacity(self.depth(id)? as usize + 1);
        self.path_into(id, &mut v).ok()?;
        Some(v)
    }

    /// Sets the novelty of every node at once (one batched rescoring pass) and recomputes the
    /// selection distribution. Non-finite scores become 0.
    pub fn set_all_novelty(&mut self, novelty: impl IntoIterator<Item = f32>) {
        for (dst, v) in self.novelty.iter_mut().zip(novelty) {
            *dst = if v.is_finite() { v } else { 0.0 };
        }
        self.sampler.rebuild(&self.novelty, &self.live, &self.expansions);
    }

    /// Sets the novelty of one node and its selection weight in O(log n) (a full recomputation
    /// only when the new value would overflow the current reference point).
    pub fn set_novelty(&mut self, id: NodeId, novelty: f32) -> Result<(), Error> {
        let i = self.check(id)?;
        let v = if novelty.is_finite() { novelty } else { 0.0 };
        self.novelty[i] = v;
        if self.live[i] && self.sampler.set(i, v, self.expansions[i]) {
            self.sampler.rebuild(&self.novelty, &self.live, &self.expansions);
        }
        Ok(())
    }

    /// How often `id` has been expanded, and how many of those expansions were feasible.
    pub fn expansions(&self, id: NodeId) -> Option<Expansions> {
        self.expansions.get(id.index()).copied()
    }

    /// Counts one expansion of `id`. Its selection weight follows at the next
    /// [`Tree::refresh_selection`], as a new novelty does.
    pub fn record_expansion(&mut self, id: NodeId, feasible: bool) -> Result<(), Error> {
        let i = self.check(id)?;
        self.expansions[i].record(feasible);
        Ok(())
    }

    /// Sets `id`'s expansion counts (restoring an exported tree); the weight follows at the next
    /// [`Tree::refresh_selection`].
    pub fn set_expansions(&mut self, id: NodeId, expansions: Expansions) -> Result<(), Error> {
        let i = self.check(id)?;
        self.expansions[i] = expansions;
        Ok(())
    }

    /// Mutable access to the novelty column for in-place rescoring; call
    /// [`Tree::refresh_selection`] afterwards.
    pub fn novelty_mut(&mut self) -> &mut [f32] {
        &mut self.novelty
    }

    /// Recomputes the selection distribution from the current novelty column.
    pub fn refresh_selection(&mut self) {
        for v in &mut self.novelty {
            if !v.is_finite() {
                *v = 0.0;
            }
        }
        self.sampler.rebuild(&self.novelty, &self.live, &self.expansions);
    }

    /// Prunes `id`: it stays in the tree (its descendants' paths run through it) but is never
    /// sampled again. The root cannot be pruned.
    pub fn prune(&mut self, id: NodeId) -> Result<(), Error> {
        let i = self.check(id)?;
        if i == 0 {
            return Err(Error::InvalidConfig("the root cannot be pruned".into()));
        }
        self.live[i] = false;
        self.sampler.remove(i);
        Ok(())
    }

    /// Prunes the least probable live nodes whose probabilities add up to at most `mass` (the
    /// paper's "discard vertices with low probability"). Returns how many were pruned. Uses
    /// `scratch` for the ordering so it does not allocate once `scratch` has grown.
    pub fn prune_low_probability(&mut self, mass: f64, scratch: &mut Vec<u32>) -> usize {
        scratch.clear();
        scratch.extend((1..self.len() as u32).filter(|&i| self.live[i as usize]));
        let sampler = &self.sampler;
        scratch.sort_unstable_by(|&a, &b| sampler.weight(a as usize).total_cmp(&sampler.weight(b as usize)).then(a.cmp(&b)));
        let total = self.sampler.total();
        let (mut acc, mut pruned) = (0.0, 0);
        for &i in scratch.iter() {
            let i = i as usize;
            acc += self.sampler.weight(i) / total;
            if acc > mass {
                break;
            }
            self.live[i] = false;
            self.sampler.remove(i);
            pruned += 1;
        }
        pruned
    }

    /// Probability that [`Tree::sample`] returns `id` (0 for an id not in this tree).
    pub fn probability(&self, id: NodeId) -> f64 {
        let t = self.sampler.total();
        if t > 0.0 && self.contains(id) { self.sampler.weight(id.index()) / t } else { 0.0 }
    }

    /// Draws a node from P(V). O(log n); never a pruned node.
    #[inline]
    pub fn sample(&self, rng: &mut PlanRng) -> NodeId {
        // The root is never pruned and the most novel live node weighs 1 after every rebuild,
        // so the total is positive; the fallback only guards an impossible state.
        NodeId(self.sampler.sample(rng).unwrap_or(0) as u32)
    }

    /// Bytes of heap this tree holds per node beyond the state payloads' own heap data.
    pub fn bytes_per_node(&self) -> f64 {
        let cap = self.parent.capacity();
        let bytes = cap * (4 + 4 + 4 + 8 + 4 + 1 + std::mem::size_of::<Expansions>() + std::mem::size_of::<St>())
            + self.obs.capacity() * 4
            + self.actions.capacity() * 4
            + self.sampler_bytes();
        bytes as f64 / self.len() as f64
    }

    fn sampler_bytes(&self) -> usize {
        self.sampler.heap_bytes()
    }

    /// Makes room for `extra` more nodes than the current capacity (up to 2^32 − 1 in all): the
    /// only way a tree grows, and an allocation, so never called on the planner's search path.
    pub fn reserve(&mut self, extra: usize) {
        let capacity = self.capacity.saturating_add(extra).min(NO_PARENT as usize);
        let extra = capacity - self.len();
        self.parent.reserve(extra);
        self.depth.reserve(extra);
        self.novelty.reserve(extra);
        self.seed.reserve(extra);
        self.batch.reserve(extra);
        self.live.reserve(extra);
        self.expansions.reserve(extra);
        self.obs.reserve(extra * self.obs_dim);
        self.actions.reserve(extra * self.action_dim);
        self.states.reserve(extra);
        self.sampler.grow_to(capacity);
        self.capacity = capacity;
    }

    /// Writes every column but the states, and the sampler, for a checkpoint.
    pub(crate) fn write_columns(&self, w: &mut crate::checkpoint::Writer) {
        w.u64(self.obs_dim as u64);
        w.u64(self.action_dim as u64);
        w.u32s(self.parent.iter().copied());
        w.u32s(self.depth.iter().copied());
        w.f32s(&self.novelty);
        w.u64s(&self.seed);
        w.u32s(self.batch.iter().copied());
        w.bools(&self.live);
        w.u32s(self.expansions.iter().flat_map(|e| [e.tried, e.feasible]).collect::<Vec<_>>().into_iter());
        w.f32s(&self.obs);
        w.f32s(&self.actions);
        self.sampler.write(w);
    }

    /// Reads what [`Tree::write_columns`] wrote, for a tree of `capacity` nodes whose states
    /// `states(i, parent, seed, action row, obs row)` gives in id order (parents before children:
    /// `states` may look at the states made so far). Checks every column's length, the parent
    /// links and that the saved root is `root_obs` before any state is made; never panics on bad
    /// bytes.
    pub(crate) fn read_columns(
        r: &mut crate::checkpoint::Reader<'_>,
        selection: Selection,
        capacity: usize,
        root: St,
        root_obs: &[f32],
        expected_action_dim: usize,
        mut state: impl FnMut(&[St], usize, usize, u64, &[f32], &[f32]) -> Result<St, crate::checkpoint::CheckpointError>,
    ) -> Result<Self, crate::checkpoint::CheckpointError> {
        use crate::checkpoint::CheckpointError;
        let bad = |m: &str| CheckpointError::Corrupt(format!("tree: {m}"));
        let obs_dim = r.usize("tree obs_dim")?;
        let action_dim = r.usize("tree action_dim")?;
        let parent = r.u32s("tree parents")?;
        let n = parent.len();
        let depth = r.u32s("tree depths")?;
        let novelty = r.f32s("tree novelty")?;
        let seed = r.u64s("tree seeds")?;
        let batch = r.u32s("tree batches")?;
        let live = r.bools("tree live flags")?;
        let ex = r.u32s("tree expansions")?;
        let obs = r.f32s("tree observations")?;
        let actions = r.f32s("tree actions")?;
        if n == 0 || n > capacity {
            return Err(bad(&format!("{n} nodes for a capacity of {capacity}")));
        }
        if [depth.len(), novelty.len(), seed.len(), batch.len(), live.len()].iter().any(|&l| l != n)
            || ex.len() != 2 * n
            || Some(obs.len()) != n.checked_mul(obs_dim)
            || Some(actions.len()) != n.checked_mul(action_dim)
        {
            return Err(bad("columns of different lengths"));
        }
        if parent[0] != NO_PARENT || depth[0] != 0 || !live[0] {
            return Err(bad("the root is not a live root"));
        }
        for i in 1..n {
            let p = parent[i] as usize;
            if p >= i || depth[i] != depth[p].wrapping_add(1) {
                return Err(bad(&format!("node {i} has parent {p} and depth {}", depth[i])));
            }
        }
        if novelty.iter().any(|v| !v.is_finite()) || obs.iter().any(|v| !v.is_finite()) {
            return Err(bad("non-finite novelty or observation"));
        }
        let expansions: Vec<Expansions> = ex.chunks_exact(2).map(|c| Expansions { tried: c[0], feasible: c[1] }).collect();
        if expansions.iter().any(|e| e.feasible > e.tried) {
            return Err(bad("more feasible expansions than expansions"));
        }
        let sampler = NoveltySampler::read(selection, capacity, r)?;
        if sampler.len() != n {
            return Err(bad("the selection weights are not one per node"));
        }
        if action_dim != expected_action_dim {
            return Err(bad(&format!("actions of {action_dim} values, this run's have {expected_action_dim}")));
        }
        if obs_dim != root_obs.len() {
            return Err(bad(&format!("observations of {obs_dim} values, this run's have {}", root_obs.len())));
        }
        if obs.len() < root_obs.len() || obs[..root_obs.len()].iter().zip(root_obs).any(|(a, b)| a.to_bits() != b.to_bits()) {
            return Err(CheckpointError::Mismatch("its start state is not this run's".into()));
        }
        let mut states = Vec::with_capacity(capacity);
        states.push(root);
        for i in 1..n {
            let st = state(
                &states,
                i,
                parent[i] as usize,
                seed[i],
                &actions[i * action_dim..(i + 1) * action_dim],
                &obs[i * obs_dim..(i + 1) * obs_dim],
            )?;
            states.push(st);
        }
        // The restored tree has the room a fresh one reserves, so the search goes on without
        // allocating on its path.
        fn with_room<T>(mut v: Vec<T>, rows: usize, width: usize) -> Vec<T> {
            v.reserve_exact(rows * width);
            v
        }
        let room = capacity - n;
        Ok(Self {
            obs_dim,
            action_dim,
            parent: with_room(parent, room, 1),
            depth: with_room(depth, room, 1),
            novelty: with_room(novelty, room, 1),
            seed: with_room(seed, room, 1),
            batch: with_room(batch, room, 1),
            live: with_room(live, room, 1),
            expansions: with_room(expansions, room, 1),
            obs: with_room(obs, room, obs_dim),
            actions: with_room(actions, room, action_dim),
            states,
            sampler,
            capacity,
        })
    }

    /// Maps the payloads, keeping everything else.
    pub fn map_states<T>(self, f: impl FnMut(St) -> T) -> Tree<T> {
        Tree {
            obs_dim: self.obs_dim,
            action_dim: self.action_dim,
            parent: self.parent,
            depth: self.depth,
            novelty: self.novelty,
            seed: self.seed,
            batch: self.batch,
            live: self.live,
            expansions: self.expansions,
            obs: self.obs,
            actions: self.actions,
            states: {
                // Keep the room: a collected vector need not hold on to it.
                let mut v = Vec::with_capacity(self.capacity);
                v.extend(self.states.into_iter().map(f));
                v
            },
            sampler: self.sampler,
            capacity: self.capacity,
        }
    }
}
