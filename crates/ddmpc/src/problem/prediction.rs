//! LTV prediction, eq (24): `x_p(k+j) = S_j U + F_j` for `j = 0..=N`, built by running the
//! incremental model (eq 23) forward with the time-varying `M(k+j)`, which forms the products
//! `M(k+j−1)···M(k+s+1) P` column by column without multiplying matrices.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{DMatrix, DVector};

use crate::problem::Sliding;
#[allow(unused_imports)] // for the docs
use crate::problem::StepData;
use crate::stages::ltv::{LtvModel, NU};

/// Predicted incremental states as affine functions of `U = [Δu(k); …; Δu(k+N−1)]`.
#[derive(Debug, Clone)]
pub struct Prediction {
    /// `N`.
    pub horizon: usize,
    /// Length of `x_p`.
    pub np: usize,
    /// Column-major `((N+1)·np) × (2N)`; block `j` holds `∂x_p(k+j)/∂U`. Only the columns
    /// of the increments before stage `j` are kept (`col < NU·j`): the rest is zero by
    /// structure, never read, and not written, so a cold build touches half the buffer.
    sx: Sliding,
    /// `np` zeros: a column of `S` past its block's increments.
    zeros: Vec<f64>,
    /// `(N+1)·np`; block `j` is the free response `x_p(k+j)` at `U = 0`.
    fx: Vec<f64>,
    /// The pose rows of `S` again, row-major `((N+1)·3) × (2N)` (block `j`'s rows keep their
    /// first `NU·j` columns, as `sx`): the condensed Hessian's products run along them.
    pose: Sliding,
    pose_offset: usize,
    /// The step and model revision `sx` holds.
    built: Option<(usize, u64)>,
}

impl Prediction {
    /// Buffers for `x_p` of length `np` over `horizon` stages.
    pub fn new(np: usize, horizon: usize) -> Self {
        let rows = (horizon + 1) * np;
        Self {
            horizon,
            np,
            sx: Sliding::zeros(rows * NU * horizon),
            zeros: vec![0.0; np],
            pose: Sliding::zeros((horizon + 1) * 3 * NU * horizon),
            pose_offset: 0,
            fx: vec![0.0; rows],
            built: None,
        }
    }

    fn rows(&self) -> usize {
        (self.horizon + 1) * self.np
    }

    /// Fills `S_j, F_j` for the model stages `k..k+N` from the measured `x_p(k)`, with
    /// `extra_affine` (block `j` added to `c(k+j)`, empty for none) as in [`StepData`].
    /// Allocation-free; `model` must have stages up to `k + N − 1`.
    ///
    /// `S` depends on the stages alone: at the step after the last build on the same
    /// [`LtvModel::revision`], block `(j, s)` is the last build's block `(j+1, s+1)`, so only
    /// block `N` is new (O(N) instead of O(N²) columns), and the result is the full build's
    /// bit for bit (the same products in the same order).
    pub fn build(&mut self, model: &LtvModel, k: usize, xp0: &[f64], extra_affine: &[f64]) {
        let key = (k, model.revision());
        self.pose_offset = model.pose_offset;
        match self.built {
            Some(b) if b == key => {}
            Some((kb, rev)) if rev == key.1 && kb + 1 == k => {
                self.shift_forced(model, k);
                let w = NU * self.horizon;
                self.pose.advance(3 * w + NU);
                self.copy_pose_rows(self.horizon);
            }
            _ => {
                for j in 1..=self.horizon {
                    self.forced_block(model, k, j);
                }
                for j in 0..=self.horizon {
                    self.copy_pose_rows(j);
                }
            }
        }
        self.built = Some(key);
        self.free(model, k, xp0, extra_affine);
    }

    /// The step and model revision `S` was last built for.
    pub fn built_for(&self) -> Option<(usize, u64)> {
        self.built
    }

