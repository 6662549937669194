//! The C ABI of curio, so that a C or C++ program can plan with the real kernel: a simulator
//! written in C plugs in as a table of callbacks ([`curio_world`]), and the built-in tasks
//! (`simple-2d`, `blocks-K`, the paper's physical tasks on rapier) are reachable by name.
//!
//! The header `include/curio.h` is generated from this crate by cbindgen and committed;
//! `tests/header.rs` regenerates it and fails when the two differ.
//!
//! Contract at the boundary, for every function here:
//! - it returns a [`curio_status`]; on an error it writes a NUL-terminated message into the
//!   caller's `err` buffer (`err_len` bytes, truncated to fit; `err` may be NULL when `err_len`
//!   is 0), and on success leaves an empty string there;
//! - a NULL pointer where an object is required, a bad size, an unknown name or a bad
//!   configuration is an error status, never undefined behaviour;
//! - no Rust panic crosses it: one is caught, reported as `CURIO_ERR_PANIC`, and the planner it
//!   happened in refuses further use (`CURIO_ERR_POISONED`) except `curio_planner_free`.
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs)]
// The C names are the public surface; cbindgen copies them into the header as written.
#![allow(non_camel_case_types)]

mod world;

pub use world::{CURIO_EXPAND_CHILD, CURIO_EXPAND_INFEASIBLE, CURIO_WORLD_THREAD_SAFE, curio_world};

use curio::nn::{CuriosityNets, PolicyNets};
use curio::{
    MaxSamples, MaxWallTime, Planner, PlannerConfig, Profile, Simulator, StateCodec, StateStorage, Status, StopReason, Termination,
};
use curio_rapier::run::{Task, start_seed};
use std::ffi::{CStr, c_char, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::time::Duration;
use world::{CState, CWorld, Fault};

/// What a function of the ABI reports. `CURIO_OK` is 0; every other value is an error, with a
/// message in the caller's `err` buffer.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum curio_status {
    /// Success.
    CURIO_OK = 0,
    /// A required pointer is NULL.
    CURIO_ERR_NULL = 1,
    /// An argument is out of its domain: a size, a step index, a string that is not UTF-8.
    CURIO_ERR_INVALID_ARGUMENT = 2,
    /// The configuration is invalid (unknown profile, curiosity or policy name, a threads value a
    /// world does not allow, a kernel configuration check).
    CURIO_ERR_INVALID_CONFIG = 3,
    /// No built-in task has this name.
    CURIO_ERR_UNKNOWN_TASK = 4,
    /// A world callback returned an error; the planner is unusable afterwards.
    CURIO_ERR_CALLBACK = 5,
    /// Re-simulating the found plan did not reproduce it: `expand` is not a pure function of
    /// (state, action, seed). The planner is unusable afterwards.
    CURIO_ERR_NOT_DETERMINISTIC = 6,
    /// The caller's buffer is shorter than the value; the needed length was written.
    CURIO_ERR_BUFFER_TOO_SMALL = 7,
    /// The last `curio_planner_solve` found no plan (or none ran).
    CURIO_ERR_NO_PLAN = 8,
    /// The operation does not apply to this planner (e.g. the states of a task whose states are
    /// engine internals).
    CURIO_ERR_UNSUPPORTED = 9,
    /// An earlier call failed in a way that leaves the planner unusable; free it.
    CURIO_ERR_POISONED = 10,
    /// A Rust panic was caught at the boundary (a bug in curio); the planner is unusable.
    CURIO_ERR_PANIC = 11,
    /// Another kernel error (the message says which).
    CURIO_ERR_KERNEL = 12,
}

/// How a successful `curio_planner_solve` ended.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum curio_outcome {
    /// A goal was reached; the plan accessors return it.
    CURIO_OUTCOME_SOLVED = 0,
    /// The budget ran out (samples, seconds, or the tree's node capacity) without a plan. Solving
    /// again continues the same search.
    CURIO_OUTCOME_EXHAUSTED = 1,
}

