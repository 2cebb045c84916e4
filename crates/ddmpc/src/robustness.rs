//! The closed loop under model error, initial offset and measurement noise: the scenarios the
//! README reports (`cargo run --release --example robustness`).

use crate::config::MpcConfig;
use crate::error::Result;
use crate::model::params::RobotParams;
use crate::reference::trajectory::Trajectory;
use crate::simulation::{simulate, MeasurementNoise, SimulationOptions, SimulationResult};

/// One perturbed run.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// What is perturbed.
    pub name: String,
    /// How the run differs from the nominal one.
    pub options: SimulationOptions,
}

/// Every plant parameter scaled by `factor` (the controller keeps the nominal model).
pub fn scaled_params(p: &RobotParams, factor: f64) -> RobotParams {
    let mut out = *p;
    for (name, v) in p.values() {
        // set() only fails on unknown names, and these come from FIELDS
        let _ = out.set(name, v * factor);
    }
    out
}

/// Nominal; plant parameters all +20 %, all −20 %, and alternating ±20 %; a 0.3 m / 0.3 rad
/// initial offset; noise of 1 cm, 0.01 rad and 2 % on speeds and currents; all together.
pub fn standard_scenarios(nominal: &RobotParams) -> Vec<Scenario> {
    let mut alternating = *nominal;
    for (i, (name, v)) in nominal.values().into_iter().enumerate() {
        let _ = alternating.set(name, v * if i % 2 == 0 { 1.2 } else { 0.8 });
    }
    let noise = MeasurementNoise {
        position_m: 0.01,
        angle_rad: 0.01,
        relative_speed: 0.02,
        relative_current: 0.02,
        seed: 1,
    };
    let base = SimulationOptions::default();
    let with = |name: &str, o: SimulationOptions| Scenario {
        name: name.to_string(),
        options: o,
    };
    vec![
        with("nominal", base.clone()),
        with(
            "plant params +20 %",
            SimulationOptions {
                plant_params: Some(scaled_params(nominal, 1.2)),
                ..base.clone()
            },
        ),
        with(
            "plant params -20 %",
            SimulationOptions {
                plant_params: Some(scaled_params(nominal, 0.8)),
                ..base.clone()
            },
        ),
        with(
            "plant params alternating ±20 %",
            SimulationOptions {
                plant_params: Some(alternating),
                ..base.clone()
            },
        ),
        with(
            "initial offset 0.3 m, 0.3 rad",
            SimulationOptions {
                initial_offset: [0.3, 0.0, 0.3],
                ..base.clone()
            },
        ),
        with(
            "measurement noise",
            SimulationOptions {
                noise: Some(noise),
                ..base.clone()
            },
        ),
        with(
            "all of the above (alternating params)",
            SimulationOptions {
                plant_params: Some(alternating),
                initial_offset: [0.3, 0.0, 0.3],
                noise: Some(noise),
                ..base
            },
        ),
    ]
}

/// Every plant parameter +20 %, −20 %, alternating ±20 %, a load torque of −0.04 N·m on each
/// wheel (about a 5° slope for the default robot), and the noise of [`standard_scenarios`]:
/// the runs offset-free tracking is measured on, after the nominal one.
pub fn offset_free_scenarios(nominal: &RobotParams) -> Vec<Scenario> {
    let std = standard_scenarios(nominal);
    let mut out: Vec<Scenario> = std[..4].to_vec();
    out.push(Scenario {
        name: "load torque -0.04 N m per wheel".to_string(),
        options: SimulationOptions {
            load_torque: [-0.04, -0.04],
            ..SimulationOptions::default()
        },
    });
    out.push(std[5].clone());
    out
}

/// RMS position error over the samples at `t ≥ from_s`.
pub fn rms_after(r: &SimulationResult, from_s: f64) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for ((t, s), p) in r.t.iter().zip(&r.state).zip(&r.reference) {
        if *t >= from_s - 1e-9 {
            sum += (s[4] - p[0]).powi(2) + (s[5] - p[1]).powi(2);
            n += 1;
        }
    }
    (sum / n.max(1) as f64).sqrt()
}

/// Runs each scenario.
pub fn run_scenarios(
    params: &RobotParams,
    config: &MpcConfig,
    trajectory: &dyn Trajectory,
    scenarios: &[Scenario],
) -> Result<Vec<(String, SimulationResult)>> {
    scenarios
        .iter()
        .map(|s| {
            Ok((
                s.name.clone(),
                simulate(*params, config.clone(), trajectory, &s.options)?,
            ))
        })
        .collect()
}
