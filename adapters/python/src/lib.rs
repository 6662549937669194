//! `import curio`: the planner kernel from Python, so that research code written against
//! pybullet, MuJoCo's bindings or a gymnasium environment can plan with CSP without writing Rust.
//!
//! - [`plan`] runs `curio plan` (the built-in tasks and scene files, every option of the command
//!   as a keyword argument) in this process and returns its run record;
//! - [`replay`] is `curio replay`;
//! - [`PyPlanner`] (`curio.Planner`) plans any Python object that follows the world protocol
//!   (`src/world.rs`), the kernel running with the GIL released and calling back into Python for
//!   each expansion, on the calling thread.
//!
//! Errors: bad input raises `curio.CurioError` (a `ValueError`) with the command's one-line
//! message; a plan that does not re-simulate raises `curio.NotDeterministicError`; an exception
//! raised by a world's callback is raised again by `Planner.solve`.
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs)]

mod world;

use curio::nn::{CuriosityNets, PolicyNets};
use curio::{MaxSamples, MaxWallTime, Profile, Simulator, Status, TerminationExt};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::time::Duration;
use world::{Fault, PyState, PyWorld};

create_exception!(curio, CurioError, PyValueError, "Bad input to curio: the one-line message `curio plan` would print.");
create_exception!(
    curio,
    NotDeterministicError,
    CurioError,
    "Re-simulating the found plan did not reproduce it: the world's `expand` is not a pure function of (state, action, seed)."
);

fn curio_error(e: curio_cli::CliError) -> PyErr {
    let curio_cli::CliError::Input(msg) = e;
    CurioError::new_err(msg.replace('\n', " "))
}

fn kernel_error(e: curio::Error) -> PyErr {
    match e {
        curio::Error::ReplayDiverged { .. } => NotDeterministicError::new_err(e.to_string()),
        other => CurioError::new_err(other.to_string()),
    }
}

/// A JSON-serialisable value as the Python value `json.loads` makes of it.
fn to_python<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| CurioError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// Rows of equal length as a 2-D float32 array (`width` columns when there are no rows).
fn rows<'py>(py: Python<'py>, rows: &[&[f32]], width: usize) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let width = rows.first().map_or(width, |r| r.len());
    let flat: Vec<f32> = rows.iter().flat_map(|r| r.iter().copied()).collect();
    PyArray1::from_vec(py, flat).reshape([rows.len(), width])
}

/// One keyword argument of [`plan`] as command-line words: `max_samples=5000` is
/// `--max-samples 5000`, `no_arm=True` is `--no-arm`, `False` and `None` leave the option out.
fn option_words(name: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    let flag = format!("--{}", name.replace('_', "-"));
    if value.is_none() {
        return Ok(Vec::new());
    }
    if let Ok(b) = value.cast::<pyo3::types::PyBool>() {
        return Ok(if b.is_true() { vec![flag] } else { Vec::new() });
    }
    Ok(vec![flag, value.str()?.to_string()])
}

/// The run record of [`plan`]: `run.json`'s contents, with the plan's arrays as NumPy arrays.
#[pyclass(name = "RunResult", module = "curio", frozen, get_all)]
pub struct RunResult {
    /// Whether a plan was found.
    solved: bool,
    /// `solved`, `budget:samples`, `budget:wall-time`, `aborted`, …
    status: String,
    /// Samples spent (to the goal when solved).
    samples: u64,
    /// Feasible samples.
    feasible: u64,
    /// Nodes in the search tree.
    nodes: usize,
    /// Planning wall time in seconds.
    wall_s: f64,
    /// The run folder written (`out=`), or `None`.
    out: Option<String>,
    /// The plan's steps as `run.json` holds them: each a dict with the decoded `macro_action`,
    /// `raw_action`, expansion `seed`, the observation `state` reached and, with the arm, the
    /// `motion` (joint trajectories).
    plan: Py<PyList>,
    /// The whole run record (`run.json`) as a dict.
    run: Py<PyDict>,
    /// The plan's raw actions, one row per step (float32, steps × action length).
    raw_actions: Py<PyAny>,
    /// The start state's observation and each step's, one row each (float32, (steps + 1) ×
    /// observation length).
    observations: Py<PyAny>,
}

