//! The Goldfarb–Idnani factorisation and its updates.
//!
//! With the (scaled) Hessian `H = L Lᵀ` and the active normals `N` (one column per active
//! constraint), the method keeps `J = L⁻ᵀ Q` and the upper triangular `R` of
//! `L⁻¹ N = Q [R; 0]`. The first `nact` columns of `J` (`J₁`) span the active normals in the
//! metric of `H⁻¹`, the others (`J₂`) their null space. Adding or removing a normal is a
//! sequence of Givens rotations, O(n²), instead of a new factorisation. (One Householder
//! reflection per addition is as fast here but loses accuracy on the slack-structured
//! problems: KKT residuals 1e-11 instead of 1e-15.)
//!
//! An added normal's rotations pair the new active column with each later column in turn
//! (not neighbour with neighbour): `J = L⁻ᵀ` is upper triangular, and rotating column `q`
//! (nonzero in rows `..k`) with column `k > q` (rows `..=k`) leaves both nonzero only in
//! rows `..=k`, so `J₂` stays upper triangular from a reset through every addition and each
//! rotation, projection and sum runs over the column's nonzero rows only (half of `n`
//! on average). Each column's nonzero length is tracked; a removal can make one column of
//! `J₂` full, after which the rotations touch the full length as before.
//!
//! All matrices are dense, column-major, `n × n`.

/// `J`, `R` and `L⁻ᵀ` (to restart from) for one problem size.
#[derive(Debug, Clone)]
pub(super) struct Factor {
    n: usize,
    /// `L⁻ᵀ` of the last accepted Hessian (upper triangular).
    j0: Vec<f64>,
    j: Vec<f64>,
    /// Rows of each column of `J` that may be nonzero: rows `len[k]..` of column `k` are 0.
    len: Vec<usize>,
    r: Vec<f64>,
    nact: usize,
    /// `J = L⁻ᵀ` with no normal added since: [`Self::reset`] has nothing to do.
    clean: bool,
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

/// `aᵀ b` with four accumulators: one running sum would make every product wait for the
/// previous addition.
#[inline]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let mut s = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum::<f64>();
    let mut acc = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    s += (acc[0] + acc[1]) + (acc[2] + acc[3]);
    s
}

