//! A simulator written in C, as the kernel sees it: the callback table of [`curio_world`] wrapped
//! in a [`Simulator`], its states fixed-size aligned byte blobs the kernel owns and copies.
//!
//! A callback's failure cannot travel through [`Simulator`] (its methods return no errors), so it
//! is recorded in a [`Fault`] shared by every clone of the world, which raises a stop flag the
//! planner's termination condition reads; from then on no clone calls C again, and the entry point
//! that ran the search reports the failure as `CURIO_ERR_CALLBACK`.

use curio::{CheckpointError, Infeasible, Outcome, SimSpec, Simulator, StateCodec, StateStorage};
use serde::Serialize;
use std::ffi::c_void;
use std::sync::Arc;

/// `expand` made a child: it wrote the child's state.
pub const CURIO_EXPAND_CHILD: i32 = 0;
/// `expand` found the action infeasible from this state: the child buffer is ignored. The sample
/// still counts, and scores no novelty.
pub const CURIO_EXPAND_INFEASIBLE: i32 = 1;
/// World flag: the callbacks may run concurrently, from several threads, with the same `user`
/// pointer. Without it a planner with `threads > 1` is refused.
pub const CURIO_WORLD_THREAD_SAFE: u32 = 1;

/// A world written in C: its sizes and its callbacks. The planner copies the table; `user` is
/// passed back to every callback untouched and must stay valid until the planner is freed.
///
/// States are opaque blobs of `state_size` bytes, aligned to 16 bytes, that the kernel allocates,
/// copies and frees: a world casts them to its own state struct. The blob is the world's whole
/// snapshot: `expand` restores the world from the parent's bytes and writes the child's, so no
/// separate snapshot or restore callback is needed.
///
/// Every callback returns a status: a negative one (or any value its description does not list)
/// is an error, after which the planner calls no callback again and the running entry point
/// returns `CURIO_ERR_CALLBACK`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct curio_world {
    /// Passed to every callback.
    pub user: *mut c_void,
    /// Bytes of one state (at least 1).
    pub state_size: usize,
    /// Length of an observation vector (at least 1): the networks' input.
    pub obs_dim: usize,
    /// Length of a raw action vector (at least 1): the policy's output.
    pub action_dim: usize,
    /// `CURIO_WORLD_THREAD_SAFE` or 0.
    pub flags: u32,
    /// Writes the observation of `state` into `obs` (`obs_dim` floats). Returns 0, or an error.
    /// Non-finite values make the sample infeasible rather than an error.
    pub observe: Option<unsafe extern "C" fn(user: *mut c_void, state: *const c_void, obs: *mut f32) -> i32>,
    /// Applies the raw action `action` (`action_dim` finite floats) to `state` and writes the
    /// result into `child` (`state_size` bytes, arriving as a copy of `state`). Must be a pure
    /// function of (`state`, `action`, `seed`): the planner re-simulates the plan it returns and
    /// fails with `CURIO_ERR_NOT_DETERMINISTIC` if the replay differs. Returns
    /// `CURIO_EXPAND_CHILD`, `CURIO_EXPAND_INFEASIBLE` or an error.
    pub expand:
        Option<unsafe extern "C" fn(user: *mut c_void, state: *const c_void, action: *const f32, seed: u64, child: *mut c_void) -> i32>,
    /// Whether `state` is a goal: 1 yes, 0 no, anything else an error.
    pub is_goal: Option<unsafe extern "C" fn(user: *mut c_void, state: *const c_void) -> i32>,
}

/// Sixteen bytes at 16-byte alignment: the unit a state blob is made of, so that a C world may
/// cast a blob to any struct (`alignof(max_align_t)` is 16 on the common 64-bit ABIs).
#[repr(C, align(16))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Chunk([u8; 16]);

/// One state of a C world: `len` bytes at the front of 16-byte aligned storage.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CState {
    chunks: Box<[Chunk]>,
    len: usize,
}