#[pymethods]
impl RunResult {
    fn __repr__(&self, py: Python<'_>) -> String {
        let task = self.run.bind(py).get_item("task").ok().flatten().map_or_else(String::new, |t| t.to_string());
        format!(
            "RunResult(task={task:?}, status={:?}, samples={}, nodes={}, plan={} steps)",
            self.status,
            self.samples,
            self.nodes,
            self.plan.bind(py).len()
        )
    }
}

impl RunResult {
    fn new(py: Python<'_>, run: &curio_cli::embed::RunFile, out: Option<String>) -> PyResult<Self> {
        let record = to_python(py, run)?;
        let plan = record.get_item("plan")?.cast_into::<PyList>()?.unbind();
        let actions: Vec<&[f32]> = run.plan.iter().map(|s| s.raw_action.as_slice()).collect();
        let obs: Vec<&[f32]> = std::iter::once(run.start_state.as_slice()).chain(run.plan.iter().map(|s| s.state.as_slice())).collect();
        Ok(Self {
            solved: run.solved,
            status: run.status.clone(),
            samples: run.samples,
            feasible: run.feasible_samples,
            nodes: run.nodes,
            wall_s: run.wall_s,
            out,
            plan,
            run: record.cast_into::<PyDict>()?.unbind(),
            raw_actions: rows(py, &actions, 0)?.into_any().unbind(),
            observations: rows(py, &obs, run.start_state.len())?.into_any().unbind(),
        })
    }
}

/// Plans a built-in task, as `curio plan TASK` does, in this process.
///
/// `task` is a name from `curio tasks` (or `None` with `scene="FILE.toml"`). Every option of
/// `curio plan` is a keyword argument, spelled with underscores: `seed=3`, `max_samples=20000`,
/// `no_arm=True`, `curiosity="fd"`, `algo="rrt"`, `out="runs/mine"` (the run folder is written
/// only when `out` is given). The defaults are the command's. Ctrl-C stops the run at its next
/// sample boundary (the folder, when written, records status `aborted`) and raises
/// `KeyboardInterrupt`. Bad input raises `CurioError` with the command's one-line message.
#[pyfunction]
#[pyo3(signature = (task=None, **options))]
fn plan(py: Python<'_>, task: Option<String>, options: Option<&Bound<'_, PyDict>>) -> PyResult<RunResult> {
    let mut argv: Vec<String> = task.into_iter().collect();
    let mut out = None;
    if let Some(options) = options {
        for (k, v) in options.iter() {
            let name: String = k.extract()?;
            if name == "out" && !v.is_none() {
                out = Some(v.str()?.to_string());
            }
            argv.extend(option_words(&name, &v)?);
        }
    }
    let stop = curio_cli::embed::stop_flag();
    stop.0.store(false, Ordering::Relaxed);
    let (tx, rx) = mpsc::channel();
    // The run goes on a thread of its own so that this one can take Ctrl-C: Python delivers
    // signals to the main thread between bytecodes, which a thread inside Rust never reaches.
    std::thread::spawn(move || {
        let _ = tx.send(curio_cli::embed::plan(argv));
    });
    let mut rx = rx;
    let run = loop {
        // The receiver moves into the detached closure and back: it is Send, not Sync.
        let (got, back) = py.detach(move || (rx.recv_timeout(Duration::from_millis(50)), rx));
        rx = back;
        match got {
            Ok(run) => break run,
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if let Err(interrupt) = py.check_signals() {
                    stop.raise();
                    // The run stops at its next sample boundary and writes its folder.
                    let _ = py.detach(move || rx.recv());
                    return Err(interrupt);
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => return Err(CurioError::new_err("the planning thread ended without a result")),
        }
    };
    RunResult::new(py, &run.map_err(curio_error)?, out)
}

/// Re-simulates the plan saved in the run folder `dir` from its start state, as `curio replay`
/// does. Returns a dict: `task`, `steps` (macro-actions replayed) and `goal_reached`. A plan that
/// does not replay as recorded raises `CurioError`.
#[pyfunction]
fn replay(py: Python<'_>, dir: std::path::PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let (run, done) = py.detach(|| curio_cli::embed::replay(&dir)).map_err(curio_error)?;
    let d = PyDict::new(py);
    d.set_item("task", run.task)?;
    d.set_item("steps", done.steps)?;
    d.set_item("goal_reached", done.goal_reached)?;
    Ok(d)
}

/// One step of a plan over a Python world.
#[pyclass(name = "Step", module = "curio", frozen, get_all)]
pub struct Step {
    /// The raw action `expand` was given (float32).
    raw_action: Py<PyAny>,
    /// The expansion seed `expand` was given.
    seed: u64,
    /// The state `expand` returned.
    state: Py<PyAny>,
    /// Its observation (float32).
    obs: Py<PyAny>,
}

#[pymethods]
impl Step {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!("Step(raw_action={}, seed={}, state={})", self.raw_action.bind(py), self.seed, self.state.bind(py))
    }
}