/// How a planner is configured. Fill it with `curio_config_default`, then change fields: a zero
/// or NULL field means the default, so a struct from `curio_config_default` is always valid.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct curio_config {
    /// Master seed: every random choice of the search (and a built-in task's start state) comes
    /// from it.
    pub seed: u64,
    /// `"paper"` (the default) or `"reference"`.
    pub profile: *const c_char,
    /// Curiosity module: `"rnd"` (the default), `"rnd-mlp"`, `"fd"` or `"none"`.
    pub curiosity: *const c_char,
    /// Policy: `"ppo"` (the default), `"a2c"` or `"random"`.
    pub policy: *const c_char,
    /// Samples per batch; 0 for the profile's (128).
    pub batch_size: usize,
    /// Expansion threads; 0 for 1. More than 1 needs a thread-safe world
    /// (`CURIO_WORLD_THREAD_SAFE`); the plan does not depend on it.
    pub threads: usize,
    /// Most tree nodes, reserved up front; 0 for the kernel's default (65,536).
    pub node_capacity: usize,
}

/// What `curio_planner_solve` reports besides its status.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct curio_solve_info {
    /// Solved or exhausted.
    pub outcome: curio_outcome,
    /// Samples spent so far over every solve call (feasible or not).
    pub samples: u64,
    /// Feasible samples so far.
    pub feasible: u64,
    /// Nodes in the search tree.
    pub nodes: usize,
    /// Steps of the plan when solved (0 when the start is a goal, or when exhausted).
    pub plan_len: usize,
}

/// A planner's dimensions.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct curio_dims {
    /// Length of an observation.
    pub obs_dim: usize,
    /// Length of a raw action.
    pub action_dim: usize,
    /// Bytes of a state for a C world; for a built-in task, the bytes of its start state's
    /// encoding, or 0 when its states are not exposed.
    pub state_size: usize,
}

/// A planner: a search over one world, continued by each `curio_planner_solve`. Opaque; made by
/// `curio_planner_new_world` or `curio_planner_new_task`, freed by `curio_planner_free`.
pub struct curio_planner {
    search: Box<dyn Search>,
    plan: Option<StoredPlan>,
    /// Why the planner refuses further use, once it does.
    poisoned: Option<String>,
}

/// A failure on its way to the caller: status and message.
#[derive(Debug)]
struct Failure(curio_status, String);

impl Failure {
    fn kernel(e: curio::Error) -> Self {
        let status = match e {
            curio::Error::InvalidConfig(_) => curio_status::CURIO_ERR_INVALID_CONFIG,
            curio::Error::ReplayDiverged { .. } => curio_status::CURIO_ERR_NOT_DETERMINISTIC,
            curio::Error::InvalidStart(_) => curio_status::CURIO_ERR_INVALID_ARGUMENT,
            _ => curio_status::CURIO_ERR_KERNEL,
        };
        Failure(status, e.to_string())
    }
}

fn fail<T>(status: curio_status, msg: impl Into<String>) -> Result<T, Failure> {
    Err(Failure(status, msg.into()))
}

/// One found plan, copied out of the kernel's types into what the accessors hand out.
struct StoredPlan {
    actions: Vec<Vec<f32>>,
    obs: Vec<Vec<f32>>,
    /// Each step's state encoding, or `None` for a world whose states are not encoded.
    states: Option<Vec<Vec<u8>>>,
}

/// A planner over some simulator, with the simulator's type erased behind the ABI's handle.
trait Search {
    fn solve(&mut self, budget: &Budget) -> Result<(curio_solve_info, Option<StoredPlan>), Failure>;
    fn dims(&self) -> curio_dims;
    /// Counters so far (a solve's budget is counted from them).
    fn progress_so_far(&self) -> curio::Progress;
    /// A C world's failure record.
    fn fault(&self) -> Option<Arc<Fault>>;
}

/// The kernel's planner with the networks the CLI builds by name.
struct Run<S: Simulator + StateCodec> {
    planner: Planner<S, Box<dyn CuriosityNets>, Box<dyn PolicyNets>>,
    /// A C world's shared failure record; `None` for a built-in task.
    fault: Option<Arc<Fault>>,
    state_size: usize,
}

/// A solve call's budget: more samples, more seconds, and a callback's failure.
struct Budget {
    samples: MaxSamples,
    wall: Option<MaxWallTime>,
    fault: Option<Arc<Fault>>,
}

impl Termination for Budget {
    fn check(&self, p: &curio::Progress) -> Option<StopReason> {
        if let Some(f) = &self.fault
            && let Some(r) = f.stop.check(p)
        {
            return Some(r);
        }
        self.samples.check(p).or_else(|| self.wall.and_then(|w| w.check(p)))
    }

