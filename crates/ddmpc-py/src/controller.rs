//! The real-time controller for users' own loops.

use numpy::{
    BorrowError, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn,
    PyReadwriteArrayDyn, PyUntypedArray, PyUntypedArrayMethods,
};
use std::sync::{Mutex, MutexGuard, TryLockError};

use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};

use crate::config::{PyMpcConfig, PyRobotParams};
use crate::convert::{self, fixed_vector, rows};
use crate::errors::{detach_interruptible, invalid, CoreError};
use crate::trajectory::PyTrajectory;

/// What one control step reports.
#[pyclass(module = "ddmpc_rs._core", frozen, name = "StepOutput")]
#[derive(Debug, Clone)]
pub struct PyStepOutput {
    inner: ddmpc::StepOutput,
}

#[pymethods]
impl PyStepOutput {
    /// Applied `[u_L, u_R]` (fractions of `U0`).
    #[getter]
    fn u<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.u)
    }
    #[getter]
    fn status(&self) -> &'static str {
        self.inner.status.as_str()
    }
    /// True when the QP solution was applied, false when the fallback was.
    #[getter]
    fn solved(&self) -> bool {
        self.inner.status.is_solved()
    }
    /// Which solver produced the input: `"unconstrained"` (Riccati, no QP solve),
    /// `"active_set"`, or `"condensed"` or `"sparse"` (Clarabel).
    #[getter]
    fn path(&self) -> &'static str {
        self.inner.path.as_str()
    }
    /// The solver's error behind a `fallback:solver_error`, else None.
    #[getter]
    fn error(&self) -> Option<String> {
        self.inner.error.as_ref().map(|e| e.to_string())
    }
    #[getter]
    fn iterations(&self) -> u32 {
        self.inner.iterations
    }
    #[getter]
    fn solve_time_us(&self) -> f64 {
        self.inner.solve_time_us
    }
    #[getter]
    fn step_time_us(&self) -> f64 {
        self.inner.step_time_us
    }
    /// Estimated `[iL, iR, wL, wR, x, y, alpha]` after the step, None without an estimator.
    #[getter]
    fn estimated_state<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner
            .estimate
            .map(|e| PyArray1::from_slice(py, &e.state))
    }
    /// Estimated disturbances in the order of `DISTURBANCE_NAMES`, None without an estimator.
    #[getter]
    fn disturbance<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner
            .estimate
            .map(|e| PyArray1::from_slice(py, &e.disturbance))
    }
    /// Which measured values of `[iL, iR, wL, wR, x, y, alpha]` the innovation gate rejected,
    /// None without an estimator.
    #[getter]
    fn rejected<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<bool>>> {
        self.inner
            .estimate
            .map(|e| PyArray1::from_slice(py, &e.rejected))
    }
    fn __repr__(&self) -> String {
        format!(
            "StepOutput(u={:?}, status={:?}, path={:?}, iterations={}, solve_time_us={:.1})",
            self.inner.u,
            self.inner.status.as_str(),
            self.inner.path.as_str(),
            self.inner.iterations,
            self.inner.solve_time_us
        )
    }
}

/// The Python class `step_output` fills: `object.__new__(cls)` with the fields written to
/// its `__dict__` (a frozen dataclass's `__init__` costs more than a short step), and the
/// status objects, one per `STEP_STATUSES` entry in that order.
#[derive(Debug)]
struct OutputType {
    cls: Py<PyType>,
    new: Py<PyAny>,
    statuses: Vec<Py<PyAny>>,
}

/// What a [`PyController`] guards.
#[derive(Debug)]
struct Native {
    inner: ddmpc::Controller,
    output: Option<OutputType>,
}

/// Constrained LTV-MPC for one robot, configuration and trajectory. Calls from several
/// threads take turns: the GIL is released while a step runs, so the controller has a lock of
/// its own.
#[pyclass(module = "ddmpc_rs._core", name = "Controller", frozen)]
#[derive(Debug)]
pub struct PyController {
    state: Mutex<Native>,
}

