#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! One constraint set, read by every form: for random robots, configs, states and increments,
//! the condensed QP's rows, the sparse QP's rows and the fast path's check (the set evaluated
//! directly on the predicted states) give the same values.

mod common;

use common::Rng;
use ddmpc::internals::{self, NU};
use ddmpc::{Controller, Formulation, ModelKind, MpcConfig, MpcSettings, PaperSCurve, Solver};
use nalgebra::DVector;

fn random_settings(rng: &mut Rng) -> MpcSettings {
    let on = |rng: &mut Rng| rng.uniform() < 0.6;
    let max_current = on(rng).then(|| rng.range(2.0, 6.0));
    MpcSettings {
        N: 1 + (rng.uniform() * 24.0) as usize,
        model: if on(rng) {
            ModelKind::Exact
        } else {
            ModelKind::Paper
        },
        max_current,
        current_limit_between_samples: max_current.is_some() && on(rng),
        intra_sample_points: 1 + (rng.uniform() * 5.0) as usize,
        max_du: on(rng).then(|| rng.range(0.02, 0.3)),
        max_wheel_speed: on(rng).then(|| rng.range(30.0, 120.0)),
        output_max: if on(rng) {
            [rng.range(0.5, 1.5), f64::INFINITY, rng.range(-1.0, 4.0)]
        } else {
            [f64::INFINITY; 3]
        },
        output_min: if on(rng) {
            [-1.5, rng.range(-6.0, 0.0), f64::NEG_INFINITY]
        } else {
            [f64::NEG_INFINITY; 3]
        },
        u_min: rng.range(0.0, 0.1),
        u_max: rng.range(0.9, 1.0),
        fast_path: false,
        ..Default::default()
    }
}

/// `A z − b` for the rows `rows` of a dense `(A, b)`.
fn row_values(
    a: &nalgebra::DMatrix<f64>,
    b: &[f64],
    z: &DVector<f64>,
    rows: std::ops::Range<usize>,
) -> Vec<f64> {
    let az = a * z;
    rows.map(|r| az[r] - b[r]).collect()
}

#[test]
fn every_form_and_the_fast_path_check_read_the_same_rows() {
    let mut rng = Rng(0x5eed_c0de);
    let mut cases = 0;
    let mut worst = 0.0f64;
    while cases < 40 {
        let params = rng.params();
        let settings = random_settings(&mut rng);
        let make = |formulation| {
            let cfg = MpcConfig::new(MpcSettings {
                formulation,
                solver: Solver::Clarabel,
                ..settings.clone()
            })
            .unwrap();
            Controller::new(params, cfg, &PaperSCurve)
        };
        // some random robots cannot follow the S-curve (unstable zero dynamics): skip them
        let (Ok(mut dense), Ok(mut sparse)) =
            (make(Formulation::Condensed), make(Formulation::Sparse))
        else {
            continue;
        };
        let n = settings.N;
        let k = (rng.uniform() * (dense.n_steps() as f64 - 1.0)) as usize;
        let at_k = dense.sample_reference(k, k + 1).unwrap();
        let (x, pose) = (at_k.x_d(k), at_k.pose(k));
        let state = [
            x[0] + rng.range(-1.0, 1.0),
            x[1] + rng.range(-1.0, 1.0),
            x[2] + rng.range(-10.0, 10.0),
            x[3] + rng.range(-10.0, 10.0),
            pose[0] + rng.range(-0.2, 0.2),
            pose[1] + rng.range(-0.2, 0.2),
            pose[2] + rng.range(-0.2, 0.2),
        ];
        dense.step(k, &state).unwrap();
        sparse.step(k, &state).unwrap();
        // the window the step read: samples k..k+N
        let r = dense.reference().clone();
        let constraints = internals::constraints(&dense);
        let m = constraints.len();
        let n_slack = constraints.n_slack();
        let pred = internals::prediction(&dense).unwrap();
        let np = pred.np;
        let (_, _, a_c, b_c) = internals::qp_data(&dense).dense();
        let sparse_data = internals::qp_data(&sparse);
        let (_, _, a_s, b_s) = sparse_data.dense();
        let n_eq = sparse_data.n_eq;
        assert_eq!(a_c.nrows(), m + n_slack);
        assert_eq!(a_s.nrows(), n_eq + m + n_slack);

        let du: Vec<f64> = (0..NU * n).map(|_| rng.range(-0.2, 0.2)).collect();
        let du_v = DVector::from_column_slice(&du);
        // x_p(j) = S_j U + F_j, eq (24)
        let xp = |j: usize| -> Vec<f64> {
            (0..np)
                .map(|row| {
                    pred.f(j)[row] + (0..NU * n).map(|c| pred.s(j, row, c) * du[c]).sum::<f64>()
                })
                .collect()
        };
        let mut z_c = du.clone();
        z_c.extend(std::iter::repeat_n(0.0, n_slack));
        let stride = NU + np;
        let mut z_s = vec![0.0; n * stride + n_slack];
        for j in 0..n {
            z_s[j * stride..j * stride + NU].copy_from_slice(&du[NU * j..NU * (j + 1)]);
            z_s[j * stride + NU..(j + 1) * stride].copy_from_slice(&xp(j + 1));
        }
        let (z_c, z_s) = (DVector::from_vec(z_c), DVector::from_vec(z_s));
        let cond = row_values(&a_c, &b_c, &z_c, 0..m);
        let spar = row_values(&a_s, &b_s, &z_s, n_eq..n_eq + m);
        // the stage models hold along the rollout, so the sparse equalities are satisfied
        let eq = row_values(&a_s, &b_s, &z_s, 0..n_eq);
        for (i, v) in eq.iter().enumerate() {
            assert!(v.abs() < 1e-10, "equality row {i}: residual {v}");
        }
        for row in 0..m {
            let j = constraints.stage(row);
            let du_j = if j < n {
                [du_v[NU * j], du_v[NU * j + 1]]
            } else {
                [0.0; 2]
            };
            let direct = constraints.violation(row, &r, k, &xp(j), du_j);
            let scale = 1.0 + direct.abs();
            for (form, v) in [("condensed", cond[row]), ("sparse", spar[row])] {
                let e = (v - direct).abs() / scale;
                worst = worst.max(e);
                assert!(
                    e < 1e-12,
                    "{form} row {row} ({}, stage {j}) of {settings:?}: {v} vs {direct}",
                    constraints.bounded(row).as_str()
                );
            }
        }
        cases += 1;
    }
    eprintln!("largest relative disagreement between forms: {worst:.1e}");
}
