//! The Goldfarb–Idnani factorisation in range-space form, and its updates.
//!
//! With the (scaled) Hessian `H = L Lᵀ` and the active normals `N` (one column per active
//! constraint), the method of Goldfarb and Idnani keeps `J = L⁻ᵀ Q` and the upper triangular
//! `R` of `L⁻¹ N = Q [R; 0]`. Only `J₁ = L⁻ᵀ Q₁`, the columns spanning the active normals, is
//! ever needed: the null-space part enters through the projector `Q₂ Q₂ᵀ = I − Q₁ Q₁ᵀ`. So this
//! factor keeps `L` itself, the orthonormal `Q₁` (`n × nact`) and `R`, and applies `L⁻¹`,
//! `L⁻ᵀ` by triangular solves. A new Hessian costs its Cholesky factorisation alone (no
//! inverse, no `n × n` copy at every solve); a normal `a` is projected as `v = L⁻¹ a` (a
//! forward solve that starts at the normal's first entry), split into `d₁ = Q₁ᵀ v` and
//! `v₂ = v − Q₁ d₁` by classical Gram–Schmidt with one reorthogonalisation when the first
//! pass cancels (so `‖v₂‖` is exact to rounding, as the dependence test needs), and its
//! addition appends the column `v₂ / ‖v₂‖` to `Q₁` and `[d₁; ‖v₂‖]` to `R`: O(n · nact),
//! no rotation. A removal restores `R`'s triangle by Givens rotations, applied to the
//! columns of `Q₁` too.
//!
//! In the notation of the method, `d = Jᵀ a` splits into `d₁` and `‖d₂‖ = ‖v₂‖`; the primal
//! direction `J₂ d₂` is `L⁻ᵀ v₂` and the dual direction `R⁻¹ d₁`.
//!
//! All matrices are dense, column-major, `n × n`.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::kernels::dot;

/// `L`, `Q₁`, `R` and the last projected normal, for one problem size.
#[derive(Debug, Clone)]
pub(super) struct Factor {
    n: usize,
    /// Cholesky factor of the last accepted Hessian (lower triangle, column-major).
    l: Vec<f64>,
    /// `1 / L_ii`.
    l_inv_diag: Vec<f64>,
    /// `Q₁`: orthonormal columns, the first `nact` in use; the rest serves as scratch.
    q: Vec<f64>,
    /// Rows of column `k` of `Q₁` before `start[k]` are 0.
    start: Vec<usize>,
    r: Vec<f64>,
    nact: usize,
    /// The last projected normal: `v₂` (rows before `v_start` are 0), `d₁` and the squared
    /// norms `‖v₂‖²`, `‖v‖²`.
    v: Vec<f64>,
    v_start: usize,
    d1: Vec<f64>,
    outside: f64,
    whole: f64,
    /// Scratch of length `n`: the Gram–Schmidt coefficients, and `L⁻¹ q` in
    /// [`Self::minimiser`].
    coef: Vec<f64>,
    y: Vec<f64>,
}

/// Takes the square root of column `k`'s pivot and divides the column below it by that
/// root; `Err((k, pivot))` when the pivot is not safely positive.
#[inline]
fn pivot_column(l: &mut [f64], n: usize, k: usize) -> Result<(), (usize, f64)> {
    let pivot = l[k + k * n];
    if pivot.is_nan() || pivot <= f64::EPSILON * n as f64 {
        return Err((k, pivot));
    }
    let d = pivot.sqrt();
    l[k + k * n] = d;
    let inv = 1.0 / d;
    l[k * n + k + 1..(k + 1) * n]
        .iter_mut()
        .for_each(|v| *v *= inv);
    Ok(())
}