    /// Rows `j` of `pose` from `S`.
    fn copy_pose_rows(&mut self, j: usize) {
        let (w, po, rows) = (NU * self.horizon, self.pose_offset, self.rows());
        let (sx, pose) = (self.sx.get(), self.pose.get_mut());
        for r in 0..3 {
            let out = &mut pose[(3 * j + r) * w..(3 * j + r + 1) * w];
            for (col, o) in out[..NU * j].iter_mut().enumerate() {
                *o = sx[col * rows + j * self.np + po + r];
            }
        }
    }

    /// `∂x̄_K(k+j)[r] / ∂U`, the pose row `r` of block `j` over the increments before stage
    /// `j` (its first `NU·j` columns; the others are zero).
    #[inline]
    pub fn pose_row(&self, j: usize, r: usize) -> &[f64] {
        let w = NU * self.horizon;
        let start = (3 * j + r) * w;
        &self.pose.get()[start..start + NU * j]
    }

    /// Free response `F_j`: `x⁺ = A x + B ū_prev + c`, `ū_prev⁺ = ū_prev`.
    fn free(&mut self, model: &LtvModel, k: usize, xp0: &[f64], extra_affine: &[f64]) {
        let (np, nx) = (self.np, model.nx);
        self.fx[..np].copy_from_slice(xp0);
        for j in 1..=self.horizon {
            let stage = k + j - 1;
            let (a, b, c) = (model.a(stage), model.b(stage), model.c(stage));
            let (prev, next) = self.fx.split_at_mut(j * np);
            let z = &prev[(j - 1) * np..];
            apply_m(a, b, nx, z, &mut next[..np]);
            for (o, ci) in next[..nx].iter_mut().zip(c) {
                *o += ci;
            }
            if let Some(e) = extra_affine.get((j - 1) * nx..j * nx) {
                for (o, ei) in next[..nx].iter_mut().zip(e) {
                    *o += ei;
                }
            }
        }
    }

    /// Block `j` of `S` from block `j − 1`: the columns of earlier increments propagate
    /// through `M(k+j−1)`, the increment of stage `j − 1` enters through `P = [B; I]`.
    fn forced_block(&mut self, model: &LtvModel, k: usize, j: usize) {
        let (np, nx, rows) = (self.np, model.nx, self.rows());
        let stage = k + j - 1;
        let (a, b) = (model.a(stage), model.b(stage));
        let sx = self.sx.get_mut();
        // the state count chosen once per block, not per column, so that the fixed-size
        // product inlines into the column loop
        match nx {
            9 => propagate_columns(sx, rows, np, nx, j, b, |z, out| {
                apply_m_fixed::<9>(a, b, z, out)
            }),
            7 => propagate_columns(sx, rows, np, nx, j, b, |z, out| {
                apply_m_fixed::<7>(a, b, z, out)
            }),
            _ => propagate_columns(sx, rows, np, nx, j, b, |z, out| apply_m(a, b, nx, z, out)),
        }
    }

    /// `S` of step `k` from that of step `k − 1` on the same stages. Block `(j, col)` sits at
    /// `base + col · rows + j · np`, so every block one stage and one increment back is `base`
    /// moved by `NU · rows + np`; what that leaves stale (the last increment's columns and
    /// block `N`) is rewritten.
    fn shift_forced(&mut self, model: &LtvModel, k: usize) {
        let (n, rows) = (self.horizon, self.rows());
        self.sx.advance(NU * rows + self.np);
        // the newest increment Δu(k+N−1) reaches x_p(k+N) only: block N, rewritten here
        self.forced_block(model, k, n);
    }

    /// `∂x_p(k+j)[r] / ∂U[col]`.
    #[inline]
    pub fn s(&self, j: usize, r: usize, col: usize) -> f64 {
        if col >= NU * j {
            return 0.0;
        }
        self.sx.get()[col * self.rows() + j * self.np + r]
    }

    /// Column `col` of block `j` of `S`.
    #[inline]
    pub fn s_col(&self, j: usize, col: usize) -> &[f64] {
        if col >= NU * j {
            return &self.zeros;
        }
        let start = col * self.rows() + j * self.np;
        &self.sx.get()[start..start + self.np]
    }