    fn sample_allowance(&self, p: &curio::Progress) -> u64 {
        self.samples.sample_allowance(p)
    }
}

impl<S: Simulator + StateCodec> Run<S> {
    fn fault_message(&self) -> Option<String> {
        self.fault.as_ref().and_then(|f| f.first())
    }
}

impl<S: Simulator + StateCodec> Search for Run<S> {
    fn solve(&mut self, budget: &Budget) -> Result<(curio_solve_info, Option<StoredPlan>), Failure> {
        let result = self.planner.solve(budget, &mut ());
        // A callback failure explains whatever the search did after it, so it is reported first.
        if let Some(m) = self.fault_message() {
            return fail(curio_status::CURIO_ERR_CALLBACK, m);
        }
        let status = result.map_err(Failure::kernel)?;
        let p = self.planner.progress();
        let mut info = curio_solve_info {
            outcome: curio_outcome::CURIO_OUTCOME_EXHAUSTED,
            samples: p.samples,
            feasible: p.feasible,
            nodes: self.planner.tree().len(),
            plan_len: 0,
        };
        let Status::Solved(plan) = status else { return Ok((info, None)) };
        info.outcome = curio_outcome::CURIO_OUTCOME_SOLVED;
        info.plan_len = plan.steps.len();
        let sim = self.planner.simulator();
        let states = match sim.state_storage() {
            StateStorage::Encoded => Some(
                plan.steps
                    .iter()
                    .map(|s| {
                        let mut bytes = Vec::new();
                        sim.encode_state(&s.state, &mut bytes).map(|_| bytes)
                    })
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|e| Failure(curio_status::CURIO_ERR_KERNEL, e.to_string()))?,
            ),
            StateStorage::Replayed => None,
        };
        let stored = StoredPlan {
            actions: plan.steps.iter().map(|s| s.raw_action.clone()).collect(),
            obs: plan.steps.iter().map(|s| s.obs.clone()).collect(),
            states,
        };
        Ok((info, Some(stored)))
    }

    fn dims(&self) -> curio_dims {
        let spec = self.planner.spec();
        curio_dims { obs_dim: spec.obs_dim, action_dim: spec.action_dim, state_size: self.state_size }
    }

    fn progress_so_far(&self) -> curio::Progress {
        self.planner.progress()
    }

    fn fault(&self) -> Option<Arc<Fault>> {
        self.fault.clone()
    }
}

/// A `curio_config` read into Rust values.
struct Settings {
    seed: u64,
    profile: Profile,
    curiosity: String,
    policy: String,
    config: PlannerConfig,
}

/// A C string field: `None` for NULL.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string.
unsafe fn opt_str(p: *const c_char, what: &str) -> Result<Option<String>, Failure> {
    if p.is_null() {
        return Ok(None);
    }
    // SAFETY: non-NULL, and the caller guarantees NUL termination.
    let s = unsafe { CStr::from_ptr(p) };
    match s.to_str() {
        Ok(s) => Ok(Some(s.to_owned())),
        Err(_) => fail(curio_status::CURIO_ERR_INVALID_ARGUMENT, format!("{what} is not UTF-8")),
    }
}

impl Settings {
    /// # Safety
    /// `c` is NULL or points to a `curio_config` whose string fields are NULL or NUL-terminated.
    unsafe fn read(c: *const curio_config) -> Result<Self, Failure> {
        if c.is_null() {
            return fail(curio_status::CURIO_ERR_NULL, "config is NULL");
        }
        // SAFETY: non-NULL and, by the caller's guarantee, a readable `curio_config`.
        let c = unsafe { *c };
        // SAFETY (the three reads): the caller guarantees each field is NULL or NUL-terminated.
        let profile_name = unsafe { opt_str(c.profile, "config.profile") }?.unwrap_or_else(|| "paper".into());
        let curiosity = unsafe { opt_str(c.curiosity, "config.curiosity") }?.unwrap_or_else(|| "rnd".into());
        let policy = unsafe { opt_str(c.policy, "config.policy") }?.unwrap_or_else(|| "ppo".into());
        let Some(profile) = Profile::by_name(&profile_name) else {
            return fail(curio_status::CURIO_ERR_INVALID_CONFIG, format!("unknown profile {profile_name:?}; valid: paper, reference"));
        };
        // The CLI's `config_for`: the profile's configuration, a batch size that fits the buffer.
        let mut config = PlannerConfig::for_profile(profile).with_threads(c.threads.max(1));
        if c.node_capacity > 0 {
            config = config.with_node_capacity(c.node_capacity);
        }
        if c.batch_size > 0 {
            config = config.with_batch_size(c.batch_size);
        }
        Ok(Self { seed: c.seed, profile, curiosity, policy, config })
    }

