//! The robot's parameters and the controller's settings as native values, checked once when
//! they are made; controllers and simulations take them as they are.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert;

/// Validated MPC settings (`ddmpc::MpcConfig`).
#[pyclass(module = "ddmpc_rs._core", frozen, name = "MpcConfig")]
#[derive(Debug, Clone)]
pub struct PyMpcConfig {
    pub inner: ddmpc::MpcConfig,
}

#[pymethods]
impl PyMpcConfig {
    /// Settings from `{name: value}`; missing names keep their defaults.
    #[new]
    #[pyo3(signature = (values=None))]
    fn new(values: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let inner = match values {
            Some(d) => convert::config(d)?,
            None => ddmpc::MpcConfig::default(),
        };
        Ok(Self { inner })
    }

    /// `{name: value}` for every setting.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        convert::config_dict(py, self.inner.settings())
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        format!("{:?}", self.inner.settings())
    }
}

/// Validated robot parameters (`ddmpc::RobotParams`).
#[pyclass(module = "ddmpc_rs._core", frozen, name = "RobotParams")]
#[derive(Debug, Clone)]
pub struct PyRobotParams {
    pub inner: ddmpc::RobotParams,
}

#[pymethods]
impl PyRobotParams {
    /// Parameters from `{symbol: value}`; missing symbols keep their defaults.
    #[new]
    #[pyo3(signature = (values=None))]
    fn new(values: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let inner = match values {
            Some(d) => convert::params(d)?,
            None => ddmpc::RobotParams::default(),
        };
        Ok(Self { inner })
    }

    /// `{symbol: value}` for every parameter.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, v) in self.inner.values() {
            d.set_item(name, v)?;
        }
        d.set_item("com_coupling", self.inner.com_coupling)?;
        Ok(d)
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        format!("{:?}", self.inner)
    }
}

/// The settings' schema: `(name, kind, unit, doc, range, honoured_by, details)` per setting, in
/// order.
pub fn config_fields(py: Python<'_>) -> PyResult<Bound<'_, PyTuple>> {
    let rows: Vec<(&str, String, &str, &str, String, &str, &str)> = ddmpc::MpcSettings::FIELDS
        .iter()
        .map(|f| {
            let kind = match f.kind {
                ddmpc::FieldKind::Float => "float".to_string(),
                ddmpc::FieldKind::OptionalFloat => "optional_float".to_string(),
                ddmpc::FieldKind::Count => "int".to_string(),
                ddmpc::FieldKind::Flag => "bool".to_string(),
                ddmpc::FieldKind::Floats(n) => format!("floats{n}"),
                ddmpc::FieldKind::Choice(names) => format!("choice:{}", names.join("|")),
            };
            let by = f.honoured_by.as_str();
            (f.name, kind, f.unit, f.doc, f.range_text(), by, f.details)
        })
        .collect();
    PyTuple::new(py, rows)
}