/// `Σ vals[t] · x[cols[t]]`, four accumulators.
#[inline]
pub(super) fn sparse_dot(cols: &[u32], vals: &[f64], x: &[f64]) -> f64 {
    let len = cols.len().min(vals.len());
    let (cols, vals) = (&cols[..len], &vals[..len]);
    let (cc, cv) = (cols.chunks_exact(4), vals.chunks_exact(4));
    let mut s = cc
        .remainder()
        .iter()
        .zip(cv.remainder())
        .map(|(&c, v)| v * x[c as usize])
        .sum::<f64>();
    let mut acc = [0.0; 4];
    for (c, v) in cc.zip(cv) {
        for l in 0..4 {
            acc[l] += v[l] * x[c[l] as usize];
        }
    }
    s += (acc[0] + acc[1]) + (acc[2] + acc[3]);
    s
}

/// A rotation `(c, s)` with `[c s; −s c] [a; b] = [ρ; 0]`, and `ρ`.
#[inline]
fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    let mut rho = (a * a + b * b).sqrt();
    if !rho.is_finite() || rho < f64::MIN_POSITIVE {
        rho = a.hypot(b);
    }
    if rho == 0.0 {
        (1.0, 0.0, 0.0)
    } else {
        (a / rho, b / rho, rho)
    }
}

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