    /// The kernel's planner over `sim` from `root`, with the networks named by the settings,
    /// seeded as `curio plan` seeds them.
    fn build<S: Simulator + StateCodec + 'static>(
        &self,
        sim: S,
        root: S::State,
        fault: Option<Arc<Fault>>,
        state_size: usize,
    ) -> Result<Box<dyn Search>, Failure> {
        let spec = sim.spec();
        let (curiosity, policy) =
            curio_rapier::run::nets_by_name(&self.curiosity, &self.policy, &spec, self.profile, self.seed).map_err(Failure::kernel)?;
        let planner = Planner::new(sim, curiosity, policy, root, self.config.clone(), self.seed);
        // The start state's observe callback may have failed: that, not its symptom, is the error.
        if let Some(m) = fault.as_ref().and_then(|f| f.first()) {
            return fail(curio_status::CURIO_ERR_CALLBACK, m);
        }
        Ok(Box::new(Run { planner: planner.map_err(Failure::kernel)?, fault, state_size }))
    }
}

/// Writes `msg` into the caller's error buffer, NUL-terminated, cut at a character boundary to fit.
///
/// # Safety
/// `err` is NULL or points to `err_len` writable bytes.
unsafe fn write_message(err: *mut c_char, err_len: usize, msg: &str) {
    if err.is_null() || err_len == 0 {
        return;
    }
    let mut n = msg.len().min(err_len - 1);
    while !msg.is_char_boundary(n) {
        n -= 1;
    }
    // SAFETY: `n + 1 <= err_len` bytes are written into the caller's buffer, which does not
    // overlap `msg` (a Rust string this crate owns).
    unsafe {
        std::ptr::copy_nonoverlapping(msg.as_ptr(), err.cast::<u8>(), n);
        *err.add(n) = 0;
    }
}

/// Runs `body` with panics caught, turning its result into a status and a message.
///
/// # Safety
/// `err` is NULL or points to `err_len` writable bytes.
unsafe fn guard(err: *mut c_char, err_len: usize, body: impl FnOnce() -> Result<(), Failure>) -> curio_status {
    let (status, msg) = match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => (curio_status::CURIO_OK, String::new()),
        Ok(Err(Failure(s, m))) => (s, m),
        Err(payload) => {
            let what = payload.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| payload.downcast_ref::<String>().cloned());
            (curio_status::CURIO_ERR_PANIC, format!("internal error (panic): {}", what.unwrap_or_else(|| "no message".into())))
        }
    };
    // SAFETY: forwarded from the caller.
    unsafe { write_message(err, err_len, &msg) };
    status
}

/// The planner behind a handle, for reading, refusing a poisoned one.
///
/// # Safety
/// `p` is NULL or a live handle from this library, not used mutably elsewhere for `'a`.
unsafe fn planner_ref<'a>(p: *const curio_planner) -> Result<&'a curio_planner, Failure> {
    // SAFETY: by the caller's guarantee a non-NULL `p` is a live handle.
    let Some(p) = (unsafe { p.as_ref() }) else { return fail(curio_status::CURIO_ERR_NULL, "planner is NULL") };
    if let Some(why) = &p.poisoned {
        return fail(curio_status::CURIO_ERR_POISONED, format!("the planner is unusable after an earlier failure: {why}"));
    }
    Ok(p)
}

/// Fills `out` with the defaults: seed 0, the paper profile, RND curiosity, the PPO policy, the
/// profile's batch size, one thread, the kernel's node capacity.
///
/// # Safety
/// `out` is NULL or points to writable memory for a `curio_config`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn curio_config_default(out: *mut curio_config) -> curio_status {
    if out.is_null() {
        return curio_status::CURIO_ERR_NULL;
    }
    let c = curio_config {
        seed: 0,
        profile: std::ptr::null(),
        curiosity: std::ptr::null(),
        policy: std::ptr::null(),
        batch_size: 0,
        threads: 0,
        node_capacity: 0,
    };
    // SAFETY: non-NULL and writable by the caller's guarantee; `write` needs no initialised value.
    unsafe { out.write(c) };
    curio_status::CURIO_OK
}

