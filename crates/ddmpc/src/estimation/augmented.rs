//! The Kalman filter of the estimator, written for its block structure: on `z = [x̄; d]` with
//! `F = [[A, B_d], [0, I]]`, diagonal `Q` and `R`, and `H` selecting measured states. The same
//! update as [`KalmanFilter`](super::kalman::KalmanFilter) on those matrices, in about a
//! quarter of the flops: the disturbance rows of `F` are an identity, and `H` only picks
//! rows and columns of `P`. Buffers are allocated once; a step does not allocate.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::error::{Error, Result};

/// Dimensions, noise and work buffers; the state and covariance are the caller's.
#[derive(Debug, Clone)]
pub struct AugmentedFilter {
    nx: usize,
    nz: usize,
    /// State measured by each measurement row (all `< nx`).
    measured: Vec<usize>,
    /// Diagonal of `Q` (`nz`) and of `R` (`ny`).
    q: Vec<f64>,
    r: Vec<f64>,
    /// `[A, B_d] P`, `nx × nz` row-major.
    t: Vec<f64>,
    /// Nonzero rows `lo..hi` of each column of `M` at this step.
    rows: Vec<(usize, usize)>,
    x_top: Vec<f64>,
    /// Cholesky factor of `S = H P Hᵀ + R`, `ny × ny` column-major (lower triangle).
    l: Vec<f64>,
    /// `P Hᵀ L⁻ᵀ`, `nz × ny` column-major.
    w: Vec<f64>,
}

impl AugmentedFilter {
    /// A filter of `nx` states and `q.len() − nx` disturbances, measuring `measured`.
    pub fn new(nx: usize, measured: Vec<usize>, q: Vec<f64>, r: Vec<f64>) -> Self {
        let (nz, ny) = (q.len(), measured.len());
        debug_assert!(measured.iter().all(|&s| s < nx) && r.len() == ny && nz >= nx);
        Self {
            nx,
            nz,
            measured,
            q,
            r,
            t: vec![0.0; nx * nz],
            rows: vec![(0, 0); nz],
            x_top: vec![0.0; nx],
            l: vec![0.0; ny * ny],
            w: vec![0.0; nz * ny],
        }
    }

    /// The diagonal of `R`, one variance per measurement row (it may change every step).
    pub fn measurement_variance_mut(&mut self) -> &mut [f64] {
        &mut self.r
    }

    /// Time update `z ← F z + [w; 0]`, `P ← F P Fᵀ + Q` with `F = [[A, B_d], [0, I]]`; `a` is
    /// `nx × nx`, `b_d` is `nx × n_d`, both column-major, `p` is `nz × nz` column-major and
    /// symmetric.
    pub fn predict(&mut self, z: &mut [f64], p: &mut [f64], a: &[f64], b_d: &[f64], w: &[f64]) {
        let (nx, nz) = (self.nx, self.nz);
        // column q of M = [A, B_d], cut to its nonzero rows (A is block triangular, B_d sparse)
        for q in 0..nz {
            let col = m_col(a, b_d, nx, q);
            let lo = col.iter().position(|&v| v != 0.0).unwrap_or(nx);
            let hi = col.iter().rposition(|&v| v != 0.0).map_or(lo, |i| i + 1);
            self.rows[q] = (lo, hi);
        }
        self.x_top.copy_from_slice(&w[..nx]);
        for (q, &(lo, hi)) in self.rows.iter().enumerate() {
            axpy(z[q], &m_col(a, b_d, nx, q)[lo..hi], &mut self.x_top[lo..hi]);
        }
        z[..nx].copy_from_slice(&self.x_top);
        // T = M P, the top rows of F P (its bottom rows are P's own), row-major: row r is
        // Σ_q M[r, q] P[q, :], and P[q, :] is column q
        self.t.fill(0.0);
        for (q, &(lo, hi)) in self.rows.iter().enumerate() {
            let (col, pq) = (m_col(a, b_d, nx, q), &p[q * nz..(q + 1) * nz]);
            for r in lo..hi {
                if col[r] != 0.0 {
                    axpy(col[r], pq, &mut self.t[r * nz..(r + 1) * nz]);
                }
            }
        }
        // P11 = M Tᵀ (lower triangle, mirrored), P12 = T[:, nx..] (F's right columns are
        // [B_d; I]), P22 unchanged
        for c in 0..nx {
            p[c * nz + c..c * nz + nx].fill(0.0);
            for (q, &(lo, hi)) in self.rows.iter().enumerate() {
                let lo = lo.max(c);
                if lo < hi {
                    let col = &m_col(a, b_d, nx, q)[lo..hi];
                    axpy(self.t[c * nz + q], col, &mut p[c * nz + lo..c * nz + hi]);
                }
            }
            for r in c + 1..nx {
                p[r * nz + c] = p[c * nz + r];
            }
            for j in nx..nz {
                let v = self.t[c * nz + j];
                p[j * nz + c] = v;
                p[c * nz + j] = v;
            }
        }
        for (i, &qi) in self.q.iter().enumerate() {
            p[i * nz + i] += qi;
        }
    }

