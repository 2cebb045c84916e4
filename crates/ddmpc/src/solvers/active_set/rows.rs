//! The sparse, scaled copy of the rows and the checks of their shape.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use super::input::check_len;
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

impl ActiveSetQp {
    /// The bounds' lengths; returns the number of rows.
    pub(super) fn check_sizes(&self, lower: &[f64], upper: &[f64]) -> Result<usize, InputError> {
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
        check_len("upper", upper.len(), m)?;
        Ok(m)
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

    /// The rows just loaded, scaled by the current Hessian's `D`, are the problem's.
    pub(super) fn rows_loaded(&mut self, feasible: bool) {
        self.rows_feasible = feasible;
        self.rows_revision = Some(self.hessian_revision);
    }
}