/// `Σ vals[t] · x[cols[t]]`, four accumulators.
#[inline]
pub(super) fn sparse_dot(cols: &[usize], vals: &[f64], x: &[f64]) -> f64 {
    let len = cols.len().min(vals.len());
    let (cols, vals) = (&cols[..len], &vals[..len]);
    let (cc, cv) = (cols.chunks_exact(4), vals.chunks_exact(4));
    let mut s = cc
        .remainder()
        .iter()
        .zip(cv.remainder())
        .map(|(&c, v)| v * x[c])
        .sum::<f64>();
    let mut acc = [0.0; 4];
    for (c, v) in cc.zip(cv) {
        for l in 0..4 {
            acc[l] += v[l] * x[c[l]];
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

/// Rotates columns `a < b` of the column-major `n`-row matrix `m` over their first `rows`
/// rows.
#[inline]
fn rotate_columns(m: &mut [f64], n: usize, (a, b): (usize, usize), rows: usize, c: f64, s: f64) {
    let (left, right) = m.split_at_mut(b * n);
    let a = &mut left[a * n..a * n + rows];
    let b = &mut right[..rows];
    for (x, y) in a.iter_mut().zip(b.iter_mut()) {
        let (xv, yv) = (*x, *y);
        *x = c * xv + s * yv;
        *y = c * yv - s * xv;
    }
}

impl Factor {
    pub(super) fn new(n: usize) -> Self {
        Self {
            n,
            j0: vec![0.0; n * n],
            j: vec![0.0; n * n],
            len: (1..=n).collect(),
            r: vec![0.0; n * n],
            nact: 0,
            clean: false,
        }
    }

    /// Number of active normals in the factorisation.
    pub(super) fn nact(&self) -> usize {
        self.nact
    }

    /// Cholesky of `h` (the lower triangle of the column-major, already scaled Hessian); on
    /// success stores `L⁻ᵀ`. On failure returns the column and its pivot and keeps the
    /// previous `L⁻ᵀ`. `self.j` serves as scratch.
    pub(super) fn set_hessian(&mut self, h: &[f64]) -> Result<(), (usize, f64)> {
        let n = self.n;
        self.clean = false;
        let l = &mut self.j;
        for c in 0..n {
            l[c * n + c..(c + 1) * n].copy_from_slice(&h[c * n + c..(c + 1) * n]);
        }
        // Right-looking, column-oriented: every inner loop runs down a contiguous column.
        // Two pivots at a time: column k + 1 is finished first, then each later column takes
        // both updates in one pass, `(l_c − l_k·a) − l_{k+1}·b`: the same operations in the
        // same order as one pivot at a time, with half the passes over the columns.
        let mut k = 0;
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
            for (c, lc) in tail
                .chunks_exact_mut(n)
                .enumerate()
                .map(|(i, v)| (k + 2 + i, v))
            {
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
        // X = L⁻ᵀ solves Lᵀ X = I: row i of X from the rows below it,
        // X[i][k] = −(Σ_{t=i+1..=k} L[t][i] X[t][k]) / L[i][i]. For one i the k are
        // independent (no chain of divisions), and each sum reads column i of L and column k
        // of X, both contiguous.
        for k in 0..n {
            self.j0[k * n + k + 1..(k + 1) * n].fill(0.0);
        }
        for i in (0..n).rev() {
            let rinv = 1.0 / l[i + i * n];
            self.j0[i * n + i] = rinv;
            let li = &l[i * n..(i + 1) * n];
            let x = &mut self.j0;
            // four columns k..k+4 per pass over the shared part t = i+1..=k of their sums
            let mut k = i + 1;
            while k + 4 <= n {
                let col = |q: usize| (k + q) * n;
                let (x0, x1, x2, x3) = (
                    &x[col(0) + i + 1..col(0) + k + 1],
                    &x[col(1) + i + 1..col(1) + k + 1],
                    &x[col(2) + i + 1..col(2) + k + 1],
                    &x[col(3) + i + 1..col(3) + k + 1],
                );
                let (mut s0, mut s1, mut s2, mut s3) = (0.0, 0.0, 0.0, 0.0);
                for ((((&lt, &a), &b), &c), &d) in
                    li[i + 1..=k].iter().zip(x0).zip(x1).zip(x2).zip(x3)
                {
                    s0 += lt * a;
                    s1 += lt * b;
                    s2 += lt * c;
                    s3 += lt * d;
                }
                let xt = |t: usize, q: usize| li[t] * x[col(q) + t];
                s1 += xt(k + 1, 1);
                s2 += xt(k + 1, 2) + xt(k + 2, 2);
                s3 += xt(k + 1, 3) + xt(k + 2, 3) + xt(k + 3, 3);
                for (q, sq) in [s0, s1, s2, s3].into_iter().enumerate() {
                    x[col(q) + i] = -sq * rinv;
                }
                k += 4;
            }
            for k in k..n {
                let xk = &x[k * n + i + 1..k * n + k + 1];
                x[k * n + i] = -dot(&li[i + 1..=k], xk) * rinv;
            }
        }
        self.reset();
        Ok(())
    }

    /// Back to no active normal: `J = L⁻ᵀ`.
    pub(super) fn reset(&mut self) {
        if !self.clean {
            self.j.copy_from_slice(&self.j0);
            for (k, len) in self.len.iter_mut().enumerate() {
                *len = k + 1;
            }
            self.clean = true;
        }
        self.nact = 0;
    }

    /// Column `k` of `J` down to its last row that may be nonzero.
    #[inline]
    pub(super) fn col(&self, k: usize) -> &[f64] {
        let n = self.n;
        &self.j[k * n..k * n + self.len[k]]
    }

    /// `d = Jᵀ n` for a sparse normal `sign · Σ vals[t] e_{cols[t]}`.
    pub(super) fn project(&self, cols: &[usize], vals: &[f64], sign: f64, d: &mut [f64]) {
        let n = self.n;
        // a column whose nonzero rows end before the normal's first entry gives 0
        let first = cols.iter().copied().min().unwrap_or(n);
        for (k, dk) in d.iter_mut().enumerate().take(n) {
            *dk = if self.len[k] <= first {
                0.0
            } else {
                sign * sparse_dot(cols, vals, &self.j[k * n..(k + 1) * n])
            };
        }
    }

    /// Squared norms `(‖d₂‖², ‖d‖²)` of `d = Jᵀ n`: `d₂` is the part outside the active span.
    pub(super) fn split_norms(&self, d: &[f64]) -> (f64, f64) {
        let (d1, d2) = (&d[..self.nact], &d[self.nact..self.n]);
        let (d1, d2) = (dot(d1, d1), dot(d2, d2));
        (d2, d1 + d2)
    }

    /// Primal direction `z = J₂ d₂` and dual direction `r = R⁻¹ d₁` (first `nact` entries).
    pub(super) fn directions(&self, d: &[f64], z: &mut [f64], r: &mut [f64]) {
        let n = self.n;
        z.iter_mut().for_each(|v| *v = 0.0);
        for k in self.nact..n {
            let dk = d[k];
            if dk != 0.0 {
                for (zi, &ji) in z.iter_mut().zip(self.col(k)) {
                    *zi += dk * ji;
                }
            }
        }
        r[..self.nact].copy_from_slice(&d[..self.nact]);
        self.solve_r(r);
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

    /// Appends the normal whose projection is `d = Jᵀ n` (overwritten). The caller checks
    /// that `n` is independent of the active normals (`‖d₂‖` not negligible).
    pub(super) fn add(&mut self, d: &mut [f64]) {
        let n = self.n;
        let q = self.nact;
        // column q with each later column in turn: J₂ keeps its triangle (module docs)
        for k in q + 1..n {
            if d[k] == 0.0 {
                continue;
            }
            let (c, s, rho) = givens(d[q], d[k]);
            d[q] = rho;
            d[k] = 0.0;
            let rows = self.len[q].max(self.len[k]);
            rotate_columns(&mut self.j, n, (q, k), rows, c, s);
            self.len[q] = rows;
            self.len[k] = rows;
        }
        self.r[q * n..q * n + q + 1].copy_from_slice(&d[..=q]);
        self.nact += 1;
        self.clean = false;
    }

    /// Removes the active normal at position `idx` (`idx < nact`).
    pub(super) fn remove(&mut self, idx: usize) {
        let n = self.n;
        let q = self.nact;
        // Shift the later columns left: R becomes upper Hessenberg from `idx` on.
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
            let rows = self.len[k].max(self.len[k + 1]);
            rotate_columns(&mut self.j, n, (k, k + 1), rows, c, s);
            self.len[k] = rows;
            self.len[k + 1] = rows;
        }
        self.nact -= 1;
    }
}
