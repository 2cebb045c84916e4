//! Whole problems posed through the active-set solver's updates, for its tests and its
//! benchmark. Dense and row-compressed rows become a pattern of their nonzeros, so the solver
//! holds the same rows from either form. A refused part leaves the parts before it set.
#![allow(dead_code)] // each test binary uses a part

use ddmpc::internals::{
    ActiveRow, ActiveSetOutcome, ActiveSetQp, ActiveSetStatus, InputError, InputProblem,
};

/// Rows given row-compressed: row `i` holds `vals[t]` at column `cols[t]` for `t` in
/// `row_start[i]..row_start[i + 1]`.
#[derive(Debug, Clone, Copy)]
pub struct SparseRows<'a> {
    pub row_start: &'a [usize],
    pub cols: &'a [usize],
    pub vals: &'a [f64],
}

/// The nonzeros of `a` (dense, `n` columns, row-major), row by row in column order, as
/// `(row_start, cols, vals)`.
pub fn nonzeros(a: &[f64], n: usize) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let (mut start, mut cols, mut vals) = (vec![0], Vec::new(), Vec::new());
    for row in a.chunks_exact(n) {
        for (c, &v) in row.iter().enumerate().filter(|(_, v)| **v != 0.0) {
            cols.push(c);
            vals.push(v);
        }
        start.push(cols.len());
    }
    (start, cols, vals)
}

fn refused(e: InputError) -> ActiveSetOutcome {
    ActiveSetOutcome {
        status: ActiveSetStatus::InvalidInput(e),
        iterations: 0,
        objective: f64::INFINITY,
    }
}

fn check_len(field: &'static str, actual: usize, expected: usize) -> Result<(), InputError> {
    if actual == expected {
        return Ok(());
    }
    Err(InputError {
        field,
        problem: InputProblem::Length { expected, actual },
    })
}

pub trait WholeProblem {
    /// Hessian `p` (dense, column-major, lower triangle read), gradient `q`, dense rows `a`
    /// (`m × n`, row-major) with their bounds, and the warm start; then the solve.
    fn solve_whole(
        &mut self,
        p: &[f64],
        q: &[f64],
        a: &[f64],
        lower: &[f64],
        upper: &[f64],
        warm: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome;

    /// [`Self::solve_whole`] on the Hessian already set.
    fn solve_same_hessian(
        &mut self,
        q: &[f64],
        a: &[f64],
        lower: &[f64],
        upper: &[f64],
        warm: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome;

    /// [`Self::solve_same_hessian`] with the rows row-compressed.
    fn solve_same_hessian_sparse(
        &mut self,
        q: &[f64],
        rows: SparseRows<'_>,
        lower: &[f64],
        upper: &[f64],
        warm: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome;

    /// The rows' values on the pattern already set (`value(t)` for its entry `t`), the
    /// gradient and the warm start; then the solve.
    fn solve_pattern(
        &mut self,
        q: &[f64],
        value: impl Fn(usize) -> f64,
        lower: &[f64],
        upper: &[f64],
        warm: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome;
}

impl WholeProblem for ActiveSetQp {
    fn solve_whole(
        &mut self,
        p: &[f64],
        q: &[f64],
        a: &[f64],
        lower: &[f64],
        upper: &[f64],
        warm: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        match self.set_hessian(p) {
            Ok(()) => self.solve_same_hessian(q, a, lower, upper, warm),
            Err(e) => refused(e),
        }
    }

    fn solve_same_hessian(
        &mut self,
        q: &[f64],
        a: &[f64],
        lower: &[f64],
        upper: &[f64],
        warm: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        if let Err(e) = check_len("a", a.len(), lower.len() * self.n()) {
            return refused(e);
        }
        let (row_start, cols, vals) = nonzeros(a, self.n());
        let rows = SparseRows {
            row_start: &row_start,
            cols: &cols,
            vals: &vals,
        };
        self.solve_same_hessian_sparse(q, rows, lower, upper, warm)
    }

    fn solve_same_hessian_sparse(
        &mut self,
        q: &[f64],
        rows: SparseRows<'_>,
        lower: &[f64],
        upper: &[f64],
        warm: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        // the pattern as given is checked before its zeros are dropped
        let checked = check_len("vals", rows.vals.len(), rows.cols.len())
            .and_then(|()| self.set_row_pattern(rows.row_start, rows.cols));
        if let Err(e) = checked {
            return refused(e);
        }
        let (mut start, mut cols, mut vals) = (vec![0], Vec::new(), Vec::new());
        for w in rows.row_start.windows(2) {
            for t in (w[0]..w[1]).filter(|&t| rows.vals[t] != 0.0) {
                cols.push(rows.cols[t]);
                vals.push(rows.vals[t]);
            }
            start.push(cols.len());
        }
        if let Err(e) = self.set_row_pattern(&start, &cols) {
            return refused(e);
        }
        self.solve_pattern(q, |t| vals[t], lower, upper, warm)
    }

    fn solve_pattern(
        &mut self,
        q: &[f64],
        value: impl Fn(usize) -> f64,
        lower: &[f64],
        upper: &[f64],
        warm: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        let set = self
            .set_rows(value, lower, upper)
            .and_then(|()| self.set_gradient(q));
        if let Err(e) = set {
            return refused(e);
        }
        self.set_warm_start(warm.unwrap_or(&[]));
        self.solve()
    }
}
