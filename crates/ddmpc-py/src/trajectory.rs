//! Reference trajectories: one Python class over every core trajectory.

use std::sync::Arc;

use numpy::{PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::convert::{float, vector};
use crate::errors::{invalid, shape, CoreError};

/// A reference path `(x_r(t), y_r(t))` with derivatives to order 4, evaluated in Rust.
#[pyclass(module = "ddmpc_rs._core", name = "Trajectory")]
#[derive(Debug, Clone)]
pub struct PyTrajectory {
    pub inner: Arc<dyn ddmpc::Trajectory>,
    kind: &'static str,
    /// The editable copy of a waypoint trajectory (`inner` is rebuilt from it on `append`).
    waypoints: Option<ddmpc::Waypoints>,
}

/// The reference robot at one instant, eqs (14)–(16).
#[pyclass(module = "ddmpc_rs._core", frozen, get_all, name = "ReferencePoint")]
#[derive(Debug, Clone, Copy)]
pub struct PyReferencePoint {
    pub x: f64,
    pub y: f64,
    pub alpha: f64,
    pub v: f64,
    pub omega: f64,
    pub dv: f64,
    pub domega: f64,
}

#[pymethods]
impl PyReferencePoint {
    fn __repr__(&self) -> String {
        format!(
            "ReferencePoint(x={}, y={}, alpha={}, v={}, omega={}, dv={}, domega={})",
            self.x, self.y, self.alpha, self.v, self.omega, self.dv, self.domega
        )
    }
}

fn finite_time(t: f64) -> PyResult<f64> {
    if t.is_finite() {
        Ok(t)
    } else {
        Err(invalid("t", t, "must be finite"))
    }
}

/// Sample times, at most [`ddmpc::MAX_SAMPLES`]: the result is ten times their size.
fn times(t: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    if t.len() > ddmpc::MAX_SAMPLES {
        return Err(invalid(
            "t",
            format!("<{} times>", t.len()),
            &format!("more than MAX_SAMPLES = {}", ddmpc::MAX_SAMPLES),
        ));
    }
    vector("t", t)
}

impl PyTrajectory {
    fn new(inner: impl ddmpc::Trajectory + 'static, kind: &'static str) -> Self {
        Self {
            inner: Arc::new(inner),
            kind,
            waypoints: None,
        }
    }
}

#[pymethods]
impl PyTrajectory {
    /// The paper's S: `x_r = sin 2t`, `y_r = 5 sin(t + π/2)`, `t ∈ [0, π]`.
    #[staticmethod]
    fn paper_s_curve() -> Self {
        Self::new(ddmpc::PaperSCurve, "paper_s_curve")
    }

    /// `center + radius·(cos(ωt+φ), sin(ωt+φ))`; one lap unless `duration` is given.
    #[staticmethod]
    #[pyo3(signature = (radius, angular_rate, center, phase, duration=None))]
    fn circle(
        radius: f64,
        angular_rate: f64,
        center: (f64, f64),
        phase: f64,
        duration: Option<f64>,
    ) -> PyResult<Self> {
        let mut c = ddmpc::Circle::new(radius, angular_rate, [center.0, center.1], phase)
            .map_err(CoreError)?;
        if let Some(d) = duration {
            c = c.with_duration(d).map_err(CoreError)?;
        }
        Ok(Self::new(c, "circle"))
    }

    /// `x = a sin ωt`, `y = (a/2) sin 2ωt`; one period unless `duration` is given.
    #[staticmethod]
    #[pyo3(signature = (amplitude, angular_rate, duration=None))]
    fn figure_eight(amplitude: f64, angular_rate: f64, duration: Option<f64>) -> PyResult<Self> {
        let mut f = ddmpc::FigureEight::new(amplitude, angular_rate).map_err(CoreError)?;
        if let Some(d) = duration {
            f = f.with_duration(d).map_err(CoreError)?;
        }
        Ok(Self::new(f, "figure_eight"))
    }

    /// Lemniscate of Bernoulli of half-width `a`; one period unless `duration` is given.
    #[staticmethod]
    #[pyo3(signature = (half_width, angular_rate, duration=None))]
    fn lemniscate(half_width: f64, angular_rate: f64, duration: Option<f64>) -> PyResult<Self> {
        let mut l = ddmpc::Lemniscate::new(half_width, angular_rate).map_err(CoreError)?;
        if let Some(d) = duration {
            l = l.with_duration(d).map_err(CoreError)?;
        }
        Ok(Self::new(l, "lemniscate"))
    }

    /// Timed waypoints joined by quintic Hermite pieces; extendable with `append`.
    #[staticmethod]
    fn waypoints(
        t: PyReadonlyArray1<'_, f64>,
        x: PyReadonlyArray1<'_, f64>,
        y: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Self> {
        let (t, x, y) = (vector("t", &t)?, vector("x", &x)?, vector("y", &y)?);
        let w = ddmpc::Waypoints::new(&t, &x, &y).map_err(CoreError)?;
        let mut me = Self::new(w.clone(), "waypoints");
        me.waypoints = Some(w);
        Ok(me)
    }

    /// Adds the waypoint `(t, x, y)` after the last one; only the last two pieces change.
    /// O(1) amortised: the copies (this object's, a controller's) share the points.
    fn append(
        &mut self,
        t: &Bound<'_, PyAny>,
        x: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let (t, x, y) = (float("t", t)?, float("x", x)?, float("y", y)?);
        let Some(w) = self.waypoints.as_mut() else {
            return Err(invalid(
                "append",
                self.kind,
                "only a waypoints trajectory can be extended",
            ));
        };
        w.append(t, x, y).map_err(CoreError)?;
        self.inner = Arc::new(w.clone());
        Ok(())
    }

    /// Piecewise polynomial: `breaks` (n+1,), coefficients (n, 6) in ascending local powers.
    #[staticmethod]
    fn piecewise_polynomial(
        breaks: PyReadonlyArray1<'_, f64>,
        coeffs_x: PyReadonlyArray2<'_, f64>,
        coeffs_y: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Self> {
        let breaks = vector("breaks", &breaks)?;
        let rows = |name: &str, c: &PyReadonlyArray2<'_, f64>| -> PyResult<Vec<[f64; 6]>> {
            let a = c.as_array();
            if a.ncols() != 6 {
                return Err(shape(name, "(n, 6)", a.shape()));
            }
            Ok(a.rows()
                .into_iter()
                .map(|r| [r[0], r[1], r[2], r[3], r[4], r[5]])
                .collect())
        };
        let pp = ddmpc::PiecewisePolynomial::new(
            breaks,
            rows("coeffs_x", &coeffs_x)?,
            rows("coeffs_y", &coeffs_y)?,
        )
        .map_err(CoreError)?;
        Ok(Self::new(pp, "piecewise_polynomial"))
    }

    /// Waypoints copied from another path's log when two copies of one path were extended
    /// differently (0 when only extended one way); None unless a waypoints trajectory.
    #[getter]
    fn copied_waypoints(&self) -> Option<usize> {
        self.waypoints.as_ref().map(ddmpc::Waypoints::copied)
    }

    /// Length of the run [s].
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration_s()
    }

    #[getter]
    fn kind(&self) -> &'static str {
        self.kind
    }

    /// `(2, 5)`: row 0 `x_r` and its derivatives 1–4 at `t`, row 1 `y_r`.
    fn eval<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.inner.eval(finite_time(t)?);
        Ok(crate::convert::rows(py, &[p.x, p.y]))
    }

    /// `(n, 2, 5)`: [`eval`] at every entry of `t`.
    fn sample<'py>(
        &self,
        py: Python<'py>,
        t: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let t = times(&t)?;
        let arr = numpy::ndarray::Array3::from_shape_fn((t.len(), 2, 5), |(i, r, j)| {
            let p = self.inner.eval(t[i]);
            if r == 0 {
                p.x[j]
            } else {
                p.y[j]
            }
        });
        Ok(PyArray3::from_owned_array(py, arr))
    }

    /// The reference robot at `t`: pose, `v_r`, `ω_r` (eqs 14–16) and their rates.
    fn reference_point(&self, t: f64) -> PyResult<PyReferencePoint> {
        let r = ddmpc::reference_point(self.inner.as_ref(), finite_time(t)?).map_err(CoreError)?;
        Ok(PyReferencePoint {
            x: r.x,
            y: r.y,
            alpha: r.alpha,
            v: r.v,
            omega: r.omega,
            dv: r.dv,
            domega: r.domega,
        })
    }

    /// `(n, 7)`: columns `x, y, alpha, v, omega, dv, domega` at every entry of `t`
    /// (`alpha` wrapped to (−π, π]).
    fn reference_points<'py>(
        &self,
        py: Python<'py>,
        t: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let t = times(&t)?;
        let mut out = Vec::with_capacity(t.len());
        for &ti in &t {
            let r = ddmpc::reference_point(self.inner.as_ref(), ti).map_err(CoreError)?;
            out.push([r.x, r.y, r.alpha, r.v, r.omega, r.dv, r.domega]);
        }
        Ok(crate::convert::rows(py, &out))
    }

    /// A copy that shares the path's data (a trajectory is a value; waypoints appended to
    /// one copy do not appear in the other).
    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "Trajectory(kind={:?}, duration={})",
            self.kind,
            self.inner.duration_s()
        )
    }
}