impl CState {
    /// A state holding a copy of `bytes`.
    pub(crate) fn from_bytes(bytes: &[u8]) -> Self {
        let mut s = Self { chunks: vec![Chunk([0; 16]); bytes.len().div_ceil(16)].into_boxed_slice(), len: bytes.len() };
        s.bytes_mut().copy_from_slice(bytes);
        s
    }

    /// The state's bytes.
    pub fn bytes(&self) -> &[u8] {
        // SAFETY: `chunks` is `len.div_ceil(16)` initialised 16-byte chunks, so its first `len`
        // bytes are initialised and in bounds; `Chunk` has no padding.
        unsafe { std::slice::from_raw_parts(self.chunks.as_ptr().cast::<u8>(), self.len) }
    }

    fn bytes_mut(&mut self) -> &mut [u8] {
        // SAFETY: as in `bytes`, and the borrow of `self` is exclusive.
        unsafe { std::slice::from_raw_parts_mut(self.chunks.as_mut_ptr().cast::<u8>(), self.len) }
    }

    fn ptr(&self) -> *const c_void {
        self.chunks.as_ptr().cast()
    }
}

/// A raw action, as a C world's plan step records it (the world decodes actions itself).
#[derive(Debug, Clone, Serialize)]
pub struct RawAction(Vec<f32>);

/// The first callback failure of a world and its clones, described.
pub(crate) type Fault = curio::Fault<String>;

/// The [`Simulator`] over a [`curio_world`] table.
#[derive(Debug, Clone)]
pub(crate) struct CWorld {
    table: curio_world,
    /// Shared by every clone: one failure stops them all.
    pub(crate) fault: Arc<Fault>,
}

// SAFETY: a clone moves to a worker thread only when the planner runs more than one thread, which
// `CWorld::new`'s caller allows only for a world flagged `CURIO_WORLD_THREAD_SAFE` (its callbacks
// accept concurrent calls with the same `user`); otherwise every call happens on the thread that
// called into the ABI, and the header documents that `user` must be usable from whichever thread
// that is.
unsafe impl Send for CWorld {}

impl CWorld {
    /// Checks the table's sizes and callbacks.
    pub(crate) fn new(table: curio_world) -> Result<Self, String> {
        if table.state_size == 0 || table.obs_dim == 0 || table.action_dim == 0 {
            return Err(format!(
                "world sizes must be positive: state_size {}, obs_dim {}, action_dim {}",
                table.state_size, table.obs_dim, table.action_dim
            ));
        }
        if table.flags & !CURIO_WORLD_THREAD_SAFE != 0 {
            return Err(format!("unknown world flags {:#x}", table.flags));
        }
        let missing: Vec<&str> =
            [("observe", table.observe.is_none()), ("expand", table.expand.is_none()), ("is_goal", table.is_goal.is_none())]
                .into_iter()
                .filter_map(|(n, m)| m.then_some(n))
                .collect();
        if !missing.is_empty() {
            return Err(format!("world callbacks are NULL: {}", missing.join(", ")));
        }
        Ok(Self { table, fault: Arc::default() })
    }

    /// Whether the world accepts concurrent callbacks.
    pub(crate) fn thread_safe(&self) -> bool {
        self.table.flags & CURIO_WORLD_THREAD_SAFE != 0
    }

    /// The state size in bytes.
    pub(crate) fn state_size(&self) -> usize {
        self.table.state_size
    }
}

impl Simulator for CWorld {
    type State = CState;
    type MacroAction = RawAction;

    fn spec(&self) -> SimSpec {
        SimSpec::new(self.table.obs_dim, self.table.action_dim)
    }

    fn observe(&self, state: &CState, obs: &mut [f32]) {
        // After a failure the search is being stopped; zeros keep whatever it still reads finite.
        obs.fill(0.0);
        if self.fault.raised() {
            return;
        }
        let Some(observe) = self.table.observe else { return };
        debug_assert_eq!(obs.len(), self.table.obs_dim);
        // SAFETY: `observe` is the caller's callback for this `user`; `state` points to
        // `state_size` bytes and `obs` to `obs_dim` writable floats (the kernel sizes it from
        // `spec()`), both live for the call.
        let rc = unsafe { observe(self.table.user, state.ptr(), obs.as_mut_ptr()) };
        if rc != 0 {
            obs.fill(0.0);
            self.fault.raise(format!("the observe callback returned {rc}"));
        }
    }