    /// The normalised innovation `|e_i| / √S_ii` of each measurement row, `S = H P Hᵀ + R`.
    pub fn normalised_innovation(&self, p: &[f64], e: &[f64], out: &mut [f64]) {
        let nz = self.nz;
        for ((o, &ei), (&s, &r)) in out.iter_mut().zip(e).zip(self.measured.iter().zip(&self.r)) {
            *o = ei.abs() / (p[s * nz + s] + r).sqrt();
        }
    }

    /// Measurement update with the innovation `e = y − H z` (the caller forms it, so an angle
    /// can be wrapped): with `S = H P Hᵀ + R = L Lᵀ` and `W = P Hᵀ L⁻ᵀ`, `z ← z + W L⁻¹ e`
    /// and `P ← P − W Wᵀ` (the gain `K = W L⁻¹`). Rows with `skip[i]` take no part: the
    /// update is the one of the other rows alone. `e` is overwritten. On an innovation
    /// covariance that is not positive definite, `z` and `p` are unchanged.
    pub fn update(
        &mut self,
        z: &mut [f64],
        p: &mut [f64],
        e: &mut [f64],
        skip: &[bool],
    ) -> Result<()> {
        let (nz, ny) = (self.nz, self.measured.len());
        // S = P[sel, sel] + R, factored in place (lower triangle, column-major); a skipped
        // row is a unit block of its own, so its L column is zero below the diagonal
        for (j, &sj) in self.measured.iter().enumerate() {
            for (i, &si) in self.measured.iter().enumerate().skip(j) {
                self.l[j * ny + i] = if skip[i] || skip[j] {
                    0.0
                } else {
                    p[sj * nz + si]
                };
            }
            self.l[j * ny + j] = if skip[j] {
                1.0
            } else {
                self.l[j * ny + j] + self.r[j]
            };
        }
        for j in 0..ny {
            let mut d = self.l[j * ny + j];
            for k in 0..j {
                d -= self.l[k * ny + j] * self.l[k * ny + j];
            }
            if !(d > 0.0 && d.is_finite()) {
                return Err(Error::invalid(
                    "Kalman filter",
                    "H P Hᵀ + R",
                    "innovation covariance is not positive definite",
                ));
            }
            let d = d.sqrt();
            self.l[j * ny + j] = d;
            for i in j + 1..ny {
                let mut v = self.l[j * ny + i];
                for k in 0..j {
                    v -= self.l[k * ny + i] * self.l[k * ny + j];
                }
                self.l[j * ny + i] = v / d;
            }
        }
        // W[:, i] = (P[:, sel_i] − Σ_{j<i} L[i, j] W[:, j]) / L[i, i]; the same on e
        for (i, &si) in self.measured.iter().enumerate() {
            let (done, rest) = self.w.split_at_mut(i * nz);
            let wi = &mut rest[..nz];
            if skip[i] {
                wi.fill(0.0);
                e[i] = 0.0;
                continue;
            }
            wi.copy_from_slice(&p[si * nz..(si + 1) * nz]);
            for j in 0..i {
                let lij = self.l[j * ny + i];
                axpy(-lij, &done[j * nz..(j + 1) * nz], wi);
                e[i] -= lij * e[j];
            }
            let inv = 1.0 / self.l[i * ny + i];
            wi.iter_mut().for_each(|v| *v *= inv);
            e[i] *= inv;
        }
        for (i, &ei) in e.iter().enumerate() {
            axpy(ei, &self.w[i * nz..(i + 1) * nz], z);
        }
        // P −= W Wᵀ on the lower triangle, mirrored
        for c in 0..nz {
            for i in 0..ny {
                let wi = &self.w[i * nz..(i + 1) * nz];
                if wi[c] != 0.0 {
                    axpy(-wi[c], &wi[c..], &mut p[c * nz + c..(c + 1) * nz]);
                }
            }
            for r in c + 1..nz {
                p[r * nz + c] = p[c * nz + r];
            }
        }
        Ok(())
    }
}

