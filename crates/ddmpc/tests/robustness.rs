//! Model error, initial offset and noise: every applied input stays inside its bounds, the
//! run stays finite, and the errors are those the README reports (bounded, not diverging).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ddmpc::robustness::{run_scenarios, scaled_params, standard_scenarios};
use ddmpc::{
    simulate, ModelKind, MpcConfig, MpcSettings, PaperSCurve, RobotParams, SimulationOptions,
};

#[test]
fn perturbed_runs_keep_inputs_in_bounds_and_errors_bounded() {
    let p = RobotParams::default();
    // the README's table: each model without and with offset-free tracking
    for (model, offset_free) in [
        (ModelKind::Paper, false),
        (ModelKind::Paper, true),
        (ModelKind::Exact, false),
        (ModelKind::Exact, true),
    ] {
        let cfg = MpcConfig::new(MpcSettings {
            model,
            offset_free,
            ..Default::default()
        })
        .unwrap();
        let runs = run_scenarios(&p, &cfg, &PaperSCurve, &standard_scenarios(&p)).unwrap();
        assert_eq!(runs.len(), 7);
        for (name, r) in &runs {
            assert!(
                r.u_min() >= 0.0 && r.u_max() <= 1.0,
                "{model:?} offset_free={offset_free} {name}: u in [{}, {}]",
                r.u_min(),
                r.u_max()
            );
            assert!(
                r.state.iter().flatten().all(|v| v.is_finite()),
                "{model:?} offset_free={offset_free} {name}"
            );
            assert!(
                r.rms_position_error() < 2.0,
                "{model:?} offset_free={offset_free} {name}: {}",
                r.rms_position_error()
            );
            assert_eq!(
                r.fallback_steps(),
                0,
                "{model:?} offset_free={offset_free} {name}"
            );
        }
        // perturbation costs accuracy relative to the nominal run
        let nominal = runs[0].1.rms_position_error();
        assert!(runs[1..]
            .iter()
            .all(|(_, r)| r.rms_position_error() > nominal));
    }
}

#[test]
fn an_initial_offset_is_reduced_by_the_end() {
    let p = RobotParams::default();
    let o = SimulationOptions {
        initial_offset: [0.3, 0.0, 0.3],
        ..Default::default()
    };
    let cfg = MpcConfig::new(MpcSettings {
        model: ModelKind::Exact,
        ..Default::default()
    })
    .unwrap();
    let r = simulate(p, cfg, &PaperSCurve, &o).unwrap();
    let err = |k: usize| {
        let (s, q) = (r.state[k], r.reference[k]);
        ((s[4] - q[0]).powi(2) + (s[5] - q[1]).powi(2)).sqrt()
    };
    let last = r.state.len() - 1;
    assert!((err(0) - 0.3).abs() < 1e-12);
    assert!(
        err(last) < 0.5 * err(0),
        "final error {} from {}",
        err(last),
        err(0)
    );
}

#[test]
fn scaled_params_scale_every_field() {
    let p = RobotParams::default();
    let q = scaled_params(&p, 1.2);
    for ((_, a), (_, b)) in p.values().into_iter().zip(q.values()) {
        assert!((b - 1.2 * a).abs() <= 1e-15 * a.abs().max(1.0));
    }
}
