//! The factor of a receding horizon's next Hessian from the last one: the leading block
//! moved and rescaled, then up to three rank-one updates.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use super::{Factor, PivotError};

/// One rank-one update's rotation `(c, s)` at an entry below the pivot: the new `L_ik`
/// (returned) and `x_i` (in place), from `L_ik` and `x_i`, with `c = L_kk / ρ`, `s = x_k / ρ`.
#[inline]
fn rotate(l: f64, x: &mut f64, (c, s): (f64, f64)) -> f64 {
    let (lv, xv) = (c * l + s * *x, c * *x - s * l);
    *x = xv;
    lv
}

/// [`rotate`] down a column.
#[inline]
fn rotate_down(col: &mut [f64], x: &mut [f64], rot: (f64, f64)) {
    for (v, xv) in col.iter_mut().zip(x) {
        *v = rotate(*v, xv, rot);
    }
}

impl Factor {
    /// The factor of `Ŝ + Σ_r x_r x_rᵀ` from the last one's, with no normal active, where `Ŝ`
    /// moves the first `n_u` variables `b` places on: its first `b` variables have the
    /// diagonal `head²` and no coupling, variable `i + b < n_u` is the last Hessian's `i`
    /// with its row scaled by `row_scale[i + b]`, and the variables from `n_u` on keep their
    /// places, rows scaled as well. The last `L`'s leading block is the factor of the leading
    /// block, so `Ŝ`'s factor is a scaled copy of it; the (at most three) `x_r`, the columns
    /// of `xs` (`n_u` rows each, overwritten), are then added by rank-one updates, all in one
    /// pass down each column: O(n_u²) against the Cholesky's O(n³/6). The last Hessian must
    /// not couple its first `n_u` variables with the rest. On failure the previous `L` stays:
    /// the new one is computed in `Q₁`'s place.
    pub(crate) fn slide(
        &mut self,
        n_u: usize,
        b: usize,
        head: &[f64],
        row_scale: &[f64],
        xs: &mut [f64],
    ) -> Result<(), PivotError> {
        let n = self.n;
        // the new `L` goes into `Q₁`'s place, as in `set_hessian`
        self.nact = 0;
        let (old, l) = (&self.l, &mut self.q1);
        for j in 0..n {
            let col = &mut l[j * n + j..(j + 1) * n];
            if j < b {
                col.fill(0.0);
                col[0] = head[j];
            } else if j < n_u {
                let src = &old[(j - b) * n + (j - b)..(j - b) * n + n_u - b];
                let (top, rest) = col.split_at_mut(n_u - j);
                for ((v, &o), &s) in top.iter_mut().zip(src).zip(&row_scale[j..n_u]) {
                    *v = o * s;
                }
                rest.fill(0.0);
            } else {
                let src = &old[j * n + j..(j + 1) * n];
                for ((v, &o), &s) in col.iter_mut().zip(src).zip(&row_scale[j..]) {
                    *v = o * s;
                }
            }
        }
        // L Lᵀ + x xᵀ = L′ L′ᵀ: at column k a rotation of [L_kk, x_k], applied down the
        // column to each (L_ik, x_i). Update r + 1 at column k needs column k after update r
        // only, so the updates run one after the other on each column, in one pass; a
        // missing update is the identity (x = 0).
        let (x0, rest) = xs.split_at_mut(n_u.min(xs.len()));
        let (x1, rest) = rest.split_at_mut(n_u.min(rest.len()));
        let end = n_u.min(rest.len());
        let x2 = &mut rest[..end];
        let mut x = [x0, x1, x2];
        for k in 0..n_u {
            let mut d = l[k + k * n];
            let mut rot = [(1.0, 0.0); 3];
            for (r, xr) in rot.iter_mut().zip(x.iter()) {
                if let Some(&xk) = xr.get(k) {
                    let rho = (d * d + xk * xk).sqrt();
                    *r = (d / rho, xk / rho);
                    d = rho;
                }
            }
            // as the Cholesky's pivot test, on `d²`
            let pivot = d * d;
            if !pivot.is_finite() || pivot <= f64::EPSILON * n as f64 {
                return Err(PivotError { column: k, pivot });
            }
            l[k + k * n] = d;
            let col = &mut l[k * n + k + 1..k * n + n_u];
            let [xa, xb, xc] = &mut x;
            match (xa.len(), xb.len(), xc.len()) {
                (0, _, _) => {}
                (_, 0, _) => rotate_down(col, &mut xa[k + 1..], rot[0]),
                (_, _, 0) => {
                    for ((v, a), b) in col.iter_mut().zip(&mut xa[k + 1..]).zip(&mut xb[k + 1..]) {
                        *v = rotate(rotate(*v, a, rot[0]), b, rot[1]);
                    }
                }
                _ => {
                    for (((v, a), b), c) in col
                        .iter_mut()
                        .zip(&mut xa[k + 1..])
                        .zip(&mut xb[k + 1..])
                        .zip(&mut xc[k + 1..])
                    {
                        *v = rotate(rotate(rotate(*v, a, rot[0]), b, rot[1]), c, rot[2]);
                    }
                }
            }
        }
        self.accept();
        Ok(())
    }
}