/// Makes a planner over the C world `world`, starting from the state `start` (`world->state_size`
/// bytes, copied). The table is copied too; `world->user` must stay valid until the planner is
/// freed. On success `*out` is the new planner; on an error it is NULL.
///
/// The start state's `observe` runs here; the other callbacks run in `curio_planner_solve`.
///
/// # Safety
/// `world` and `config` are NULL or readable; `start` is NULL or points to `world->state_size`
/// readable bytes; `out` is NULL or writable; `err` is NULL or points to `err_len` writable bytes;
/// the callbacks honour their documented contracts.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn curio_planner_new_world(
    world: *const curio_world,
    start: *const c_void,
    config: *const curio_config,
    out: *mut *mut curio_planner,
    err: *mut c_char,
    err_len: usize,
) -> curio_status {
    let body = || {
        if out.is_null() {
            return fail(curio_status::CURIO_ERR_NULL, "out is NULL");
        }
        // SAFETY: non-NULL and writable by the caller's guarantee.
        unsafe { out.write(std::ptr::null_mut()) };
        // SAFETY: NULL or readable by the caller's guarantee.
        let Some(table) = (unsafe { world.as_ref() }).copied() else { return fail(curio_status::CURIO_ERR_NULL, "world is NULL") };
        if start.is_null() {
            return fail(curio_status::CURIO_ERR_NULL, "start is NULL");
        }
        // SAFETY: by the caller's guarantee about `config`.
        let settings = unsafe { Settings::read(config) }?;
        let sim = CWorld::new(table).map_err(|m| Failure(curio_status::CURIO_ERR_INVALID_ARGUMENT, m))?;
        if settings.config.threads > 1 && !sim.thread_safe() {
            return fail(
                curio_status::CURIO_ERR_INVALID_CONFIG,
                format!("threads = {} needs a world flagged CURIO_WORLD_THREAD_SAFE", settings.config.threads),
            );
        }
        // SAFETY: non-NULL, and `state_size` readable bytes by the caller's guarantee.
        let root = CState::from_bytes(unsafe { std::slice::from_raw_parts(start.cast::<u8>(), sim.state_size()) });
        let (fault, size) = (Arc::clone(&sim.fault), sim.state_size());
        let search = settings.build(sim, root, Some(fault), size)?;
        let handle = Box::new(curio_planner { search, plan: None, poisoned: None });
        // SAFETY: as above.
        unsafe { out.write(Box::into_raw(handle)) };
        Ok(())
    };
    // SAFETY: forwarded from the caller.
    unsafe { guard(err, err_len, body) }
}

/// Makes a planner over the built-in task `task` (`"simple-2d"`, `"blocks-3"` … `"blocks-5"`, or
/// a physical task such as `"three-stack"`, simulated on rapier with teleporting macro-actions),
/// its start state drawn from `config->seed` as `curio plan` draws it. On success `*out` is the
/// new planner; on an error it is NULL.
///
/// # Safety
/// `task` is NULL or NUL-terminated; `config` is NULL or readable; `out` is NULL or writable;
/// `err` is NULL or points to `err_len` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn curio_planner_new_task(
    task: *const c_char,
    config: *const curio_config,
    out: *mut *mut curio_planner,
    err: *mut c_char,
    err_len: usize,
) -> curio_status {
    let body = || {
        if out.is_null() {
            return fail(curio_status::CURIO_ERR_NULL, "out is NULL");
        }
        // SAFETY: non-NULL and writable by the caller's guarantee.
        unsafe { out.write(std::ptr::null_mut()) };
        // SAFETY: NULL or NUL-terminated by the caller's guarantee.
        let Some(name) = (unsafe { opt_str(task, "task") })? else { return fail(curio_status::CURIO_ERR_NULL, "task is NULL") };
        // SAFETY: by the caller's guarantee about `config`.
        let settings = unsafe { Settings::read(config) }?;
        let task = Task::by_name(&name).map_err(|m| Failure(curio_status::CURIO_ERR_UNKNOWN_TASK, m))?;
        let seed = start_seed(settings.seed);
        let search = match task {
            Task::Simple2d => {
                let sim = curio_sims::analytic::Simple2d;
                let root = sim.start_state();
                settings.build(sim, root, None, 8)?
            }
            Task::Blocks(sim) => {
                let root = sim.start_state(seed);
                let mut bytes = Vec::new();
                sim.encode_state(&root, &mut bytes).map_err(|e| Failure(curio_status::CURIO_ERR_KERNEL, e.to_string()))?;
                settings.build(sim, root, None, bytes.len())?
            }
            Task::Physical(name) => {
                let options = curio_sims::TaskOptions::profile(settings.profile);
                let spec = curio_sims::task_spec(name, &options).map_err(|e| Failure(curio_status::CURIO_ERR_KERNEL, e.to_string()))?;
                let mut sim = curio_rapier::RapierSim::new(spec).map_err(|e| Failure(curio_status::CURIO_ERR_KERNEL, e.to_string()))?;
                let root = sim.start_state(seed).map_err(|e| Failure(curio_status::CURIO_ERR_KERNEL, e.to_string()))?;
                settings.build(sim, root, None, 0)?
            }
        };
        let handle = Box::new(curio_planner { search, plan: None, poisoned: None });
        // SAFETY: as above.
        unsafe { out.write(Box::into_raw(handle)) };
        Ok(())
    };
    // SAFETY: forwarded from the caller.
    unsafe { guard(err, err_len, body) }
}

