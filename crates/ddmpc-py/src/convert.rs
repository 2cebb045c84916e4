//! Python values to core types: parameter and config mappings, numpy arrays.

use ddmpc::{FieldInfo, FieldKind, FieldValue, MpcConfig, MpcSettings, RobotParams};
use nalgebra::DMatrix;
use numpy::{PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{invalid, shape, CoreError};

pub fn float(field: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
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
        if name == "com_coupling" {
            p.com_coupling = v.extract::<bool>().map_err(|_| {
                invalid(
                    "com_coupling",
                    v.repr().map_or("?".into(), |r| r.to_string()),
                    "expected a bool",
                )
            })?;
            continue;
        }
        let value = float(&name, &v)?;
        p.set(&name, value).map_err(CoreError)?;
    }
    p.validate().map_err(CoreError)?;
    Ok(p)
}

/// A setting of the schema from a Python value, by its kind.
fn field_value(info: &FieldInfo, v: &Bound<'_, PyAny>) -> PyResult<FieldValue> {
    let name = info.name;
    let repr = || v.repr().map_or("?".into(), |r| r.to_string());
    Ok(match info.kind {
        FieldKind::Float => FieldValue::Float(float(name, v)?),
        FieldKind::OptionalFloat => FieldValue::OptionalFloat(optional_float(name, v)?),
        FieldKind::Count => FieldValue::Count(count(name, v).map_err(|e| {
            // a negative number: say the range the core would
            match v.extract::<i128>() {
                Ok(i) if i < 0 && !info.range.is_empty() => invalid(name, i, info.range),
                _ => e,
            }
        })?),
        FieldKind::Flag => FieldValue::Flag(
            v.extract::<bool>()
                .map_err(|_| invalid(name, repr(), "expected a bool"))?,
        ),
        FieldKind::Floats(3) => FieldValue::Floats(floats::<3>(name, v)?.to_vec()),
        FieldKind::Floats(2) => FieldValue::Floats(floats::<2>(name, v)?.to_vec()),
        FieldKind::Floats(4) => FieldValue::Floats(floats::<4>(name, v)?.to_vec()),
        FieldKind::Floats(n) => {
            return Err(invalid(name, repr(), &format!("expected {n} numbers")))
        }
        FieldKind::Choice(names) => {
            let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
            let s: String = v.extract().map_err(|_| {
                invalid(
                    name,
                    repr(),
                    &format!("expected one of {}", quoted.join(", ")),
                )
            })?;
            FieldValue::Choice(s)
        }
    })
}

/// `MpcConfig` from a mapping of schema names (`T`, `N`, `Qy`, …); missing names keep the
/// defaults, unknown names are an error.
pub fn config(d: &Bound<'_, PyDict>) -> PyResult<MpcConfig> {
    let mut s = MpcSettings::default();
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            invalid(
                "MpcConfig field",
                k.repr().map_or("?".into(), |r| r.to_string()),
                "names must be strings",
            )
        })?;
        let value = match MpcSettings::FIELDS.iter().find(|f| f.name == key) {
            Some(info) => field_value(info, &v)?,
            // the core names the known fields
            None => FieldValue::Flag(false),
        };
        s.set(&key, value).map_err(CoreError)?;
    }
    Ok(MpcConfig::new(s).map_err(CoreError)?)
}

/// The config under the schema names, the inverse of [`config`].
pub fn config_dict<'py>(py: Python<'py>, c: &MpcSettings) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for f in MpcSettings::FIELDS {
        match c.get(f.name).map_err(CoreError)? {
            FieldValue::Float(v) => d.set_item(f.name, v)?,
            FieldValue::OptionalFloat(v) => d.set_item(f.name, v)?,
            FieldValue::Count(v) => d.set_item(f.name, v)?,
            FieldValue::Flag(v) => d.set_item(f.name, v)?,
            FieldValue::Floats(v) => d.set_item(f.name, v)?,
            FieldValue::Choice(v) => d.set_item(f.name, v)?,
        }
    }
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
