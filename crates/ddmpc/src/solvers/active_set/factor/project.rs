//! Projecting a normal onto the factor, and the solves with it: the directions of a step and
//! the minimiser on the active set.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::kernels::dot;

use super::Factor;

/// `v ← L⁻¹ v` for the column-major lower triangular `l`, `v` zero before `from`.
#[inline]
fn forward_solve(l: &[f64], l_inv_diag: &[f64], n: usize, from: usize, v: &mut [f64]) {
    for j in from..n {
        let vj = v[j] * l_inv_diag[j];
        v[j] = vj;
        if vj != 0.0 {
            for (vi, &lij) in v[j + 1..n].iter_mut().zip(&l[j * n + j + 1..(j + 1) * n]) {
                *vi -= vj * lij;
            }
        }
    }
}

/// `z = L⁻ᵀ v`: row `i` from the rows below it, each sum a dot product down column `i` of `L`.
#[inline]
fn backward_solve(l: &[f64], l_inv_diag: &[f64], n: usize, v: &[f64], z: &mut [f64]) {
    for i in (0..n).rev() {
        let s = dot(&l[i * n + i + 1..(i + 1) * n], &z[i + 1..n]);
        z[i] = (v[i] - s) * l_inv_diag[i];
    }
}

/// One classical Gram–Schmidt pass: `e = Q₁ᵀ v` (into `coef`; `Q₁` the columns of `q` with
/// the given starts), `v ← v − Q₁ e` and `acc += e`; `v` is zero before `v_start`. Returns
/// `v`'s new start.
fn gram_schmidt(
    q: &[f64],
    start: &[usize],
    n: usize,
    v: &mut [f64],
    v_start: usize,
    coef: &mut [f64],
    acc: &mut [f64],
) -> usize {
    // every coefficient from the same `v` (classical, not modified, Gram–Schmidt): the dot
    // products do not wait on each other's subtractions
    for (k, (&s, e)) in start.iter().zip(coef.iter_mut()).enumerate() {
        let from = s.max(v_start);
        *e = dot(&q[k * n + from..(k + 1) * n], &v[from..]);
    }
    let mut new_start = v_start;
    for (k, ((&s, &e), a)) in start
        .iter()
        .zip(coef.iter())
        .zip(acc.iter_mut())
        .enumerate()
    {
        if e != 0.0 {
            for (vi, &qi) in v[s..].iter_mut().zip(&q[k * n + s..(k + 1) * n]) {
                *vi -= e * qi;
            }
            new_start = new_start.min(s);
            *a += e;
        }
    }
    new_start
}

impl Factor {
    /// Projects the sparse normal `a = sign · Σ vals[t] e_{cols[t]}`: `v = L⁻¹ a`, split into
    /// `d₁ = Q₁ᵀ v` and `v₂ = v − Q₁ d₁`, kept for [`Self::directions`] and [`Self::add`].
    pub(crate) fn project(&mut self, cols: &[u32], vals: &[f64], sign: f64) {
        let n = self.n;
        let first = cols.iter().map(|&c| c as usize).min().unwrap_or(n);
        let v = &mut self.v;
        v.fill(0.0);
        for (&c, &x) in cols.iter().zip(vals) {
            v[c as usize] += sign * x;
        }
        // `L⁻¹` keeps the zeros before the first entry
        forward_solve(&self.l, &self.l_inv_diag, n, first, v);
        self.v_norm_sq = dot(&v[first..], &v[first..]);
        self.v_start = first;
        self.d1[..self.nact].fill(0.0);
        self.orthogonalise();
        // Twice is enough: a second pass when the first cancelled more than half of `v`.
        if self.v2_norm_sq < 0.5 * self.v_norm_sq {
            self.orthogonalise();
        }
    }

    /// One classical Gram–Schmidt pass of `v` against `Q₁`, accumulated into `d₁`.
    fn orthogonalise(&mut self) {
        self.v_start = gram_schmidt(
            &self.q1,
            &self.q1_start[..self.nact],
            self.n,
            &mut self.v,
            self.v_start,
            &mut self.gs_coef,
            &mut self.d1,
        );
        self.v2_norm_sq = dot(&self.v[self.v_start..], &self.v[self.v_start..]);
    }

