//! The C ABI called as C calls it (raw pointers, `extern "C"` callbacks), from Rust: every misuse
//! is a status with a message, never a crash; a callback's error stops the search; the same seed
//! gives the same plan, whatever the thread count.

use curio_ffi::*;
use std::ffi::{CStr, c_char, c_void};
use std::ptr::{null, null_mut};
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};

/// A 1-D reach world: x moves by 0.3 × clamp(a, -1, 1), inside [-1, 1]; the goal is x > 0.8.
/// What its callbacks return can be rigged, to test the error paths.
#[derive(Default)]
struct Line {
    /// After this many expansions, `expand` returns this error (`fail_code`); negative: never.
    fail_after: AtomicI64,
    fail_code: AtomicI64,
    /// Returned by `observe` when non-zero.
    observe_rc: AtomicI64,
    /// Returned by `is_goal` for goal states when not 0.
    goal_rc: AtomicI64,
    /// Adds `expansions × drift` to each child: an `expand` that is not a pure function.
    drift: AtomicI64,
    expansions: AtomicU64,
}

impl Line {
    fn new() -> Self {
        let l = Self::default();
        l.fail_after.store(-1, Ordering::Relaxed);
        l
    }
}

fn line(user: *mut c_void) -> &'static Line {
    // SAFETY: every world in these tests passes a `Line` that outlives its planner.
    unsafe { &*(user as *const Line) }
}

unsafe extern "C" fn observe(user: *mut c_void, state: *const c_void, obs: *mut f32) -> i32 {
    let rc = line(user).observe_rc.load(Ordering::Relaxed) as i32;
    // SAFETY: the ABI passes a state of 4 bytes (16-byte aligned) and one writable float.
    unsafe { *obs = *(state as *const f32) };
    rc
}

unsafe extern "C" fn expand(user: *mut c_void, state: *const c_void, action: *const f32, _seed: u64, child: *mut c_void) -> i32 {
    let l = line(user);
    let n = l.expansions.fetch_add(1, Ordering::Relaxed) as i64;
    let after = l.fail_after.load(Ordering::Relaxed);
    if after >= 0 && n >= after {
        return l.fail_code.load(Ordering::Relaxed) as i32;
    }
    // SAFETY: one float state, one float action, one writable float child.
    let (x, a) = unsafe { (*(state as *const f32), *action) };
    let nx = x + 0.3 * a.clamp(-1.0, 1.0) + 1e-3 * (n * l.drift.load(Ordering::Relaxed)) as f32;
    if !(-1.0..=1.0).contains(&nx) {
        return CURIO_EXPAND_INFEASIBLE;
    }
    // SAFETY: as above.
    unsafe { *(child as *mut f32) = nx };
    CURIO_EXPAND_CHILD
}

unsafe extern "C" fn is_goal(user: *mut c_void, state: *const c_void) -> i32 {
    // SAFETY: one float state.
    let goal = unsafe { *(state as *const f32) } > 0.8;
    let rc = line(user).goal_rc.load(Ordering::Relaxed) as i32;
    if goal && rc != 0 { rc } else { goal as i32 }
}

fn world(l: &Line, flags: u32) -> curio_world {
    curio_world {
        user: l as *const Line as *mut c_void,
        state_size: 4,
        obs_dim: 1,
        action_dim: 1,
        flags,
        observe: Some(observe),
        expand: Some(expand),
        is_goal: Some(is_goal),
    }
}

fn config(seed: u64) -> curio_config {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: a writable config.
    assert_eq!(unsafe { curio_config_default(c.as_mut_ptr()) }, curio_status::CURIO_OK);
    // SAFETY: just initialised.
    let mut c = unsafe { c.assume_init() };
    c.seed = seed;
    c.batch_size = 32;
    c
}

/// An error buffer and the message in it.
struct ErrBuf([c_char; 512]);

impl ErrBuf {
    fn new() -> Self {
        Self([1; 512])
    }
    fn ptr(&mut self) -> *mut c_char {
        self.0.as_mut_ptr()
    }
    fn msg(&self) -> String {
        // SAFETY: the ABI NUL-terminates what it writes.
        unsafe { CStr::from_ptr(self.0.as_ptr()) }.to_string_lossy().into_owned()
    }
}