/// Searches until a goal is reached or the budget of this call is spent: at most `max_samples`
/// more samples (at least 1), and, when `max_seconds` is positive, at most that much more wall
/// time. Calling it again continues the same search. `info` (optional) receives the outcome and
/// counters; the plan of a solved search is read with the `curio_planner_plan_*` accessors.
///
/// With a sample budget only, the result is a pure function of the seed, the configuration and
/// the world (whatever the thread count); a wall-time budget makes where it stops depend on speed.
///
/// # Safety
/// `planner` is NULL or a live planner not used by another thread during the call; `info` is
/// NULL or writable; `err` is NULL or points to `err_len` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn curio_planner_solve(
    planner: *mut curio_planner,
    max_samples: u64,
    max_seconds: f64,
    info: *mut curio_solve_info,
    err: *mut c_char,
    err_len: usize,
) -> curio_status {
    let body = || {
        // SAFETY: NULL or a live handle, used by this call alone (the caller's guarantee).
        let Some(p) = (unsafe { planner.as_mut() }) else { return fail(curio_status::CURIO_ERR_NULL, "planner is NULL") };
        if let Some(why) = &p.poisoned {
            return fail(curio_status::CURIO_ERR_POISONED, format!("the planner is unusable after an earlier failure: {why}"));
        }
        if max_samples == 0 {
            return fail(curio_status::CURIO_ERR_INVALID_ARGUMENT, "max_samples must be at least 1");
        }
        let Ok(seconds) = Duration::try_from_secs_f64(max_seconds) else {
            return fail(curio_status::CURIO_ERR_INVALID_ARGUMENT, format!("max_seconds must be finite and >= 0, got {max_seconds}"));
        };
        p.plan = None;
        let so_far = p.search.progress_so_far();
        let budget = Budget {
            samples: MaxSamples(so_far.samples.saturating_add(max_samples)),
            wall: (!seconds.is_zero()).then(|| MaxWallTime(so_far.elapsed.saturating_add(seconds))),
            fault: p.search.fault(),
        };
        match p.search.solve(&budget) {
            Ok((i, plan)) => {
                p.plan = plan;
                if !info.is_null() {
                    // SAFETY: non-NULL and writable by the caller's guarantee.
                    unsafe { info.write(i) };
                }
                Ok(())
            }
            Err(f) => {
                if matches!(
                    f.0,
                    curio_status::CURIO_ERR_CALLBACK | curio_status::CURIO_ERR_NOT_DETERMINISTIC | curio_status::CURIO_ERR_KERNEL
                ) {
                    p.poisoned = Some(f.1.clone());
                }
                Err(f)
            }
        }
    };
    // SAFETY: forwarded from the caller.
    let status = unsafe { guard(err, err_len, body) };
    if status == curio_status::CURIO_ERR_PANIC {
        // SAFETY: the body's borrow ended with its unwinding; NULL or live as above.
        if let Some(p) = unsafe { planner.as_mut() } {
            p.poisoned = Some("a panic was caught during curio_planner_solve".into());
        }
    }
    status
}

