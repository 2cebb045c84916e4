#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Factorisation updates against dense linear algebra (nalgebra), and the solver's handling
//! of the cases whose answer is known in closed form.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{DMatrix, DVector};

use super::factor::Factor;
use super::*;

/// Deterministic uniform numbers (xorshift64*).
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

fn random_pd(rng: &mut Rng, n: usize) -> DMatrix<f64> {
    let b = DMatrix::from_fn(n, n, |_, _| rng.range(-1.0, 1.0));
    &b * b.transpose() + DMatrix::identity(n, n) * 0.5
}

/// A random positive definite `H`; `blocky`: block diagonal in 3 × 3 blocks, so `L` has
/// zeros and the factorisation skips updates.
fn factor_test_hessian(rng: &mut Rng, n: usize, blocky: bool) -> DMatrix<f64> {
    let mut h = random_pd(rng, n);
    if blocky {
        for r in 0..n {
            for c in 0..n {
                if (r / 3) != (c / 3) {
                    h[(r, c)] = 0.0;
                }
            }
        }
        h += DMatrix::identity(n, n) * n as f64;
    }
    h
}

/// The factor's directions for the normal `a` (dense): `(z, r)` with `z` the primal and `r`
/// the dual direction (first `nact` entries).
fn directions(f: &mut Factor, a: &[f64]) -> (DVector<f64>, Vec<f64>) {
    let n = a.len();
    let cols: Vec<u32> = (0..n as u32).collect();
    f.project(&cols, a, 1.0);
    let (mut z, mut r) = (vec![0.0; n], vec![0.0; n]);
    f.directions(&mut z, &mut r);
    r.truncate(f.nact());
    (DVector::from_vec(z), r)
}

/// The same directions from nalgebra: with `S = Nᵀ H⁻¹ N`, `r = S⁻¹ Nᵀ H⁻¹ a` and
/// `z = H⁻¹ a − H⁻¹ N r` (the step in the null space of the active normals).
fn dense_directions(
    h_inv: &DMatrix<f64>,
    normals: &[DVector<f64>],
    a: &DVector<f64>,
) -> (DVector<f64>, DVector<f64>) {
    let n = a.len();
    let mut big_n = DMatrix::zeros(n, normals.len());
    for (k, v) in normals.iter().enumerate() {
        big_n.set_column(k, v);
    }
    let s = big_n.transpose() * h_inv * &big_n;
    let r = if normals.is_empty() {
        DVector::zeros(0)
    } else {
        s.lu().solve(&(big_n.transpose() * h_inv * a)).unwrap()
    };
    let z = h_inv * a - h_inv * &big_n * &r;
    (z, r)
}