/// What `Planner.solve` found.
#[pyclass(name = "SolveResult", module = "curio", frozen, get_all)]
pub struct SolveResult {
    /// Whether a plan was found.
    solved: bool,
    /// `solved`, `budget:samples`, `budget:wall-time`, …, as `curio plan`'s run.json says it.
    status: String,
    /// Samples spent so far over every `solve` (to the goal when solved).
    samples: u64,
    /// Feasible samples so far.
    feasible: u64,
    /// Nodes in the search tree.
    nodes: usize,
    /// The start state's observation (float32).
    start_obs: Py<PyAny>,
    /// The plan's steps, start to goal (empty when not solved).
    plan: Vec<Py<Step>>,
}

#[pymethods]
impl SolveResult {
    fn __repr__(&self) -> String {
        format!("SolveResult(status={:?}, samples={}, nodes={}, plan={} steps)", self.status, self.samples, self.nodes, self.plan.len())
    }
}

type Kernel = curio::Planner<PyWorld, Box<dyn CuriosityNets>, Box<dyn PolicyNets>>;

/// CSP over a world written in Python.
///
/// `world` is any object with `obs_dim` and `action_dim` (positive ints) and three methods:
/// `observe(state)` returns the state's observation (`obs_dim` numbers, any array-like; a float32
/// NumPy array is read without a copy); `expand(state, raw_action, seed)` applies the raw action
/// (a float32 array of `action_dim` finite values) to the state and returns the new state, or
/// `None` when the action is infeasible there; `is_goal(state)` says whether a state is a goal.
/// An optional `predict_mask` (observation indices) names what curiosity learns to predict, as
/// the released code predicts object positions only; without it, the whole observation.
/// States are plain Python values the planner keeps in its tree and hands back: `expand` must not
/// change the state it is given, and must be a pure function of (state, raw_action, seed), because
/// the found plan is re-simulated before it is returned (else `NotDeterministicError`).
///
/// `start` is the start state. `seed` seeds every random choice (same seed, same plan);
/// `profile` is `"paper"` or `"reference"`, `curiosity` `"rnd"`, `"rnd-mlp"`, `"fd"` or `"none"`,
/// `policy` `"ppo"`, `"a2c"` or `"random"`; `batch_size` and `node_capacity` default to the
/// profile's. The kernel trains and scores with the GIL released; the callbacks run on the thread
/// that called `solve`, one at a time.
#[pyclass(name = "Planner", module = "curio", unsendable)]
pub struct PyPlanner {
    kernel: Kernel,
    fault: Arc<Fault>,
    /// Why the planner refuses further use, once it does.
    poisoned: Option<String>,
}

