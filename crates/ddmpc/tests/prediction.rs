//! LTV prediction (eq 24) against the incremental model (eq 23) simulated step by step, and
//! against the explicit products of the time-varying `M(k+j)`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{ClosedLoop, Rng};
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

/// What a closed loop builds one stage on from the step before (`S`, then `P`, `q`, `A`, `b`)
/// equals, bit for bit, a build from scratch on the same stages at the same measured state,
/// through consecutive steps, a repeated step, a jump and a path replaced mid-run.
#[test]
fn one_stage_on_equals_a_build_from_scratch_bit_for_bit() {
    use ddmpc::{Circle, ModelKind};
    let circle = Circle::new(1.5, 0.4, [0.0, 0.0], 0.0).unwrap();
    for (model, n, every_family) in [
        (ModelKind::Paper, 1, false),
        (ModelKind::Paper, 5, false),
        (ModelKind::Exact, 5, false),
        (ModelKind::Paper, 20, false),
        (ModelKind::Paper, 7, true),
        (ModelKind::Exact, 12, true),
    ] {
        // every family of rows: the currents between the samples, the wheel speeds and the
        // output bounds too (each side of a two-sided row steps on with its own side)
        let cfg = MpcConfig::new(MpcSettings {
            model,
            N: n,
            fast_path: false,
            max_current: Some(4.0),
            max_du: Some(0.05),
            current_limit_between_samples: every_family,
            intra_sample_points: 3,
            max_wheel_speed: every_family.then_some(60.0),
            output_min: if every_family {
                [-0.5, -2.0, f64::NEG_INFINITY]
            } else {
                [f64::NEG_INFINITY; 3]
            },
            output_max: if every_family {
                [3.0, 2.0, f64::INFINITY]
            } else {
                [f64::INFINITY; 3]
            },
            ..Default::default()
        })
        .unwrap();
        let mut lp = ClosedLoop::nominal(RobotParams::default(), &cfg, &PaperSCurve, 1e-4);
        lp.state[4] += 0.03;
        let steps: Vec<usize> = (0..12).chain([12, 12, 15]).chain(16..50).collect();
        let mut reused = 0;
        for (i, &k) in steps.iter().enumerate() {
            if k == 20 && steps[i - 1] != 20 {
                lp.ctrl.set_trajectory(&circle, 20).unwrap();
            }
            let before = internals::prediction(&lp.ctrl).and_then(|p| p.built_for());
            lp.step(k);
            let model_k = internals::model(&lp.ctrl);
            let pred = internals::prediction(&lp.ctrl).unwrap();
            if before.is_some_and(|(kb, rev)| kb + 1 == k && rev == model_k.revision()) {
                reused += 1;
            }
            let mut fresh = internals::Prediction::new(model_k.np(), n);
            fresh.build(model_k, k, internals::measured_xp(&lp.ctrl), &[]);
            let at = format!("{model:?} N = {n}, k = {k}");
            for j in 0..=n {
                let bits = |p: &internals::Prediction| -> Vec<u64> {
                    let mut v: Vec<u64> = p.f(j).iter().map(|x| x.to_bits()).collect();
                    for c in 0..2 * n {
                        v.extend(p.s_col(j, c).iter().map(|x| x.to_bits()));
                    }
                    v
                };
                assert_eq!(bits(pred), bits(&fresh), "{at}: block {j}");
            }
            let constraints = internals::constraints(&lp.ctrl);
            let mut qp = internals::CondensedQp::new(&cfg, constraints, model_k.pose_offset);
            qp.fill(&fresh, constraints, lp.ctrl.reference(), k);
            let (want, got) = (qp.data().dense(), internals::qp_data(&lp.ctrl).dense());
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(got.0.as_slice()), bits(want.0.as_slice()), "{at}: P");
            assert_eq!(bits(&got.1), bits(&want.1), "{at}: q");
            assert_eq!(bits(got.2.as_slice()), bits(want.2.as_slice()), "{at}: A");
            assert_eq!(bits(&got.3), bits(&want.3), "{at}: b");
        }
        // every step but the first, the repeat, the jump and the replacement went one stage on
        assert!(reused >= steps.len() - 5, "{model:?} N = {n}: {reused}");
    }
}