/// A planner over `w`, or the status and message of the failure.
fn new_planner(w: &curio_world, c: &curio_config) -> Result<*mut curio_planner, (curio_status, String)> {
    let mut out = std::ptr::dangling_mut::<curio_planner>();
    let mut e = ErrBuf::new();
    let start = 0.0f32;
    // SAFETY: valid pointers throughout.
    let st = unsafe { curio_planner_new_world(w, &start as *const f32 as *const c_void, c, &mut out, e.ptr(), 512) };
    if st == curio_status::CURIO_OK {
        assert_eq!(e.msg(), "", "success leaves an empty message");
        Ok(out)
    } else {
        assert!(out.is_null(), "a failed new leaves *out NULL");
        assert!(!e.msg().is_empty(), "{st:?} without a message");
        Err((st, e.msg()))
    }
}

fn solve(p: *mut curio_planner, samples: u64) -> Result<curio_solve_info, (curio_status, String)> {
    let mut info = std::mem::MaybeUninit::<curio_solve_info>::uninit();
    let mut e = ErrBuf::new();
    // SAFETY: a live planner and valid buffers.
    let st = unsafe { curio_planner_solve(p, samples, 0.0, info.as_mut_ptr(), e.ptr(), 512) };
    // SAFETY: written on success.
    if st == curio_status::CURIO_OK { Ok(unsafe { info.assume_init() }) } else { Err((st, e.msg())) }
}

/// The plan's raw actions and states.
fn plan(p: *mut curio_planner) -> (Vec<f32>, Vec<f32>) {
    let mut e = ErrBuf::new();
    let mut len = 0usize;
    // SAFETY: valid pointers.
    assert_eq!(unsafe { curio_planner_plan_len(p, &mut len, e.ptr(), 512) }, curio_status::CURIO_OK, "{}", e.msg());
    let (mut actions, mut states) = (Vec::new(), Vec::new());
    for i in 0..len {
        let (mut a, mut s, mut n) = (0f32, 0f32, 0usize);
        // SAFETY: one float of room each.
        unsafe {
            assert_eq!(curio_planner_plan_action(p, i, &mut a, 1, &mut n, e.ptr(), 512), curio_status::CURIO_OK);
            assert_eq!(n, 1);
            assert_eq!(curio_planner_plan_state(p, i, &mut s as *mut f32 as *mut c_void, 4, &mut n, e.ptr(), 512), curio_status::CURIO_OK);
            assert_eq!(n, 4);
        }
        actions.push(a);
        states.push(s);
    }
    (actions, states)
}

fn free(p: *mut curio_planner) {
    // SAFETY: a live planner, not used afterwards.
    assert_eq!(unsafe { curio_planner_free(p) }, curio_status::CURIO_OK);
}

#[test]
fn a_c_world_is_solved_and_its_plan_reaches_the_goal() {
    let l = Line::new();
    let p = new_planner(&world(&l, 0), &config(3)).unwrap();
    let info = solve(p, 20_000).unwrap();
    assert_eq!(info.outcome, curio_outcome::CURIO_OUTCOME_SOLVED);
    let (actions, states) = plan(p);
    assert_eq!(actions.len(), info.plan_len);
    assert!(info.plan_len >= 3, "0 → above 0.8 takes at least 3 steps of 0.3");
    // The states are the ones the world's own dynamics give, and the last is a goal.
    let mut x = 0.0f32;
    for (a, s) in actions.iter().zip(&states) {
        x += 0.3 * a.clamp(-1.0, 1.0);
        assert_eq!(x.to_bits(), s.to_bits());
    }
    assert!(x > 0.8);
    let mut dims = curio_dims { obs_dim: 0, action_dim: 0, state_size: 0 };
    // SAFETY: valid pointers.
    assert_eq!(unsafe { curio_planner_dims(p, &mut dims, null_mut(), 0) }, curio_status::CURIO_OK);
    assert_eq!(dims, curio_dims { obs_dim: 1, action_dim: 1, state_size: 4 });
    free(p);
}

