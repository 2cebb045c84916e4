//! The paper scenario in closed loop on the nonlinear plant: the accuracy figures of the core
//! issue (an independent implementation reaches 0.0125 / 0.0188 m at N = 5, 0.0068 m at N = 20,
//! 0.035 m with a 4 A limit).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ddmpc::{
    simulate, MpcConfig, MpcSettings, PaperSCurve, RobotParams, SimulationOptions, SimulationResult,
};

fn run(cfg: MpcConfig) -> SimulationResult {
    simulate(
        RobotParams::default(),
        cfg,
        &PaperSCurve,
        &SimulationOptions::default(),
    )
    .unwrap()
}

fn assert_inputs_in_bounds(r: &SimulationResult, lo: f64, hi: f64) {
    for (k, u) in r.u.iter().enumerate() {
        assert!(
            u[0] >= lo && u[0] <= hi && u[1] >= lo && u[1] <= hi,
            "u[{k}] = {u:?}"
        );
    }
}

#[test]
fn paper_scenario_n5_tracks_within_2_cm_rms() {
    let r = run(MpcConfig::default());
    assert_eq!(r.t.len(), 32);
    assert!(r.status.iter().all(|s| s.is_solved()));
    assert_inputs_in_bounds(&r, 0.0, 1.0);
    let (rms, max) = (r.rms_position_error(), r.max_position_error());
    assert!(rms <= 0.02, "rms {rms}");
    assert!(max <= 0.03, "max {max}");
    // the feedback is doing something: the open-loop feed-forward alone drifts more
    assert!(rms > 1e-4);
}

#[test]
fn paper_scenario_n20_tracks_within_1_cm_rms() {
    let r = run(MpcConfig::new(MpcSettings {
        N: 20,
        ..Default::default()
    })
    .unwrap());
    assert_inputs_in_bounds(&r, 0.0, 1.0);
    assert!(
        r.rms_position_error() <= 0.01,
        "rms {}",
        r.rms_position_error()
    );
}

#[test]
fn a_4a_current_limit_holds_at_the_samples() {
    let free = run(MpcConfig::default());
    assert!(
        free.peak_current_at_samples_a() > 4.2,
        "the limit must be active: {}",
        free.peak_current_at_samples_a()
    );
    let r = run(MpcConfig::new(MpcSettings {
        max_current: Some(4.0),
        ..Default::default()
    })
    .unwrap());
    assert_inputs_in_bounds(&r, 0.0, 1.0);
    let i_max = r.peak_current_at_samples_a();
    assert!(i_max <= 4.04, "sampled current {i_max}");
    assert!(
        r.rms_position_error() <= 0.06,
        "rms {}",
        r.rms_position_error()
    );
    // between the samples the limit is not imposed by this formulation
    assert!(r.peak_current_between_samples_a >= i_max);
}

#[test]
fn tighter_input_bounds_are_respected() {
    let r = run(MpcConfig::new(MpcSettings {
        u_min: 0.15,
        u_max: 0.8,
        ..Default::default()
    })
    .unwrap());
    assert_inputs_in_bounds(&r, 0.15, 0.8);
    assert!(
        r.u_max() > 0.79,
        "upper bound should be active: {}",
        r.u_max()
    );
}
