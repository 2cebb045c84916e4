//! Sizes that cannot fit are refused by name before anything is allocated, and long runs stop
//! when their interrupt hook asks.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ddmpc::{
    simulate, simulate_with, Circle, Controller, Error, MpcConfig, RobotParams, SimulationOptions,
    MAX_SAMPLES,
};

fn endless() -> Circle {
    Circle::new(1.5, 1.5, [0.0, 0.0], 0.0)
        .unwrap()
        .with_duration(f64::INFINITY)
        .unwrap()
}

fn run(t_end: f64) -> Result<(), Error> {
    let options = SimulationOptions {
        t_end_s: Some(t_end),
        ..SimulationOptions::default()
    };
    simulate(
        RobotParams::default(),
        MpcConfig::default(),
        &endless(),
        &options,
    )
    .map(|_| ())
}

#[test]
fn a_run_too_long_to_log_is_refused_by_name() {
    // 1e12 s once asked for 80 TB and aborted; 1e18 overflowed the capacity; 1e300 saturated
    // the cast and ran 0 rows
    for t_end in [1e12, 1e18, 1e300, MAX_SAMPLES as f64 * 0.1] {
        let e = run(t_end).unwrap_err().to_string();
        assert!(e.contains("`t_end`") && e.contains("MAX_SAMPLES"), "{e}");
    }
}

#[test]
fn a_reference_range_too_long_is_refused_by_name() {
    let ctrl = Controller::new(RobotParams::default(), MpcConfig::default(), &endless()).unwrap();
    let e = ctrl.sample_reference(0, 1_000_000_000_000).unwrap_err();
    assert!(e.to_string().contains("`stop`"), "{e}");
    // the limit itself is a size, not a panic: just past it is refused, within it works
    assert!(ctrl.sample_reference(5, 6 + MAX_SAMPLES).is_err());
    assert_eq!(ctrl.sample_reference(5, 25).unwrap().end(), 25);
}

#[test]
fn the_interrupt_hook_stops_a_run_and_is_asked_every_interval() {
    let options = SimulationOptions {
        t_end_s: Some(1e5),
        ..SimulationOptions::default()
    };
    let mut calls = 0;
    let e = simulate_with(
        RobotParams::default(),
        MpcConfig::default(),
        &endless(),
        &options,
        &mut || {
            calls += 1;
            calls == 3
        },
    )
    .unwrap_err();
    let Error::Interrupted { step } = e else {
        panic!("{e}")
    };
    // three intervals of 50 ms, far short of the 10⁶ steps asked for
    assert_eq!(calls, 3);
    assert!(step > 0 && step < 1_000_000, "{step}");
}
