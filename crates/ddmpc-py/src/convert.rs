//! Python values to core types: parameter and config mappings, numpy arrays.

use ddmpc::{ModelKind, MpcConfig, RobotParams};
use nalgebra::DMatrix;
use numpy::{PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{invalid, shape, CoreError};

fn float(field: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(invalid(field, v.repr()?, "expected a number, not a bool"));
    }
    v.extract::<f64>().map_err(|_| {
        invalid(
            field,
            v.repr().map_or("?".into(), |r| r.to_string()),
            "expected a number",
        )
    })
}

fn optional_float(field: &str, v: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    if v.is_none() {
        Ok(None)
    } else {
        float(field, v).map(Some)
    }
}

fn count(field: &str, v: &Bound<'_, PyAny>) -> PyResult<usize> {
    let repr = || v.repr().map_or("?".into(), |r| r.to_string());
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(invalid(field, repr(), "expected an integer, not a bool"));
    }
    let i: i128 = v
        .extract()
        .map_err(|_| invalid(field, repr(), "expected an integer"))?;
    usize::try_from(i).map_err(|_| invalid(field, i, "must be >= 0 and fit in 64 bits"))
}

fn floats<const N: usize>(field: &str, v: &Bound<'_, PyAny>) -> PyResult<[f64; N]> {
    let items: Vec<Bound<'_, PyAny>> = v
        .try_iter()
        .map_err(|_| {
            invalid(
                field,
                v.repr().map_or("?".into(), |r| r.to_string()),
                &format!("expected {N} numbers"),
            )
        })?
        .collect::<PyResult<_>>()?;
    if items.len() != N {
        return Err(shape(field, &format!("({N},)"), &[items.len()]));
    }
    let mut out = [0.0; N];
    for (i, item) in items.iter().enumerate() {
        out[i] = float(&format!("{field}[{i}]"), item)?;
    }
    Ok(out)
}

/// `RobotParams` from a mapping `{symbol: value}`; missing symbols keep their defaults.
pub fn params(d: &Bound<'_, PyDict>) -> PyResult<RobotParams> {
    let mut p = RobotParams::default();
    for (k, v) in d.iter() {
        let name: String = k.extract().map_err(|_| {
            invalid(
                "RobotParams field",
                k.repr().map_or("?".into(), |r| r.to_string()),
                "names must be strings",
            )
        })?;
        let value = float(&name, &v)?;
        p.set(&name, value).map_err(CoreError)?;
    }
    p.validate().map_err(CoreError)?;
    Ok(p)
}

/// `MpcConfig` from a mapping with the Python names (`T`, `N`, `Qy`, …); missing keys keep the
/// defaults, unknown keys are an error.
pub fn config(d: &Bound<'_, PyDict>) -> PyResult<MpcConfig> {
    let mut c = MpcConfig::default();
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            invalid(
                "MpcConfig field",
                k.repr().map_or("?".into(), |r| r.to_string()),
                "names must be strings",
            )
        })?;
        let v = &v;
        match key.as_str() {
            "T" => c.sample_time_s = float("T", v)?,
            "N" => c.horizon = count("N", v)?,
            "Qy" => c.qy = floats("Qy", v)?,
            "Rdu" => c.rdu = floats("Rdu", v)?,
            "u_min" => c.u_min = float("u_min", v)?,
            "u_max" => c.u_max = float("u_max", v)?,
            "max_du" => c.max_du = optional_float("max_du", v)?,
            "max_current" => c.max_current_a = optional_float("max_current", v)?,
            "current_limit_between_samples" => {
                c.current_limit_between_samples = v.extract::<bool>().map_err(|_| {
                    invalid(
                        &key,
                        v.repr().map_or("?".into(), |r| r.to_string()),
                        "expected a bool",
                    )
                })?
            }
            "intra_sample_points" => c.intra_sample_points = count(&key, v)?,
            "max_wheel_speed" => c.max_wheel_speed_rad_s = optional_float(&key, v)?,
            "output_min" => c.output_min = floats(&key, v)?,
            "output_max" => c.output_max = floats(&key, v)?,
            "soft_constraint_weight" => c.soft_constraint_weight = float(&key, v)?,
            "model" => {
                let s: String = v.extract().map_err(|_| {
                    invalid(
                        "model",
                        v.repr().map_or("?".into(), |r| r.to_string()),
                        "expected \"paper\" or \"exact\"",
                    )
                })?;
                c.model = ModelKind::parse(&s).map_err(CoreError)?;
            }
            "time_limit" => c.time_limit_s = optional_float(&key, v)?,
            "fast_path" => {
                c.fast_path = v.extract::<bool>().map_err(|_| {
                    invalid(
                        &key,
                        v.repr().map_or("?".into(), |r| r.to_string()),
                        "expected a bool",
                    )
                })?
            }
            "formulation" => {
                let s: String = v.extract().map_err(|_| {
                    invalid(
                        "formulation",
                        v.repr().map_or("?".into(), |r| r.to_string()),
                        "expected \"auto\", \"condensed\" or \"sparse\"",
                    )
                })?;
                c.formulation = ddmpc::Formulation::parse(&s).map_err(CoreError)?;
            }
            "max_iterations" => {
                let n = count(&key, v)?;
                c.max_iterations =
                    u32::try_from(n).map_err(|_| invalid(&key, n, "must fit in 32 bits"))?;
            }
            _ => return Err(invalid("MpcConfig field", &key, "unknown name")),
        }
    }
    c.validate().map_err(CoreError)?;
    Ok(c)
}

