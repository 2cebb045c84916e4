//! The exact model against central differences of the nonlinear plant, and its closed-loop
//! figures (an independent implementation: 0.00085 m at N = 5, 0.00048 m at N = 20).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use ddmpc::{
    simulate, ModelKind, MpcConfig, MpcSettings, PaperSCurve, RobotParams, SimulationOptions,
};

fn exact_cfg(n: usize) -> MpcConfig {
    MpcConfig::new(MpcSettings {
        N: n,
        model: ModelKind::Exact,
        ..Default::default()
    })
    .unwrap()
}

#[test]
fn stage_matrices_and_drift_match_the_nonlinear_plant() {
    let p = RobotParams::default();
    let worst = common::stages_against_plant(&p, &exact_cfg(5), &PaperSCurve, &[0, 7, 15, 30]);
    assert!(worst <= 1.0, "worst entry at {worst} of its tolerance");
}

#[test]
fn exact_model_tracks_below_a_millimetre() {
    let r5 = simulate(
        RobotParams::default(),
        exact_cfg(5),
        &PaperSCurve,
        &SimulationOptions::default(),
    )
    .unwrap();
    assert!(
        r5.rms_position_error() <= 0.001,
        "N = 5: {}",
        r5.rms_position_error()
    );
    let r20 = simulate(
        RobotParams::default(),
        exact_cfg(20),
        &PaperSCurve,
        &SimulationOptions::default(),
    )
    .unwrap();
    assert!(
        r20.rms_position_error() <= 0.0006,
        "N = 20: {}",
        r20.rms_position_error()
    );
    for r in [&r5, &r20] {
        assert!(r.u_min() >= 0.0 && r.u_max() <= 1.0);
        assert_eq!(r.fallback_steps(), 0);
    }
    let paper = simulate(
        RobotParams::default(),
        MpcConfig::default(),
        &PaperSCurve,
        &SimulationOptions::default(),
    )
    .unwrap();
    assert!(paper.rms_position_error() > 5.0 * r5.rms_position_error());
}