    /// Free response `x_p(k+j)`.
    #[inline]
    pub fn f(&self, j: usize) -> &[f64] {
        &self.fx[j * self.np..(j + 1) * self.np]
    }

    /// `(G, f)` of eq (24) for the outputs `x̄_K` at rows `pose_offset..+3` (allocates).
    pub fn output_matrices(&self, pose_offset: usize) -> (DMatrix<f64>, DVector<f64>) {
        let n = self.horizon;
        let mut g = DMatrix::zeros(3 * n, NU * n);
        let mut f = DVector::zeros(3 * n);
        for j in 1..=n {
            for r in 0..3 {
                f[3 * (j - 1) + r] = self.f(j)[pose_offset + r];
                for col in 0..NU * n {
                    g[(3 * (j - 1) + r, col)] = self.s(j, pose_offset + r, col);
                }
            }
        }
        (g, f)
    }
}

/// The columns of block `j` of the column-major `sx` (`rows` rows, blocks of `np`): those of
/// earlier increments from block `j − 1` by `m` (`out = M z`), the increment of stage
/// `j − 1` from `P = [B; I]`.
#[inline(always)]
fn propagate_columns(
    sx: &mut [f64],
    rows: usize,
    np: usize,
    nx: usize,
    j: usize,
    b: &[f64],
    m: impl Fn(&[f64], &mut [f64]),
) {
    for col in 0..NU * j {
        let base = col * rows;
        let (prev, next) = sx[base..base + rows].split_at_mut(j * np);
        let out = &mut next[..np];
        if col < NU * (j - 1) {
            m(&prev[(j - 1) * np..], out);
        } else {
            let i = col - NU * (j - 1);
            out[..nx].copy_from_slice(&b[i * nx..(i + 1) * nx]);
            out[nx..].fill(0.0);
            out[nx + i] = 1.0;
        }
    }
}

/// `out = M z` with `M = [[A, B], [0, I]]`, `z = [z_x; z_u]`.
#[inline]
fn apply_m(a: &[f64], b: &[f64], nx: usize, z: &[f64], out: &mut [f64]) {
    // the models' 9 (paper) and 7 (exact) states: loops of fixed length unroll, where
    // short loops over slices spend more on their setup and remainders than on the products
    match nx {
        9 => return apply_m_fixed::<9>(a, b, z, out),
        7 => return apply_m_fixed::<7>(a, b, z, out),
        _ => {}
    }
    out[..nx].fill(0.0);
    for (col, &zc) in z[..nx].iter().enumerate() {
        if zc != 0.0 {
            for (o, &ac) in out[..nx].iter_mut().zip(&a[col * nx..(col + 1) * nx]) {
                *o += ac * zc;
            }
        }
    }
    for i in 0..NU {
        let zu = z[nx + i];
        if zu != 0.0 {
            for (o, &bc) in out[..nx].iter_mut().zip(&b[i * nx..(i + 1) * nx]) {
                *o += bc * zu;
            }
        }
        out[nx + i] = zu;
    }
}

/// [`apply_m`] for `NX` states: the same sums in the same order (a zero `z` entry adds
/// zeros instead of being skipped).
#[inline(always)]
fn apply_m_fixed<const NX: usize>(a: &[f64], b: &[f64], z: &[f64], out: &mut [f64]) {
    let (a, b, z, out) = (
        &a[..NX * NX],
        &b[..NX * NU],
        &z[..NX + NU],
        &mut out[..NX + NU],
    );
    let mut acc = [0.0; NX];
    for (ac, &zc) in a.chunks_exact(NX).zip(&z[..NX]) {
        for (o, &v) in acc.iter_mut().zip(ac) {
            *o += v * zc;
        }
    }
    for (bc, &zu) in b.chunks_exact(NX).zip(&z[NX..]) {
        for (o, &v) in acc.iter_mut().zip(bc) {
            *o += v * zu;
        }
    }
    out[..NX].copy_from_slice(&acc);
    out[NX..].copy_from_slice(&z[NX..]);
}
