//! Physical limits beyond the paper: currents between samples, voltage rate, wheel speeds.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ddmpc::{
    simulate, ModelKind, MpcConfig, MpcSettings, PaperSCurve, RobotParams, SimulationOptions,
    SimulationResult,
};

fn run(cfg: MpcConfig) -> SimulationResult {
    simulate(
        RobotParams::default(),
        cfg,
        &PaperSCurve,
        &SimulationOptions {
            plant_substep_s: 1e-4,
            ..Default::default()
        },
    )
    .unwrap()
}

#[test]
fn current_limit_between_samples_holds_on_the_plant_grid() {
    for model in [ModelKind::Paper, ModelKind::Exact] {
        let at_samples = run(MpcConfig::new(MpcSettings {
            max_current: Some(4.0),
            model,
            ..Default::default()
        })
        .unwrap());
        // the sample-instant limit lets the current overshoot in between
        assert!(
            at_samples.peak_current_between_samples_a > 4.3,
            "{model:?}: {}",
            at_samples.peak_current_between_samples_a
        );
        let r = run(MpcConfig::new(MpcSettings {
            max_current: Some(4.0),
            current_limit_between_samples: true,
            model,
            ..Default::default()
        })
        .unwrap());
        assert!(
            r.peak_current_between_samples_a <= 4.04,
            "{model:?}: {}",
            r.peak_current_between_samples_a
        );
        assert!(r.u_min() >= 0.0 && r.u_max() <= 1.0);
        assert!(
            r.rms_position_error() < 0.3,
            "{model:?}: {}",
            r.rms_position_error()
        );
    }
}

#[test]
fn voltage_rate_limit_is_active_and_respected() {
    let free = run(MpcConfig::default());
    let rate = |r: &SimulationResult| {
        r.u.windows(2)
            .map(|w| (w[1][0] - w[0][0]).abs().max((w[1][1] - w[0][1]).abs()))
            .fold(0.0, f64::max)
    };
    let d_free = rate(&free);
    let limit = 0.5 * d_free;
    let r = run(MpcConfig::new(MpcSettings {
        max_du: Some(limit),
        ..Default::default()
    })
    .unwrap());
    let d = rate(&r);
    assert!(d <= limit + 1e-9, "max |Δu| {d} > {limit}");
    assert!(
        d > 0.95 * limit,
        "the limit should be active: {d} vs {limit}"
    );
    assert!(r.u_min() >= 0.0 && r.u_max() <= 1.0);
}

#[test]
fn wheel_speed_limit_is_active_and_respected() {
    let free = run(MpcConfig::default());
    let w_max = |r: &SimulationResult| {
        r.state
            .iter()
            .map(|s| s[2].abs().max(s[3].abs()))
            .fold(0.0, f64::max)
    };
    let w_free = w_max(&free);
    let limit = 0.9 * w_free;
    let r = run(MpcConfig::new(MpcSettings {
        max_wheel_speed: Some(limit),
        ..Default::default()
    })
    .unwrap());
    let w = w_max(&r);
    assert!(w <= limit * 1.01, "wheel speed {w} > {limit}");
    assert!(
        w > 0.97 * limit,
        "the limit should be active: {w} vs {limit}"
    );
}
