#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Factorisation updates against dense linear algebra (nalgebra), and the solver's handling
//! of the cases whose answer is known in closed form.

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

/// `J` itself, row by row from the projections of the unit vectors (`Jᵀ e_i` is row `i`).
fn j_matrix(f: &Factor, n: usize) -> DMatrix<f64> {
    let cols: Vec<usize> = (0..n).collect();
    let mut d = vec![0.0; n];
    let mut j = DMatrix::zeros(n, n);
    for i in 0..n {
        let mut e = vec![0.0; n];
        e[i] = 1.0;
        f.project(&cols, &e, 1.0, &mut d);
        j.set_row(i, &DVector::from_column_slice(&d).transpose());
    }
    j
}

/// After any sequence of additions and removals, `J Jᵀ = H⁻¹` and `R` factors the active
/// normals: `Jᵀ n` has no part outside the active span, and `Rᵀ R = Nᵀ H⁻¹ N`.
#[test]
fn updates_keep_the_factorisation_exact() {
    let mut rng = Rng(7);
    for trial in 0..40 {
        let n = 2 + trial % 7;
        let h = random_pd(&mut rng, n);
        let h_inv = h.clone().try_inverse().unwrap();
        let mut f = Factor::new(n);
        f.set_hessian(h.as_slice()).unwrap();
        let cols: Vec<usize> = (0..n).collect();
        let mut normals: Vec<DVector<f64>> = Vec::new();
        let mut d = vec![0.0; n];
        for step in 0..3 * n {
            let remove = !normals.is_empty() && (normals.len() == n || rng.uniform() < 0.4);
            if remove {
                let pos = (rng.uniform() * normals.len() as f64) as usize % normals.len();
                f.remove(pos);
                normals.remove(pos);
            } else {
                let v = DVector::from_fn(n, |_, _| rng.range(-1.0, 1.0));
                f.project(&cols, v.as_slice(), 1.0, &mut d);
                f.add(&mut d);
                normals.push(v);
            }
            assert_eq!(f.nact(), normals.len(), "trial {trial} step {step}");
            // J Jᵀ = H⁻¹ from the projections of the unit vectors.
            let j = j_matrix(&f, n);
            let jjt = &j * j.transpose();
            assert!((&jjt - &h_inv).amax() < 1e-10, "trial {trial} step {step}");
            for (k, v) in normals.iter().enumerate() {
                f.project(&cols, v.as_slice(), 1.0, &mut d);
                let (outside, whole) = f.split_norms(&d);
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
        }
    }
}

/// From a reset, additions keep the null-space columns `J₂` upper triangular (the rotations
/// pair the new active column with each later one), and the nonzero prefix `col(k)` covers
/// every nonzero of column `k`, also after removals; `J Jᵀ = H⁻¹` throughout.
#[test]
fn additions_keep_the_null_space_columns_triangular() {
    let mut rng = Rng(11);
    for n in [3, 8, 21, 42] {
        let h = random_pd(&mut rng, n);
        let h_inv = h.clone().try_inverse().unwrap();
        let mut f = Factor::new(n);
        f.set_hessian(h.as_slice()).unwrap();
        let cols: Vec<usize> = (0..n).collect();
        let mut d = vec![0.0; n];
        for step in 0..2 * (n / 2) {
            let removing = step >= n / 2;
            if removing {
                f.remove(0);
            } else {
                let v: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
                f.project(&cols, &v, 1.0, &mut d);
                f.add(&mut d);
            }
            let j = j_matrix(&f, n);
            assert!(
                (&j * j.transpose() - &h_inv).amax() < 1e-10,
                "n = {n}, step {step}"
            );
            for k in 0..n {
                let len = f.col(k).len();
                assert!((len..n).all(|i| j[(i, k)] == 0.0), "n = {n}, column {k}");
                if !removing && k >= f.nact() {
                    assert!(
                        len <= k + 1,
                        "n = {n}, step {step}: column {k} has {len} rows"
                    );
                }
            }
        }
    }
}

/// A normal whose entries sit in the last columns (the MPC rows in the order the active-set
/// path gives the solver) projects to exact zeros in the null-space columns that end before
/// its first entry, equals the dense `Jᵀ n` elsewhere, and its addition leaves those columns
/// untouched: only the columns from its first entry on are rotated.
#[test]
fn a_normal_in_the_last_columns_rotates_only_those() {
    let mut rng = Rng(13);
    for n in [6, 12, 42] {
        let h = random_pd(&mut rng, n);
        let mut f = Factor::new(n);
        f.set_hessian(h.as_slice()).unwrap();
        let mut d = vec![0.0; n];
        for (step, s) in [2, 4, 3, n / 2].into_iter().enumerate() {
            let first = n - s;
            let cols: Vec<usize> = (first..n).collect();
            let v: Vec<f64> = cols.iter().map(|_| rng.range(-1.0, 1.0)).collect();
            let before = j_matrix(&f, n);
            f.project(&cols, &v, 1.0, &mut d);
            let mut dense = DVector::zeros(n);
            for (&c, &x) in cols.iter().zip(&v) {
                dense[c] = x;
            }
            let expected = before.transpose() * dense;
            let nact = f.nact();
            for k in 0..n {
                if k >= nact && k < first {
                    assert_eq!(d[k], 0.0, "n = {n}, step {step}, column {k}");
                } else {
                    assert!((d[k] - expected[k]).abs() < 1e-12, "n = {n}, step {step}");
                }
            }
            f.add(&mut d);
            let after = j_matrix(&f, n);
            for k in nact + 1..first {
                assert_eq!(
                    after.column(k),
                    before.column(k),
                    "n = {n}, step {step}: column {k} was rotated"
                );
            }
        }
    }
}

/// The factorisation alone, at every size up to past the condensed N = 20 problem (both
/// parities of the paired pivots, every remainder of the four-column passes of `L⁻ᵀ`) and
/// with zeros in `L` (a block-diagonal `H` skips updates): `J = L⁻ᵀ` is upper triangular,
/// `J Jᵀ = H⁻¹` and `Jᵀ H J = I`, against nalgebra's inverse.
#[test]
fn the_factor_of_a_new_hessian_is_its_inverse_cholesky_factor() {
    let mut rng = Rng(11);
    for n in 1..=45 {
        for blocky in [false, true] {
            let mut h = random_pd(&mut rng, n);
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
            let mut f = Factor::new(n);
            f.set_hessian(h.as_slice()).unwrap();
            let j = j_matrix(&f, n);
            let jt = j.transpose();
            for c in 0..n {
                for r in c + 1..n {
                    assert_eq!(j[(r, c)], 0.0, "n {n}: J[{r}][{c}] below the diagonal");
                }
            }
            let h_inv = h.clone().try_inverse().unwrap();
            let scale = h_inv.amax().max(1.0);
            assert!(
                (&j * &jt - &h_inv).amax() < 1e-11 * scale,
                "n {n} blocky {blocky}"
            );
            let unit = &jt * &h * &j - DMatrix::<f64>::identity(n, n);
            assert!(
                unit.amax() < 1e-11,
                "n {n} blocky {blocky}: {}",
                unit.amax()
            );
        }
    }
}

#[test]
fn a_non_positive_definite_hessian_is_refused_and_the_previous_one_kept() {
    let mut f = Factor::new(2);
    f.set_hessian(&[2.0, 0.0, 0.0, 2.0]).unwrap();
    let err = f.set_hessian(&[1.0, 2.0, 2.0, 1.0]).unwrap_err();
    assert_eq!(err.0, 1);
    assert!(err.1 < 0.0);
    // A solve starts from the stored L⁻ᵀ.
    f.reset();
    let mut d = vec![0.0; 2];
    f.project(&[0, 1], &[1.0, 0.0], 1.0, &mut d);
    assert!((d[0] - 0.5f64.sqrt()).abs() < 1e-15 && d[1] == 0.0, "{d:?}");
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
