//! The motor + chassis model, its discretisation and the simulated plant.

use numpy::{PyArray1, PyArray2, PyReadonlyArray2, PyReadonlyArrayDyn};
use pyo3::prelude::*;

use crate::config::PyRobotParams;
use crate::convert::{fixed_vector, matrix, to_numpy};
use crate::errors::{invalid, shape, CoreError};

type Array2<'py> = Bound<'py, PyArray2<f64>>;
type Matrices<'py> = (Array2<'py>, Array2<'py>, Array2<'py>);

/// `A_D (4, 4)`, `B_D (4, 2)`, `C_D (2, 4)` of eq (10).
#[pyfunction]
pub fn dynamics_matrices<'py>(py: Python<'py>, params: &PyRobotParams) -> PyResult<Matrices<'py>> {
    let p = params.inner;
    let m = ddmpc::dynamics_matrices(&p).map_err(CoreError)?;
    Ok((to_numpy(py, &m.a), to_numpy(py, &m.b), to_numpy(py, &m.c)))
}

/// Eq (9): `[iL, iR, wL, wR, ML, MR, vB, wB]` for constant inputs.
#[pyfunction]
pub fn steady_state<'py>(
    py: Python<'py>,
    params: &PyRobotParams,
    u_l: f64,
    u_r: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p = params.inner;
    let s = ddmpc::steady_state(&p, u_l, u_r).map_err(CoreError)?;
    Ok(PyArray1::from_slice(py, s.as_slice()))
}

/// Zero-order hold of `dx/dt = A x + B u` over `T` seconds: `(A_d, B_d)`.
#[pyfunction]
#[pyo3(name = "discretize")]
pub fn discretize<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    sample_time: f64,
) -> PyResult<(Array2<'py>, Array2<'py>)> {
    let (a, b) = (matrix(&a), matrix(&b));
    if a.nrows() > 1000 || b.ncols() > 1000 {
        return Err(shape(
            "A",
            "at most 1000 states and inputs",
            &[a.nrows(), b.ncols()],
        ));
    }
    let (ad, bd) = py
        .detach(|| ddmpc::zoh(&a, &b, sample_time))
        .map_err(CoreError)?;
    Ok((to_numpy(py, &ad), to_numpy(py, &bd)))
}

/// The simulated robot: the continuous model with the input held over each sample.
#[pyclass(module = "ddmpc_rs._core", frozen, name = "Plant")]
#[derive(Debug)]
pub struct PyPlant {
    inner: ddmpc::Plant,
}

#[pymethods]
impl PyPlant {
    #[new]
    #[pyo3(signature = (params, sample_time, substep=1e-4))]
    fn new(params: &PyRobotParams, sample_time: f64, substep: f64) -> PyResult<Self> {
        let p = params.inner;
        let inner = ddmpc::Plant::new(&p, sample_time, substep).map_err(CoreError)?;
        Ok(Self { inner })
    }

    #[getter]
    fn substeps(&self) -> usize {
        self.inner.substeps()
    }

    /// One sample under the held input `u (2,)` from `state (7,)`:
    /// `(next_state (7,), largest |i| inside the sample [A])`.
    fn advance<'py>(
        &self,
        py: Python<'py>,
        state: PyReadonlyArrayDyn<'py, f64>,
        u: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let s = fixed_vector("state", &state, 7)?;
        let u = fixed_vector("u", &u, 2)?;
        let mut x = [0.0; 7];
        x.copy_from_slice(&s);
        let u = [u[0], u[1]];
        if u.iter().any(|v| v.abs() > 1e6) {
            return Err(invalid("u", format!("{u:?}"), "implausibly large input"));
        }
        let ext = py.detach(|| self.inner.advance(&mut x, u));
        Ok((PyArray1::from_slice(py, &x), ext.max_abs_current_a))
    }

    fn __repr__(&self) -> String {
        format!("Plant(substeps={})", self.inner.substeps())
    }
}