#[pymethods]
impl PyPlanner {
    #[new]
    #[pyo3(signature = (world, start, *, seed=0, profile="paper", curiosity="rnd", policy="ppo", batch_size=None, node_capacity=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        world: &Bound<'_, PyAny>,
        start: &Bound<'_, PyAny>,
        seed: u64,
        profile: &str,
        curiosity: &str,
        policy: &str,
        batch_size: Option<usize>,
        node_capacity: Option<usize>,
    ) -> PyResult<Self> {
        let sim = PyWorld::new(world)?;
        let Some(profile) = Profile::by_name(profile) else {
            return Err(CurioError::new_err(format!("unknown profile {profile:?} (paper or reference)")));
        };
        let mut config = curio::PlannerConfig::for_profile(profile);
        if let Some(b) = batch_size {
            config = config.with_batch_size(b);
        }
        if let Some(n) = node_capacity {
            config = config.with_node_capacity(n);
        }
        let (curiosity, policy) = curio_rapier::run::nets_by_name(curiosity, policy, &sim.spec(), profile, seed).map_err(kernel_error)?;
        let fault = Arc::clone(&sim.fault);
        let kernel = curio::Planner::new(sim, curiosity, policy, PyState(Arc::new(start.clone().unbind())), config, seed);
        // The start state's observe may have raised: that, not its symptom, is the error.
        if let Some(e) = fault.take() {
            return Err(e);
        }
        Ok(Self { kernel: kernel.map_err(kernel_error)?, fault, poisoned: None })
    }

    /// Continues the search until a goal is reached or the budget is spent: `max_samples` more
    /// samples and/or `max_seconds` more seconds (both `None`: until solved). Returns a
    /// `SolveResult`; a callback's exception is raised here, after which the planner is unusable.
    #[pyo3(signature = (*, max_samples=None, max_seconds=None))]
    fn solve(&mut self, py: Python<'_>, max_samples: Option<u64>, max_seconds: Option<f64>) -> PyResult<SolveResult> {
        if let Some(why) = &self.poisoned {
            return Err(CurioError::new_err(format!("the planner is unusable after an earlier failure: {why}")));
        }
        let wall = match max_seconds {
            None => Duration::MAX,
            Some(s) if s == f64::INFINITY => Duration::MAX,
            Some(s) => Duration::try_from_secs_f64(s)
                .map_err(|_| CurioError::new_err(format!("max_seconds must be a non-negative number, got {s}")))?,
        };
        let kernel = &mut self.kernel;
        let done = kernel.progress().samples;
        let budget = MaxSamples(max_samples.map_or(u64::MAX, |n| done.saturating_add(n)))
            .or(MaxWallTime(kernel.progress().elapsed.saturating_add(wall)))
            .or(self.fault.stop.clone());
        let status = py.detach(|| kernel.solve(&budget, &mut ()));
        if let Some(e) = self.fault.take() {
            self.poisoned = Some(format!("a world callback raised {e}"));
            return Err(e);
        }
        let status = match status {
            Ok(s) => s,
            Err(e) => {
                self.poisoned = Some(e.to_string());
                return Err(kernel_error(e));
            }
        };
        let p = kernel.progress();
        let mut result = SolveResult {
            solved: status.is_solved(),
            status: status.label(),
            samples: p.samples,
            feasible: p.feasible,
            nodes: kernel.tree().len(),
            start_obs: PyArray1::from_slice(py, kernel.tree().root_obs()).into_any().unbind(),
            plan: Vec::new(),
        };
        if let Status::Solved(plan) = status {
            result.samples = plan.samples;
            for s in plan.steps {
                let step = Step {
                    raw_action: PyArray1::from_vec(py, s.raw_action).into_any().unbind(),
                    seed: s.seed,
                    state: s.state.0.clone_ref(py),
                    obs: PyArray1::from_vec(py, s.obs).into_any().unbind(),
                };
                result.plan.push(Py::new(py, step)?);
            }
        }
        Ok(result)
    }

    /// Samples spent so far.
    #[getter]
    fn samples(&self) -> u64 {
        self.kernel.progress().samples
    }

    /// Nodes in the search tree.
    #[getter]
    fn nodes(&self) -> usize {
        self.kernel.tree().len()
    }

    /// The search tree as data (`curio plan`'s tree.json): each node's parent, depth, observation,
    /// novelty and how many times it was chosen for expansion.
    fn tree<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.kernel.export())
    }
}

/// The `curio` module.
#[pymodule(name = "curio")]
fn curio_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(replay, m)?)?;
    m.add_class::<PyPlanner>()?;
    m.add_class::<SolveResult>()?;
    m.add_class::<Step>()?;
    m.add_class::<RunResult>()?;
    m.add("CurioError", m.py().get_type::<CurioError>())?;
    m.add("NotDeterministicError", m.py().get_type::<NotDeterministicError>())?;
    Ok(())
}