    /// The last projection's `v₂` (all `n` rows) and `d₁` (first `nact` entries).
    #[cfg(test)]
    pub(crate) fn projected(&self) -> (&[f64], &[f64]) {
        (&self.v, &self.d1[..self.nact])
    }

    /// Squared norms `(‖v₂‖², ‖v‖²)` of the last projection: `v₂` is the part of the normal
    /// outside the active span.
    pub(crate) fn projected_norms_sq(&self) -> (f64, f64) {
        (self.v2_norm_sq, self.v_norm_sq)
    }

    /// Primal direction `z = L⁻ᵀ v₂` (`= J₂ d₂`) and dual direction `r = R⁻¹ d₁` (first `nact`
    /// entries) of the last projection.
    pub(crate) fn directions(&self, z: &mut [f64], r: &mut [f64]) {
        backward_solve(&self.l, &self.l_inv_diag, self.n, &self.v, z);
        r[..self.nact].copy_from_slice(&self.d1[..self.nact]);
        self.solve_r(r);
    }

    /// The minimiser on the active set. With `y = L⁻¹ q` split into `w₁ = Q₁ᵀ y` and
    /// `y₂ = y − Q₁ w₁` (two Gram–Schmidt passes: the part of `q` in the active span may be
    /// much the larger), and `v = R⁻ᵀ b` (`b` the active bounds, the first `nact` entries of
    /// `t` on entry, overwritten): `x = L⁻ᵀ (Q₁ v − y₂)` and `u = R⁻¹ (v + w₁)`.
    pub(crate) fn minimiser(&mut self, q: &[f64], t: &mut [f64], x: &mut [f64], u: &mut [f64]) {
        let n = self.n;
        let nact = self.nact;
        let y = &mut self.l_inv_q;
        y.copy_from_slice(&q[..n]);
        let first = y.iter().position(|&v| v != 0.0).unwrap_or(n);
        forward_solve(&self.l, &self.l_inv_diag, n, first, y);
        let w1 = &mut u[..nact];
        w1.fill(0.0);
        let start = &self.q1_start[..nact];
        let mut y_start = first;
        for _ in 0..2 {
            y_start = gram_schmidt(&self.q1, start, n, y, y_start, &mut self.gs_coef, w1);
        }
        self.solve_rt(t);
        // `y ← Q₁ v − y₂`, then `x = L⁻ᵀ y`
        let y = &mut self.l_inv_q;
        y.iter_mut().for_each(|v| *v = -*v);
        for k in 0..nact {
            let tk = t[k];
            let from = self.q1_start[k];
            for (yi, &qi) in y[from..]
                .iter_mut()
                .zip(&self.q1[k * n + from..(k + 1) * n])
            {
                *yi += tk * qi;
            }
        }
        backward_solve(&self.l, &self.l_inv_diag, n, &self.l_inv_q, x);
        for (uk, &vk) in u[..nact].iter_mut().zip(&t[..nact]) {
            *uk += vk;
        }
        self.solve_r(u);
    }

    /// `v ← R⁻¹ v` on the first `nact` entries (by columns of R).
    pub(crate) fn solve_r(&self, v: &mut [f64]) {
        let n = self.n;
        for i in (0..self.nact).rev() {
            let col = &self.r[i * n..i * n + i + 1];
            let vi = v[i] / col[i];
            v[i] = vi;
            if vi != 0.0 {
                for (vk, &rk) in v[..i].iter_mut().zip(col) {
                    *vk -= vi * rk;
                }
            }
        }
    }

    /// `v ← R⁻ᵀ v` on the first `nact` entries.
    pub(crate) fn solve_rt(&self, v: &mut [f64]) {
        let n = self.n;
        for i in 0..self.nact {
            let col = &self.r[i * n..i * n + i + 1];
            v[i] = (v[i] - dot(&col[..i], &v[..i])) / col[i];
        }
    }
}
