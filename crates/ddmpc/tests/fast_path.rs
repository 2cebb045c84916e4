//! The Riccati fast path: its sequence is the unconstrained minimiser of the condensed QP
//! (solved here by a dense Cholesky of the QP's own P, q), it is used only when that minimiser
//! is feasible, and closed loops with and without it agree.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ddmpc::internals::{self, RiccatiPath};
use ddmpc::{
    simulate, Controller, ModelKind, MpcConfig, MpcSettings, PaperSCurve, RobotParams,
    SimulationOptions, SolvePath,
};
use nalgebra::DVector;

#[test]
fn riccati_equals_the_dense_unconstrained_minimiser() {
    for model in [ModelKind::Paper, ModelKind::Exact] {
        for n in [1, 5, 17, 30, 40, 50] {
            let cfg = MpcConfig::new(MpcSettings {
                N: n,
                model,
                fast_path: false,
                formulation: ddmpc::Formulation::Condensed,
                ..Default::default()
            })
            .unwrap();
            let mut ctrl =
                Controller::new(RobotParams::default(), cfg.clone(), &PaperSCurve).unwrap();
            let mut fast = RiccatiPath::new(&cfg, internals::model(&ctrl));
            for k in [0, 6, 13] {
                let r = ctrl.reference_state(k).unwrap();
                let (x, q) = (&r[..4], &r[4..]);
                let s = [
                    x[0] + 0.2,
                    x[1] - 0.1,
                    x[2] + 2.0,
                    x[3] - 1.0,
                    q[0] + 0.03,
                    q[1] - 0.02,
                    q[2] + 0.02,
                ];
                ctrl.reset();
                ctrl.step(k, &s).unwrap();
                let xp0 = internals::prediction(&ctrl).unwrap().f(0).to_vec();
                let (p, q, _, _) = internals::qp_data(&ctrl).dense();
                let nu = 2 * n;
                let puu = p.view((0, 0), (nu, nu)).into_owned();
                let u_dense = -puu
                    .cholesky()
                    .unwrap()
                    .solve(&DVector::from_column_slice(&q[..nu]));
                // accept or not, the recursion's sequence is computed
                let _ = fast.solve(&internals::StepData {
                    model: internals::model(&ctrl),
                    constraints: internals::constraints(&ctrl),
                    reference: ctrl.reference(),
                    k,
                    xp0: &xp0,
                    extra_affine: &[],
                });
                let u_ric = fast.increments();
                for i in 0..nu {
                    assert!(
                        (u_ric[i] - u_dense[i]).abs() < 1e-9 * (1.0 + u_dense[i].abs()),
                        "{model:?} N = {n} k = {k} U[{i}]: {} vs {}",
                        u_ric[i],
                        u_dense[i]
                    );
                }
            }
        }
    }
}

#[test]
fn closed_loops_with_and_without_the_fast_path_agree() {
    for cfg in [
        MpcConfig::default(),
        MpcConfig::new(MpcSettings {
            N: 20,
            ..Default::default()
        })
        .unwrap(),
        // long horizons, past the active set's first iterate: an unsymmetrised Riccati
        // recursion drifted here (1e-2 at N = 50)
        MpcConfig::new(MpcSettings {
            N: 70,
            ..Default::default()
        })
        .unwrap(),
        MpcConfig::new(MpcSettings {
            N: 65,
            model: ModelKind::Exact,
            ..Default::default()
        })
        .unwrap(),
        MpcConfig::new(MpcSettings {
            max_current: Some(4.0),
            ..Default::default()
        })
        .unwrap(),
        MpcConfig::new(MpcSettings {
            u_max: 0.8,
            model: ModelKind::Exact,
            ..Default::default()
        })
        .unwrap(),
    ] {
        let run = |fast_path: bool| {
            simulate(
                RobotParams::default(),
                MpcConfig::new(MpcSettings {
                    fast_path,
                    ..cfg.settings().clone()
                })
                .unwrap(),
                &PaperSCurve,
                &SimulationOptions::default(),
            )
            .unwrap()
        };
        let (a, b) = (run(true), run(false));
        for (ua, ub) in a.u.iter().zip(&b.u) {
            assert!(
                (ua[0] - ub[0]).abs() < 1e-6 && (ua[1] - ub[1]).abs() < 1e-6,
                "{ua:?} vs {ub:?}"
            );
        }
        assert!((a.rms_position_error() - b.rms_position_error()).abs() < 1e-6);
    }
}

#[test]
fn active_constraints_go_to_the_qp_solver() {
    let mut ctrl = Controller::new(
        RobotParams::default(),
        MpcConfig::new(MpcSettings {
            u_max: 0.8,
            ..Default::default()
        })
        .unwrap(),
        &PaperSCurve,
    )
    .unwrap();
    let mut paths = Vec::new();
    for k in 0..ctrl.n_steps() {
        let r = ctrl.reference_state(k).unwrap();
        let (x, q) = (&r[..4], &r[4..]);
        let out = ctrl
            .step(k, &[x[0], x[1], x[2], x[3], q[0], q[1], q[2]])
            .unwrap();
        assert!(out.u[0] <= 0.8 && out.u[1] <= 0.8);
        match out.path {
            SolvePath::Unconstrained => assert_eq!(out.iterations, 0),
            // a right warm start (the last set, one stage on) needs no iteration
            SolvePath::ActiveSet => {}
            _ => assert!(out.iterations > 0),
        }
        paths.push(out.path);
    }
    // the feed-forward exceeds 0.8 around the S's bends: those steps need the QP (the
    // active set at this horizon, with no Clarabel fallback)
    assert!(paths.contains(&SolvePath::ActiveSet));
    assert!(!paths.contains(&SolvePath::Condensed));
    assert!(paths.contains(&SolvePath::Unconstrained));
}
