//! The factorisation and its updates against dense linear algebra.

use nalgebra::{DMatrix, DVector};

use super::super::factor::Factor;
use super::{dense_directions, directions, for_each_factor_test_hessian, random_pd, Rng};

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
                let (v2_norm_sq, v_norm_sq) = f.projected_norms_sq();
                assert!(
                    v2_norm_sq < 1e-20 * v_norm_sq.max(1.0),
                    "normal {k} left the span"
                );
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
            let (v2_norm_sq, v_norm_sq) = f.projected_norms_sq();
            if v2_norm_sq > 1e-20 * v_norm_sq {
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
            let (v2_norm_sq, _) = f.projected_norms_sq();
            assert!(
                (&z - h_inv.column(i)).amax() < 1e-11 * scale,
                "n {n} blocky {blocky} column {i}"
            );
            // ‖L⁻¹ e_i‖² = (H⁻¹)_ii
            assert!(
                (v2_norm_sq - h_inv[(i, i)]).abs() < 1e-11 * scale,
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
    assert_eq!(err.column, 1);
    assert!(err.pivot < 0.0);
    // A solve runs on the stored L = √2 I.
    f.reset();
    f.project(&[0, 1], &[1.0, 0.0], 1.0);
    let (v, _) = f.projected();
    assert!((v[0] - 0.5f64.sqrt()).abs() < 1e-15 && v[1] == 0.0, "{v:?}");
}