/// Column `q` of `M = [A, B_d]` (`nx` rows).
#[inline]
fn m_col<'a>(a: &'a [f64], b_d: &'a [f64], nx: usize, q: usize) -> &'a [f64] {
    if q < nx {
        &a[q * nx..(q + 1) * nx]
    } else {
        &b_d[(q - nx) * nx..(q - nx + 1) * nx]
    }
}

/// `y += a x`.
#[inline]
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, &xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, DVector};
    use proptest::prelude::*;

    use super::*;
    use crate::estimation::kalman::KalmanFilter;

    /// Uniform in [-1, 1) from a 64-bit LCG.
    fn uniform(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// A case shaped like the estimator's: `A` block lower triangular, `B_d` with zero rows,
    /// `P` symmetric positive definite, `Q` and `R` diagonal.
    #[allow(clippy::type_complexity)]
    fn case(
        seed: &mut u64,
        nx: usize,
        nd: usize,
        measured: &[usize],
    ) -> (
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
    ) {
        let nz = nx + nd;
        let a: Vec<f64> = (0..nx * nx)
            .map(|i| {
                let (r, c) = (i % nx, i / nx);
                if c >= 4 && r < 4 {
                    0.0
                } else {
                    uniform(seed) + if r == c { 1.0 } else { 0.0 }
                }
            })
            .collect();
        let b_d: Vec<f64> = (0..nx * nd)
            .map(|i| {
                if (i / nx + i % nx) % 3 == 0 {
                    0.0
                } else {
                    uniform(seed)
                }
            })
            .collect();
        let g = DMatrix::from_fn(nz, nz, |_, _| uniform(seed));
        let p = (&g * g.transpose() + DMatrix::identity(nz, nz) * 0.1)
            .as_slice()
            .to_vec();
        let q = (0..nz).map(|_| 0.01 + uniform(seed).abs()).collect();
        let r = measured
            .iter()
            .map(|_| 0.01 + uniform(seed).abs())
            .collect();
        let z = (0..nz).map(|_| uniform(seed)).collect();
        let w = (0..nx).map(|_| uniform(seed)).collect();
        (a, b_d, p, q, r, z, w)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn predict_and_update_match_the_dense_filter(
            mut seed in any::<u64>(),
            nx in prop::sample::select(vec![7usize, 9]),
            nd in 0usize..=7,
            mask in 1u32..(1 << 7),
            skip_mask in 0u32..(1 << 7),
        ) {
            let measured: Vec<usize> = (0..7).filter(|i| mask & (1 << i) != 0).collect();
            let nz = nx + nd;
            let (a, b_d, p0, q, r, z0, w) = case(&mut seed, nx, nd, &measured);
            let mut f = DMatrix::identity(nz, nz);
            f.view_mut((0, 0), (nx, nx)).copy_from_slice(&a);
            f.view_mut((0, nx), (nx, nd)).copy_from_slice(&b_d);
            let mut h = DMatrix::zeros(measured.len(), nz);
            for (row, &s) in measured.iter().enumerate() {
                h[(row, s)] = 1.0;
            }
            let y = DVector::from_fn(measured.len(), |_, _| uniform(&mut seed));

            let mut dense = KalmanFilter::new(nz, measured.len());
            dense.x.copy_from_slice(&z0);
            dense.p.copy_from_slice(&p0);
            let mut w_full = DVector::zeros(nz);
            w_full.rows_mut(0, nx).copy_from_slice(&w);
            dense.predict(&f, &w_full, &DMatrix::from_diagonal(&DVector::from_vec(q.clone())));
            let mut e_dense = y.clone();
            e_dense.gemv(-1.0, &h, &dense.x, 1.0);

            let mut filter = AugmentedFilter::new(nx, measured.clone(), q, r.clone());
            let (mut z, mut p) = (z0, p0);
            filter.predict(&mut z, &mut p, &a, &b_d, &w);
            let scale = dense.p.amax();
            for (u, v) in z.iter().zip(dense.x.iter()) {
                prop_assert!((u - v).abs() <= 1e-12 * (1.0 + v.abs()), "predicted z {u} vs {v}");
            }
            for (u, v) in p.iter().zip(dense.p.iter()) {
                prop_assert!((u - v).abs() <= 1e-12 * scale, "predicted P {u} vs {v}");
            }

            // skipped rows: the dense filter updates on the others alone
            let skip: Vec<bool> = (0..measured.len()).map(|i| skip_mask & (1 << i) != 0).collect();
            let kept: Vec<usize> = (0..measured.len()).filter(|&i| !skip[i]).collect();
            if !kept.is_empty() {
                let h_kept = DMatrix::from_fn(kept.len(), nz, |i, j| h[(kept[i], j)]);
                let r_kept = DVector::from_fn(kept.len(), |i, _| r[kept[i]]);
                let e_kept = DVector::from_fn(kept.len(), |i, _| e_dense[kept[i]]);
                let mut kept_filter = KalmanFilter::new(nz, kept.len());
                kept_filter.x.copy_from(&dense.x);
                kept_filter.p.copy_from(&dense.p);
                kept_filter
                    .update(&h_kept, &DMatrix::from_diagonal(&r_kept), &e_kept)
                    .unwrap();
                dense.x.copy_from(&kept_filter.x);
                dense.p.copy_from(&kept_filter.p);
            }
            let mut e: Vec<f64> = measured.iter().enumerate().map(|(i, &s)| y[i] - z[s]).collect();
            filter.update(&mut z, &mut p, &mut e, &skip).unwrap();
            for (u, v) in z.iter().zip(dense.x.iter()) {
                prop_assert!((u - v).abs() <= 1e-10 * (1.0 + v.abs()), "updated z {u} vs {v}");
            }
            for (u, v) in p.iter().zip(dense.p.iter()) {
                prop_assert!((u - v).abs() <= 1e-10 * scale, "updated P {u} vs {v}");
            }
            for c in 0..nz {
                for row in 0..c {
                    prop_assert_eq!(p[c * nz + row], p[row * nz + c]);
                }
            }
        }
    }

    #[test]
    fn an_innovation_covariance_that_is_not_positive_definite_changes_nothing() {
        // P = 0 on the measured state and R = 0: S = 0
        let mut filter = AugmentedFilter::new(2, vec![1], vec![0.0; 3], vec![0.0]);
        let mut p = vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let mut z = vec![1.0, 2.0, 3.0];
        let (p0, z0) = (p.clone(), z.clone());
        let err = filter
            .update(&mut z, &mut p, &mut [1.0], &[false])
            .unwrap_err();
        assert!(err.to_string().contains("positive definite"), "{err}");
        assert_eq!((z, p), (z0, p0));
    }
}