/// Writes the planner's dimensions into `out`.
///
/// # Safety
/// `planner` is NULL or a live planner; `out` is NULL or writable; `err` is NULL or points to
/// `err_len` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn curio_planner_dims(
    planner: *const curio_planner,
    out: *mut curio_dims,
    err: *mut c_char,
    err_len: usize,
) -> curio_status {
    let body = || {
        // SAFETY: by the caller's guarantee.
        let p = unsafe { planner_ref(planner) }?;
        if out.is_null() {
            return fail(curio_status::CURIO_ERR_NULL, "out is NULL");
        }
        // SAFETY: non-NULL and writable by the caller's guarantee.
        unsafe { out.write(p.search.dims()) };
        Ok(())
    };
    // SAFETY: forwarded from the caller.
    unsafe { guard(err, err_len, body) }
}

/// Writes the number of steps of the last solve's plan into `out` (0 when the start was a goal);
/// `CURIO_ERR_NO_PLAN` when the last solve found none.
///
/// # Safety
/// As `curio_planner_dims`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn curio_planner_plan_len(
    planner: *const curio_planner,
    out: *mut usize,
    err: *mut c_char,
    err_len: usize,
) -> curio_status {
    let body = || {
        // SAFETY: by the caller's guarantee.
        let p = unsafe { planner_ref(planner) }?;
        let plan = stored_plan(p)?;
        if out.is_null() {
            return fail(curio_status::CURIO_ERR_NULL, "out is NULL");
        }
        // SAFETY: non-NULL and writable by the caller's guarantee.
        unsafe { out.write(plan.actions.len()) };
        Ok(())
    };
    // SAFETY: forwarded from the caller.
    unsafe { guard(err, err_len, body) }
}

fn stored_plan(p: &curio_planner) -> Result<&StoredPlan, Failure> {
    p.plan.as_ref().ok_or_else(|| Failure(curio_status::CURIO_ERR_NO_PLAN, "the last curio_planner_solve found no plan".into()))
}

/// Copies `value` out through the size-query protocol of the plan accessors.
///
/// # Safety
/// `buf` is NULL or points to `cap` writable `T`s; `len_out` is NULL or writable.
unsafe fn copy_out<T: Copy>(value: &[T], buf: *mut T, cap: usize, len_out: *mut usize) -> Result<(), Failure> {
    if !len_out.is_null() {
        // SAFETY: non-NULL and writable by the caller's guarantee.
        unsafe { len_out.write(value.len()) };
    }
    if buf.is_null() {
        return if len_out.is_null() { fail(curio_status::CURIO_ERR_NULL, "both buf and len_out are NULL") } else { Ok(()) };
    }
    if cap < value.len() {
        return fail(curio_status::CURIO_ERR_BUFFER_TOO_SMALL, format!("the buffer holds {cap}, the value is {} long", value.len()));
    }
    // SAFETY: `value.len() <= cap` elements fit the caller's buffer, which cannot overlap the
    // planner's own storage.
    unsafe { std::ptr::copy_nonoverlapping(value.as_ptr(), buf, value.len()) };
    Ok(())
}

/// The step `step` of the plan, checked against its length.
fn step_of<T>(steps: &[T], step: usize) -> Result<&T, Failure> {
    steps.get(step).ok_or_else(|| {
        Failure(curio_status::CURIO_ERR_INVALID_ARGUMENT, format!("step {step} is outside the plan of {} steps", steps.len()))
    })
}

/// Copies the raw action of plan step `step` (`action_dim` floats) into `buf` (`cap` floats).
/// Size queries: `*len_out` (when `len_out` is not NULL) always receives the length; with `buf`
/// NULL nothing else is written; a `cap` below the length is `CURIO_ERR_BUFFER_TOO_SMALL`.
///
/// # Safety
/// `planner` is NULL or a live planner; `buf` is NULL or points to `cap` writable floats;
/// `len_out` is NULL or writable; `err` is NULL or points to `err_len` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn curio_planner_plan_action(
    planner: *const curio_planner,
    step: usize,
    buf: *mut f32,
    cap: usize,
    len_out: *mut usize,
    err: *mut c_char,
    err_len: usize,
) -> curio_status {
    let body = || {
        // SAFETY: by the caller's guarantee.
        let p = unsafe { planner_ref(planner) }?;
        let v = step_of(&stored_plan(p)?.actions, step)?;
        // SAFETY: by the caller's guarantee.
        unsafe { copy_out(v, buf, cap, len_out) }
    };
    // SAFETY: forwarded from the caller.
    unsafe { guard(err, err_len, body) }
}

