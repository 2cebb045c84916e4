//! A row pattern fixed once, and solves that only bring its values: each value is checked,
//! scaled and summed into its row's norm in one pass, and the pattern is not looked at again.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use super::rows::{check_bound_pair, check_finite, check_len};
use super::{ActiveRow, ActiveSetOutcome, ActiveSetQp, InputError, InputProblem};

/// A row pattern fixed by [`ActiveSetQp::set_row_pattern`], and the scratch the values of a
/// pattern solve are written into until they are checked.
#[derive(Debug, Clone, Default)]
pub(super) struct RowPattern {
    /// Whether a pattern was accepted.
    set: bool,
    /// Whether the solver's `row_start` and `cols` hold this pattern (no other rows were
    /// loaded since).
    loaded: bool,
    start: Vec<usize>,
    cols: Vec<u32>,
    /// The scaled values of the next pattern solve, swapped with the solver's `vals` once
    /// checked (as long as those).
    vals: Vec<f64>,
    /// The squared norm of each unscaled row of the next pattern solve.
    row_sq: Vec<f64>,
}

impl RowPattern {
    /// Other rows were loaded over the pattern.
    pub(super) fn forget_loaded(&mut self) {
        self.loaded = false;
    }

    /// Whether a pattern was accepted.
    pub(super) fn is_set(&self) -> bool {
        self.set
    }

    /// Entries of the pattern (0 when none is set).
    pub(super) fn nnz(&self) -> usize {
        self.cols.len()
    }
}

impl ActiveSetQp {
    /// Fixes the rows' pattern for the following [`Self::solve_same_hessian_pattern`] calls:
    /// row `i` has entries `row_start[i]..row_start[i + 1]` at columns `cols[t]`, as in
    /// [`SparseRows`] and checked as [`Self::solve_same_hessian_sparse`] checks them
    /// (`row_start` has `m + 1 ≥ 1` entries, `m ≤ m_max`). Entries whose value turns out 0
    /// may stay in the pattern. On an error the previous pattern stays. Allocates; the
    /// solves that use it do not.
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
        p.start.clear();
        p.start.extend_from_slice(row_start);
        p.cols.clear();
        // checked below `n`, which fits four bytes (`ActiveSetQp::new`)
        p.cols.extend(cols.iter().map(|&c| c as u32));
        p.vals.resize(self.vals.len(), 0.0);
        p.row_sq.resize(m, 0.0);
        p.set = true;
        p.loaded = false;
        Ok(())
    }

    /// [`Self::solve_same_hessian_sparse`] on the pattern of the last successful
    /// [`Self::set_row_pattern`], with `vals` (one per entry of the pattern) its values:
    /// the entries are checked and scaled in one pass, the pattern not at all. The result
    /// is that of `solve_same_hessian_sparse` on the same rows, to rounding where the pattern
    /// holds zeros (a row is zero, so ignored or infeasible, when its squared norm is 0).
    pub fn solve_same_hessian_pattern(
        &mut self,
        q: &[f64],
        vals: &[f64],
        lower: &[f64],
        upper: &[f64],
        warm_start: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        if self.hessian_set && self.pattern.is_set() {
            if let Err(e) = check_len("vals", vals.len(), self.pattern.nnz()) {
                return ActiveSetOutcome::refused(e);
            }
        }
        // Read only once the Hessian and the pattern are there, so `vals` has `nnz` entries.
        self.solve_same_hessian_pattern_with(q, |t| vals[t], lower, upper, warm_start)
    }

    /// [`Self::solve_same_hessian_pattern`] with the values given by `value(t)` for entry
    /// `t` of the pattern, so a caller can gather them from its own storage straight into
    /// the solver's scaled rows. `value` is called once per entry in order, and again for
    /// entries of a call refused for a non-finite value (to name it), so it must give the
    /// same value each time.
    pub fn solve_same_hessian_pattern_with(
        &mut self,
        q: &[f64],
        value: impl Fn(usize) -> f64,
        lower: &[f64],
        upper: &[f64],
        warm_start: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        self.checked_run(
            q,
            warm_start,
            |s| s.check_pattern_problem(q, value, lower, upper),
            |s| s.load_pattern_rows(lower, upper),
        )
    }

    /// Checks a pattern solve and writes its scaled values and row norms into the pattern's
    /// scratch in one pass over `value(0..nnz)` (called once per entry in order, and again to
    /// name a non-finite one). Changes nothing the solver reads until
    /// [`Self::load_pattern_rows`].
    pub(super) fn check_pattern_problem(
        &mut self,
        q: &[f64],
        value: impl Fn(usize) -> f64,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), InputError> {
        if !self.pattern.set {
            return Err(InputError {
                field: "row_start",
                problem: InputProblem::NoPattern,
            });
        }
        let m = self.check_sizes(q, lower, upper)?;
        check_len("lower", m, self.pattern.start.len() - 1)?;
        check_finite("q", q)?;
        let p = &mut self.pattern;
        let scale = &self.scale;
        // A non-finite value makes its row's square sum, and so the total, non-finite; a
        // total that overflowed from finite values is found finite on the second look.
        let mut total = 0.0;
        for (w, sq_out) in p.start.windows(2).zip(&mut p.row_sq) {
            let span = w[0]..w[1];
            let mut sq = 0.0;
            for ((out, &c), t) in p.vals[span.clone()]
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
    /// copied in only if other rows were loaded since) and sets each row's state as
    /// [`Self::load_rows`] does; a row is zero when its squared norm is, since the pattern
    /// may hold zeros.
    pub(super) fn load_pattern_rows(&mut self, lower: &[f64], upper: &[f64]) -> bool {
        let m = lower.len();
        if !self.pattern.loaded {
            let nnz = self.pattern.nnz();
            self.row_start[..=m].copy_from_slice(&self.pattern.start);
            self.cols[..nnz].copy_from_slice(&self.pattern.cols);
            self.pattern.loaded = true;
        }
        std::mem::swap(&mut self.vals, &mut self.pattern.vals);
        self.m = m;
        self.lower[..m].copy_from_slice(lower);
        self.upper[..m].copy_from_slice(upper);
        let mut feasible = true;
        for i in 0..m {
            let sq = self.pattern.row_sq[i];
            feasible &= self.close_row(i, sq == 0.0, sq, lower[i], upper[i]);
        }
        feasible
    }
}
