//! The real-time controller for users' own loops.

use numpy::{PyArray1, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::{PyMpcConfig, PyRobotParams};
use crate::convert::{self, fixed_vector, rows};
use crate::errors::{invalid, CoreError};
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

/// Constrained LTV-MPC for one robot, configuration and trajectory.
#[pyclass(module = "ddmpc_rs._core", name = "Controller")]
#[derive(Debug)]
pub struct PyController {
    inner: ddmpc::Controller,
}

fn step_index(k: &Bound<'_, PyAny>, n_steps: usize) -> PyResult<usize> {
    let i = convert::index("k", k)?;
    if i < n_steps {
        Ok(i)
    } else {
        Err(invalid("k", i, &format!("must be a step in 0..{n_steps}")))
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
        Ok(Self { inner })
    }

    /// One step at sample `k` from the measured `[iL, iR, wL, wR, x, y, alpha]`.
    fn step(
        &mut self,
        py: Python<'_>,
        k: &Bound<'_, PyAny>,
        state: PyReadonlyArrayDyn<'_, f64>,
    ) -> PyResult<PyStepOutput> {
        let k = step_index(k, self.inner.n_steps())?;
        let state = fixed_vector("state", &state, ddmpc::STATE_LEN)?;
        let inner = &mut self.inner;
        let out = py.detach(|| inner.step(k, &state)).map_err(CoreError)?;
        Ok(PyStepOutput { inner: out })
    }

    /// Number of control steps `k = 0..n_steps`.
    #[getter]
    fn n_steps(&self) -> usize {
        self.inner.n_steps()
    }

    #[getter]
    fn sample_time(&self) -> f64 {
        self.inner.config().T
    }

    /// Feed-forward `u_D,r(k)`.
    fn feedforward<'py>(
        &self,
        py: Python<'py>,
        k: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let k = step_index(k, self.inner.n_steps())?;
        let u = self.inner.feedforward(k).map_err(CoreError)?;
        Ok(PyArray1::from_slice(py, &u))
    }

    /// Forgets the previous step.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The sampled reference: `pose (n, 3)`, `velocity (n, 2)` = `[v_r, ω_r]`,
    /// `x_d (n, 4)` dynamic states, `u_d (n-1, 2)` feed-forward inputs.
    fn reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = self.inner.reference();
        let d = PyDict::new(py);
        d.set_item("pose", rows(py, &r.pose))?;
        let vel: Vec<[f64; 2]> = r.v.iter().zip(&r.omega).map(|(&v, &w)| [v, w]).collect();
        d.set_item("velocity", rows(py, &vel))?;
        let x_d: Vec<[f64; 4]> = r.x_d.iter().map(|x| [x[0], x[1], x[2], x[3]]).collect();
        d.set_item("x_d", rows(py, &x_d))?;
        let u_d: Vec<[f64; 2]> = r.u_d.iter().map(|u| [u[0], u[1]]).collect();
        d.set_item("u_d", rows::<2>(py, &u_d))?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "Controller(T={}, N={}, model={:?}, n_steps={})",
            c.T,
            c.N,
            c.model.as_str(),
            self.inner.n_steps()
        )
    }
}