/// Copies the observation of the state plan step `step` reaches (`obs_dim` floats) into `buf`,
/// with the size queries of `curio_planner_plan_action`.
///
/// # Safety
/// As `curio_planner_plan_action`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn curio_planner_plan_obs(
    planner: *const curio_planner,
    step: usize,
    buf: *mut f32,
    cap: usize,
    len_out: *mut usize,
    err: *mut c_char,
    err_len: usize,
) -> curio_status {
    let body = || {
        // SAFETY: by the caller's guarantee.
        let p = unsafe { planner_ref(planner) }?;
        let v = step_of(&stored_plan(p)?.obs, step)?;
        // SAFETY: by the caller's guarantee.
        unsafe { copy_out(v, buf, cap, len_out) }
    };
    // SAFETY: forwarded from the caller.
    unsafe { guard(err, err_len, body) }
}

/// Copies the state plan step `step` reaches into `buf` (`cap` bytes), with the size queries of
/// `curio_planner_plan_action`: a C world's `state_size` bytes, or a built-in analytic task's
/// encoding. `CURIO_ERR_UNSUPPORTED` for a physical task, whose states are engine internals.
///
/// # Safety
/// As `curio_planner_plan_action`, with `buf` pointing to `cap` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn curio_planner_plan_state(
    planner: *const curio_planner,
    step: usize,
    buf: *mut c_void,
    cap: usize,
    len_out: *mut usize,
    err: *mut c_char,
    err_len: usize,
) -> curio_status {
    let body = || {
        // SAFETY: by the caller's guarantee.
        let p = unsafe { planner_ref(planner) }?;
        let plan = stored_plan(p)?;
        let Some(states) = &plan.states else {
            return fail(curio_status::CURIO_ERR_UNSUPPORTED, "this task's states are engine internals and are not exposed");
        };
        let v = step_of(states, step)?;
        // SAFETY: by the caller's guarantee.
        unsafe { copy_out(v, buf.cast::<u8>(), cap, len_out) }
    };
    // SAFETY: forwarded from the caller.
    unsafe { guard(err, err_len, body) }
}

/// Frees a planner (NULL is allowed and does nothing). A poisoned planner is freed too.
///
/// # Safety
/// `planner` is NULL or a live planner from this library, not used again afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn curio_planner_free(planner: *mut curio_planner) -> curio_status {
    if planner.is_null() {
        return curio_status::CURIO_OK;
    }
    // A panic in a destructor must not unwind into C either.
    let freed = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: a live handle from `Box::into_raw`, given up by the caller.
        drop(unsafe { Box::from_raw(planner) });
    }));
    if freed.is_ok() { curio_status::CURIO_OK } else { curio_status::CURIO_ERR_PANIC }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(buf: &[c_char]) -> String {
        // SAFETY: `write_message` NUL-terminates inside the buffer.
        unsafe { CStr::from_ptr(buf.as_ptr()) }.to_string_lossy().into_owned()
    }

    #[test]
    fn a_panic_becomes_a_status_and_a_message() {
        let mut buf = [1 as c_char; 64];
        // SAFETY: a 64-byte buffer.
        let st = unsafe { guard(buf.as_mut_ptr(), buf.len(), || panic!("boom")) };
        assert_eq!(st, curio_status::CURIO_ERR_PANIC);
        assert_eq!(message(&buf), "internal error (panic): boom");
    }

    #[test]
    fn messages_are_cut_at_a_character_boundary() {
        let mut buf = [1 as c_char; 4];
        // SAFETY: a 4-byte buffer: room for 3 bytes and the NUL.
        unsafe { write_message(buf.as_mut_ptr(), buf.len(), "aé€") };
        assert_eq!(message(&buf), "aé");
        // SAFETY: NULL and zero lengths write nothing.
        unsafe {
            write_message(std::ptr::null_mut(), 10, "x");
            write_message(buf.as_mut_ptr(), 0, "x");
        }
    }
}
