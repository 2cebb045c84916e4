//! Clarabel's solution of the controller's QP against a second solver: a dense ADMM written
//! here, run to high accuracy on the same data (`min ½xᵀPx + qᵀx  s.t.  Ax ≤ b`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ddmpc::internals;
use ddmpc::{Controller, ModelKind, MpcConfig, MpcSettings, PaperSCurve, RobotParams};
use nalgebra::{DMatrix, DVector};

fn admm(p: &DMatrix<f64>, q: &[f64], a: &DMatrix<f64>, b: &[f64]) -> DVector<f64> {
    let (m, n) = (a.nrows(), a.ncols());
    let (rho, sigma) = (1.0, 1e-6);
    let q = DVector::from_column_slice(q);
    let b = DVector::from_column_slice(b);
    let k = p + DMatrix::identity(n, n) * sigma + a.transpose() * a * rho;
    let chol = k.cholesky().expect("ADMM matrix is positive definite");
    let (mut x, mut z, mut y) = (DVector::zeros(n), DVector::zeros(m), DVector::zeros(m));
    for _ in 0..200_000 {
        let rhs = &x * sigma - &q + a.transpose() * (&z * rho - &y);
        x = chol.solve(&rhs);
        let ax = a * &x;
        z = (&ax + &y / rho).zip_map(&b, f64::min);
        y += (&ax - &z) * rho;
        let r_prim = (&ax - &z).amax();
        if r_prim < 1e-11 && (p * &x + &q + a.transpose() * &y).amax() < 1e-9 {
            break;
        }
    }
    x
}

#[test]
fn clarabel_agrees_with_an_independent_admm_on_active_constraints() {
    for model in [ModelKind::Paper, ModelKind::Exact] {
        let cfg = MpcConfig::new(MpcSettings {
            max_current: Some(4.0),
            u_max: 0.75,
            model,
            // Clarabel on every step: the fast path leaves the inspected QP data unfilled
            fast_path: false,
            ..Default::default()
        })
        .unwrap();
        let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap();
        let mut active_seen = 0;
        for (k, sg) in [
            (2, 1.0),
            (8, 1.0),
            (8, -1.0),
            (12, -1.0),
            (14, -1.0),
            (20, 1.0),
            (26, -1.0),
        ] {
            let r = ctrl.reference_state(k).unwrap();
            let (x, pose) = (&r[..4], &r[4..]);
            let s = [
                x[0] + 0.5 * sg,
                x[1] - 0.3 * sg,
                x[2] + 5.0 * sg,
                x[3] - 5.0 * sg,
                pose[0] + 0.2 * sg,
                pose[1] - 0.2 * sg,
                pose[2] + 0.1 * sg,
            ];
            ctrl.reset();
            let out = ctrl.step(k, &s).unwrap();
            assert!(out.status.is_solved());
            let (p, q, a, b) = internals::qp_data(&ctrl).dense();
            let x_admm = admm(&p, &q, &a, &b);
            let x_cl = DVector::from_column_slice(internals::qp_solution(&ctrl));
            let obj =
                |x: &DVector<f64>| 0.5 * x.dot(&(&p * x)) + DVector::from_column_slice(&q).dot(x);
            let (o_cl, o_admm) = (obj(&x_cl), obj(&x_admm));
            assert!(
                (o_cl - o_admm).abs() <= 1e-6 * (1.0 + o_admm.abs()),
                "{model:?} k = {k}: objective {o_cl} vs {o_admm}"
            );
            let n_u = 2 * ctrl.config().N;
            for i in 0..n_u {
                assert!(
                    (x_cl[i] - x_admm[i]).abs() < 1e-5,
                    "{model:?} k = {k}: U[{i}] {} vs {}",
                    x_cl[i],
                    x_admm[i]
                );
            }
            // constraints matter here: the unconstrained minimiser is elsewhere
            let x_free = -p
                .clone()
                .cholesky()
                .unwrap()
                .solve(&DVector::from_column_slice(&q));
            if (x_free.rows(0, n_u) - x_cl.rows(0, n_u)).amax() > 1e-3 {
                active_seen += 1;
            }
        }
        assert!(
            active_seen >= 2,
            "{model:?}: constraints active at {active_seen} steps; the check would be weak"
        );
    }
}
