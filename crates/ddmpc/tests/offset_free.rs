//! Offset-free tracking and estimation against the real nonlinear plant with perturbed
//! parameters and loads (the controller stays nominal).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ddmpc::internals::{self, Disturbance};
use ddmpc::robustness::{offset_free_scenarios, rms_after, scaled_params};
use ddmpc::{
    simulate, Circle, Controller, FigureEight, Measured, ModelKind, MpcConfig, MpcSettings,
    PaperSCurve, RobotParams, SimulationOptions, Trajectory,
};

fn cfg(offset_free: bool, measured: Measured) -> MpcConfig {
    MpcConfig::new(MpcSettings {
        model: ModelKind::Exact,
        offset_free,
        measured,
        ..Default::default()
    })
    .unwrap()
}

#[test]
fn the_rank_check_rejects_disturbances_that_cannot_be_offset_free() {
    let p = RobotParams::default();
    let ctrl = Controller::new(p, cfg(true, Measured::NoCurrents), &PaperSCurve).unwrap();
    // torques and voltages are not told apart by the wheel speeds: 7 disturbances, 5 outputs
    let all = internals::default_disturbances(true, Measured::Full);
    let e = internals::estimator_for(&ctrl, all)
        .unwrap_err()
        .to_string();
    assert!(e.contains("rank") && e.contains("offset_free"), "{e}");
    // the same disturbance twice is not detectable either
    let twice = vec![Disturbance::Voltage(0), Disturbance::Voltage(0)];
    let e = internals::estimator_for(&ctrl, twice)
        .unwrap_err()
        .to_string();
    assert!(e.contains("voltage_L, voltage_L"), "{e}");
    // the default choice passes
    let ok = internals::default_disturbances(true, Measured::NoCurrents);
    assert!(internals::estimator_for(&ctrl, ok).is_ok());
}

#[test]
fn a_bad_measurement_is_named_and_leaves_the_estimate_as_it_was() {
    let p = RobotParams::default();
    let mut a = Controller::new(p, cfg(true, Measured::NoCurrents), &PaperSCurve).unwrap();
    let mut b = Controller::new(p, cfg(true, Measured::NoCurrents), &PaperSCurve).unwrap();
    let y = |c: &Controller, k: usize| {
        let s = c.reference_state(k).unwrap();
        vec![s[2], s[3], s[4], s[5], s[6]]
    };
    for k in 0..3 {
        let yk = y(&a, k);
        assert_eq!(a.step(k, &yk).unwrap().u, b.step(k, &yk).unwrap().u);
    }
    let before = a.step(2, &y(&a, 2)).unwrap().estimate;
    let good = y(&a, 3);
    let full = [0.0; 7];
    let e = a.step(3, &full).unwrap_err().to_string();
    assert!(
        e.contains("`state` has shape 7") && e.contains("no_currents"),
        "{e}"
    );
    let mut nan = good.clone();
    nan[2] = f64::NAN;
    let e = a.step(3, &nan).unwrap_err().to_string();
    assert!(e.contains("`state[2] (x)` = NaN"), "{e}");
    let est = internals::estimator(&a).unwrap().estimate(a.reference(), 2);
    assert_eq!(Some(est), before);
    let (oa, ob) = (a.step(3, &good).unwrap(), b.step(3, &good).unwrap());
    assert_eq!(oa.u, ob.u);
    assert_eq!(oa.estimate, ob.estimate);
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "eight 60 s closed loops: scripts/check.sh runs this file in release"
)]
fn the_circle_has_no_standing_error_under_model_error_and_load() {
    // targets ≤ 2 mm; asserted with margin at 1 mm over the last 30 s of 60 s
    let p = RobotParams::default();
    let circle = Circle::new(1.0, 0.5, [0.0, 0.0], 0.0)
        .unwrap()
        .with_duration(60.0)
        .unwrap();
    let scenarios = offset_free_scenarios(&p);
    for s in &scenarios[1..5] {
        let off = simulate(p, cfg(false, Measured::Full), &circle, &s.options).unwrap();
        let on = simulate(p, cfg(true, Measured::Full), &circle, &s.options).unwrap();
        let (e_off, e_on) = (rms_after(&off, 30.0), rms_after(&on, 30.0));
        assert!(e_on < 1e-3, "{}: {e_on}", s.name);
        assert!(e_off > 50.0 * e_on, "{}: {e_off} vs {e_on}", s.name);
        assert_eq!(on.fallback_steps(), 0, "{}", s.name);
        assert!(on.u_min() >= 0.0 && on.u_max() <= 1.0, "{}", s.name);
    }
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "three-lap closed loops: scripts/check.sh runs this file in release"
)]
fn the_figure_eight_error_halves_over_a_steady_lap() {
    // the eight's speed and turn rate change all the time, so the plant error acts as a
    // varying disturbance: measured over the third lap, once the estimate has settled
    let p = RobotParams::default();
    let lap = FigureEight::new(2.0, 0.8).unwrap().duration_s();
    let eights = FigureEight::new(2.0, 0.8)
        .unwrap()
        .with_duration(3.0 * lap)
        .unwrap();
    for s in &offset_free_scenarios(&p)[1..4] {
        let off = simulate(p, cfg(false, Measured::Full), &eights, &s.options).unwrap();
        let on = simulate(p, cfg(true, Measured::Full), &eights, &s.options).unwrap();
        let (e_off, e_on) = (rms_after(&off, 2.0 * lap), rms_after(&on, 2.0 * lap));
        assert!(e_on < 0.45 * e_off, "{}: {e_on} vs {e_off}", s.name);
        assert_eq!(on.fallback_steps(), 0, "{}", s.name);
        assert!(on.u_min() >= 0.0 && on.u_max() <= 1.0, "{}", s.name);
    }
}

#[test]
fn the_s_curve_error_halves_and_estimation_without_currents_keeps_up() {
    let p = RobotParams::default();
    for factor in [1.2, 0.8] {
        let o = SimulationOptions {
            plant_params: Some(scaled_params(&p, factor)),
            ..Default::default()
        };
        let off = simulate(p, cfg(false, Measured::Full), &PaperSCurve, &o).unwrap();
        let on = simulate(p, cfg(true, Measured::Full), &PaperSCurve, &o).unwrap();
        let (e_off, e_on) = (off.rms_position_error(), on.rms_position_error());
        assert!(e_on < 0.5 * e_off, "{factor}: {e_on} vs {e_off}");
        assert_eq!(on.fallback_steps(), 0);
        assert!(on.u_min() >= 0.0 && on.u_max() <= 1.0);
    }
    let o = SimulationOptions::default();
    let paper = simulate(p, cfg(false, Measured::Full), &PaperSCurve, &o).unwrap();
    let full = simulate(p, cfg(true, Measured::Full), &PaperSCurve, &o).unwrap();
    let blind = simulate(p, cfg(true, Measured::NoCurrents), &PaperSCurve, &o).unwrap();
    let (e0, e1, e2) = (
        paper.rms_position_error(),
        full.rms_position_error(),
        blind.rms_position_error(),
    );
    assert!(e1 <= 1.05 * e0, "nominal: {e1} vs {e0}");
    assert!(e2 <= 1.3 * e1, "no currents: {e2} vs {e1}");
    assert_eq!(blind.fallback_steps(), 0);
}
