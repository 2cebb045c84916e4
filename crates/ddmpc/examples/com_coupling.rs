//! The robot with its centre of mass ahead of the axle (`com_coupling` in the plant): each
//! model without and with offset-free, leaving the terms out of the controller or modelling
//! them. Prints RMS position errors [m], the feed-forward's input range, the median step, and
//! the S-curve under a 4 A current limit (RMS and the peak current at the samples).
//!
//! `cargo run --release --example com_coupling`

mod cli;
mod out;

use ddmpc::internals::median;
use ddmpc::{
    internals, simulate, Circle, FigureEight, ModelKind, MpcConfig, MpcSettings, PaperSCurve,
    RobotParams, SimulationOptions, Trajectory,
};

const USAGE: &str = "cargo run --release --example com_coupling
The robot with its centre of mass ahead of the axle: tracking errors without and with the terms.";

fn main() -> ddmpc::Result<()> {
    cli::args(USAGE, &[], &[], 0);
    let plant = RobotParams {
        com_coupling: true,
        ..Default::default()
    };
    let circle = Circle::new(1.0, 0.5, [0.0, 0.0], 0.0)?.with_duration(20.0)?;
    let eight = FigureEight::new(2.0, 0.8)?;
    let trajs: [(&str, &dyn Trajectory); 3] = [
        ("S-curve", &PaperSCurve),
        ("circle, 20 s", &circle),
        ("figure eight", &eight),
    ];
    out::say!(
        "| trajectory | N | model | offset-free | terms left out | modelled | step p50 [µs] |"
    );
    out::say!("|---|---|---|---|---|---|---|");
    for (name, traj) in trajs {
        for n in [5, 20] {
            for model in [ModelKind::Paper, ModelKind::Exact] {
                for offset_free in [false, true] {
                    let cfg = MpcConfig::new(MpcSettings {
                        N: n,
                        model,
                        offset_free,
                        ..Default::default()
                    })?;
                    let opts = SimulationOptions {
                        plant_params: Some(plant),
                        ..Default::default()
                    };
                    let without = simulate(RobotParams::default(), cfg.clone(), traj, &opts)?;
                    let with = simulate(plant, cfg, traj, &opts)?;
                    out::say!(
                        "| {name} | {n} | {model:?} | {offset_free} | {:.4} | {:.4} | {:.1} ({:.1}) |",
                        without.rms_position_error(),
                        with.rms_position_error(),
                        median(&with.step_time_us),
                        median(&without.step_time_us),
                    );
                }
            }
        }
        // the input the coupled robot needs to follow the path exactly
        let cfg = MpcConfig::default();
        let samples = (traj.duration_s() / cfg.T) as usize;
        let (r, _) = internals::precomputed(&plant, &cfg, traj, samples)?;
        let (lo, hi) = (0..samples - 1)
            .flat_map(|k| [r.u_d(k)[0], r.u_d(k)[1]])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), u| {
                (lo.min(u), hi.max(u))
            });
        out::say!("| {name}: feed-forward of the coupled robot in [{lo:.4}, {hi:.4}] |");
    }
    out::say!("");
    out::say!(
        "| S-curve, 4 A | model | offset-free | terms left out: RMS [m], peak [A] | modelled |"
    );
    out::say!("|---|---|---|---|---|");
    for model in [ModelKind::Paper, ModelKind::Exact] {
        for offset_free in [false, true] {
            let cfg = MpcConfig::new(MpcSettings {
                model,
                offset_free,
                max_current: Some(4.0),
                ..Default::default()
            })?;
            let opts = SimulationOptions {
                plant_params: Some(plant),
                ..Default::default()
            };
            let without = simulate(RobotParams::default(), cfg.clone(), &PaperSCurve, &opts)?;
            let with = simulate(plant, cfg, &PaperSCurve, &opts)?;
            out::say!(
                "| | {model:?} | {offset_free} | {:.3}, {:.3} | {:.3}, {:.3} |",
                without.rms_position_error(),
                without.peak_current_at_samples_a(),
                with.rms_position_error(),
                with.peak_current_at_samples_a(),
            );
        }
    }
    Ok(())
}
