//! Core errors as Python exceptions. The newtype exists because the orphan rule forbids
//! `impl From<ddmpc::Error> for PyErr` in this crate.

use pyo3::exceptions::{PyKeyboardInterrupt, PyMemoryError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    ddmpc_rs,
    InvalidValueError,
    PyValueError,
    "A value, shape or reference that the controller cannot use; the message names the field and the value."
);
pyo3::create_exception!(
    ddmpc_rs,
    DdmpcError,
    PyRuntimeError,
    "The QP solver could not be set up or refused its data, or the simulated plant diverged."
);

/// A core error on its way to Python.
#[derive(Debug)]
pub struct CoreError(pub ddmpc::Error);

impl From<ddmpc::Error> for CoreError {
    fn from(e: ddmpc::Error) -> Self {
        Self(e)
    }
}

impl From<CoreError> for PyErr {
    fn from(e: CoreError) -> Self {
        let msg = e.0.to_string();
        match e.0 {
            ddmpc::Error::SolverSetup { .. }
            | ddmpc::Error::DataUpdate { .. }
            | ddmpc::Error::PlantDiverged { .. } => DdmpcError::new_err(msg),
            ddmpc::Error::InvalidValue { .. }
            | ddmpc::Error::Shape { .. }
            | ddmpc::Error::Reference { .. } => InvalidValueError::new_err(msg),
            ddmpc::Error::OutOfMemory { .. } => PyMemoryError::new_err(msg),
            ddmpc::Error::Interrupted { .. } => PyKeyboardInterrupt::new_err(msg),
        }
    }
}

/// Runs `f` with the GIL released, handing it an interrupt hook that looks for a signal
/// (`Python::check_signals`, so Ctrl-C on the main thread) and, when given, asks
/// `cancel.is_set()` (a `threading.Event` set by a sweep that stops, for runs on other
/// threads). The signal handler's own exception (`KeyboardInterrupt`) replaces the core's
/// [`ddmpc::Error::Interrupted`].
pub fn detach_interruptible<T: Send>(
    py: Python<'_>,
    cancel: Option<Py<PyAny>>,
    f: impl Send + FnOnce(&mut dyn FnMut() -> bool) -> ddmpc::Result<T>,
) -> PyResult<T> {
    let (result, pending) = py.detach(|| {
        let mut pending: Option<PyErr> = None;
        let mut hook = || {
            let stop = Python::attach(|py| {
                py.check_signals()?;
                match &cancel {
                    Some(c) => c.call_method0(py, "is_set")?.is_truthy(py),
                    None => Ok(false),
                }
            });
            match stop {
                Ok(stop) => stop,
                Err(e) => {
                    pending = Some(e);
                    true
                }
            }
        };
        let result = f(&mut hook);
        (result, pending)
    });
    match (result, pending) {
        (Ok(v), _) => Ok(v),
        (Err(ddmpc::Error::Interrupted { .. }), Some(e)) => Err(e),
        (Err(e), _) => Err(CoreError(e).into()),
    }
}

/// `InvalidValueError` in the core's wording, for checks done at the boundary.
pub fn invalid(field: &str, value: impl std::fmt::Display, reason: &str) -> PyErr {
    InvalidValueError::new_err(format!("invalid `{field}` = {value}: {reason}"))
}

/// Shape mismatch in the core's wording.
pub fn shape(field: &str, expected: &str, got: &[usize]) -> PyErr {
    let dims: Vec<String> = got.iter().map(usize::to_string).collect();
    let comma = if dims.len() == 1 { "," } else { "" };
    InvalidValueError::new_err(format!(
        "`{field}` has shape ({}{comma}), expected {expected}",
        dims.join(", ")
    ))
}
