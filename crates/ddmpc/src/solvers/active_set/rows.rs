//! The sparse, scaled copy of the rows, from dense or row-compressed rows, and the checks
//! of their shape.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use super::input::{check_bound_pair, check_finite, check_len};
use super::{ActiveSetQp, InputError, InputProblem, EQUALITY, IGNORED, INACTIVE};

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

/// Rows given row-compressed: row `i` holds `vals[t]` at column `cols[t]` for `t` in
/// `row_start[i]..row_start[i + 1]`.
#[derive(Debug, Clone, Copy)]
pub struct SparseRows<'a> {
    /// `m + 1` offsets, from 0 to `cols.len()`, never decreasing.
    pub row_start: &'a [usize],
    /// Column of each entry, below `n`.
    pub cols: &'a [usize],
    /// Value of each entry.
    pub vals: &'a [f64],
}

impl ActiveSetQp {
    /// The lengths every form of the rows shares (and `q`'s, when given); returns the
    /// number of rows.
    pub(super) fn check_sizes(
        &self,
        q: Option<&[f64]>,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<usize, InputError> {
        let m = lower.len();
        if m > self.m_max {
            return Err(InputError {
                field: "lower",
                problem: InputProblem::TooManyRows {
                    max: self.m_max,
                    actual: m,
                },
            });
        }
        if let Some(q) = q {
            check_len("q", q.len(), self.n)?;
        }
        check_len("upper", upper.len(), m)?;
        Ok(m)
    }

    /// Everything but the Hessian, checked before anything is changed.
    pub(super) fn check_problem(
        &self,
        q: &[f64],
        a: &[f64],
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), InputError> {
        let m = self.check_sizes(Some(q), lower, upper)?;
        check_len("a", a.len(), m * self.n)?;
        check_finite("q", q)?;
        check_finite("a", a)?;
        check_bound_pair(lower, upper)
    }

    /// Row-compressed rows, checked against `n` and the bounds' length, or the field and
    /// the entry that is wrong.
    pub(super) fn check_sparse_problem(
        &self,
        q: &[f64],
        rows: SparseRows<'_>,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), InputError> {
        let m = self.check_sizes(Some(q), lower, upper)?;
        check_len("row_start", rows.row_start.len(), m + 1)?;
        check_len("vals", rows.vals.len(), rows.cols.len())?;
        self.check_row_pattern(rows.row_start, rows.cols)?;
        check_finite("q", q)?;
        check_finite("vals", rows.vals)?;
        check_bound_pair(lower, upper)
    }

    /// `row_start` from 0, never decreasing, to `cols.len()` (at most `m_max · n`), and
    /// every column below `n`; `row_start` is not empty.
    pub(super) fn check_row_pattern(
        &self,
        row_start: &[usize],
        cols: &[usize],
    ) -> Result<(), InputError> {
        let m = row_start.len() - 1;
        let nnz = cols.len();
        let index = |field, index, value, limit| InputError {
            field,
            problem: InputProblem::Index {
                index,
                value,
                limit,
            },
        };
        let cap = self.m_max * self.n;
        if nnz > cap {
            return Err(index("row_start", m, nnz, cap + 1));
        }
        // from 0, never decreasing, to `nnz`
        let mut prev = 0;
        for (i, &s) in row_start.iter().enumerate() {
            let ok = s >= prev && s <= nnz && (i > 0 || s == 0) && (i < m || s == nnz);
            if !ok {
                return Err(index("row_start", i, s, nnz + 1));
            }
            prev = s;
        }
        if let Some(t) = cols.iter().position(|&c| c >= self.n) {
            return Err(index("cols", t, cols[t], self.n));
        }
        Ok(())
    }

    /// Sets row `i`'s scan weights and state once its entries are in place (`zero`: it has no
    /// nonzero entry); `false` when the row alone is infeasible.
    pub(super) fn close_row(&mut self, i: usize, zero: bool, sq: f64, lo: f64, up: f64) -> bool {
        let norm = sq.sqrt();
        self.lower_weight[i] = 1.0 / (norm + lo.abs());
        self.upper_weight[i] = 1.0 / (norm + up.abs());
        let mut feasible = true;
        self.row_state[i] = if lo > up {
            feasible = false;
            INACTIVE
        } else if zero {
            let tol = self.settings.primal_tolerance;
            if lo > tol * (1.0 + lo.abs()) || up < -tol * (1.0 + up.abs()) {
                feasible = false;
            }
            IGNORED
        } else if lo == f64::NEG_INFINITY && up == f64::INFINITY {
            IGNORED
        } else if lo == up {
            EQUALITY
        } else {
            INACTIVE
        };
        feasible
    }

    /// Copies the checked rows into the sparse scaled form and sets each row's state, and
    /// whether every row alone is feasible (no crossed bounds, no zero row whose bounds
    /// exclude 0).
    pub(super) fn load_rows(&mut self, a: &[f64], lower: &[f64], upper: &[f64]) {
        let n = self.n;
        self.load_entries(lower, upper, |i| {
            a[i * n..(i + 1) * n].iter().copied().enumerate()
        })
    }

    /// [`Self::load_rows`] from checked row-compressed rows.
    pub(super) fn load_sparse_rows(&mut self, rows: SparseRows<'_>, lower: &[f64], upper: &[f64]) {
        self.load_entries(lower, upper, |i| {
            let span = rows.row_start[i]..rows.row_start[i + 1];
            rows.cols[span.clone()]
                .iter()
                .copied()
                .zip(rows.vals[span].iter().copied())
        })
    }

    /// Row `i`'s `(column, value)` entries from `entries(i)`, zeros dropped.
    fn load_entries<I: Iterator<Item = (usize, f64)>>(
        &mut self,
        lower: &[f64],
        upper: &[f64],
        entries: impl Fn(usize) -> I,
    ) {
        let m = lower.len();
        self.m = m;
        self.lower[..m].copy_from_slice(lower);
        self.upper[..m].copy_from_slice(upper);
        let mut nnz = 0;
        let mut feasible = true;
        for i in 0..m {
            self.row_start[i] = nnz;
            let mut sq = 0.0;
            for (c, v) in entries(i) {
                if v != 0.0 {
                    // `c < n`, and `n` fits four bytes (`new`)
                    self.row_cols[nnz] = c as u32;
                    self.row_vals[nnz] = v * self.scale[c];
                    nnz += 1;
                    sq += v * v;
                }
            }
            let zero = nnz == self.row_start[i];
            feasible &= self.close_row(i, zero, sq, lower[i], upper[i]);
        }
        self.row_start[m] = nnz;
        self.pattern.forget_loaded();
        self.rows_loaded(feasible);
    }

    /// The rows just loaded, scaled by the current Hessian's `D`, are the problem's.
    pub(super) fn rows_loaded(&mut self, feasible: bool) {
        self.rows_feasible = feasible;
        self.rows_revision = Some(self.hessian_revision);
    }
}