#[test]
fn the_same_seed_gives_the_same_plan_and_threads_do_not_change_it() {
    let run = |seed: u64, threads: usize| {
        let l = Line::new();
        let mut c = config(seed);
        c.threads = threads;
        let p = new_planner(&world(&l, CURIO_WORLD_THREAD_SAFE), &c).unwrap();
        let info = solve(p, 20_000).unwrap();
        let plan = plan(p);
        free(p);
        (info.samples, plan.0.iter().map(|a| a.to_bits()).collect::<Vec<_>>())
    };
    let once = run(5, 1);
    assert_eq!(once, run(5, 1), "same seed, same plan");
    assert_eq!(once, run(5, 2), "two expansion threads, same plan");
}

#[test]
fn several_threads_need_a_thread_safe_world() {
    let l = Line::new();
    let mut c = config(1);
    c.threads = 2;
    let (st, msg) = new_planner(&world(&l, 0), &c).unwrap_err();
    assert_eq!(st, curio_status::CURIO_ERR_INVALID_CONFIG);
    assert!(msg.contains("CURIO_WORLD_THREAD_SAFE"), "{msg}");
}

#[test]
fn null_pointers_are_errors() {
    let l = Line::new();
    let (w, c) = (world(&l, 0), config(1));
    let start = 0.0f32;
    let s = &start as *const f32 as *const c_void;
    let mut out = null_mut();
    let mut e = ErrBuf::new();
    // SAFETY: each call passes NULL where the ABI must refuse it, and valid pointers elsewhere.
    unsafe {
        assert_eq!(curio_planner_new_world(null(), s, &c, &mut out, e.ptr(), 512), curio_status::CURIO_ERR_NULL);
        assert!(e.msg().contains("world"), "{}", e.msg());
        assert_eq!(curio_planner_new_world(&w, null(), &c, &mut out, e.ptr(), 512), curio_status::CURIO_ERR_NULL);
        assert_eq!(curio_planner_new_world(&w, s, null(), &mut out, e.ptr(), 512), curio_status::CURIO_ERR_NULL);
        assert_eq!(curio_planner_new_world(&w, s, &c, null_mut(), e.ptr(), 512), curio_status::CURIO_ERR_NULL);
        assert_eq!(curio_planner_new_task(null(), &c, &mut out, e.ptr(), 512), curio_status::CURIO_ERR_NULL);
        assert_eq!(curio_planner_solve(null_mut(), 10, 0.0, null_mut(), e.ptr(), 512), curio_status::CURIO_ERR_NULL);
        assert_eq!(curio_planner_plan_len(null(), null_mut(), e.ptr(), 512), curio_status::CURIO_ERR_NULL);
        assert_eq!(curio_planner_dims(null(), null_mut(), null_mut(), 0), curio_status::CURIO_ERR_NULL);
        assert_eq!(curio_config_default(null_mut()), curio_status::CURIO_ERR_NULL);
        assert_eq!(curio_planner_free(null_mut()), curio_status::CURIO_OK);
    }
    let p = new_planner(&w, &c).unwrap();
    // SAFETY: a live planner; NULL outputs.
    unsafe {
        assert_eq!(curio_planner_dims(p, null_mut(), e.ptr(), 512), curio_status::CURIO_ERR_NULL);
        solve(p, 20_000).unwrap();
        assert_eq!(curio_planner_plan_len(p, null_mut(), e.ptr(), 512), curio_status::CURIO_ERR_NULL);
        assert_eq!(curio_planner_plan_action(p, 0, null_mut(), 0, null_mut(), e.ptr(), 512), curio_status::CURIO_ERR_NULL);
    }
    free(p);
}

