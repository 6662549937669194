//! A simulator written in Python, as the kernel sees it: any object with `obs_dim`,
//! `action_dim`, `observe`, `expand` and `is_goal` (and optionally `predict_mask`) wrapped in a
//! [`Simulator`], its states the Python values `expand` returns.
//!
//! The kernel runs with the GIL released; each callback takes it back for the call. A Python
//! exception cannot travel through [`Simulator`] (its methods return no errors), so the first one
//! is kept in a [`Fault`] shared by the world's clones, which raises a stop flag the planner's
//! termination condition reads; from then on no clone calls Python again, and `Planner.solve`
//! raises that exception.

use curio::{Infeasible, Outcome, SimSpec, Simulator};
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use serde::Serialize;
use std::sync::Arc;

/// A node's state: the Python value `expand` returned (or the start value). Shared, not copied:
/// the kernel clones states freely, and a Python value is cloned by reference without the GIL.
#[derive(Clone)]
pub(crate) struct PyState(pub(crate) Arc<Py<PyAny>>);

/// A raw action, as a Python world's plan step records it (the world decodes actions itself).
#[derive(Debug, Clone, Serialize)]
pub(crate) struct RawAction(Vec<f32>);

/// The first exception a callback raised, for `Planner.solve` to raise again.
pub(crate) type Fault = curio::Fault<PyErr>;

/// The [`Simulator`] over a Python world object.
#[derive(Clone)]
pub(crate) struct PyWorld {
    world: Arc<Py<PyAny>>,
    obs_dim: usize,
    action_dim: usize,
    /// The observation indices curiosity learns to predict (the world's `predict_mask`, or all).
    predict_mask: Vec<usize>,
    /// Shared by every clone: one exception stops them all.
    pub(crate) fault: Arc<Fault>,
}

/// `numpy.asarray`, looked up once.
static ASARRAY: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

/// `value` as a flat float32 NumPy array of exactly `len` numbers, without a copy when it is one
/// already; `what` names the value in the error.
fn f32s<'py>(py: Python<'py>, value: &Bound<'py, PyAny>, len: usize, what: &str) -> PyResult<Bound<'py, PyArray1<f32>>> {
    let asarray = ASARRAY.get_or_try_init(py, || py.import("numpy")?.getattr("asarray").map(Bound::unbind))?.bind(py);
    let array = asarray.call1((value, "float32"))?.call_method1("reshape", (-1,))?;
    let array = array.cast_into::<PyArray1<f32>>().map_err(|e| pyo3::exceptions::PyTypeError::new_err(format!("{what}: {e}")))?;
    if array.len() != len {
        return Err(pyo3::exceptions::PyValueError::new_err(format!("{what} has {} values, expected {len}", array.len())));
    }
    Ok(array)
}

impl PyWorld {
    /// Reads the world's sizes and checks its callbacks.
    pub(crate) fn new(world: &Bound<'_, PyAny>) -> PyResult<Self> {
        let size = |name: &str| -> PyResult<usize> {
            let v = world.getattr(name).map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!(
                    "the world has no `{name}` (the length of its {} vectors)",
                    &name[..name.len() - 4]
                ))
            })?;
            match v.extract::<usize>() {
                Ok(n) if n > 0 => Ok(n),
                _ => Err(pyo3::exceptions::PyValueError::new_err(format!("the world's `{name}` must be a positive integer, got {v}"))),
            }
        };
        let (obs_dim, action_dim) = (size("obs_dim")?, size("action_dim")?);
        let missing: Vec<&str> =
            ["observe", "expand", "is_goal"].into_iter().filter(|m| !world.getattr(*m).is_ok_and(|f| f.is_callable())).collect();
        if !missing.is_empty() {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!("the world has no callable {}", missing.join(", "))));
        }
        let predict_mask = match world.getattr("predict_mask").ok().filter(|m| !m.is_none()) {
            None => (0..obs_dim).collect(),
            Some(m) => {
                let bad = || {
                    pyo3::exceptions::PyValueError::new_err(format!(
                        "the world's `predict_mask` must be distinct observation indices below obs_dim = {obs_dim}, got {m}"
                    ))
                };
                let mut mask: Vec<usize> = m.extract().map_err(|_| bad())?;
                mask.sort_unstable();
                let len = mask.len();
                mask.dedup();
                if mask.is_empty() || mask.len() != len || mask.last().is_some_and(|&i| i >= obs_dim) {
                    return Err(bad());
                }
                mask
            }
        };
        Ok(Self { world: Arc::new(world.clone().unbind()), obs_dim, action_dim, predict_mask, fault: Arc::default() })
    }

    fn try_observe(&self, py: Python<'_>, state: &PyState, obs: &mut [f32]) -> PyResult<()> {
        let value = self.world.bind(py).call_method1("observe", (state.0.bind(py),))?;
        let array = f32s(py, &value, self.obs_dim, "observe(state)")?;
        let view = array.readonly();
        for (o, v) in obs.iter_mut().zip(view.as_array().iter()) {
            *o = *v;
        }
        Ok(())
    }

    fn try_expand(&self, py: Python<'_>, state: &PyState, action: &RawAction, seed: u64) -> PyResult<Option<PyState>> {
        let raw = PyArray1::from_slice(py, &action.0);
        let child = self.world.bind(py).call_method1("expand", (state.0.bind(py), raw, seed))?;
        Ok((!child.is_none()).then(|| PyState(Arc::new(child.unbind()))))
    }
}

impl Simulator for PyWorld {
    type State = PyState;
    type MacroAction = RawAction;

    fn spec(&self) -> SimSpec {
        SimSpec::new(self.obs_dim, self.action_dim).with_predict_mask(self.predict_mask.clone())
    }

    fn observe(&self, state: &PyState, obs: &mut [f32]) {
        // After an exception the search is being stopped; zeros keep what it still reads finite.
        obs.fill(0.0);
        if self.fault.raised() {
            return;
        }
        Python::attach(|py| {
            if let Err(e) = self.try_observe(py, state, obs) {
                obs.fill(0.0);
                self.fault.raise(e);
            }
        });
    }

    fn decode(&self, _state: &PyState, raw: &[f32]) -> Option<RawAction> {
        (raw.len() == self.action_dim && raw.iter().all(|v| v.is_finite())).then(|| RawAction(raw.to_vec()))
    }

    fn expand(&mut self, state: &PyState, action: &RawAction, seed: u64) -> Outcome<PyState> {
        if self.fault.raised() {
            return Outcome::Infeasible(Infeasible::NotApplicable);
        }
        Python::attach(|py| match self.try_expand(py, state, action, seed) {
            Ok(Some(child)) => Outcome::Child(child),
            Ok(None) => Outcome::Infeasible(Infeasible::NotApplicable),
            Err(e) => {
                self.fault.raise(e);
                Outcome::Infeasible(Infeasible::NotApplicable)
            }
        })
    }

    fn is_goal(&self, state: &PyState) -> bool {
        if self.fault.raised() {
            return false;
        }
        Python::attach(|py| match self.world.bind(py).call_method1("is_goal", (state.0.bind(py),)).and_then(|v| v.is_truthy()) {
            Ok(goal) => goal,
            Err(e) => {
                self.fault.raise(e);
                false
            }
        })
    }
}
