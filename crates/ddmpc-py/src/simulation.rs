//! The closed-loop run, returned as numpy arrays (rows are samples) and the core's metrics.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::{PyMpcConfig, PyRobotParams};
use crate::convert::rows;
use crate::errors::{detach_interruptible, invalid};
use crate::trajectory::PyTrajectory;

fn noise(d: &Bound<'_, PyDict>) -> PyResult<ddmpc::MeasurementNoise> {
    let mut n = ddmpc::MeasurementNoise {
        position_m: 0.0,
        angle_rad: 0.0,
        relative_speed: 0.0,
        relative_current: 0.0,
        seed: 0,
    };
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let num = |v: &Bound<'_, PyAny>| {
            v.extract::<f64>()
                .map_err(|_| invalid(&format!("noise.{key}"), v.to_string(), "expected a number"))
        };
        match key.as_str() {
            "position" => n.position_m = num(&v)?,
            "angle" => n.angle_rad = num(&v)?,
            "relative_speed" => n.relative_speed = num(&v)?,
            "relative_current" => n.relative_current = num(&v)?,
            "seed" => {
                n.seed = v
                    .extract::<u64>()
                    .map_err(|_| invalid("noise.seed", v.to_string(), "expected an integer >= 0"))?
            }
            _ => return Err(invalid("noise field", &key, "unknown name")),
        }
    }
    Ok(n)
}

/// Runs the closed loop; returns a dict of arrays and metrics. Ctrl-C stops it (checked
/// every [`ddmpc::INTERRUPT_CHECK_INTERVAL`]), and so does `cancel.is_set()` when given.
#[pyfunction]
#[pyo3(signature = (params, config, trajectory, t_end=None, plant_params=None,
                    plant_substep=1e-4, initial_offset=(0.0, 0.0, 0.0), noise=None,
                    load_torque=(0.0, 0.0), cancel=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    params: &PyRobotParams,
    config: &PyMpcConfig,
    trajectory: &PyTrajectory,
    t_end: Option<f64>,
    plant_params: Option<&PyRobotParams>,
    plant_substep: f64,
    initial_offset: (f64, f64, f64),
    noise: Option<&Bound<'py, PyDict>>,
    load_torque: (f64, f64),
    cancel: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params.inner;
    let c = config.inner.clone();
    let options = ddmpc::SimulationOptions {
        t_end_s: t_end,
        plant_params: plant_params.map(|p| p.inner),
        plant_substep_s: plant_substep,
        initial_offset: [initial_offset.0, initial_offset.1, initial_offset.2],
        noise: noise.map(self::noise).transpose()?,
        load_torque: [load_torque.0, load_torque.1],
    };
    let traj = trajectory.inner.clone();
    let r = detach_interruptible(py, cancel, |hook| {
        ddmpc::simulate_with(p, c, traj.as_ref(), &options, hook)
    })?;
    let d = PyDict::new(py);
    d.set_item("t", PyArray1::from_slice(py, &r.t))?;
    d.set_item("state", rows(py, &r.state))?;
    d.set_item("u", rows(py, &r.u))?;
    d.set_item("reference", rows(py, &r.reference))?;
    d.set_item("u_reference", rows(py, &r.u_reference))?;
    d.set_item("velocity_reference", rows(py, &r.velocity_reference))?;
    d.set_item("solve_time_us", PyArray1::from_slice(py, &r.solve_time_us))?;
    d.set_item("step_time_us", PyArray1::from_slice(py, &r.step_time_us))?;
    let iterations: Vec<i64> = r.iterations.iter().map(|&i| i64::from(i)).collect();
    d.set_item("iterations", PyArray1::from_slice(py, &iterations))?;
    let status: Vec<&str> = r.status.iter().map(|s| s.as_str()).collect();
    d.set_item("status", status)?;
    let path: Vec<&str> = r.path.iter().map(|p| p.as_str()).collect();
    d.set_item("path", path)?;
    d.set_item(
        "peak_current_between_samples",
        r.peak_current_between_samples_a,
    )?;
    d.set_item("rms_position_error", r.rms_position_error())?;
    d.set_item("max_position_error", r.max_position_error())?;
    d.set_item("peak_current", r.peak_current_at_samples_a())?;
    d.set_item("u_min", r.u_min())?;
    d.set_item("u_max", r.u_max())?;
    d.set_item("median_solve_time_us", r.median_solve_time_us())?;
    d.set_item("fallback_steps", r.fallback_steps())?;
    Ok(d)
}
