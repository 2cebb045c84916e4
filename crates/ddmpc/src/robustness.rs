//! The closed loop under model error, initial offset, loads and measurement noise: the
//! scenarios and the table docs/robustness.md reports (`cargo run --release --example robustness`).

use crate::config::{ModelKind, MpcConfig};
use crate::error::Result;
use crate::model::params::RobotParams;
use crate::reference::trajectory::{Circle, FigureEight, PaperSCurve, Trajectory};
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

/// The noise of the table: 1 cm, 0.01 rad, 2 % on speeds and currents.
pub const TABLE_NOISE: MeasurementNoise = MeasurementNoise {
    position_m: 0.01,
    angle_rad: 0.01,
    relative_speed: 0.02,
    relative_current: 0.02,
    seed: 1,
};

/// The rows of the robustness table: nominal; plant +20 %, −20 %, alternating ±20 %; a
/// 0.3 m / 0.3 rad initial offset; noise; a −0.04 N·m load on each wheel; noise with +20 % and
/// with −20 %; all together (alternating, offset, noise, load).
pub fn table_scenarios(nominal: &RobotParams) -> Vec<Scenario> {
    let std = standard_scenarios(nominal);
    let load = [-0.04, -0.04];
    let mut out: Vec<Scenario> = std[..6].to_vec();
    out.push(Scenario {
        name: "load torque -0.04 N m per wheel".to_string(),
        options: SimulationOptions {
            load_torque: load,
            ..SimulationOptions::default()
        },
    });
    for (name, f) in [("noise, plant +20 %", 1.2), ("noise, plant -20 %", 0.8)] {
        out.push(Scenario {
            name: name.to_string(),
            options: SimulationOptions {
                plant_params: Some(scaled_params(nominal, f)),
                noise: Some(TABLE_NOISE),
                ..SimulationOptions::default()
            },
        });
    }
    let mut all = std[6].clone();
    all.name = "all together (alternating, offset, noise, load)".to_string();
    all.options.load_torque = load;
    out.push(all);
    out
}

/// A trajectory of the table and the time its RMS error is taken from.
#[allow(missing_debug_implementations)]
pub struct TableTrajectory {
    /// Short name.
    pub name: &'static str,
    /// The path.
    pub trajectory: Box<dyn Trajectory + Send + Sync>,
    /// The RMS error is over the samples at `t ≥ rms_from_s`.
    pub rms_from_s: f64,
}

/// The paper's S-curve (whole run); a circle of 1 m at 0.5 rad/s for 60 s (RMS over the last
/// 30 s); a figure eight of 2 m at 0.8 rad/s, two laps (RMS over the last lap).
pub fn table_trajectories() -> Result<Vec<TableTrajectory>> {
    let eight = FigureEight::new(2.0, 0.8)?;
    let lap = eight.duration_s();
    Ok(vec![
        TableTrajectory {
            name: "S-curve",
            trajectory: Box::new(PaperSCurve),
            rms_from_s: 0.0,
        },
        TableTrajectory {
            name: "circle",
            trajectory: Box::new(Circle::new(1.0, 0.5, [0.0, 0.0], 0.0)?.with_duration(60.0)?),
            rms_from_s: 30.0,
        },
        TableTrajectory {
            name: "eight",
            trajectory: Box::new(eight.with_duration(2.0 * lap)?),
            rms_from_s: lap,
        },
    ])
}

/// One row of the table: a model, with or without offset-free, on one trajectory and scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct TableRow {
    /// The controller's model.
    pub model: ModelKind,
    /// Whether the controller estimates disturbances.
    pub offset_free: bool,
    /// [`TableTrajectory::name`].
    pub trajectory: &'static str,
    /// [`Scenario::name`].
    pub scenario: String,
    /// RMS position error over the trajectory's window \[m\].
    pub rms_m: f64,
    /// Largest position error over the run \[m\].
    pub max_m: f64,
    /// Smallest and largest input applied.
    pub u_range: [f64; 2],
    /// Share of the steps with an input at one of its bounds.
    pub at_bound: f64,
    /// Largest plant current between samples \[A\].
    pub peak_current_a: f64,
    /// Steps that fell back to the feed-forward.
    pub fallbacks: usize,
}

/// Runs every scenario on every trajectory with `config` (its model and offset-free as set).
pub fn run_table(
    params: &RobotParams,
    config: &MpcConfig,
    trajectories: &[TableTrajectory],
    scenarios: &[Scenario],
) -> Result<Vec<TableRow>> {
    let mut rows = Vec::with_capacity(trajectories.len() * scenarios.len());
    let (lo, hi) = (config.u_min, config.u_max);
    let tol = 1e-9 * (hi - lo);
    for t in trajectories {
        for s in scenarios {
            let r = simulate(*params, config.clone(), &*t.trajectory, &s.options)?;
            let at_bound =
                r.u.iter()
                    .filter(|u| u.iter().any(|&v| v <= lo + tol || v >= hi - tol))
                    .count();
            rows.push(TableRow {
                model: config.model,
                offset_free: config.offset_free,
                trajectory: t.name,
                scenario: s.name.clone(),
                rms_m: rms_after(&r, t.rms_from_s),
                max_m: r.max_position_error(),
                u_range: [r.u_min(), r.u_max()],
                at_bound: at_bound as f64 / r.u.len().max(1) as f64,
                peak_current_a: r.peak_current_between_samples_a,
                fallbacks: r.fallback_steps(),
            });
        }
    }
    Ok(rows)
}
