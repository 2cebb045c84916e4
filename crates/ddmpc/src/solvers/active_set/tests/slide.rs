//! A slid Hessian against the same Hessian factored afresh.

use nalgebra::DMatrix;

use super::super::*;
use super::{random_pd, set_dense, Rng};

/// A slid Hessian (the first `n_u` variables `b` places on, a new diagonal block in front, up
/// to three rank-one terms, the rest unchanged) gives the factor and the solutions of the same
/// Hessian formed in full and factored afresh.
#[test]
fn a_slid_hessian_factors_and_solves_as_the_same_hessian_afresh() {
    let mut rng = Rng(29);
    let m = 4;
    for trial in 0..60 {
        let b = 1 + trial % 3;
        let n_u = b + trial % 10;
        let n = n_u + trial % 4;
        let mut p0 = DMatrix::zeros(n, n);
        p0.view_mut((0, 0), (n_u, n_u))
            .copy_from(&random_pd(&mut rng, n_u));
        for i in n_u..n {
            p0[(i, i)] = rng.range(0.5, 2.0);
        }
        let head: Vec<f64> = (0..b).map(|_| rng.range(0.1, 3.0)).collect();
        let vs: Vec<Vec<f64>> = (0..trial % 4)
            .map(|_| (0..n_u).map(|_| rng.range(-2.0, 2.0)).collect())
            .collect();
        let mut p1 = p0.clone();
        p1.view_mut((0, 0), (n_u, n_u)).fill(0.0);
        for (i, &h) in head.iter().enumerate() {
            p1[(i, i)] = h;
        }
        p1.view_mut((b, b), (n_u - b, n_u - b))
            .copy_from(&p0.view((0, 0), (n_u - b, n_u - b)));
        for v in &vs {
            for r in 0..n_u {
                for c in 0..n_u {
                    p1[(r, c)] += v[r] * v[c];
                }
            }
        }
        let diag: Vec<f64> = (0..n).map(|i| p1[(i, i)]).collect();
        let vectors: Vec<&[f64]> = vs.iter().map(Vec::as_slice).collect();
        let settings = ActiveSetSettings::default();
        let mut slid = ActiveSetQp::new(n, m, settings).unwrap();
        slid.set_hessian(p0.as_slice()).unwrap();
        slid.slide_hessian(n_u, &head, &vectors, &diag).unwrap();
        let mut fresh = ActiveSetQp::new(n, m, settings).unwrap();
        fresh.set_hessian(p1.as_slice()).unwrap();
        for c in 0..n {
            for r in c..n {
                let (x, y) = (
                    slid.factor.lower()[r + c * n],
                    fresh.factor.lower()[r + c * n],
                );
                assert!(
                    (x - y).abs() <= 1e-12,
                    "trial {trial}: L[{r}, {c}] {x} against {y}"
                );
            }
        }
        let q: Vec<f64> = (0..n).map(|_| rng.range(-3.0, 3.0)).collect();
        let a: Vec<f64> = (0..m * n).map(|_| rng.range(-1.0, 1.0)).collect();
        let (lower, upper) = (vec![-0.3; m], vec![0.3; m]);
        set_dense(&mut slid, &q, &a, &lower, &upper);
        set_dense(&mut fresh, &q, &a, &lower, &upper);
        let (x, y) = (slid.solve(), fresh.solve());
        assert!(x.is_solved() && y.is_solved(), "trial {trial}: {x:?} {y:?}");
        assert!((x.objective - y.objective).abs() <= 1e-10 * (1.0 + y.objective.abs()));
        for (i, (u, v)) in slid.solution().iter().zip(fresh.solution()).enumerate() {
            assert!(
                (u - v).abs() <= 1e-9 * (1.0 + v.abs()),
                "trial {trial}: z[{i}]"
            );
        }
    }
}

/// A slide refuses bad input by name and leaves the factor as it was.
#[test]
fn a_bad_slide_is_refused_by_name_and_changes_nothing() {
    let settings = ActiveSetSettings::default();
    let mut qp = ActiveSetQp::new(3, 1, settings).unwrap();
    let v = [1.0, 0.5];
    let e = qp.slide_hessian(2, &[1.0], &[&v], &[1.0; 3]).unwrap_err();
    assert_eq!((e.field, e.problem), ("p", InputProblem::NoHessian));
    let p = [4.0, 1.0, 0.0, 1.0, 3.0, 0.0, 0.0, 0.0, 2.0];
    qp.set_hessian(&p).unwrap();
    let before = qp.factor.lower().to_vec();
    // (head, vectors, diag, the message's start)
    type Case<'a> = (&'a [f64], &'a [&'a [f64]], &'a [f64], &'a str);
    let cases: [Case<'_>; 6] = [
        (
            &[1.0],
            &[&v, &v, &v, &v],
            &[1.0; 3],
            "`vectors` has 4 entries, expected 3",
        ),
        (
            &[1.0],
            &[&[1.0]],
            &[1.0; 3],
            "`vectors` has 1 entries, expected 2",
        ),
        (
            &[1.0],
            &[&[1.0, f64::NAN]],
            &[1.0; 3],
            "`vectors[1]` = NaN is not finite",
        ),
        (&[0.0], &[&v], &[1.0; 3], "`head`"),
        (&[1.0], &[&v], &[1.0, -1.0, 1.0], "`diag`"),
        (
            &[1.0, 1.0, 1.0],
            &[&v],
            &[1.0; 3],
            "`head` has 3 entries, expected 2",
        ),
    ];
    for (head, vectors, diag, want) in cases {
        let e = qp.slide_hessian(2, head, vectors, diag).unwrap_err();
        assert!(e.to_string().starts_with(want), "{e} against {want}");
        assert_eq!(qp.factor.lower(), &before[..]);
    }
    qp.slide_hessian(2, &[1.0], &[&v], &[2.0, 4.0 + 0.25, 2.0])
        .unwrap();
}
