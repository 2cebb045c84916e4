//! Whole-problem calls: each hands the solver a complete problem (or all of it but the
//! Hessian) and solves it, by the same updates and checks as [`ActiveSetQp::solve_current`].
//! The crate's tests and benchmarks pose their problems so; the controller uses the updates. A refused call changes nothing (every part is checked before any
//! is set).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use super::input::check_len;
use super::{ActiveRow, ActiveSetOutcome, ActiveSetQp, InputError, InputProblem, SparseRows};

impl ActiveSetQp {
    /// Solves with Hessian `p` (dense `n × n`, column-major, symmetric: only the lower
    /// triangle is read), linear term `q` (`n`), rows `a` (dense `m × n`, row-major) and
    /// bounds `lower`, `upper` (`m` each, ±∞ allowed). `warm_start` lists rows to start
    /// active, any list is accepted (see the module docs).
    #[doc(hidden)]
    pub fn solve(
        &mut self,
        p: &[f64],
        q: &[f64],
        a: &[f64],
        lower: &[f64],
        upper: &[f64],
        warm_start: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        // the rest first, so a refused call changes nothing
        if let Err(e) = self.check_problem(q, a, lower, upper) {
            return ActiveSetOutcome::refused(e);
        }
        if let Err(e) = self.set_hessian(p) {
            return ActiveSetOutcome::refused(e);
        }
        self.solve_same_hessian(q, a, lower, upper, warm_start)
    }

    /// [`Self::solve`] with the Hessian of the last successful [`Self::set_hessian`].
    #[doc(hidden)]
    pub fn solve_same_hessian(
        &mut self,
        q: &[f64],
        a: &[f64],
        lower: &[f64],
        upper: &[f64],
        warm_start: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        self.solve_whole(
            q,
            warm_start,
            |s| s.check_problem(q, a, lower, upper),
            |s| s.load_rows(a, lower, upper),
        )
    }

    /// [`Self::solve_same_hessian`] with the rows given row-compressed: the same rows with
    /// their nonzeros in the same order give the same result bit for bit, without the
    /// O(m·n) scans of a dense `a`.
    #[doc(hidden)]
    pub fn solve_same_hessian_sparse(
        &mut self,
        q: &[f64],
        rows: SparseRows<'_>,
        lower: &[f64],
        upper: &[f64],
        warm_start: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        self.solve_whole(
            q,
            warm_start,
            |s| s.check_sparse_problem(q, rows, lower, upper),
            |s| s.load_sparse_rows(rows, lower, upper),
        )
    }

    /// [`Self::solve_same_hessian_sparse`] on the pattern of the last successful
    /// [`Self::set_row_pattern`], with `vals` (one per entry of the pattern) its values, as
    /// [`Self::set_rows`] takes them: the result is that of `solve_same_hessian_sparse` on the
    /// same rows, to rounding where the pattern holds zeros.
    #[doc(hidden)]
    pub fn solve_same_hessian_pattern(
        &mut self,
        q: &[f64],
        vals: &[f64],
        lower: &[f64],
        upper: &[f64],
        warm_start: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        if self.has_hessian && self.pattern.is_set() {
            if let Err(e) = check_len("vals", vals.len(), self.pattern.nnz()) {
                return ActiveSetOutcome::refused(e);
            }
        }
        // Read only once the Hessian and the pattern are there, so `vals` has `nnz` entries.
        self.solve_same_hessian_pattern_with(q, |t| vals[t], lower, upper, warm_start)
    }

    /// [`Self::solve_same_hessian_pattern`] with the values given by `value(t)` for entry
    /// `t` of the pattern, as [`Self::set_rows`] takes them.
    #[doc(hidden)]
    pub fn solve_same_hessian_pattern_with(
        &mut self,
        q: &[f64],
        value: impl Fn(usize) -> f64,
        lower: &[f64],
        upper: &[f64],
        warm_start: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        self.solve_whole(
            q,
            warm_start,
            |s| s.check_pattern_problem(Some(q), value, lower, upper),
            |s| s.load_pattern_rows(lower, upper),
        )
    }

    /// Refuses a call before any Hessian or with bad parts, else sets `q`, the rows (by
    /// `load`, once `check` passed) and the warm start, and solves.
    fn solve_whole(
        &mut self,
        q: &[f64],
        warm_start: Option<&[ActiveRow]>,
        check: impl FnOnce(&mut Self) -> Result<(), InputError>,
        load: impl FnOnce(&mut Self),
    ) -> ActiveSetOutcome {
        if !self.has_hessian {
            return ActiveSetOutcome::refused(InputError {
                field: "p",
                problem: InputProblem::NoHessian,
            });
        }
        if let Err(e) = check(self) {
            return ActiveSetOutcome::refused(e);
        }
        self.q.copy_from_slice(q);
        load(self);
        // the list as given, not copied: it may be longer than the solver's own
        self.solve_checked(warm_start.unwrap_or(&[]))
    }
}
