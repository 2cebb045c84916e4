//! `ddmpc_rs._core`: the Python face of the `ddmpc` crate. It converts types and nothing else;
//! the Python layer in `python/ddmpc_rs/` builds the user-facing API on top.

use pyo3::prelude::*;

mod config;
mod controller;
mod convert;
mod errors;
mod model;
mod simulation;
mod trajectory;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    // load numpy's API capsule now: loaded on first use, a Ctrl-C pending then is a panic
    drop(numpy::PyArray1::<f64>::zeros(py, 0, false));
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "PARAM_FIELDS",
        pyo3::types::PyTuple::new(py, ddmpc::RobotParams::FIELDS)?,
    )?;
    let defaults = pyo3::types::PyDict::new(py);
    for (name, v) in ddmpc::RobotParams::default().values() {
        defaults.set_item(name, v)?;
    }
    m.add("DEFAULT_PARAMS", defaults)?;
    m.add(
        "DEFAULT_CONFIG",
        convert::config_dict(py, &ddmpc::MpcSettings::default())?,
    )?;
    m.add("CONFIG_FIELDS", config::config_fields(py)?)?;
    m.add("MAX_SAMPLES", ddmpc::MAX_SAMPLES)?;
    m.add("MAX_NOISE", ddmpc::MAX_NOISE)?;
    m.add("PARAM_RANGE", ddmpc::PARAM_RANGE)?;
    m.add(
        "INTERRUPT_CHECK_INTERVAL_S",
        ddmpc::INTERRUPT_CHECK_INTERVAL.as_secs_f64(),
    )?;
    let statuses: Vec<&str> = ddmpc::StepStatus::ALL.iter().map(|s| s.as_str()).collect();
    m.add("STEP_STATUSES", pyo3::types::PyTuple::new(py, statuses)?)?;
    m.add_class::<config::PyMpcConfig>()?;
    m.add_class::<config::PyRobotParams>()?;
    m.add(
        "InvalidValueError",
        py.get_type::<errors::InvalidValueError>(),
    )?;
    m.add("DdmpcError", py.get_type::<errors::DdmpcError>())?;
    m.add_class::<trajectory::PyTrajectory>()?;
    m.add_class::<trajectory::PyReferencePoint>()?;
    m.add_class::<controller::PyController>()?;
    m.add_class::<controller::PyStepOutput>()?;
    m.add_class::<model::PyPlant>()?;
    m.add_function(wrap_pyfunction!(model::dynamics_matrices, m)?)?;
    m.add_function(wrap_pyfunction!(model::steady_state, m)?)?;
    m.add_function(wrap_pyfunction!(model::discretize, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_fn, m)?)?;
    m.add_function(wrap_pyfunction!(model::kalman_filter, m)?)?;
    m.add(
        "DISTURBANCE_NAMES",
        pyo3::types::PyTuple::new(py, ddmpc::DISTURBANCE_NAMES)?,
    )?;
    Ok(())
}

use simulation::simulate as simulate_fn;
