#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The solver's tests by topic: the factorisation against dense linear algebra (nalgebra),
//! the Hessian's slide, solves whose answer is known in closed form, and the closing check.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{DMatrix, DVector};

use super::factor::Factor;
use super::ActiveSetQp;

mod certificate;
mod factor;
mod slide;
mod solve;

/// Sets the gradient `q` and the rows `a` (dense `m × n`, row-major, every entry in the
/// pattern) with their bounds.
pub(super) fn set_dense(qp: &mut ActiveSetQp, q: &[f64], a: &[f64], lower: &[f64], upper: &[f64]) {
    let n = qp.n();
    let row_start: Vec<usize> = (0..=lower.len()).map(|i| i * n).collect();
    let cols: Vec<usize> = (0..a.len()).map(|t| t % n).collect();
    qp.set_row_pattern(&row_start, &cols).unwrap();
    qp.set_rows(|t| a[t], lower, upper).unwrap();
    qp.set_gradient(q).unwrap();
}

/// Deterministic uniform numbers (xorshift64*).
pub(super) struct Rng(pub(super) u64);

impl Rng {
    pub(super) fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
    pub(super) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

pub(super) fn random_pd(rng: &mut Rng, n: usize) -> DMatrix<f64> {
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
pub(super) fn directions(f: &mut Factor, a: &[f64]) -> (DVector<f64>, Vec<f64>) {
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
pub(super) fn dense_directions(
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

/// `check(n, blocky, H)` for every size from 1 to past the condensed N = 20 problem (every
/// remainder of the pivots taken four at a time), dense and block-diagonal.
pub(super) fn for_each_factor_test_hessian(
    seed: u64,
    mut check: impl FnMut(usize, bool, DMatrix<f64>),
) {
    let mut rng = Rng(seed);
    for n in 1..=45 {
        for blocky in [false, true] {
            check(n, blocky, factor_test_hessian(&mut rng, n, blocky));
        }
    }
}
