//! The MPC problem at one step: the prediction (eq 24), the constraint set (eq 26 and the
//! limits beyond the paper) and the two QP forms built from them (condensed and sparse).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

pub(crate) mod condensed;
pub(crate) mod constraints;
pub(crate) mod prediction;
pub(crate) mod sparse;

use nalgebra::DMatrix;

use crate::reference::Reference;
use crate::stages::ltv::LtvModel;
use constraints::ConstraintSet;

/// A window of `len` values that moves on by a fixed offset each step (entry `i` becomes what
/// entry `i + offset` was), through a buffer twice as long: the window's start moves, and the
/// data move back to the front only when the window reaches the buffer's end.
#[derive(Debug, Clone)]
pub(crate) struct Sliding {
    buf: Vec<f64>,
    base: usize,
    len: usize,
}

impl Sliding {
    pub(crate) fn zeros(len: usize) -> Self {
        Self {
            buf: vec![0.0; 2 * len],
            base: 0,
            len,
        }
    }

    #[inline]
    pub(crate) fn get(&self) -> &[f64] {
        &self.buf[self.base..self.base + self.len]
    }

    #[inline]
    pub(crate) fn get_mut(&mut self) -> &mut [f64] {
        &mut self.buf[self.base..self.base + self.len]
    }

    /// Entry `i` becomes what entry `i + offset` was; the last `offset` entries are stale
    /// (all of them when `offset ≥ len`).
    pub(crate) fn advance(&mut self, offset: usize) {
        if offset >= self.len {
            return;
        }
        if self.base + offset + self.len > self.buf.len() {
            let b = self.base;
            self.buf.copy_within(b + offset..b + self.len, 0);
            self.base = 0;
        } else {
            self.base += offset;
        }
    }
}

/// What one step's problem is built from.
#[derive(Debug, Clone, Copy)]
pub struct StepData<'a> {
    /// The stage models.
    pub model: &'a LtvModel,
    /// The rows every form and solver reads.
    pub constraints: &'a ConstraintSet,
    /// The reference along the horizon.
    pub reference: &'a Reference,
    /// The step.
    pub k: usize,
    /// The measured incremental state `x_p(k)`, eq (23).
    pub xp0: &'a [f64],
    /// Added to the stage models' affine term along the horizon: block `j` (`nx` values) to
    /// `c(k+j)`, for `j = 0..N`; empty for none. The estimated disturbance enters here.
    pub extra_affine: &'a [f64],
}

impl StepData<'_> {
    /// Row `r` of the affine term of horizon stage `j`: `c(k+j) + extra_affine[j]`.
    #[inline]
    pub fn affine(&self, j: usize, r: usize) -> f64 {
        let nx = self.model.nx;
        self.model.c(self.k + j)[r] + self.extra_affine.get(j * nx + r).copied().unwrap_or(0.0)
    }
}

/// A QP `min ½ zᵀ P z + qᵀ z  s.t.  A z + s = b, s ∈ {0}^{n_eq} × ℝ₊^{m − n_eq}` in compressed
/// sparse columns (`P` upper triangle only), as every form hands it to a solver. The pattern is
/// fixed at construction; each step overwrites the values.
#[derive(Debug, Clone, Default)]
pub struct QpData {
    /// Number of variables.
    pub n: usize,
    /// Number of rows of `A`.
    pub m: usize,
    /// Leading rows of `A` that are equalities.
    pub n_eq: usize,
    pub(crate) p_colptr: Vec<usize>,
    pub(crate) p_rowval: Vec<usize>,
    pub(crate) p_nz: Vec<f64>,
    pub(crate) q: Vec<f64>,
    pub(crate) a_colptr: Vec<usize>,
    pub(crate) a_rowval: Vec<usize>,
    pub(crate) a_nz: Vec<f64>,
    pub(crate) b: Vec<f64>,
}

impl QpData {
    /// Dense copies `(P, q, A, b)`, `P` symmetric in full (for checks with other solvers).
    pub fn dense(&self) -> (DMatrix<f64>, Vec<f64>, DMatrix<f64>, Vec<f64>) {
        let mut p = DMatrix::zeros(self.n, self.n);
        for c in 0..self.n {
            for nz in self.p_colptr[c]..self.p_colptr[c + 1] {
                let r = self.p_rowval[nz];
                p[(r, c)] = self.p_nz[nz];
                p[(c, r)] = self.p_nz[nz];
            }
        }
        let mut a = DMatrix::zeros(self.m, self.n);
        for c in 0..self.n {
            for nz in self.a_colptr[c]..self.a_colptr[c + 1] {
                a[(self.a_rowval[nz], c)] = self.a_nz[nz];
            }
        }
        (p, self.q.clone(), a, self.b.clone())
    }
}

/// Column pointers and row indices of the `(row, column)` pairs, and for each pair its index
/// into the values, in the order given.
pub(crate) fn csc_pattern(
    n_cols: usize,
    entries: &[(usize, usize)],
) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
    let mut colptr = vec![0usize; n_cols + 1];
    for &(_, c) in entries {
        colptr[c + 1] += 1;
    }
    for c in 0..n_cols {
        colptr[c + 1] += colptr[c];
    }
    let mut next = colptr.clone();
    let mut rowval = vec![0usize; entries.len()];
    let mut index = Vec::with_capacity(entries.len());
    for &(r, c) in entries {
        let nz = next[c];
        next[c] += 1;
        rowval[nz] = r;
        index.push(nz);
    }
    (colptr, rowval, index)
}