/// After any sequence of additions and removals the factor's primal and dual directions for a
/// random normal equal the dense projection, each active normal lies in the active span, and
/// `R` factors `Nᵀ H⁻¹ N`; the minimiser on the active set solves the equality-constrained
/// KKT system.
#[test]
fn updates_keep_the_factorisation_exact() {
    let mut rng = Rng(7);
    for trial in 0..40 {
        let n = 2 + trial % 7;
        let h = random_pd(&mut rng, n);
        let h_inv = h.clone().try_inverse().unwrap();
        let mut f = Factor::new(n);
        f.set_hessian(h.as_slice()).unwrap();
        let cols: Vec<u32> = (0..n as u32).collect();
        let mut normals: Vec<DVector<f64>> = Vec::new();
        for step in 0..3 * n {
            let remove = !normals.is_empty() && (normals.len() == n || rng.uniform() < 0.4);
            if remove {
                let pos = (rng.uniform() * normals.len() as f64) as usize % normals.len();
                f.remove(pos);
                normals.remove(pos);
            } else {
                let v = DVector::from_fn(n, |_, _| rng.range(-1.0, 1.0));
                f.project(&cols, v.as_slice(), 1.0);
                f.add();
                normals.push(v);
            }
            assert_eq!(f.nact(), normals.len(), "trial {trial} step {step}");
            let a = DVector::from_fn(n, |_, _| rng.range(-1.0, 1.0));
            let (z, r) = directions(&mut f, a.as_slice());
            let (z_ref, r_ref) = dense_directions(&h_inv, &normals, &a);
            let scale = z_ref.amax().max(1.0);
            assert!(
                (&z - &z_ref).amax() < 1e-10 * scale,
                "trial {trial} step {step}: z"
            );
            for (x, y) in r.iter().zip(r_ref.iter()) {
                assert!(
                    (x - y).abs() < 1e-9 * r_ref.amax().max(1.0),
                    "trial {trial} step {step}: r"
                );
            }
            for (k, v) in normals.iter().enumerate() {
                f.project(&cols, v.as_slice(), 1.0);
                let (outside, whole) = f.split_norms();
                assert!(outside < 1e-20 * whole.max(1.0), "normal {k} left the span");
                // R⁻¹ R⁻ᵀ (Nᵀ H⁻¹ n_k) = e_k.
                let mut w: Vec<f64> = normals.iter().map(|m| m.dot(&(&h_inv * v))).collect();
                f.solve_rt(&mut w);
                f.solve_r(&mut w);
                for (i, wi) in w.iter().enumerate() {
                    let expected = if i == k { 1.0 } else { 0.0 };
                    assert!((wi - expected).abs() < 1e-8, "R of trial {trial}: {w:?}");
                }
            }
            // min ½ xᵀ H x + qᵀ x subject to N ᵀ x = b, against the dense KKT solve
            let me = normals.len();
            let q = DVector::from_fn(n, |_, _| rng.range(-1.0, 1.0));
            let b = DVector::from_fn(me, |_, _| rng.range(-1.0, 1.0));
            let mut kkt = DMatrix::zeros(n + me, n + me);
            kkt.view_mut((0, 0), (n, n)).copy_from(&h);
            for (k, v) in normals.iter().enumerate() {
                kkt.view_mut((0, n + k), (n, 1)).copy_from(&(-v));
                kkt.view_mut((n + k, 0), (1, n)).copy_from(&v.transpose());
            }
            let mut rhs = DVector::zeros(n + me);
            rhs.rows_mut(0, n).copy_from(&(-&q));
            rhs.rows_mut(n, me).copy_from(&b);
            let sol = kkt.lu().solve(&rhs).unwrap();
            let (mut t, mut x, mut u) = (b.as_slice().to_vec(), vec![0.0; n], vec![0.0; n]);
            t.resize(n, 0.0);
            f.minimiser(q.as_slice(), &mut t, &mut x, &mut u);
            for i in 0..n {
                assert!(
                    (x[i] - sol[i]).abs() < 1e-9 * sol.amax().max(1.0),
                    "trial {trial} step {step}: x"
                );
            }
            for k in 0..me {
                assert!(
                    (u[k] - sol[n + k]).abs() < 1e-8 * sol.amax().max(1.0),
                    "trial {trial} step {step}: u"
                );
            }
        }
    }
}

/// A normal whose entries sit in the last columns (the MPC rows in the order the active-set
/// path gives the solver): its projection `L⁻¹ a` and the part of it outside the active span
/// are exactly zero before the first entry of every normal added so far, and the directions
/// still equal the dense ones, through additions and a removal, at sizes up to past the
/// condensed N = 20 problem.
#[test]
fn a_normal_in_the_last_columns_projects_to_zeros_before_its_first_entry() {
    let mut rng = Rng(13);
    for n in [6, 12, 42, 45] {
        let h = random_pd(&mut rng, n);
        let h_inv = h.clone().try_inverse().unwrap();
        let mut f = Factor::new(n);
        f.set_hessian(h.as_slice()).unwrap();
        let mut normals: Vec<DVector<f64>> = Vec::new();
        let mut earliest = n;
        for (step, s) in [2, 4, 3, n / 2, 1].into_iter().enumerate() {
            let first = n - s;
            let cols: Vec<u32> = (first as u32..n as u32).collect();
            let v: Vec<f64> = cols.iter().map(|_| rng.range(-1.0, 1.0)).collect();
            f.project(&cols, &v, 1.0);
            let (v2, _) = f.projected();
            if f.nact() == 0 {
                assert!(
                    v2[..first].iter().all(|&x| x == 0.0),
                    "n = {n}, step {step}"
                );
            }
            // the part outside the span is zero before every normal added so far
            earliest = earliest.min(first);
            assert!(
                v2[..earliest].iter().all(|&x| x == 0.0),
                "n = {n}, step {step}"
            );
            // (at n = 6 the last normal lies in the span of those before it)
            let (outside, whole) = f.split_norms();
            if outside > 1e-20 * whole {
                f.add();
                let mut dense = DVector::zeros(n);
                for (&c, &x) in cols.iter().zip(&v) {
                    dense[c as usize] = x;
                }
                normals.push(dense);
            }
            if step == 3 {
                f.remove(1);
                normals.remove(1);
            }
            let a = DVector::from_fn(n, |_, _| rng.range(-1.0, 1.0));
            let (z, r) = directions(&mut f, a.as_slice());
            let (z_ref, r_ref) = dense_directions(&h_inv, &normals, &a);
            assert!(
                (&z - &z_ref).amax() < 1e-10 * z_ref.amax().max(1.0),
                "n = {n}, step {step}"
            );
            for (x, y) in r.iter().zip(r_ref.iter()) {
                assert!(
                    (x - y).abs() < 1e-9 * r_ref.amax().max(1.0),
                    "n = {n}, step {step}"
                );
            }
        }
    }
}