/// The config under the Python names, the inverse of [`config`].
pub fn config_dict<'py>(py: Python<'py>, c: &MpcConfig) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("T", c.sample_time_s)?;
    d.set_item("N", c.horizon)?;
    d.set_item("Qy", c.qy.to_vec())?;
    d.set_item("Rdu", c.rdu.to_vec())?;
    d.set_item("u_min", c.u_min)?;
    d.set_item("u_max", c.u_max)?;
    d.set_item("max_du", c.max_du)?;
    d.set_item("max_current", c.max_current_a)?;
    d.set_item(
        "current_limit_between_samples",
        c.current_limit_between_samples,
    )?;
    d.set_item("intra_sample_points", c.intra_sample_points)?;
    d.set_item("max_wheel_speed", c.max_wheel_speed_rad_s)?;
    d.set_item("output_min", c.output_min.to_vec())?;
    d.set_item("output_max", c.output_max.to_vec())?;
    d.set_item("soft_constraint_weight", c.soft_constraint_weight)?;
    d.set_item("model", c.model.as_str())?;
    d.set_item("max_iterations", c.max_iterations)?;
    d.set_item("time_limit", c.time_limit_s)?;
    d.set_item("fast_path", c.fast_path)?;
    d.set_item("formulation", c.formulation.as_str())?;
    Ok(d)
}

/// An integer index `>= 0`; anything else is an error naming `field`.
pub fn index(field: &str, v: &Bound<'_, PyAny>) -> PyResult<usize> {
    count(field, v)
}

/// Any float array that must be 1-D with `len` entries, every entry finite.
pub fn fixed_vector(
    field: &str,
    a: &numpy::PyReadonlyArrayDyn<'_, f64>,
    len: usize,
) -> PyResult<Vec<f64>> {
    let view = a.as_array();
    if view.ndim() != 1 || view.len() != len {
        return Err(shape(field, &format!("({len},)"), view.shape()));
    }
    let v: Vec<f64> = view.iter().copied().collect();
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(invalid(&format!("{field}[{i}]"), x, "must be finite"));
    }
    Ok(v)
}

/// A 1-D float array as a vector, every entry finite.
pub fn vector(field: &str, a: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    let v: Vec<f64> = a.as_array().iter().copied().collect();
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(invalid(&format!("{field}[{i}]"), x, "must be finite"));
    }
    Ok(v)
}

/// A 2-D float array as a matrix (rows stay rows).
pub fn matrix(a: &PyReadonlyArray2<'_, f64>) -> DMatrix<f64> {
    let view = a.as_array();
    let (r, c) = view.dim();
    DMatrix::from_fn(r, c, |i, j| view[(i, j)])
}

/// Rows of fixed width as an `(n, W)` array.
pub fn rows<'py, const W: usize>(py: Python<'py>, rows: &[[f64; W]]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let arr = numpy::ndarray::Array2::from_shape_vec((rows.len(), W), flat)
        .unwrap_or_else(|_| numpy::ndarray::Array2::zeros((0, W)));
    PyArray2::from_owned_array(py, arr)
}

/// A nalgebra matrix as a numpy array of the same shape.
pub fn to_numpy<'py, R, C, S>(
    py: Python<'py>,
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> Bound<'py, PyArray2<f64>>
where
    R: nalgebra::Dim,
    C: nalgebra::Dim,
    S: nalgebra::RawStorage<f64, R, C>,
{
    let (r, c) = m.shape();
    let arr = numpy::ndarray::Array2::from_shape_fn((r, c), |(i, j)| m[(i, j)]);
    PyArray2::from_owned_array(py, arr)
}
