//! LTV prediction (eq 24) against the incremental model (eq 23) simulated step by step, and
//! against the explicit products of the time-varying `M(k+j)`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::Rng;
use ddmpc::internals;
use ddmpc::{Controller, MpcConfig, MpcSettings, PaperSCurve, RobotParams};
use nalgebra::{DMatrix, DVector};

fn controller(n: usize) -> Controller {
    let cfg = MpcConfig::new(MpcSettings {
        N: n,
        // the fast path skips the condensed build this test inspects
        fast_path: false,
        ..Default::default()
    })
    .unwrap();
    Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap()
}

#[test]
fn g_and_f_match_step_by_step_simulation_for_random_increments() {
    let mut rng = Rng(5);
    for n in [1, 5, 12] {
        let mut ctrl = controller(n);
        for k in [0, 3, 17] {
            let state = [0.5, 1.0, 40.0, 60.0, 0.1, 4.9, 0.2];
            ctrl.step(k, &state).unwrap();
            let model = internals::model(&ctrl);
            let pred = internals::prediction(&ctrl).unwrap();
            let np = model.np();
            let xp0 = DVector::from_column_slice(pred.f(0));
            let (g, f) = pred.output_matrices(model.pose_offset);
            for _ in 0..5 {
                let u = DVector::from_fn(2 * n, |_, _| rng.range(-0.2, 0.2));
                let y = &g * &u + &f;
                let mut x = xp0.clone();
                for j in 0..n {
                    let (m, p, o) = model.incremental_matrices(k + j);
                    x = &m * &x + &p * u.rows(2 * j, 2);
                    let yj = &o * &x;
                    for r in 0..3 {
                        let e = (yj[r] - y[3 * j + r]).abs();
                        assert!(
                            e < 1e-11 * (1.0 + yj[r].abs()),
                            "N = {n}, k = {k}, j = {j}: {e}"
                        );
                    }
                }
                assert_eq!(x.len(), np);
            }
        }
    }
}

#[test]
fn g_blocks_are_products_of_the_time_varying_m() {
    let n = 6;
    let mut ctrl = controller(n);
    let k = 9;
    ctrl.step(k, &[0.0, 0.0, 50.0, 50.0, 0.0, 5.0, 0.0])
        .unwrap();
    let model = internals::model(&ctrl);
    let (g, f) = internals::prediction(&ctrl)
        .unwrap()
        .output_matrices(model.pose_offset);
    let xp0 = DVector::from_column_slice(internals::prediction(&ctrl).unwrap().f(0));
    let np = model.np();
    for j in 1..=n {
        let (_, _, o) = model.incremental_matrices(k);
        // f_j = O M(k+j−1)…M(k) x_p
        let mut phi = DMatrix::<f64>::identity(np, np);
        for s in 0..j {
            phi = &model.incremental_matrices(k + s).0 * phi;
        }
        let fj = &o * &phi * &xp0;
        for r in 0..3 {
            assert!((fj[r] - f[3 * (j - 1) + r]).abs() < 1e-11 * (1.0 + fj[r].abs()));
        }
        // G(j, s) = O M(k+j−1)…M(k+s+1) P(k+s)
        for s in 0..j {
            let mut blk = model.incremental_matrices(k + s).1.clone();
            for q in s + 1..j {
                blk = &model.incremental_matrices(k + q).0 * blk;
            }
            let gjs = &o * blk;
            for r in 0..3 {
                for c in 0..2 {
                    let a = g[(3 * (j - 1) + r, 2 * s + c)];
                    assert!(
                        (gjs[(r, c)] - a).abs() < 1e-11 * (1.0 + a.abs()),
                        "G({j},{s})"
                    );
                }
            }
        }
        // causality: no dependence on later increments
        for s in j..n {
            for r in 0..3 {
                assert_eq!(g[(3 * (j - 1) + r, 2 * s)], 0.0);
            }
        }
    }
}
