//! Saving a planner's whole search and resuming it, kept beside the loop because it reads every
//! private part of it; the byte format and the state codec are in [`crate::checkpoint`].

use super::{Mark, Planner, PlannerConfig};
use crate::checkpoint::{
    CheckpointError, Reader, Restorer, StateCodec, StateStorage, Writer, encode_states, read_head, seal, write_head, write_modules,
};
use crate::curiosity::Curiosity;
use crate::error::Error;
use crate::policy::Policy;
use crate::tree::{NodeId, Tree};

/// The kernel's part of a checkpoint's identity: what must be equal for the saved search to be
/// this planner's. The thread count is left out (results do not depend on it).
fn identity<S: StateCodec, C: Curiosity, P: Policy>(p: &Planner<S, C, P>) -> String {
    let config = PlannerConfig { threads: 1, ..p.config.clone() };
    serde_json::json!({
        "kernel": env!("CARGO_PKG_VERSION"),
        "seed": p.seed.to_string(),
        "config": config,
        "obs_dim": p.spec.obs_dim,
        "action_dim": p.spec.action_dim,
        "predict_mask": p.spec.predict_mask,
        "curiosity": p.curiosity.name(),
        "policy": p.policy.name(),
        "states": match p.sim.state_storage() { StateStorage::Encoded => "encoded", StateStorage::Replayed => "replayed" },
    })
    .to_string()
}

impl<S, C, P> Planner<S, C, P>
where
    S: StateCodec,
    C: Curiosity,
    P: Policy,
{
    /// The whole search as a checkpoint (see [`crate::checkpoint`]), with the caller's `meta`
    /// bytes stored verbatim (the CLI keeps its run description there; [`Planner::checkpoint_meta`]
    /// reads them back). Call it between `solve` calls or from [`Planner::solve_with`]'s hook:
    /// after a batch a stop cut short, it saves the search as it stood before that batch, so a
    /// resumed search runs the whole batch. Allocates (it is never on the search path).
    pub fn checkpoint(&self, meta: &[u8]) -> Result<Vec<u8>, Error> {
        let mut w = Writer::new();
        let mark = self.interrupted.clone().unwrap_or_else(|| Mark {
            rng: self.rng.clone(),
            policy_rng: self.policy_rng.clone(),
            curiosity_rng: self.curiosity_rng.clone(),
            progress: self.progress,
        });
        write_head(&mut w, meta, &identity(self), &mark.progress, &[&mark.rng, &mark.policy_rng, &mark.curiosity_rng]);
        let b = &self.buffer;
        // The encoded states come before the tree and buffer they belong to, so a restore reads
        // them as it rebuilds the nodes in one pass.
        let tree_states = self.tree.ids().skip(1).map(|id| self.tree.state_at(id));
        w.bytes(&encode_states(&self.sim, tree_states.chain(b.state.iter().flatten()))?);
        self.tree.write_columns(&mut w);
        w.u32s(b.parent.iter().map(|p| p.0));
        w.u64s(&b.seed);
        w.bools(&b.state.iter().map(Option::is_some).collect::<Vec<_>>());
        w.f32s(&b.parent_obs);
        w.f32s(&b.actions);
        w.f32s(&b.child_obs);
        w.f32s(&b.before_obs);
        w.bools(&b.feasible);
        w.f32s(&b.novelty);
        write_modules(&mut w, &self.curiosity, &self.policy)?;
        Ok(seal(&w.buf))
    }

    /// The caller's bytes a checkpoint stores (the `meta` of [`Planner::checkpoint`]), after
    /// checking the checkpoint's header and checksum: what a caller needs to rebuild the parts
    /// before [`Planner::resume`].
    pub fn checkpoint_meta(bytes: &[u8]) -> Result<&[u8], Error> {
        Ok(crate::checkpoint::caller_meta(bytes)?)
    }

    /// The planner [`Planner::new`] builds from these arguments, continued from `checkpoint`:
    /// the search goes on exactly as the one that wrote it would have. The arguments must be the
    /// ones that search was built with (the thread count may differ); a checkpoint of another
    /// search (seed, configuration, simulator dimensions, module names, kernel version), a
    /// corrupt or truncated one, or a restored state that does not reproduce its saved
    /// observation is an [`Error::Checkpoint`]. The curiosity module's and policy's own
    /// state replaces whatever weights they were built with.
    pub fn resume(
        sim: S,
        curiosity: C,
        policy: P,
        root: S::State,
        config: PlannerConfig,
        seed: u64,
        checkpoint: &[u8],
    ) -> Result<Self, Error> {
        let mut planner = Self::new(sim, curiosity, policy, root, config, seed)?;
        planner.restore(checkpoint)?;
        Ok(planner)
    }

    /// Replaces a fresh planner's search with `bytes`' (see [`Planner::resume`]).
    fn restore(&mut self, bytes: &[u8]) -> Result<(), Error> {
        let (mut r, mut progress, [rng, policy_rng, curiosity_rng]) =
            read_head(bytes, &identity(self), ["search stream", "policy stream", "curiosity stream"])?;
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let mut states = Restorer::new(self.sim.state_storage(), r.bytes("encoded states")?, d);
        let root = self.tree.root_state().clone();
        let root_obs = self.tree.root_obs().to_vec();
        let sim = &mut self.sim;
        let tree = Tree::read_columns(
            &mut r,
            self.config.selection,
            self.config.node_capacity,
            root,
            &root_obs,
            a,
            |made, i, p, seed, action, want| states.state(sim, &made[p], i, seed, action, want),
        )?;

        let buffer = BufferRows::read(&mut r, d, a)?;
        let curiosity_state = r.bytes("curiosity state")?;
        let policy_state = r.bytes("policy state")?;
        r.finish("the checkpoint")?;
        let n = tree.len();
        let mut buffered = Vec::with_capacity(buffer.parent.len());
        for (row, (&p, &has)) in buffer.parent.iter().zip(&buffer.has_state).enumerate() {
            if p as usize >= n {
                return Err(CheckpointError::Corrupt(format!("candidate {row} has parent {p}, past the tree")).into());
            }
            buffered.push(if has {
                let parent = tree.state_at(NodeId(p));
                let want = &buffer.child_obs[row * d..(row + 1) * d];
                Some(states.state(&mut *sim, parent, n + row, buffer.seed[row], &buffer.actions[row * a..(row + 1) * a], want)?)
            } else {
                None
            });
        }
        states.finish()?;
        if buffer.parent.len() > self.config.buffer_cap {
            return Err(CheckpointError::Corrupt("more candidates than the buffer holds".into()).into());
        }
        self.curiosity.load_state(curiosity_state)?;
        self.policy.load_state(policy_state)?;
        // Nothing below can fail: the search is replaced as a whole.
        let b = &mut self.buffer;
        b.clear();
        b.parent.extend(buffer.parent.iter().map(|&p| NodeId(p)));
        b.seed.extend_from_slice(&buffer.seed);
        b.state.extend(buffered);
        b.parent_obs.extend_from_slice(&buffer.parent_obs);
        b.actions.extend_from_slice(&buffer.actions);
        b.child_obs.extend_from_slice(&buffer.child_obs);
        b.before_obs.extend_from_slice(&buffer.before_obs);
        b.feasible.extend_from_slice(&buffer.feasible);
        b.novelty.extend_from_slice(&buffer.novelty);
        progress.nodes = tree.len();
        self.tree = tree;
        self.progress = progress;
        self.rng = rng;
        self.policy_rng = policy_rng;
        self.curiosity_rng = curiosity_rng;
        self.interrupted = None;
        Ok(())
    }
}