/// `check(n, blocky, H)` for every size from 1 to past the condensed N = 20 problem (every
/// remainder of the pivots taken four at a time), dense and block-diagonal.
fn for_each_factor_test_hessian(seed: u64, mut check: impl FnMut(usize, bool, DMatrix<f64>)) {
    let mut rng = Rng(seed);
    for n in 1..=45 {
        for blocky in [false, true] {
            check(n, blocky, factor_test_hessian(&mut rng, n, blocky));
        }
    }
}

/// The factorisation alone, with zeros in `L` where `H` is block-diagonal (updates skipped):
/// with nothing active the primal direction of `e_i` is column `i` of `H⁻¹`, against
/// nalgebra's inverse.
#[test]
fn the_factor_of_a_new_hessian_solves_with_its_inverse() {
    for_each_factor_test_hessian(11, |n, blocky, h| {
        let mut f = Factor::new(n);
        f.set_hessian(h.as_slice()).unwrap();
        let h_inv = h.clone().try_inverse().unwrap();
        let scale = h_inv.amax().max(1.0);
        for i in 0..n {
            let mut e = vec![0.0; n];
            e[i] = 1.0;
            let (z, _) = directions(&mut f, &e);
            let (outside, _) = f.split_norms();
            assert!(
                (&z - h_inv.column(i)).amax() < 1e-11 * scale,
                "n {n} blocky {blocky} column {i}"
            );
            // ‖L⁻¹ e_i‖² = (H⁻¹)_ii
            assert!(
                (outside - h_inv[(i, i)]).abs() < 1e-11 * scale,
                "n {n} column {i}"
            );
        }
    });
}

/// The four pivots per pass do the operations of a plain right-looking Cholesky (one pivot
/// at a time, `l_c ← l_c − l_k·l_ck` down each later column) in the same order: the factors
/// agree bit for bit, so blocking the loop changes no input a controller applies.
#[test]
fn the_blocked_cholesky_equals_one_pivot_at_a_time_bit_for_bit() {
    for_each_factor_test_hessian(5, |n, blocky, h| {
        let mut l = h.clone();
        for k in 0..n {
            let d = l[(k, k)].sqrt();
            l[(k, k)] = d;
            let inv = 1.0 / d;
            for r in k + 1..n {
                l[(r, k)] *= inv;
            }
            for c in k + 1..n {
                let a = l[(c, k)];
                if a != 0.0 {
                    for r in c..n {
                        l[(r, c)] -= l[(r, k)] * a;
                    }
                }
            }
        }
        let mut f = Factor::new(n);
        f.set_hessian(h.as_slice()).unwrap();
        for c in 0..n {
            for r in c..n {
                assert_eq!(
                    f.lower()[r + c * n].to_bits(),
                    l[(r, c)].to_bits(),
                    "n {n} blocky {blocky} L[{r}, {c}]"
                );
            }
        }
    });
}

#[test]
fn a_non_positive_definite_hessian_is_refused_and_the_previous_one_kept() {
    let mut f = Factor::new(2);
    f.set_hessian(&[2.0, 0.0, 0.0, 2.0]).unwrap();
    let err = f.set_hessian(&[1.0, 2.0, 2.0, 1.0]).unwrap_err();
    assert_eq!(err.0, 1);
    assert!(err.1 < 0.0);
    // A solve runs on the stored L = √2 I.
    f.reset();
    f.project(&[0, 1], &[1.0, 0.0], 1.0);
    let (v, _) = f.projected();
    assert!((v[0] - 0.5f64.sqrt()).abs() < 1e-15 && v[1] == 0.0, "{v:?}");
}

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
        let out = qp.solve(
            h.as_slice(),
            q.as_slice(),
            &a_rows,
            b.as_slice(),
            b.as_slice(),
            None,
        );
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
    let out = qp.solve(&[1.0], &[-3.0], &[1.0], &[0.0], &[1.0], None);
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
    let out = qp.solve(&p, &[0.0, f64::NAN], &[1.0, 0.0], &[0.0], &[1.0], None);
    let ActiveSetStatus::InvalidInput(e) = out.status else {
        panic!("{out:?}")
    };
    assert_eq!(e.to_string(), "`q[1]` = NaN is not finite");
    let out = qp.solve(&p, &[0.0, 0.0], &[1.0], &[0.0], &[1.0], None);
    let ActiveSetStatus::InvalidInput(e) = out.status else {
        panic!("{out:?}")
    };
    assert_eq!(e.to_string(), "`a` has 1 entries, expected 2");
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
        let x = slid.solve_same_hessian(&q, &a, &lower, &upper, None);
        let y = fresh.solve_same_hessian(&q, &a, &lower, &upper, None);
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
        let out = qp.solve(h.as_slice(), q.as_slice(), &a_rows, &lower, &upper, None);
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