impl PyController {
    /// The controller, for this call alone. A thread that finds it taken waits with the GIL
    /// released (the holder may need the GIL to finish), then tries again. Not reentrant: a
    /// method holding it must not call another that takes it.
    fn native(&self, py: Python<'_>) -> MutexGuard<'_, Native> {
        loop {
            match self.state.try_lock() {
                Ok(g) => return g,
                // a panic inside a step left it: the controller's data are still whole
                Err(TryLockError::Poisoned(p)) => return p.into_inner(),
                Err(TryLockError::WouldBlock) => py.detach(|| drop(self.state.lock())),
            }
        }
    }
}

/// The measurement from a 1-D float64 array without numpy's borrow bookkeeping (the entries
/// are copied at once, under the GIL); a strided array goes the checked way, and anything
/// else array-like through `numpy.asarray` first.
fn measurement(field: &str, y: &Bound<'_, PyAny>, len: usize) -> PyResult<Vec<f64>> {
    let Ok(a) = y.cast::<PyArrayDyn<f64>>() else {
        let a = as_float_array(field, y)?;
        return measurement(field, &a, len);
    };
    if a.ndim() != 1 || a.len() != len {
        return Err(crate::errors::shape(field, &format!("({len},)"), a.shape()));
    }
    let v = match a.to_vec() {
        Ok(v) => v,
        Err(_) => return fixed_vector(field, &a.readonly(), len),
    };
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(invalid(&format!("{field}[{i}]"), x, "must be finite"));
    }
    Ok(v)
}

/// `numpy.asarray(v, dtype=float64)`, refused by name (not numpy's own `TypeError` or
/// `ValueError` about a string or a ragged list).
fn as_float_array<'py>(field: &str, v: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let py = v.py();
    let np = py.import(intern!(py, "numpy"))?;
    let kwargs = pyo3::types::PyDict::new(py);
    kwargs.set_item(intern!(py, "dtype"), np.getattr(intern!(py, "float64"))?)?;
    match np
        .getattr(intern!(py, "asarray"))?
        .call((v,), Some(&kwargs))
    {
        Ok(a) if a.cast::<PyArrayDyn<f64>>().is_ok() => Ok(a),
        Ok(_) => Err(invalid(
            field,
            v.repr().map_or_else(|_| "?".into(), |r| r.to_string()),
            "expected an array of numbers",
        )),
        Err(e)
            if e.is_instance_of::<pyo3::exceptions::PyTypeError>(py)
                || e.is_instance_of::<pyo3::exceptions::PyValueError>(py) =>
        {
            let mut shown = v.repr().map_or_else(|_| "?".into(), |r| r.to_string());
            if shown.chars().count() > 60 {
                shown = shown.chars().take(57).collect::<String>() + "...";
            }
            Err(invalid(
                field,
                shown,
                &format!("expected an array of numbers ({})", e.value(py)),
            ))
        }
        Err(e) => Err(e),
    }
}

/// The caller's output array `name` for writing: a 1-D float64 array of `len` entries,
/// C-contiguous and writeable, refused by name otherwise.
fn output_array<'py>(
    name: &str,
    a: &Bound<'py, PyAny>,
    len: usize,
) -> PyResult<PyReadwriteArrayDyn<'py, f64>> {
    let want =
        || format!("expected a writeable C-contiguous float64 numpy array of shape ({len},)");
    let Ok(arr) = a.cast::<PyArrayDyn<f64>>() else {
        let got = match a.cast::<PyUntypedArray>() {
            Ok(u) => format!("an array of dtype {}", u.dtype()),
            Err(_) => format!("a {}", a.get_type().name()?),
        };
        return Err(invalid(name, got, &want()));
    };
    if arr.ndim() != 1 || arr.len() != len {
        return Err(crate::errors::shape(
            name,
            &format!("({len},)"),
            arr.shape(),
        ));
    }
    if !arr.is_c_contiguous() {
        return Err(invalid(name, "a strided array", &want()));
    }
    arr.try_readwrite().map_err(|e| match e {
        BorrowError::NotWriteable => invalid(name, "a read-only array", &want()),
        _ => invalid(
            name,
            "an array in use",
            "shares memory with another array of this call",
        ),
    })
}