#[test]
fn bad_worlds_and_configs_are_refused_with_a_message() {
    let l = Line::new();
    let c = config(1);
    let cases: Vec<(curio_world, curio_config, curio_status, &str)> = vec![
        (curio_world { state_size: 0, ..world(&l, 0) }, c, curio_status::CURIO_ERR_INVALID_ARGUMENT, "positive"),
        (curio_world { obs_dim: 0, ..world(&l, 0) }, c, curio_status::CURIO_ERR_INVALID_ARGUMENT, "positive"),
        (curio_world { expand: None, ..world(&l, 0) }, c, curio_status::CURIO_ERR_INVALID_ARGUMENT, "expand"),
        (curio_world { flags: 0x80, ..world(&l, 0) }, c, curio_status::CURIO_ERR_INVALID_ARGUMENT, "flags"),
        (world(&l, 0), curio_config { curiosity: c"xyz".as_ptr(), ..c }, curio_status::CURIO_ERR_INVALID_CONFIG, "unknown curiosity"),
        (world(&l, 0), curio_config { policy: c"sac".as_ptr(), ..c }, curio_status::CURIO_ERR_INVALID_CONFIG, "unknown policy"),
        (world(&l, 0), curio_config { profile: c"bogus".as_ptr(), ..c }, curio_status::CURIO_ERR_INVALID_CONFIG, "unknown profile"),
        (world(&l, 0), curio_config { profile: c"\xff".as_ptr(), ..c }, curio_status::CURIO_ERR_INVALID_ARGUMENT, "UTF-8"),
    ];
    for (w, c, want, says) in cases {
        let (st, msg) = new_planner(&w, &c).unwrap_err();
        assert_eq!(st, want, "{msg}");
        assert!(msg.contains(says), "{msg:?} should say {says:?}");
    }
    // A zero budget, a NaN time limit.
    let p = new_planner(&world(&l, 0), &c).unwrap();
    assert_eq!(solve(p, 0).unwrap_err().0, curio_status::CURIO_ERR_INVALID_ARGUMENT);
    let mut e = ErrBuf::new();
    // SAFETY: a live planner.
    assert_eq!(unsafe { curio_planner_solve(p, 10, f64::NAN, null_mut(), e.ptr(), 512) }, curio_status::CURIO_ERR_INVALID_ARGUMENT);
    free(p);
}

#[test]
fn callback_errors_stop_the_search_and_poison_the_planner() {
    // expand fails after 50 expansions.
    let l = Line::new();
    l.fail_after.store(50, Ordering::Relaxed);
    l.fail_code.store(-5, Ordering::Relaxed);
    let p = new_planner(&world(&l, 0), &config(2)).unwrap();
    let (st, msg) = solve(p, 100_000).unwrap_err();
    assert_eq!(st, curio_status::CURIO_ERR_CALLBACK);
    assert!(msg.contains("expand callback returned -5"), "{msg}");
    // No callback runs after the failure.
    assert_eq!(l.expansions.load(Ordering::Relaxed), 51);
    let (st, msg) = solve(p, 10).unwrap_err();
    assert_eq!(st, curio_status::CURIO_ERR_POISONED, "{msg}");
    let mut n = 0;
    // SAFETY: a live (poisoned) planner.
    assert_eq!(unsafe { curio_planner_plan_len(p, &mut n, null_mut(), 0) }, curio_status::CURIO_ERR_POISONED);
    free(p);

    // An unlisted expand status is an error too.
    let l = Line::new();
    l.fail_after.store(0, Ordering::Relaxed);
    l.fail_code.store(2, Ordering::Relaxed);
    let p = new_planner(&world(&l, 0), &config(2)).unwrap();
    assert_eq!(solve(p, 1000).unwrap_err().0, curio_status::CURIO_ERR_CALLBACK);
    free(p);

    // observe failing on the start state fails the planner's construction.
    let l = Line::new();
    l.observe_rc.store(-1, Ordering::Relaxed);
    let (st, msg) = new_planner(&world(&l, 0), &config(2)).unwrap_err();
    assert_eq!(st, curio_status::CURIO_ERR_CALLBACK);
    assert!(msg.contains("observe callback returned -1"), "{msg}");

    // is_goal answering neither 0 nor 1.
    let l = Line::new();
    l.goal_rc.store(7, Ordering::Relaxed);
    let p = new_planner(&world(&l, 0), &config(2)).unwrap();
    let (st, msg) = solve(p, 20_000).unwrap_err();
    assert_eq!(st, curio_status::CURIO_ERR_CALLBACK);
    assert!(msg.contains("is_goal callback returned 7"), "{msg}");
    free(p);
}

#[test]
fn an_expand_that_is_not_a_pure_function_is_reported() {
    let l = Line::new();
    l.drift.store(1, Ordering::Relaxed);
    let p = new_planner(&world(&l, 0), &config(4)).unwrap();
    let (st, msg) = solve(p, 20_000).unwrap_err();
    assert_eq!(st, curio_status::CURIO_ERR_NOT_DETERMINISTIC, "{msg}");
    free(p);
}

