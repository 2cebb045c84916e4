//! The closing check's shortcut past a second scan of the rows.

use nalgebra::{DMatrix, DVector};

use super::super::*;
use super::{random_pd, set_dense, Rng};

/// The closing check's shortcut (`moved_within`) is sound: a move of the iterate it accepts
/// leaves every inactive row within half the tolerance, the move that changes a row the most
/// per unit of `‖D Δx‖` included, and a move past its bound is not accepted. The Hessian's
/// diagonal spans 1e-4 … 1e4, so `D` is far from the identity both ways.
#[test]
fn a_refresh_is_accepted_without_a_scan_only_when_no_row_can_become_violated() {
    let mut rng = Rng(29);
    let tol = ActiveSetSettings::default().primal_tolerance;
    for trial in 0..200 {
        let (n, m) = (2 + trial % 7, 1 + trial % 5);
        let mut h = random_pd(&mut rng, n);
        let d: Vec<f64> = (0..n).map(|_| 10f64.powf(rng.range(-2.0, 2.0))).collect();
        for r in 0..n {
            for c in 0..n {
                h[(r, c)] *= d[r] * d[c];
            }
        }
        let q = DVector::from_fn(n, |_, _| rng.range(-1.0, 1.0));
        let z_star = -h.clone().cholesky().unwrap().solve(&q);
        let a = DMatrix::from_fn(m, n, |_, _| rng.range(-1.0, 1.0));
        // lower bounds just under the unconstrained optimum: no row active, each a little
        // inside its bound
        let lower: Vec<f64> = (0..m)
            .map(|i| (a.row(i) * &z_star)[0] - 10f64.powf(rng.range(-12.0, -9.0)))
            .collect();
        let upper = vec![f64::INFINITY; m];
        let a_rows: Vec<f64> = a.transpose().as_slice().to_vec();
        let mut qp = ActiveSetQp::new(n, m, ActiveSetSettings::default()).unwrap();
        qp.set_hessian(h.as_slice()).unwrap();
        set_dense(&mut qp, q.as_slice(), &a_rows, &lower, &upper);
        let out = qp.solve();
        assert_eq!(out.status, ActiveSetStatus::Solved, "trial {trial}");
        assert!(qp.active_set().is_empty(), "trial {trial}");
        let (found, top) = qp.most_violated();
        assert!(found.is_none() && top < 0.5 * tol, "trial {trial}: {top:e}");
        let before = qp.x.clone();
        // the row nearest its bound, and the move of ‖D Δx‖ = t that lowers a_i·z the most
        let i = (0..m)
            .max_by(|&r, &s| {
                let v = |k: usize| (lower[k] - (a.row(k) * &z_star)[0]) / a.row(k).norm();
                v(r).total_cmp(&v(s))
            })
            .unwrap();
        let a_i = a.row(i);
        let room = 0.5 * tol - top;
        for (t, accepted) in [(0.99 * room, true), (1.01 * room, false)] {
            for c in 0..n {
                // Δz = D Δx = −t a_i / ‖a_i‖
                qp.x[c] = before[c] - t * a_i[c] / a_i.norm() / qp.scale[c];
            }
            assert_eq!(
                qp.moved_within(&before, top),
                accepted,
                "trial {trial}, t {t:e}"
            );
            if accepted {
                let after = qp.most_violated().1;
                assert!(
                    after <= 0.5 * tol,
                    "trial {trial}: accepted, then {after:e}"
                );
            }
        }
        // random moves: whatever is accepted leaves the rows within half the tolerance
        for _ in 0..20 {
            let size = 10f64.powf(rng.range(-14.0, -8.0));
            for c in 0..n {
                qp.x[c] = before[c] + size * rng.range(-1.0, 1.0) / qp.scale[c];
            }
            if qp.moved_within(&before, top) {
                let after = qp.most_violated().1;
                assert!(
                    after <= 0.5 * tol,
                    "trial {trial}: accepted, then {after:e}"
                );
            }
        }
        qp.x[0] = f64::NAN;
        assert!(
            !qp.moved_within(&before, top),
            "trial {trial}: NaN accepted"
        );
    }
}