    fn decode(&self, _state: &Self::State, raw: &[f32]) -> Option<RawAction> {
        (raw.len() == self.table.action_dim && raw.iter().all(|v| v.is_finite())).then(|| RawAction(raw.to_vec()))
    }

    fn expand(&mut self, state: &CState, action: &RawAction, seed: u64) -> Outcome<CState> {
        if self.fault.raised() {
            return Outcome::Infeasible(Infeasible::NotApplicable);
        }
        let Some(expand) = self.table.expand else { return Outcome::Infeasible(Infeasible::NotApplicable) };
        if action.0.len() != self.table.action_dim {
            return Outcome::Infeasible(Infeasible::BadAction);
        }
        let mut child = state.clone();
        let out = child.chunks.as_mut_ptr().cast::<c_void>();
        // SAFETY: the callback gets the parent's `state_size` bytes, `action_dim` floats (checked
        // above) and a distinct writable blob of `state_size` bytes, all live for the call.
        let rc = unsafe { expand(self.table.user, state.ptr(), action.0.as_ptr(), seed, out) };
        match rc {
            CURIO_EXPAND_CHILD => Outcome::Child(child),
            CURIO_EXPAND_INFEASIBLE => Outcome::Infeasible(Infeasible::NotApplicable),
            other => {
                self.fault.raise(format!("the expand callback returned {other}"));
                Outcome::Infeasible(Infeasible::NotApplicable)
            }
        }
    }

    fn is_goal(&self, state: &CState) -> bool {
        if self.fault.raised() {
            return false;
        }
        let Some(is_goal) = self.table.is_goal else { return false };
        // SAFETY: the callback gets `state_size` readable bytes, live for the call.
        match unsafe { is_goal(self.table.user, state.ptr()) } {
            1 => true,
            0 => false,
            other => {
                self.fault.raise(format!("the is_goal callback returned {other}"));
                false
            }
        }
    }
}

/// A C world's state is its own encoding: the bytes, as the plan accessors hand them out.
impl StateCodec for CWorld {
    fn state_storage(&self) -> StateStorage {
        StateStorage::Encoded
    }

    fn encode_state(&self, state: &CState, out: &mut Vec<u8>) -> Result<(), CheckpointError> {
        out.extend_from_slice(state.bytes());
        Ok(())
    }

    fn decode_state(&self, bytes: &[u8]) -> Result<CState, CheckpointError> {
        if bytes.len() != self.table.state_size {
            return Err(CheckpointError::Corrupt(format!("a state of this world is {} bytes, got {}", self.table.state_size, bytes.len())));
        }
        Ok(CState::from_bytes(bytes))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn states_are_aligned_and_keep_their_bytes() {
        for n in [1usize, 15, 16, 17, 40] {
            let bytes: Vec<u8> = (0..n as u8).collect();
            let s = CState::from_bytes(&bytes);
            assert_eq!(s.bytes(), &bytes[..]);
            assert_eq!(s.ptr() as usize % 16, 0);
            assert_eq!(s.clone(), s);
        }
    }

    #[test]
    fn a_table_with_zero_sizes_null_callbacks_or_unknown_flags_is_refused() {
        let t = curio_world {
            user: std::ptr::null_mut(),
            state_size: 8,
            obs_dim: 2,
            action_dim: 2,
            flags: 0,
            observe: None,
            expand: None,
            is_goal: None,
        };
        assert!(CWorld::new(t).unwrap_err().contains("observe, expand, is_goal"));
        assert!(CWorld::new(curio_world { state_size: 0, ..t }).unwrap_err().contains("positive"));
        assert!(CWorld::new(curio_world { flags: 6, ..t }).unwrap_err().contains("flags"));
    }
}
