//! A row pattern fixed once, and rows that then bring only its values: each value is
//! checked, scaled and summed into its row's norm in one pass, and the pattern is not looked
//! at again.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use super::input::{check_bound_pair, check_len};
use super::{ActiveSetQp, InputError, InputProblem};

/// A row pattern fixed by [`ActiveSetQp::set_row_pattern`], and the values of
/// [`ActiveSetQp::set_rows`] until they are checked.
#[derive(Debug, Clone, Default)]
pub(super) struct RowPattern {
    // Kept across steps: the pattern.
    /// Whether a pattern was accepted.
    accepted: bool,
    /// Whether the solver's `row_start` and `row_cols` hold this pattern (copied in by the
    /// first `set_rows` after it was fixed).
    in_solver: bool,
    /// `m + 1`: row `i`'s entries are `row_start[i]..row_start[i + 1]`.
    row_start: Vec<usize>,
    /// `nnz`: each entry's column.
    cols: Vec<u32>,
    // Scratch for one `set_rows`.
    /// `m_max · n`, the first `nnz` in use: the values being set, scaled; swapped with the
    /// solver's `row_vals` once checked, so as long as those.
    scaled_vals: Vec<f64>,
    /// `m`: the squared norm of each unscaled row being set.
    row_norm_sq: Vec<f64>,
}

impl RowPattern {
    /// Entries of the pattern (0 when none is set).
    pub(super) fn nnz(&self) -> usize {
        self.cols.len()
    }
}

impl ActiveSetQp {
    /// Fixes the rows' pattern for the following [`Self::set_rows`] calls: row `i` has
    /// entries `row_start[i]..row_start[i + 1]` at columns `cols[t]`, as in
    /// row-compressed rows (`row_start` has `m + 1 ≥ 1` entries, `m ≤ m_max`, from 0, never
    /// decreasing, each column below `n`). Entries whose value turns out 0 may stay in the
    /// pattern. On an error the previous pattern stays. Allocates; `set_rows` does not.
    pub fn set_row_pattern(
        &mut self,
        row_start: &[usize],
        cols: &[usize],
    ) -> Result<(), InputError> {
        let Some(m) = row_start.len().checked_sub(1) else {
            return Err(InputError {
                field: "row_start",
                problem: InputProblem::Length {
                    expected: 1,
                    actual: 0,
                },
            });
        };
        if m > self.m_max {
            return Err(InputError {
                field: "row_start",
                problem: InputProblem::TooManyRows {
                    max: self.m_max,
                    actual: m,
                },
            });
        }
        self.check_row_pattern(row_start, cols)?;
        let p = &mut self.pattern;
        p.row_start.clear();
        p.row_start.extend_from_slice(row_start);
        p.cols.clear();
        // checked below `n`, which fits four bytes (`ActiveSetQp::new`)
        p.cols.extend(cols.iter().map(|&c| c as u32));
        p.scaled_vals.resize(self.row_vals.len(), 0.0);
        p.row_norm_sq.resize(m, 0.0);
        p.accepted = true;
        p.in_solver = false;
        Ok(())
    }

    /// Sets the rows for the following solves: the pattern of the last successful
    /// [`Self::set_row_pattern`] with `value(t)` the value of its entry `t`, and the bounds
    /// `lower`, `upper` (`m` each, ±∞ allowed). The values are checked and scaled by the
    /// current Hessian in one pass, the pattern not at all; a row is zero (so ignored, or
    /// infeasible when its bounds exclude 0) when its squared norm is 0. `value` is called
    /// once per entry in order, so a caller can gather the values from its own storage
    /// straight into the solver's rows, and again to name a non-finite one: it must give the
    /// same value each time. On an error the previous rows stay. Allocation-free.
    pub fn set_rows(
        &mut self,
        value: impl Fn(usize) -> f64,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), InputError> {
        self.check_pattern_problem(value, lower, upper)?;
        self.load_pattern_rows(lower, upper);
        Ok(())
    }

    /// Checks the pattern's values and bounds and writes the scaled values and row
    /// norms into the pattern's scratch in one pass over `value(0..nnz)` (called once per
    /// entry in order, and again to name a non-finite one). Changes nothing the solver reads
    /// until [`Self::load_pattern_rows`].
    pub(super) fn check_pattern_problem(
        &mut self,
        value: impl Fn(usize) -> f64,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), InputError> {
        if !self.pattern.accepted {
            return Err(InputError {
                field: "row_start",
                problem: InputProblem::NoPattern,
            });
        }
        let m = self.check_sizes(lower, upper)?;
        check_len("lower", m, self.pattern.row_start.len() - 1)?;
        let p = &mut self.pattern;
        let scale = &self.scale;
        // A non-finite value makes its row's square sum, and so the total, non-finite; a
        // total that overflowed from finite values is found finite on the second look.
        let mut total = 0.0;
        for (w, sq_out) in p.row_start.windows(2).zip(&mut p.row_norm_sq) {
            let span = w[0]..w[1];
            let mut sq = 0.0;
            for ((out, &c), t) in p.scaled_vals[span.clone()]
                .iter_mut()
                .zip(&p.cols[span.clone()])
                .zip(span)
            {
                let v = value(t);
                *out = v * scale[c as usize];
                sq += v * v;
            }
            *sq_out = sq;
            total += sq;
        }
        if !total.is_finite() {
            if let Some(index) = (0..p.cols.len()).find(|&t| !value(t).is_finite()) {
                return Err(InputError {
                    field: "vals",
                    problem: InputProblem::NotFinite {
                        index,
                        value: value(index),
                    },
                });
            }
        }
        check_bound_pair(lower, upper)
    }

    /// Makes the values checked by [`Self::check_pattern_problem`] the rows (the pattern is
    /// copied in only once per pattern) and sets each row's state; a row is zero when its
    /// squared norm is, since the pattern may hold zeros.
    pub(super) fn load_pattern_rows(&mut self, lower: &[f64], upper: &[f64]) {
        let m = lower.len();
        if !self.pattern.in_solver {
            let nnz = self.pattern.nnz();
            self.row_start[..=m].copy_from_slice(&self.pattern.row_start);
            self.row_cols[..nnz].copy_from_slice(&self.pattern.cols);
            self.pattern.in_solver = true;
        }
        std::mem::swap(&mut self.row_vals, &mut self.pattern.scaled_vals);
        self.m = m;
        self.lower[..m].copy_from_slice(lower);
        self.upper[..m].copy_from_slice(upper);
        let mut feasible = true;
        for i in 0..m {
            let sq = self.pattern.row_norm_sq[i];
            feasible &= self.close_row(i, sq == 0.0, sq, lower[i], upper[i]);
        }
        self.rows_loaded(feasible);
    }
}