/// Copies `v` into the checked output array (its length was checked with the borrow).
fn write_all(name: &str, out: &mut PyReadwriteArrayDyn<'_, f64>, v: &[f64]) -> PyResult<()> {
    let dst = out
        .as_slice_mut()
        .map_err(|_| invalid(name, "a strided array", "expected a C-contiguous array"))?;
    dst.copy_from_slice(v);
    Ok(())
}

/// The status's string, interned: one object per status, not one per step.
fn status_str(py: Python<'_>, s: ddmpc::StepStatus) -> &Bound<'_, pyo3::types::PyString> {
    use ddmpc::StepStatus as S;
    let out = match s {
        S::Solved => intern!(py, "solved"),
        S::AlmostSolved => intern!(py, "almost_solved"),
        S::MaxIterations => intern!(py, "fallback:max_iterations"),
        S::MaxTime => intern!(py, "fallback:max_time"),
        S::NumericalError => intern!(py, "fallback:numerical_error"),
        S::Infeasible => intern!(py, "fallback:infeasible"),
        S::InsufficientProgress => intern!(py, "fallback:insufficient_progress"),
        S::NonFiniteSolution => intern!(py, "fallback:non_finite_solution"),
        S::SolverError => intern!(py, "fallback:solver_error"),
        S::SolverUnavailable => intern!(py, "fallback:solver_unavailable"),
        S::Unsolved => intern!(py, "fallback:unsolved"),
    };
    debug_assert_eq!(out.to_str().ok(), Some(s.as_str()));
    out
}

fn step_index(k: &Bound<'_, PyAny>, n_steps: usize) -> PyResult<usize> {
    let range = || {
        if n_steps == usize::MAX {
            format!("must be in 0..{n_steps} (the path has no end; usize::MAX marks that)")
        } else {
            format!("must be a step in 0..{n_steps}")
        }
    };
    if let Ok(i) = k.extract::<i64>() {
        if !k.is_instance_of::<pyo3::types::PyBool>() {
            return usize::try_from(i)
                .ok()
                .filter(|&i| i < n_steps)
                .ok_or_else(|| invalid("k", i, &range()));
        }
    }
    let i = convert::index("k", k)?;
    if i < n_steps {
        Ok(i)
    } else {
        Err(invalid("k", i, &range()))
    }
}

#[pymethods]
impl PyController {
    #[new]
    fn new(
        py: Python<'_>,
        params: &PyRobotParams,
        config: &PyMpcConfig,
        trajectory: &PyTrajectory,
    ) -> PyResult<Self> {
        let p = params.inner;
        let c = config.inner.clone();
        let traj = trajectory.inner.clone();
        let inner = py
            .detach(|| ddmpc::Controller::new(p, c, traj.as_ref()))
            .map_err(CoreError)?;
        Ok(Self {
            state: Mutex::new(Native {
                inner,
                output: None,
            }),
        })
    }

    /// Makes [`Self::step_output`] return instances of `cls`, whose fields it writes to the
    /// instance's `__dict__`, with `status` one of `statuses` (one per `STEP_STATUSES` entry,
    /// in that order).
    fn set_output_type(
        &self,
        py: Python<'_>,
        cls: Bound<'_, PyType>,
        statuses: Vec<Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let mut guard = self.native(py);
        let native = &mut *guard;
        let want = ddmpc::StepStatus::ALL.len();
        if statuses.len() != want {
            return Err(invalid(
                "statuses",
                statuses.len(),
                &format!("must hold one object per STEP_STATUSES entry ({want})"),
            ));
        }
        let new = py.get_type::<PyAny>().getattr(intern!(py, "__new__"))?;
        native.output = Some(OutputType {
            cls: cls.unbind(),
            new: new.unbind(),
            statuses: statuses.into_iter().map(Bound::unbind).collect(),
        });
        Ok(())
    }

    /// One control step at `t = k·T` from the measured `state` (`[iL, iR, wL, wR, x, y,
    /// alpha]`, or `[wL, wR, x, y, alpha]` with `measured="no_currents"`): the input to hold
    /// over the next sample, as an instance of the class given to `set_output_type`
    /// (`ddmpc_rs.StepOutput`). Refuses a bad `k` or `state` by name, leaving the controller
    /// as it was.
    fn step_output<'py>(
        &self,
        py: Python<'py>,
        k: &Bound<'py, PyAny>,
        state: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut guard = self.native(py);
        let native = &mut *guard;
        let Some(t) = &native.output else {
            return Err(pyo3::exceptions::PyRuntimeError::new_err(
                "step_output needs set_output_type first",
            ));
        };
        let k = step_index(k, native.inner.n_steps())?;
        let state = measurement("state", state, native.inner.measurement_len())?;
        let inner = &mut native.inner;
        let out = py.detach(|| inner.step(k, &state)).map_err(CoreError)?;
        let obj = t.new.bind(py).call1((t.cls.bind(py),))?;
        let d = obj
            .getattr(intern!(py, "__dict__"))?
            .cast_into::<PyDict>()?;
        let status = ddmpc::StepStatus::ALL
            .iter()
            .position(|&s| s == out.status)
            .map_or_else(|| py.None(), |i| t.statuses[i].clone_ref(py));
        d.set_item(intern!(py, "u"), PyArray1::from_slice(py, &out.u))?;
        d.set_item(intern!(py, "status"), status)?;
        // interned: one string object per path, not one per step
        let path = match out.path {
            ddmpc::SolvePath::Unconstrained => intern!(py, "unconstrained"),
            ddmpc::SolvePath::ActiveSet => intern!(py, "active_set"),
            ddmpc::SolvePath::Condensed => intern!(py, "condensed"),
            ddmpc::SolvePath::Sparse => intern!(py, "sparse"),
        };
        debug_assert_eq!(path.to_str().ok(), Some(out.path.as_str()));
        d.set_item(intern!(py, "path"), path)?;
        d.set_item(intern!(py, "iterations"), out.iterations)?;
        d.set_item(intern!(py, "solve_time_us"), out.solve_time_us)?;
        d.set_item(intern!(py, "step_time_us"), out.step_time_us)?;
        d.set_item(
            intern!(py, "error"),
            out.error.as_ref().map(ToString::to_string),
        )?;
        let (est, dist, rejected) = match out.estimate {
            Some(e) => (
                Some(PyArray1::from_slice(py, &e.state)),
                Some(PyArray1::from_slice(py, &e.disturbance)),
                Some(PyArray1::from_slice(py, &e.rejected)),
            ),
            None => (None, None, None),
        };
        d.set_item(intern!(py, "estimated_state"), est)?;
        d.set_item(intern!(py, "disturbance"), dist)?;
        d.set_item(intern!(py, "rejected"), rejected)?;
        Ok(obj)
    }

    /// One step at sample `k` from the measurement `y`: `[iL, iR, wL, wR, x, y, alpha]`, or
    /// `[wL, wR, x, y, alpha]` with `measured="no_currents"`.
    fn step(
        &self,
        py: Python<'_>,
        k: &Bound<'_, PyAny>,
        y: PyReadonlyArrayDyn<'_, f64>,
    ) -> PyResult<PyStepOutput> {
        let mut guard = self.native(py);
        let native = &mut *guard;
        let k = step_index(k, native.inner.n_steps())?;
        let state = fixed_vector("state", &y, native.inner.measurement_len())?;
        let inner = &mut native.inner;
        let out = py.detach(|| inner.step(k, &state)).map_err(CoreError)?;
        Ok(PyStepOutput { inner: out })
    }

    /// One step at sample `k` from the measured `state`, as [`Self::step_output`], that writes the
    /// input into the caller's `u_out` (float64, shape (2,), C-contiguous, writeable) and, with
    /// `stats_out` (float64, shape (3,)), `[solve_time_us, step_time_us, iterations]` there;
    /// no `StepOutput` is made. Returns the status: the `STEP_STATUSES` object given to
    /// `set_output_type`, else the status string. Refuses a bad `k`, `state`, `u_out` or
    /// `stats_out` by name before the step, leaving the controller and the arrays as they were.
    #[pyo3(signature = (k, state, u_out, stats_out=None))]
    fn step_into<'py>(
        &self,
        py: Python<'py>,
        k: &Bound<'py, PyAny>,
        state: &Bound<'py, PyAny>,
        u_out: &Bound<'py, PyAny>,
        stats_out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut guard = self.native(py);
        let native = &mut *guard;
        let k = step_index(k, native.inner.n_steps())?;
        let state = measurement("state", state, native.inner.measurement_len())?;
        let mut u_view = output_array("u_out", u_out, 2)?;
        let mut stats_view = stats_out
            .map(|s| output_array("stats_out", s, 3))
            .transpose()?;
        let inner = &mut native.inner;
        let out = py.detach(|| inner.step(k, &state)).map_err(CoreError)?;
        write_all("u_out", &mut u_view, &out.u)?;
        if let Some(v) = stats_view.as_mut() {
            let stats = [
                out.solve_time_us,
                out.step_time_us,
                f64::from(out.iterations),
            ];
            write_all("stats_out", v, &stats)?;
        }
        if let Some(t) = &native.output {
            if let Some(i) = ddmpc::StepStatus::ALL.iter().position(|&s| s == out.status) {
                return Ok(t.statuses[i].bind(py).clone());
            }
        }
        Ok(status_str(py, out.status).clone().into_any())
    }

    /// Length of the measurement `step` takes.
    #[getter]
    fn measurement_len(&self, py: Python<'_>) -> usize {
        let mut guard = self.native(py);
        let native = &mut *guard;
        native.inner.measurement_len()
    }

    /// The estimator's matrices at stage `k` under the input deviation `du`:
    /// `(F, w, Q, H, R, P0)` of `[x̄; d](k+1) = F [x̄; d](k) + w`, `y = H [x̄; d]`; None without
    /// an estimator. For checks against other implementations.
    #[allow(clippy::type_complexity)]
    fn estimator_matrices<'py>(
        &self,
        py: Python<'py>,
        k: &Bound<'py, PyAny>,
        du: (f64, f64),
    ) -> PyResult<Option<Vec<Bound<'py, PyArray2<f64>>>>> {
        let mut guard = self.native(py);
        let native = &mut *guard;
        let k = step_index(k, native.inner.n_steps())?;
        let Some((f, w, q, h, r, p0)) =
            ddmpc::internals::estimator_matrices(&mut native.inner, k, [du.0, du.1])
        else {
            return Ok(None);
        };
        let w = nalgebra::DMatrix::from_column_slice(w.len(), 1, w.as_slice());
        Ok(Some(
            [f, w, q, h, r, p0]
                .iter()
                .map(|m| convert::to_numpy(py, m))
                .collect(),
        ))
    }

    /// The estimator's covariance after the last step, None without an estimator.
    fn estimator_covariance<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        let mut guard = self.native(py);
        let native = &mut *guard;
        ddmpc::internals::estimator(&native.inner).map(|e| convert::to_numpy(py, e.covariance()))
    }

    /// Number of control steps `k = 0..n_steps`; None for a trajectory without end.
    #[getter]
    fn n_steps(&self, py: Python<'_>) -> Option<usize> {
        let mut guard = self.native(py);
        let native = &mut *guard;
        let n = native.inner.n_steps();
        (n != usize::MAX).then_some(n)
    }

    #[getter]
    fn sample_time(&self, py: Python<'_>) -> f64 {
        let mut guard = self.native(py);
        let native = &mut *guard;
        native.inner.config().T
    }

    /// Feed-forward `u_D,r(k)`.
    fn feedforward<'py>(
        &self,
        py: Python<'py>,
        k: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut guard = self.native(py);
        let native = &mut *guard;
        let k = step_index(k, native.inner.n_steps())?;
        let u = native.inner.feedforward(k).map_err(CoreError)?;
        Ok(PyArray1::from_slice(py, &u))
    }

    /// Forgets the previous step and prepares the first one.
    fn reset(&self, py: Python<'_>) {
        let mut guard = self.native(py);
        let inner = &mut guard.inner;
        py.detach(|| inner.reset());
    }

    /// Builds ahead what step `k` computes without its measurement.
    fn prepare(&self, py: Python<'_>, k: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut guard = self.native(py);
        let native = &mut *guard;
        let k = step_index(k, native.inner.n_steps())?;
        let inner = &mut native.inner;
        py.detach(|| inner.prepare(k)).map_err(CoreError)?;
        Ok(())
    }

    /// Follows `trajectory` from step `k_start` on, keeping the solver and the last input.
    fn set_trajectory(
        &self,
        py: Python<'_>,
        trajectory: &PyTrajectory,
        k_start: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let mut guard = self.native(py);
        let native = &mut *guard;
        let k_start = convert::index("k_start", k_start)?;
        let traj = trajectory.inner.clone();
        let inner = &mut native.inner;
        py.detach(|| inner.set_trajectory(traj.as_ref(), k_start))
            .map_err(CoreError)?;
        Ok(())
    }

    /// The reference at samples `start..stop` (default: every step plus one horizon of a
    /// finite trajectory): `pose (n, 3)`, `velocity (n, 2)` = `[v_r, ω_r]`, `x_d (n, 4)`
    /// dynamic states, `u_d (n-1, 2)` feed-forward inputs.
    #[pyo3(signature = (start=None, stop=None))]
    fn reference<'py>(
        &self,
        py: Python<'py>,
        start: Option<&Bound<'py, PyAny>>,
        stop: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut guard = self.native(py);
        let native = &mut *guard;
        let first = start
            .map(|s| convert::index("start", s))
            .transpose()?
            .unwrap_or(0);
        let end = match stop {
            Some(s) => convert::index("stop", s)?,
            None if native.inner.n_steps() == usize::MAX => {
                return Err(invalid(
                    "stop",
                    "None",
                    "is needed for a trajectory without end",
                ))
            }
            None => native.inner.n_steps() + native.inner.config().N + 1,
        };
        let inner = &native.inner;
        let r = detach_interruptible(py, None, |hook| {
            inner.sample_reference_with(first, end, hook)
        })?;
        let d = PyDict::new(py);
        let ks = first..end;
        let pose: Vec<[f64; 3]> = ks.clone().map(|k| r.pose(k)).collect();
        d.set_item("pose", rows(py, &pose))?;
        let vel: Vec<[f64; 2]> = ks.clone().map(|k| [r.v(k), r.omega(k)]).collect();
        d.set_item("velocity", rows(py, &vel))?;
        let x_d: Vec<[f64; 4]> = ks
            .clone()
            .map(|k| {
                let x = r.x_d(k);
                [x[0], x[1], x[2], x[3]]
            })
            .collect();
        d.set_item("x_d", rows(py, &x_d))?;
        let u_d: Vec<[f64; 2]> = (first..end - 1)
            .map(|k| {
                let u = r.u_d(k);
                [u[0], u[1]]
            })
            .collect();
        d.set_item("u_d", rows::<2>(py, &u_d))?;
        Ok(d)
    }

    /// `[iL, iR, wL, wR, x, y, alpha]` of the reference robot at step `k`.
    fn reference_state<'py>(
        &self,
        py: Python<'py>,
        k: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut guard = self.native(py);
        let native = &mut *guard;
        let k = convert::index("k", k)?;
        let s = native.inner.reference_state(k).map_err(CoreError)?;
        Ok(PyArray1::from_slice(py, &s))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let guard = self.native(py);
        let (c, n) = (guard.inner.config(), guard.inner.n_steps());
        format!(
            "Controller(T={}, N={}, model={:?}, n_steps={})",
            c.T,
            c.N,
            c.model.as_str(),
            if n == usize::MAX {
                "None".to_string()
            } else {
                n.to_string()
            }
        )
    }
}
