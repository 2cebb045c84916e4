//! The motor + chassis model, its discretisation and the simulated plant.

use numpy::{PyArray1, PyArray2, PyReadonlyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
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

/// Runs a Kalman filter over given data (for checks against other implementations): for each
/// step, predict `x = F x + w`, `P = F P Fᵀ + Q` (not at step 0, where `x0`, `P0` is the
/// prior), then update with `y`. Returns the filtered `(x (n_steps, n), P (n_steps, n, n))`
/// as lists.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[allow(clippy::type_complexity)]
pub fn kalman_filter<'py>(
    py: Python<'py>,
    f: Vec<PyReadonlyArray2<'py, f64>>,
    w: Vec<PyReadonlyArrayDyn<'py, f64>>,
    q: PyReadonlyArray2<'py, f64>,
    h: PyReadonlyArray2<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
    x0: PyReadonlyArrayDyn<'py, f64>,
    p0: PyReadonlyArray2<'py, f64>,
    y: Vec<PyReadonlyArrayDyn<'py, f64>>,
) -> PyResult<(Vec<Bound<'py, PyArray1<f64>>>, Vec<Array2<'py>>)> {
    let vec = |name: &str, a: &PyReadonlyArrayDyn<'py, f64>| -> PyResult<nalgebra::DVector<f64>> {
        let v: Vec<f64> = a.as_array().iter().copied().collect();
        if a.ndim() != 1 {
            return Err(shape(name, "(n,)", a.shape()));
        }
        Ok(nalgebra::DVector::from_vec(v))
    };
    let f: Vec<_> = f.iter().map(matrix).collect();
    let w = w
        .iter()
        .map(|a| vec("w", a))
        .collect::<PyResult<Vec<_>>>()?;
    let y = y
        .iter()
        .map(|a| vec("y", a))
        .collect::<PyResult<Vec<_>>>()?;
    let (q, h, r, p0) = (matrix(&q), matrix(&h), matrix(&r), matrix(&p0));
    let x0 = vec("x0", &x0)?;
    let run = py
        .detach(|| ddmpc::internals::run_kalman_filter(&f, &w, &q, &h, &r, &x0, &p0, &y))
        .map_err(CoreError)?;
    let xs = run
        .iter()
        .map(|(x, _)| PyArray1::from_slice(py, x.as_slice()))
        .collect();
    let ps = run.iter().map(|(_, p)| to_numpy(py, p)).collect();
    Ok((xs, ps))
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
    #[pyo3(signature = (params, sample_time, substep=1e-4, load_torque=(0.0, 0.0)))]
    fn new(
        params: &PyRobotParams,
        sample_time: f64,
        substep: f64,
        load_torque: (f64, f64),
    ) -> PyResult<Self> {
        let p = params.inner;
        let inner = ddmpc::Plant::new(&p, sample_time, substep)
            .and_then(|pl| pl.with_load_torque([load_torque.0, load_torque.1]))
            .map_err(CoreError)?;
        Ok(Self { inner })
    }

    /// Constant external torque on the axles `(tau_L, tau_R)` [N·m].
    #[getter]
    fn load_torque(&self) -> (f64, f64) {
        let t = self.inner.load_torque();
        (t[0], t[1])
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
        let t = self.inner.load_torque();
        format!(
            "Plant(substeps={}, load_torque=({}, {}))",
            self.inner.substeps(),
            t[0],
            t[1]
        )
    }
}
