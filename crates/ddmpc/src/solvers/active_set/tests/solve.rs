//! Solves whose answer is known in closed form, and refused inputs.

use nalgebra::{DMatrix, DVector};

use super::super::*;
use super::{random_pd, set_dense, Rng};

/// Equality-constrained QPs against the dense KKT system.
#[test]
fn equality_constrained_minimiser_matches_the_kkt_system() {
    let mut rng = Rng(11);
    for trial in 0..50 {
        let n = 3 + trial % 6;
        let me = 1 + trial % (n - 1);
        let h = random_pd(&mut rng, n);
        let q = DVector::from_fn(n, |_, _| rng.range(-1.0, 1.0));
        let a = DMatrix::from_fn(me, n, |_, _| rng.range(-1.0, 1.0));
        let b = DVector::from_fn(me, |_, _| rng.range(-1.0, 1.0));
        let mut kkt = DMatrix::zeros(n + me, n + me);
        kkt.view_mut((0, 0), (n, n)).copy_from(&h);
        kkt.view_mut((0, n), (n, me)).copy_from(&a.transpose());
        kkt.view_mut((n, 0), (me, n)).copy_from(&a);
        let mut rhs = DVector::zeros(n + me);
        rhs.rows_mut(0, n).copy_from(&(-&q));
        rhs.rows_mut(n, me).copy_from(&b);
        let sol = kkt.lu().solve(&rhs).unwrap();
        let a_rows: Vec<f64> = a.transpose().as_slice().to_vec();
        let mut qp = ActiveSetQp::new(n, me, ActiveSetSettings::default()).unwrap();
        qp.set_hessian(h.as_slice()).unwrap();
        set_dense(&mut qp, q.as_slice(), &a_rows, b.as_slice(), b.as_slice());
        let out = qp.solve();
        assert_eq!(out.status, ActiveSetStatus::Solved, "trial {trial}");
        for i in 0..n {
            assert!((qp.solution()[i] - sol[i]).abs() < 1e-9, "trial {trial}");
        }
        // KKT: H z + q + Aᵀ y = 0 with y the multipliers.
        for i in 0..me {
            assert!(
                (qp.multipliers()[i] - sol[n + i]).abs() < 1e-8,
                "trial {trial}"
            );
        }
        assert_eq!(qp.active_set().len(), me);
    }
}

/// One variable: min ½ z² − 3 z on 0 ≤ z ≤ 1 is z = 1 with multiplier 2 at the upper bound.
#[test]
fn a_clipped_scalar_sits_at_its_bound() {
    let mut qp = ActiveSetQp::new(1, 1, ActiveSetSettings::default()).unwrap();
    qp.set_hessian(&[1.0]).unwrap();
    set_dense(&mut qp, &[-3.0], &[1.0], &[0.0], &[1.0]);
    let out = qp.solve();
    assert!(out.is_solved());
    assert_eq!(qp.solution(), &[1.0]);
    assert!((qp.multipliers()[0] - 2.0).abs() < 1e-15);
    assert_eq!(
        qp.active_set(),
        &[ActiveRow {
            row: 0,
            side: Side::Upper
        }]
    );
    assert!((out.objective - (0.5 - 3.0)).abs() < 1e-15);
}

#[test]
fn errors_name_the_field_and_the_value() {
    let mut qp = ActiveSetQp::new(2, 1, ActiveSetSettings::default()).unwrap();
    let p = [1.0, 0.0, 0.0, 1.0];
    let e = qp.set_hessian(&p[..3]).unwrap_err();
    assert_eq!(e.to_string(), "`p` has 3 entries, expected 4");
    let e = qp.set_gradient(&[0.0, f64::NAN]).unwrap_err();
    assert_eq!(e.to_string(), "`q[1]` = NaN is not finite");
    let e = qp.set_gradient(&[0.0]).unwrap_err();
    assert_eq!(e.to_string(), "`q` has 1 entries, expected 2");
    let bad = ActiveSetSettings {
        primal_tolerance: -1.0,
        ..Default::default()
    };
    let e = ActiveSetQp::new(2, 1, bad).unwrap_err();
    assert_eq!(e.to_string(), "setting `primal_tolerance` = -1 is invalid");
    let e = ActiveSetQp::new(0, 1, ActiveSetSettings::default()).unwrap_err();
    assert_eq!(e.to_string(), "setting `n` = 0 is invalid");
    assert!(ActiveSetQp::new(1 << 40, 1, ActiveSetSettings::default()).is_err());
}

/// The updates in any order give the same answer bit for bit, refused solves in between
/// changing nothing; a solve is refused before a Hessian or rows are set, and when the rows
/// were set before the last Hessian (they are scaled by it).
#[test]
fn the_updates_solve_as_the_whole_problem_call() {
    let mut rng = Rng(41);
    let (n, m) = (5, 4);
    let h = random_pd(&mut rng, n);
    let q: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
    let a: Vec<f64> = (0..m * n).map(|_| rng.range(-1.0, 1.0)).collect();
    let (lower, upper) = (vec![-0.2; m], vec![0.2; m]);
    let row_start: Vec<usize> = (0..=m).map(|i| i * n).collect();
    let cols: Vec<usize> = (0..m * n).map(|t| t % n).collect();
    let mut whole = ActiveSetQp::new(n, m, ActiveSetSettings::default()).unwrap();
    whole.set_hessian(h.as_slice()).unwrap();
    whole.set_gradient(&q).unwrap();
    whole.set_row_pattern(&row_start, &cols).unwrap();
    whole.set_rows(|t| a[t], &lower, &upper).unwrap();
    let reference = whole.solve();
    assert!(reference.is_solved(), "{reference:?}");
    let mut parts = ActiveSetQp::new(n, m, ActiveSetSettings::default()).unwrap();
    parts.set_row_pattern(&row_start, &cols).unwrap();
    parts.set_rows(|t| a[t], &lower, &upper).unwrap();
    let problem = |out: ActiveSetOutcome| match out.status {
        ActiveSetStatus::InvalidInput(e) => e.problem,
        other => panic!("{other:?}"),
    };
    assert_eq!(problem(parts.solve()), InputProblem::NoHessian);
    parts.set_hessian(h.as_slice()).unwrap();
    parts.set_gradient(&q).unwrap();
    assert_eq!(problem(parts.solve()), InputProblem::RowsBeforeHessian);
    parts.set_rows(|t| a[t], &lower, &upper).unwrap();
    let out = parts.solve();
    assert_eq!(out, reference);
    let bits = |s: &ActiveSetQp| {
        let z = s.solution().iter().chain(s.multipliers());
        z.map(|x| x.to_bits()).collect::<Vec<_>>()
    };
    assert_eq!(bits(&parts), bits(&whole));
    assert_eq!(parts.active_set(), whole.active_set());
    // warm from the optimal set: the same optimum, the warm start kept for the next solve
    let optimal = whole.active_set().to_vec();
    parts.set_warm_start(&optimal);
    for _ in 0..2 {
        assert!(parts.solve().is_solved());
        assert_eq!(parts.active_set(), &optimal[..]);
    }
    let mut fresh = ActiveSetQp::new(n, m, ActiveSetSettings::default()).unwrap();
    fresh.set_hessian(h.as_slice()).unwrap();
    assert_eq!(problem(fresh.solve()), InputProblem::NoRows);
}