/// Rotates columns `a < b` of the column-major `n`-row matrix `m` over rows `from..n`.
#[inline]
fn rotate_columns(m: &mut [f64], n: usize, (a, b): (usize, usize), from: usize, c: f64, s: f64) {
    let (left, right) = m.split_at_mut(b * n);
    let a = &mut left[a * n + from..(a + 1) * n];
    let b = &mut right[from..n];
    for (x, y) in a.iter_mut().zip(b.iter_mut()) {
        let (xv, yv) = (*x, *y);
        *x = c * xv + s * yv;
        *y = c * yv - s * xv;
    }
}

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
    pub(super) fn new(n: usize) -> Self {
        Self {
            n,
            l: vec![0.0; n * n],
            l_inv_diag: vec![0.0; n],
            q: vec![0.0; n * n],
            start: vec![0; n],
            r: vec![0.0; n * n],
            nact: 0,
            v: vec![0.0; n],
            v_start: n,
            d1: vec![0.0; n],
            outside: 0.0,
            whole: 0.0,
            coef: vec![0.0; n],
            y: vec![0.0; n],
        }
    }

    /// Number of active normals in the factorisation.
    pub(super) fn nact(&self) -> usize {
        self.nact
    }

    /// Cholesky of `h` (the lower triangle of the column-major, already scaled Hessian),
    /// with no normal active. On failure returns the column and its pivot and keeps the
    /// previous `L`. The unused `Q₁` serves as scratch.
    pub(super) fn set_hessian(&mut self, h: &[f64]) -> Result<(), (usize, f64)> {
        let n = self.n;
        self.nact = 0;
        let l = &mut self.q;
        for c in 0..n {
            l[c * n + c..(c + 1) * n].copy_from_slice(&h[c * n + c..(c + 1) * n]);
        }
        // Right-looking, column-oriented: every inner loop runs down a contiguous column.
        // Four pivots at a time: columns k + 1 … k + 3 are finished first, then each later
        // column takes the four updates in one pass, `((l_c − l_k·a) − l_{k+1}·b) − …`: the
        // same operations in the same order as one pivot at a time, with a quarter of the
        // passes over the columns (each pass has a fixed cost the short columns feel). The
        // last columns go two and one at a time.
        let mut k = 0;
        while k + 4 <= n {
            for j in k..k + 4 {
                pivot_column(l, n, j)?;
                // the block's later columns take column j's update now, in pivot order
                let (head, tail) = l.split_at_mut((j + 1) * n);
                let col_j = &head[j * n..];
                // columns by index, not `chunks_exact_mut(n)`, which divides by `n` each call
                for c in j + 1..k + 4 {
                    let lc = &mut tail[(c - j - 1) * n..(c - j) * n];
                    let a = col_j[c];
                    if a != 0.0 {
                        for (v, &x) in lc[c..n].iter_mut().zip(&col_j[c..n]) {
                            *v -= x * a;
                        }
                    }
                }
            }
            let (head, tail) = l.split_at_mut((k + 4) * n);
            let (c0, rest) = head[k * n..].split_at(n);
            let (c1, rest) = rest.split_at(n);
            let (c2, c3) = rest.split_at(n);
            for c in k + 4..n {
                let lc = &mut tail[(c - k - 4) * n..(c - k - 3) * n];
                let m = [c0[c], c1[c], c2[c], c3[c]];
                if m.iter().all(|&x| x != 0.0) {
                    for ((((v, &x0), &x1), &x2), &x3) in lc[c..n]
                        .iter_mut()
                        .zip(&c0[c..n])
                        .zip(&c1[c..n])
                        .zip(&c2[c..n])
                        .zip(&c3[c..n])
                    {
                        *v = (((*v - x0 * m[0]) - x1 * m[1]) - x2 * m[2]) - x3 * m[3];
                    }
                } else {
                    // a zero multiplier (the slacks' columns) adds nothing: the others in order
                    for (col, &a) in [c0, c1, c2, c3].into_iter().zip(&m) {
                        if a != 0.0 {
                            for (v, &x) in lc[c..n].iter_mut().zip(&col[c..n]) {
                                *v -= x * a;
                            }
                        }
                    }
                }
            }
            k += 4;
        }
        while k < n {
            pivot_column(l, n, k)?;
            if k + 1 == n {
                break;
            }
            let (k1, a1) = (k + 1, l[k + 1 + k * n]);
            if a1 != 0.0 {
                let (head, tail) = l.split_at_mut(k1 * n);
                for (lc, &lk) in tail[k1..n].iter_mut().zip(&head[k * n + k1..(k + 1) * n]) {
                    *lc -= lk * a1;
                }
            }
            pivot_column(l, n, k1)?;
            let (head, tail) = l.split_at_mut((k + 2) * n);
            let (colk, colk1) = head[k * n..].split_at(n);
            for c in k + 2..n {
                let lc = &mut tail[(c - k - 2) * n..(c - k - 1) * n];
                let (a, b) = (colk[c], colk1[c]);
                let (lk, lk1) = (&colk[c..n], &colk1[c..n]);
                match (a != 0.0, b != 0.0) {
                    (true, true) => {
                        for ((v, &x), &y) in lc[c..n].iter_mut().zip(lk).zip(lk1) {
                            *v = (*v - x * a) - y * b;
                        }
                    }
                    (true, false) => {
                        for (v, &x) in lc[c..n].iter_mut().zip(lk) {
                            *v -= x * a;
                        }
                    }
                    (false, true) => {
                        for (v, &y) in lc[c..n].iter_mut().zip(lk1) {
                            *v -= y * b;
                        }
                    }
                    (false, false) => {}
                }
            }
            k += 2;
        }
        self.accept();
        Ok(())
    }

    /// Makes the factor just computed in the scratch (`Q₁`'s place) the current one.
    fn accept(&mut self) {
        let n = self.n;
        std::mem::swap(&mut self.l, &mut self.q);
        for (k, d) in self.l_inv_diag.iter_mut().enumerate() {
            *d = 1.0 / self.l[k + k * n];
        }
        self.nact = 0;
    }

    /// The factor of `Ŝ + Σ_r x_r x_rᵀ` from the last one's, with no normal active, where `Ŝ`
    /// moves the first `n_u` variables `b` places on: its first `b` variables have the
    /// diagonal `head²` and no coupling, variable `i + b < n_u` is the last Hessian's `i`
    /// with its row scaled by `row_scale[i + b]`, and the variables from `n_u` on keep their
    /// places, rows scaled as well. The last `L`'s leading block is the factor of the leading
    /// block, so `Ŝ`'s factor is a scaled copy of it; the (at most three) `x_r`, the columns
    /// of `xs` (`n_u` rows each, overwritten), are then added by rank-one updates, all in one
    /// pass down each column: O(n_u²) against the Cholesky's O(n³/6). The last Hessian must
    /// not couple its first `n_u` variables with the rest. On failure returns the column and
    /// its pivot and keeps the previous `L`. The unused `Q₁` serves as scratch.
    pub(super) fn slide(
        &mut self,
        n_u: usize,
        b: usize,
        head: &[f64],
        row_scale: &[f64],
        xs: &mut [f64],
    ) -> Result<(), (usize, f64)> {
        let n = self.n;
        // `Q₁` becomes scratch, as in `set_hessian`
        self.nact = 0;
        let (old, l) = (&self.l, &mut self.q);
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
                return Err((k, pivot));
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

    /// `½ xᵀ L Lᵀ x`, the Hessian's quadratic form from its factor.
    pub(super) fn half_quadratic(&self, x: &[f64]) -> f64 {
        let n = self.n;
        let mut s = 0.0;
        for j in 0..n {
            let y = dot(&self.l[j * n + j..(j + 1) * n], &x[j..n]);
            s += y * y;
        }
        0.5 * s
    }

    /// Back to no active normal.
    pub(super) fn reset(&mut self) {
        self.nact = 0;
    }

    /// Projects the sparse normal `a = sign · Σ vals[t] e_{cols[t]}`: `v = L⁻¹ a`, split into
    /// `d₁ = Q₁ᵀ v` and `v₂ = v − Q₁ d₁`, kept for [`Self::directions`] and [`Self::add`].
    pub(super) fn project(&mut self, cols: &[u32], vals: &[f64], sign: f64) {
        let n = self.n;
        let first = cols.iter().map(|&c| c as usize).min().unwrap_or(n);
        let v = &mut self.v;
        v.fill(0.0);
        for (&c, &x) in cols.iter().zip(vals) {
            v[c as usize] += sign * x;
        }
        // `L⁻¹` keeps the zeros before the first entry
        forward_solve(&self.l, &self.l_inv_diag, n, first, v);
        self.whole = dot(&v[first..], &v[first..]);
        self.v_start = first;
        self.d1[..self.nact].fill(0.0);
        self.orthogonalise();
        // Twice is enough: a second pass when the first cancelled more than half of `v`.
        if self.outside < 0.5 * self.whole {
            self.orthogonalise();
        }
    }

    /// One classical Gram–Schmidt pass of `v` against `Q₁`, accumulated into `d₁`.
    fn orthogonalise(&mut self) {
        self.v_start = gram_schmidt(
            &self.q,
            &self.start[..self.nact],
            self.n,
            &mut self.v,
            self.v_start,
            &mut self.coef,
            &mut self.d1,
        );
        self.outside = dot(&self.v[self.v_start..], &self.v[self.v_start..]);
    }

    /// The column-major `L` of the last successful `set_hessian`.
    #[cfg(test)]
    pub(super) fn lower(&self) -> &[f64] {
        &self.l
    }

    /// The last projection's `v₂` (all `n` rows) and `d₁` (first `nact` entries).
    #[cfg(test)]
    pub(super) fn projected(&self) -> (&[f64], &[f64]) {
        (&self.v, &self.d1[..self.nact])
    }

    /// Squared norms `(‖v₂‖², ‖v‖²)` of the last projection: `v₂` is the part of the normal
    /// outside the active span.
    pub(super) fn split_norms(&self) -> (f64, f64) {
        (self.outside, self.whole)
    }

    /// Primal direction `z = L⁻ᵀ v₂` (`= J₂ d₂`) and dual direction `r = R⁻¹ d₁` (first `nact`
    /// entries) of the last projection.
    pub(super) fn directions(&self, z: &mut [f64], r: &mut [f64]) {
        backward_solve(&self.l, &self.l_inv_diag, self.n, &self.v, z);
        r[..self.nact].copy_from_slice(&self.d1[..self.nact]);
        self.solve_r(r);
    }

    /// The minimiser on the active set. With `y = L⁻¹ q` split into `w₁ = Q₁ᵀ y` and
    /// `y₂ = y − Q₁ w₁` (two Gram–Schmidt passes: the part of `q` in the active span may be
    /// much the larger), and `v = R⁻ᵀ b` (`b` the active bounds, the first `nact` entries of
    /// `t` on entry, overwritten): `x = L⁻ᵀ (Q₁ v − y₂)` and `u = R⁻¹ (v + w₁)`.
    pub(super) fn minimiser(&mut self, q: &[f64], t: &mut [f64], x: &mut [f64], u: &mut [f64]) {
        let n = self.n;
        let nact = self.nact;
        let y = &mut self.y;
        y.copy_from_slice(&q[..n]);
        let first = y.iter().position(|&v| v != 0.0).unwrap_or(n);
        forward_solve(&self.l, &self.l_inv_diag, n, first, y);
        let w1 = &mut u[..nact];
        w1.fill(0.0);
        let start = &self.start[..nact];
        let mut y_start = first;
        for _ in 0..2 {
            y_start = gram_schmidt(&self.q, start, n, y, y_start, &mut self.coef, w1);
        }
        self.solve_rt(t);
        // `y ← Q₁ v − y₂`, then `x = L⁻ᵀ y`
        let y = &mut self.y;
        y.iter_mut().for_each(|v| *v = -*v);
        for k in 0..nact {
            let tk = t[k];
            let from = self.start[k];
            for (yi, &qi) in y[from..].iter_mut().zip(&self.q[k * n + from..(k + 1) * n]) {
                *yi += tk * qi;
            }
        }
        backward_solve(&self.l, &self.l_inv_diag, n, &self.y, x);
        for (uk, &vk) in u[..nact].iter_mut().zip(&t[..nact]) {
            *uk += vk;
        }
        self.solve_r(u);
    }

    /// `v ← R⁻¹ v` on the first `nact` entries (by columns of R).
    pub(super) fn solve_r(&self, v: &mut [f64]) {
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
    pub(super) fn solve_rt(&self, v: &mut [f64]) {
        let n = self.n;
        for i in 0..self.nact {
            let col = &self.r[i * n..i * n + i + 1];
            v[i] = (v[i] - dot(&col[..i], &v[..i])) / col[i];
        }
    }

    /// Appends the last projected normal. The caller checks that it is independent of the
    /// active normals (`‖v₂‖` not negligible).
    pub(super) fn add(&mut self) {
        let n = self.n;
        let q = self.nact;
        let rho = self.outside.sqrt();
        let inv = 1.0 / rho;
        let from = self.v_start;
        let col = &mut self.q[q * n..(q + 1) * n];
        col[..from].fill(0.0);
        for (c, &v) in col[from..].iter_mut().zip(&self.v[from..]) {
            *c = v * inv;
        }
        self.start[q] = from;
        self.r[q * n..q * n + q].copy_from_slice(&self.d1[..q]);
        self.r[q * n + q] = rho;
        self.nact += 1;
    }

    /// Removes the active normal at position `idx` (`idx < nact`).
    pub(super) fn remove(&mut self, idx: usize) {
        let n = self.n;
        let q = self.nact;
        // Shift R's later columns left: it becomes upper Hessenberg from `idx` on, with `Q₁`
        // unchanged; the rotations that restore the triangle turn `Q₁`'s last column into
        // the one that leaves.
        for k in idx..q - 1 {
            let (head, tail) = self.r.split_at_mut((k + 1) * n);
            head[k * n..k * n + k + 2].copy_from_slice(&tail[..k + 2]);
        }
        for k in idx..q - 1 {
            let (a, b) = (self.r[k + k * n], self.r[k + 1 + k * n]);
            let (c, s, rho) = givens(a, b);
            self.r[k + k * n] = rho;
            self.r[k + 1 + k * n] = 0.0;
            if s == 0.0 && c == 1.0 {
                continue;
            }
            for col in k + 1..q - 1 {
                let (x, y) = (self.r[k + col * n], self.r[k + 1 + col * n]);
                self.r[k + col * n] = c * x + s * y;
                self.r[k + 1 + col * n] = c * y - s * x;
            }
            let from = self.start[k].min(self.start[k + 1]);
            // rows before both starts are 0 in both columns and stay so
            rotate_columns(&mut self.q, n, (k, k + 1), from, c, s);
            self.start[k] = from;
            self.start[k + 1] = from;
        }
        self.nact -= 1;
    }
}
