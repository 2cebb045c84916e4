#![allow(clippy::unwrap_used)] // a test fails loudly on an unexpected error
//! The sparse formulation solves the condensed QP's problem: the same control at every step of
//! the closed loop (to the interior-point tolerance), with and without soft constraints.

use ddmpc::internals;
use ddmpc::{
    simulate, Controller, Formulation, ModelKind, MpcConfig, MpcSettings, PaperSCurve, RobotParams,
    SimulationOptions, Solver,
};

fn same_control_on_the_same_states(cfg: MpcConfig, tol: f64) {
    let params = RobotParams::default();
    let run = simulate(
        params,
        MpcConfig::new(MpcSettings {
            formulation: Formulation::Condensed,
            ..cfg.settings().clone()
        })
        .unwrap(),
        &PaperSCurve,
        &SimulationOptions::default(),
    )
    .unwrap();
    let with = |formulation| {
        Controller::new(
            params,
            MpcConfig::new(MpcSettings {
                formulation,
                solver: Solver::Clarabel,
                // both must solve their QP, not take the unconstrained shortcut
                fast_path: false,
                ..cfg.settings().clone()
            })
            .unwrap(),
            &PaperSCurve,
        )
        .unwrap()
    };
    let (mut dense, mut sparse) = (with(Formulation::Condensed), with(Formulation::Sparse));
    assert!(internals::is_sparse(&sparse) && !internals::is_sparse(&dense));
    let mut worst = 0.0f64;
    for (k, state) in run.state.iter().enumerate() {
        let a = dense.step(k, state).unwrap();
        let b = sparse.step(k, state).unwrap();
        assert!(
            a.status.is_solved() && b.status.is_solved(),
            "k = {k}: {:?} {:?} {}",
            a.status,
            b.status,
            b.iterations
        );
        for i in 0..2 {
            worst = worst.max((a.u[i] - b.u[i]).abs());
        }
    }
    eprintln!(
        "N = {}: largest |u_condensed − u_sparse| = {worst:.2e}",
        cfg.N
    );
    assert!(worst < tol, "N = {}: {worst}", cfg.N);
}

#[test]
fn paper_scenario_same_control() {
    for n in [1, 5, 20, 50] {
        same_control_on_the_same_states(
            MpcConfig::new(MpcSettings {
                N: n,
                ..Default::default()
            })
            .unwrap(),
            1e-7,
        );
    }
}

/// With active soft limits the exact-penalty optimum is flat along the slacks (their quadratic
/// weight is 1e-6), so the two interior-point runs stop ~1e-5 apart in `u`.
const SOFT_TOL: f64 = 1e-4;

#[test]
fn soft_limits_rate_bound_and_exact_model_same_control() {
    same_control_on_the_same_states(
        MpcConfig::new(MpcSettings {
            N: 10,
            max_current: Some(4.0),
            current_limit_between_samples: true,
            max_du: Some(0.3),
            max_wheel_speed: Some(200.0),
            output_min: [-1.5, -6.0, f64::NEG_INFINITY],
            output_max: [1.5, 6.0, f64::INFINITY],
            ..Default::default()
        })
        .unwrap(),
        SOFT_TOL,
    );
    same_control_on_the_same_states(
        MpcConfig::new(MpcSettings {
            N: 8,
            model: ModelKind::Exact,
            max_current: Some(4.0),
            ..Default::default()
        })
        .unwrap(),
        SOFT_TOL,
    );
}

#[test]
fn auto_picks_by_horizon() {
    let at = |n| {
        let cfg = MpcConfig::new(MpcSettings {
            N: n,
            solver: Solver::Clarabel,
            ..Default::default()
        })
        .unwrap();
        internals::is_sparse(&Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap())
    };
    let from = Formulation::SPARSE_FROM_HORIZON;
    assert!(!at(from - 1) && at(from));
    assert_eq!(Formulation::parse("sparse"), Ok(Formulation::Sparse));
    assert!(Formulation::parse("dense").is_err());
}