/// The candidate buffer's columns as a checkpoint holds them, checked for consistent lengths.
struct BufferRows {
    parent: Vec<u32>,
    seed: Vec<u64>,
    has_state: Vec<bool>,
    parent_obs: Vec<f32>,
    actions: Vec<f32>,
    child_obs: Vec<f32>,
    before_obs: Vec<f32>,
    feasible: Vec<bool>,
    novelty: Vec<f32>,
}

impl BufferRows {
    fn read(r: &mut Reader<'_>, d: usize, a: usize) -> Result<Self, CheckpointError> {
        let b = Self {
            parent: r.u32s("candidate parents")?,
            seed: r.u64s("candidate seeds")?,
            has_state: r.bools("candidate states")?,
            parent_obs: r.f32s("candidate parent observations")?,
            actions: r.f32s("candidate actions")?,
            child_obs: r.f32s("candidate observations")?,
            before_obs: r.f32s("candidate observations before settling")?,
            feasible: r.bools("candidate feasibility")?,
            novelty: r.f32s("candidate novelty")?,
        };
        let n = b.parent.len();
        let rows = |v: &[f32], w: usize| Some(v.len()) == n.checked_mul(w);
        if b.seed.len() != n
            || b.has_state.len() != n
            || b.feasible.len() != n
            || b.novelty.len() != n
            || !rows(&b.parent_obs, d)
            || !rows(&b.actions, a)
            || !rows(&b.child_obs, d)
            || !rows(&b.before_obs, d)
        {
            return Err(CheckpointError::Corrupt("candidate buffer columns of different lengths".into()));
        }
        if b.has_state.iter().zip(&b.feasible).any(|(&s, &f)| s && !f) {
            return Err(CheckpointError::Corrupt("an infeasible candidate with a state".into()));
        }
        Ok(b)
    }
}