#[test]
fn plan_accessors_check_steps_and_buffer_sizes() {
    let l = Line::new();
    let p = new_planner(&world(&l, 0), &config(3)).unwrap();
    let mut e = ErrBuf::new();
    let mut n = 0usize;
    // SAFETY: a live planner and valid buffers throughout.
    unsafe {
        assert_eq!(curio_planner_plan_len(p, &mut n, e.ptr(), 512), curio_status::CURIO_ERR_NO_PLAN);
        let info = solve(p, 20_000).unwrap();
        // Size query, then a buffer too small for a 4-byte state.
        assert_eq!(curio_planner_plan_state(p, 0, null_mut(), 0, &mut n, e.ptr(), 512), curio_status::CURIO_OK);
        assert_eq!(n, 4);
        let mut small = [0u8; 3];
        assert_eq!(
            curio_planner_plan_state(p, 0, small.as_mut_ptr().cast(), 3, &mut n, e.ptr(), 512),
            curio_status::CURIO_ERR_BUFFER_TOO_SMALL
        );
        assert_eq!(n, 4, "the needed length is written with the error");
        let mut obs = 0f32;
        assert_eq!(curio_planner_plan_obs(p, 0, &mut obs, 1, null_mut(), e.ptr(), 512), curio_status::CURIO_OK);
        assert_eq!(
            curio_planner_plan_obs(p, info.plan_len, &mut obs, 1, null_mut(), e.ptr(), 512),
            curio_status::CURIO_ERR_INVALID_ARGUMENT
        );
        assert!(e.msg().contains("outside the plan"), "{}", e.msg());
    }
    free(p);
}

#[test]
fn messages_are_cut_to_the_buffer_and_nul_terminated() {
    let l = Line::new();
    let mut buf = [1 as c_char; 6];
    let start = 0.0f32;
    let mut out = null_mut();
    let c = config(1);
    // SAFETY: a 6-byte error buffer.
    let st = unsafe { curio_planner_new_world(null(), &start as *const f32 as *const c_void, &c, &mut out, buf.as_mut_ptr(), buf.len()) };
    assert_eq!(st, curio_status::CURIO_ERR_NULL);
    // SAFETY: NUL-terminated within the buffer.
    assert_eq!(unsafe { CStr::from_ptr(buf.as_ptr()) }.to_bytes(), b"world");
    let _ = l;
}

#[test]
fn built_in_tasks_are_reachable_by_name() {
    let mut c = config(9);
    c.policy = c"random".as_ptr();
    let mut out = null_mut();
    let mut e = ErrBuf::new();
    // SAFETY: valid pointers throughout.
    unsafe {
        assert_eq!(curio_planner_new_task(c"simple-2d".as_ptr(), &c, &mut out, e.ptr(), 512), curio_status::CURIO_OK, "{}", e.msg());
        let info = solve(out, 50_000).unwrap();
        assert_eq!(info.outcome, curio_outcome::CURIO_OUTCOME_SOLVED);
        let mut obs = [0f32; 2];
        let last = info.plan_len - 1;
        assert_eq!(curio_planner_plan_obs(out, last, obs.as_mut_ptr(), 2, null_mut(), e.ptr(), 512), curio_status::CURIO_OK);
        assert!(obs[0] > 0.5 && obs[1] > 0.5, "simple-2d's goal: {obs:?}");
        free(out);

        assert_eq!(curio_planner_new_task(c"no-such-task".as_ptr(), &c, &mut out, e.ptr(), 512), curio_status::CURIO_ERR_UNKNOWN_TASK);
        assert!(e.msg().contains("three-stack"), "the message lists the tasks: {}", e.msg());

        // A physical task on rapier: built, and a short search runs.
        c.batch_size = 8;
        assert_eq!(curio_planner_new_task(c"three-stack".as_ptr(), &c, &mut out, e.ptr(), 512), curio_status::CURIO_OK, "{}", e.msg());
        let mut dims = curio_dims { obs_dim: 0, action_dim: 0, state_size: 1 };
        assert_eq!(curio_planner_dims(out, &mut dims, e.ptr(), 512), curio_status::CURIO_OK);
        assert!(dims.obs_dim > 0 && dims.action_dim > 0 && dims.state_size == 0, "{dims:?}");
        let info = solve(out, 8).unwrap();
        assert_eq!((info.outcome, info.samples), (curio_outcome::CURIO_OUTCOME_EXHAUSTED, 8));
        free(out);
    }
}
