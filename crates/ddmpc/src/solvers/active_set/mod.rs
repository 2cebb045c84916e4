//! A dense, warm-started dual active-set QP solver:
//!
//! ```text
//! minimise ½ zᵀ P z + qᵀ z   subject to   lower_i ≤ a_iᵀ z ≤ upper_i,  i = 0..m,
//! ```
//!
//! with `P` symmetric positive definite. The method is the dual active-set method of
//! D. Goldfarb and A. Idnani, *A numerically stable dual method for solving strictly convex
//! quadratic programs*, Mathematical Programming 27 (1983) 1–33. It starts from the
//! unconstrained minimiser (or from the minimiser on a warm-start set, see below) and adds one
//! violated constraint at a time, dropping active constraints whose multiplier would turn
//! negative. Every iterate is the minimiser of the objective on its active set with
//! non-negative multipliers, so the dual objective never decreases; the first primal-feasible
//! iterate is the optimum. The factorisation is the method's `J = L⁻ᵀ Q`, `R` held in
//! range-space form: the Cholesky factor `L`, the orthonormal basis `Q₁` of `L⁻¹ N` for the
//! active normals `N`, and `R`; an addition appends a column in O(n · nact), a removal
//! restores the triangle by Givens rotations (see [`factor`]).
//!
//! Additions to the textbook method:
//! - **Scaling.** The variables are scaled by `1/√P_ii`, so a block of tiny diagonal entries
//!   (soft-constraint slacks with weight 1e-6 next to entries ~1e3) costs no accuracy.
//! - **Rows.** Two-sided rows are two one-sided constraints of which at most one is active;
//!   rows with `lower = upper` are equalities, added first and never dropped; rows are held
//!   sparse, so a simple bound (a unit row) costs O(1) to check and O(n) to project. A
//!   caller whose rows keep their pattern fixes it once ([`ActiveSetQp::set_row_pattern`])
//!   and then brings only the values, checked and scaled in one pass (see [`pattern`]).
//! - **Warm start.** The given rows are made active together (those independent of the ones
//!   before them), the minimiser on that set is computed directly, and rows with a negative
//!   multiplier are dropped one by one until the set is dual feasible. From there the method
//!   runs as usual, so any list of rows (wrong, dependent, contradictory) gives the same
//!   optimum; a good list only saves iterations.
//! - **Termination.** Ties are broken by the lowest index, an iteration cap bounds the work,
//!   the factorisation is rebuilt every `refactor_every` iterations, and the answer is
//!   accepted only after `x` and the multipliers are recomputed from the factorisation and
//!   checked (the rows are scanned again only when the recomputation moved `x` by more than
//!   the rows' margin can take). A violated constraint that is dependent on the active set with no multiplier to
//!   decrease proves the problem infeasible.
//! - **Sliding Hessians.** A receding horizon's condensed Hessian at the next step is the
//!   last one with its first stage dropped, a new stage in front and a low-rank term of the
//!   new last stage. [`ActiveSetQp::slide_hessian`] takes it in that form: the last factor's
//!   leading block, rescaled, plus rank-one updates (O(n²), no Cholesky).
//!
//! All workspace is allocated by [`ActiveSetQp::new`]; `solve` allocates nothing.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

mod factor;
mod iterate;
mod pattern;
mod rows;

pub use rows::SparseRows;
#[cfg(test)]
mod tests;

use crate::clock::Deadline;
use std::fmt;

use factor::Factor;

/// Which bound of a row is active.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// `a_iᵀ z = lower_i`.
    Lower,
    /// `a_iᵀ z = upper_i`.
    Upper,
}

/// A row of the constraint matrix held at one of its bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ActiveRow {
    /// Index of the row.
    pub row: usize,
    /// Which bound holds.
    pub side: Side,
}

/// Tolerances and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveSetSettings {
    /// Cap on active-set changes (additions and removals) per solve.
    pub max_iterations: usize,
    /// A row is violated when `(lower − a_iᵀz) / (‖a_i‖ + |lower|)` (or the same at the upper
    /// bound) exceeds this.
    pub primal_tolerance: f64,
    /// An active multiplier below `−dual_tolerance · max(1, max |u|)` is dropped when the
    /// answer is checked.
    pub dual_tolerance: f64,
    /// A constraint is dependent on the active ones when the part of its normal outside their
    /// span is below this fraction of the whole (in the metric of `P⁻¹`).
    pub dependence_tolerance: f64,
    /// Rebuild the factorisation of the active rows from `L` every this many iterations (0:
    /// never).
    pub refactor_every: usize,
}

impl Default for ActiveSetSettings {
    fn default() -> Self {
        Self {
            max_iterations: 1000,
            primal_tolerance: 1e-10,
            dual_tolerance: 1e-12,
            dependence_tolerance: 1e-10,
            refactor_every: 64,
        }
    }
}

/// What is wrong with an input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InputProblem {
    /// The slice has `actual` entries, `expected` were due.
    Length {
        /// Entries due.
        expected: usize,
        /// Entries given.
        actual: usize,
    },
    /// More rows than the solver was built for.
    TooManyRows {
        /// Rows the solver was built for.
        max: usize,
        /// Rows given.
        actual: usize,
    },
    /// `field[index]` is NaN or infinite.
    NotFinite {
        /// Position in the slice.
        index: usize,
        /// The entry.
        value: f64,
    },
    /// `lower[index] = +∞` or `upper[index] = −∞`: no point satisfies the row.
    InfiniteBound {
        /// The row.
        index: usize,
        /// The bound.
        value: f64,
    },
    /// The Cholesky pivot of `column` is not positive.
    NotPositiveDefinite {
        /// The column.
        column: usize,
        /// Its pivot.
        pivot: f64,
    },
    /// A setting is outside its domain.
    Setting {
        /// The value given.
        value: f64,
    },
    /// [`ActiveSetQp::solve_same_hessian`] before any Hessian was accepted.
    NoHessian,
    /// [`ActiveSetQp::solve_same_hessian_pattern`] before any row pattern was accepted.
    NoPattern,
    /// `field[index] = value` is out of order or not below `limit`.
    Index {
        /// Position in the slice.
        index: usize,
        /// The entry.
        value: usize,
        /// What it must stay below.
        limit: usize,
    },
}

/// An input refused before solving; names the field and the value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputError {
    /// The argument or setting.
    pub field: &'static str,
    /// What is wrong with it.
    pub problem: InputProblem,
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let field = self.field;
        match self.problem {
            InputProblem::Length { expected, actual } => {
                write!(f, "`{field}` has {actual} entries, expected {expected}")
            }
            InputProblem::TooManyRows { max, actual } => {
                write!(
                    f,
                    "`{field}` has {actual} rows, the solver holds at most {max}"
                )
            }
            InputProblem::NotFinite { index, value } => {
                write!(f, "`{field}[{index}]` = {value} is not finite")
            }
            InputProblem::InfiniteBound { index, value } => {
                write!(f, "`{field}[{index}]` = {value} cannot be met by any point")
            }
            InputProblem::NotPositiveDefinite { column, pivot } => write!(
                f,
                "`{field}` is not positive definite (Cholesky pivot {pivot} in column {column})"
            ),
            InputProblem::Setting { value } => write!(f, "setting `{field}` = {value} is invalid"),
            InputProblem::NoHessian | InputProblem::NoPattern => {
                write!(f, "`{field}` was never set")
            }
            InputProblem::Index {
                index,
                value,
                limit,
            } => write!(
                f,
                "`{field}[{index}]` = {value} is out of order or not below {limit}"
            ),
        }
    }
}

impl core::error::Error for InputError {}

impl From<InputError> for crate::error::Error {
    fn from(e: InputError) -> Self {
        crate::error::Error::SolverSetup {
            problem: "active-set QP".into(),
            reason: e.to_string(),
        }
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActiveSetStatus {
    /// Optimal within the tolerances; solution, multipliers and active set are valid.
    Solved,
    /// No point satisfies the rows (crossed bounds, contradictory rows or equalities).
    Infeasible,
    /// The iteration cap was reached; the solution is the last iterate (not feasible).
    MaxIterations,
    /// The deadline of [`ActiveSetQp::set_deadline`] passed; the solution is the last
    /// iterate (not feasible).
    MaxTime,
    /// The iterate left the finite numbers (a badly conditioned problem).
    NumericalError,
    /// An input was refused before solving; nothing was changed.
    InvalidInput(InputError),
}

/// Result of [`ActiveSetQp::solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveSetOutcome {
    /// How the solve ended.
    pub status: ActiveSetStatus,
    /// Active-set changes (additions and removals) made by the dual iteration.
    pub iterations: usize,
    /// `½ zᵀ P z + qᵀ z` at the returned point; `+∞` when infeasible or on an error.
    pub objective: f64,
}

impl ActiveSetOutcome {
    /// Whether the optimum was certified.
    pub fn is_solved(&self) -> bool {
        self.status == ActiveSetStatus::Solved
    }

    pub(super) fn refused(e: InputError) -> Self {
        Self {
            status: ActiveSetStatus::InvalidInput(e),
            iterations: 0,
            objective: f64::INFINITY,
        }
    }
}

/// Row states (`ActiveSetQp::state`).
const INACTIVE: u8 = 0;
const AT_LOWER: u8 = 1;
const AT_UPPER: u8 = 2;
const EQUALITY: u8 = 3;
/// Never binding: both bounds infinite, or a zero row whose bounds hold 0.
const IGNORED: u8 = 4;

/// The solver and all its workspace, for `n` variables and up to `m_max` rows.
#[derive(Debug, Clone)]
pub struct ActiveSetQp {
    n: usize,
    m_max: usize,
    settings: ActiveSetSettings,
    factor: Factor,
    hessian_set: bool,
    /// `z = D x`, `D = diag(1/√P_ii)`; the method works on `x`.
    scale: Vec<f64>,
    /// The next Hessian's `D P D` until the factorisation accepts it.
    factor_scratch: Vec<f64>,
    /// The scaled vectors of [`Self::slide_hessian`].
    slide_scratch: Vec<f64>,
    /// `D q`.
    qs: Vec<f64>,
    // Rows of the current problem: sparse, columns scaled by D.
    m: usize,
    row_start: Vec<usize>,
    /// Four bytes per entry: the scan at every iteration reads them all.
    cols: Vec<u32>,
    vals: Vec<f64>,
    /// `1 / (‖a_i‖ + |l_i|)` and `1 / (‖a_i‖ + |u_i|)` of the unscaled row: the scan of the
    /// rows at every iteration multiplies by them instead of dividing.
    inv_lower: Vec<f64>,
    inv_upper: Vec<f64>,
    /// The pattern of [`Self::solve_same_hessian_pattern`] and its scratch.
    pattern: pattern::RowPattern,
    lower: Vec<f64>,
    upper: Vec<f64>,
    state: Vec<u8>,
    // The iterate: x, the active constraints (`2·row + side`) and their multipliers.
    x: Vec<f64>,
    active: Vec<usize>,
    u: Vec<f64>,
    // Scratch of length n.
    z: Vec<f64>,
    rdir: Vec<f64>,
    w: Vec<f64>,
    // Outputs of the last solve.
    solution: Vec<f64>,
    multipliers: Vec<f64>,
    active_rows: Vec<ActiveRow>,
    /// Solves stop with [`ActiveSetStatus::MaxTime`] once this instant has passed.
    deadline: Option<Deadline>,
}

impl ActiveSetQp {
    /// Allocates every buffer for `n ≥ 1` variables and at most `m_max` rows.
    pub fn new(n: usize, m_max: usize, settings: ActiveSetSettings) -> Result<Self, InputError> {
        let setting = |field, value: f64, ok: bool| {
            if ok {
                Ok(())
            } else {
                Err(InputError {
                    field,
                    problem: InputProblem::Setting { value },
                })
            }
        };
        setting(
            "n",
            n as f64,
            n >= 1 && n.checked_mul(n).is_some() && u32::try_from(n).is_ok(),
        )?;
        setting("m_max", m_max as f64, m_max.checked_mul(n).is_some())?;
        let tolerance_ok = |t: f64| t.is_finite() && t > 0.0 && t < 1.0;
        let s = &settings;
        setting(
            "primal_tolerance",
            s.primal_tolerance,
            tolerance_ok(s.primal_tolerance),
        )?;
        setting(
            "dual_tolerance",
            s.dual_tolerance,
            tolerance_ok(s.dual_tolerance),
        )?;
        setting(
            "dependence_tolerance",
            s.dependence_tolerance,
            tolerance_ok(s.dependence_tolerance),
        )?;
        Ok(Self {
            n,
            m_max,
            settings,
            factor: Factor::new(n),
            hessian_set: false,
            scale: vec![1.0; n],
            factor_scratch: vec![0.0; n * n],
            slide_scratch: vec![0.0; 3 * n],
            qs: vec![0.0; n],
            m: 0,
            row_start: vec![0; m_max + 1],
            cols: vec![0; m_max * n],
            vals: vec![0.0; m_max * n],
            inv_lower: vec![0.0; m_max],
            inv_upper: vec![0.0; m_max],
            pattern: pattern::RowPattern::default(),
            lower: vec![0.0; m_max],
            upper: vec![0.0; m_max],
            state: vec![INACTIVE; m_max],
            x: vec![0.0; n],
            active: vec![0; n],
            u: vec![0.0; n],
            z: vec![0.0; n],
            rdir: vec![0.0; n],
            w: vec![0.0; n],
            solution: vec![0.0; n],
            multipliers: vec![0.0; m_max],
            active_rows: Vec::with_capacity(n),
            deadline: None,
        })
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Most rows a problem may have.
    pub fn m_max(&self) -> usize {
        self.m_max
    }

    /// The settings it was built with.
    pub fn settings(&self) -> &ActiveSetSettings {
        &self.settings
    }

    /// Solves from now on stop with [`ActiveSetStatus::MaxTime`] once `deadline` has passed,
    /// checked before each warm-start activation and each iteration; `None` (the default)
    /// for no deadline.
    pub fn set_deadline(&mut self, deadline: Option<Deadline>) {
        self.deadline = deadline;
    }

    /// Solves with Hessian `p` (dense `n × n`, column-major, symmetric: only the lower
    /// triangle is read), linear term `q` (`n`), rows `a` (dense `m × n`, row-major) and
    /// bounds `lower`, `upper` (`m` each, ±∞ allowed). `warm_start` lists rows to start
    /// active, any list is accepted (see the module docs).
    pub fn solve(
        &mut self,
        p: &[f64],
        q: &[f64],
        a: &[f64],
        lower: &[f64],
        upper: &[f64],
        warm_start: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        // Check the rest first so a refused call changes nothing.
        if let Err(e) = self.check_problem(q, a, lower, upper) {
            return ActiveSetOutcome::refused(e);
        }
        if let Err(e) = self.set_hessian(p) {
            return ActiveSetOutcome::refused(e);
        }
        self.solve_same_hessian(q, a, lower, upper, warm_start)
    }

    /// Checks and factors the Hessian for the following [`Self::solve_same_hessian`] calls:
    /// O(n³), so a caller whose `P` is constant pays it once. On an error the previous
    /// Hessian stays.
    pub fn set_hessian(&mut self, p: &[f64]) -> Result<(), InputError> {
        rows::check_len("p", p.len(), self.n * self.n)?;
        rows::check_finite("p", p)?;
        let n = self.n;
        for k in 0..n {
            let pkk = p[k + k * n];
            if pkk.is_nan() || pkk <= 0.0 {
                return Err(InputError {
                    field: "p",
                    problem: InputProblem::NotPositiveDefinite {
                        column: k,
                        pivot: pkk,
                    },
                });
            }
            self.w[k] = 1.0 / pkk.sqrt();
        }
        // Scaled into `self.w`'s metric in a copy first: the factor keeps the last `L` on a refusal.
        let h = &mut self.factor_scratch;
        for c in 0..n {
            let wc = self.w[c];
            let col = c * n + c..(c + 1) * n;
            for ((hv, &pv), &wr) in h[col.clone()].iter_mut().zip(&p[col]).zip(&self.w[c..]) {
                *hv = pv * wr * wc;
            }
        }
        if let Err((column, pivot)) = self.factor.set_hessian(&self.factor_scratch) {
            return Err(InputError {
                field: "p",
                problem: InputProblem::NotPositiveDefinite { column, pivot },
            });
        }
        self.scale.copy_from_slice(&self.w);
        self.hessian_set = true;
        Ok(())
    }

    /// Accepts `P′ = Ŝ + Σ_r v_r v_rᵀ` as [`Self::set_hessian`] would, without forming or
    /// factoring it: `Ŝ` is the last accepted Hessian with its first `n_u` variables moved
    /// `head.len()` places on (its last `head.len()` of them dropping out) and `head` the
    /// diagonal of the variables that come in front, coupled with nothing in `Ŝ`; the
    /// variables from `n_u` on keep their places. Each of the at most three `vectors` has
    /// `n_u` entries (zero past them). `diag` is `P′`'s diagonal, which scales the problem
    /// as `set_hessian` does. The last Hessian must not couple its first `n_u` variables
    /// with the rest (an MPC's inputs and slacks). A receding horizon's condensed Hessian
    /// moves so at each step: O(n_u²) here against the Cholesky's O(n³). On an error the
    /// solver is as it was. Allocation-free.
    pub fn slide_hessian(
        &mut self,
        n_u: usize,
        head: &[f64],
        vectors: &[&[f64]],
        diag: &[f64],
    ) -> Result<(), InputError> {
        let n = self.n;
        if !self.hessian_set {
            return Err(InputError {
                field: "p",
                problem: InputProblem::NoHessian,
            });
        }
        if n_u > n {
            return Err(InputError {
                field: "n_u",
                problem: InputProblem::Index {
                    index: 0,
                    value: n_u,
                    limit: n + 1,
                },
            });
        }
        let b = head.len();
        if b > n_u {
            return Err(InputError {
                field: "head",
                problem: InputProblem::Length {
                    expected: n_u,
                    actual: b,
                },
            });
        }
        if vectors.len() > 3 {
            return Err(InputError {
                field: "vectors",
                problem: InputProblem::Length {
                    expected: 3,
                    actual: vectors.len(),
                },
            });
        }
        for v in vectors {
            rows::check_len("vectors", v.len(), n_u)?;
            rows::check_finite("vectors", v)?;
        }
        rows::check_len("diag", diag.len(), n)?;
        for (field, d) in [("diag", diag), ("head", head)] {
            rows::check_finite(field, d)?;
            if let Some(k) = d.iter().position(|&v| v <= 0.0) {
                return Err(InputError {
                    field,
                    problem: InputProblem::NotPositiveDefinite {
                        column: k,
                        pivot: d[k],
                    },
                });
            }
        }
        for (w, &d) in self.w.iter_mut().zip(diag) {
            *w = 1.0 / d.sqrt();
        }
        // row i of the moved factor: from the scaling of its old place to the new one's
        let row_scale = &mut self.z;
        for i in 0..n {
            let old = if i < n_u { i.checked_sub(b) } else { Some(i) };
            row_scale[i] = old.map_or(0.0, |o| self.w[i] / self.scale[o]);
        }
        for (h, (&d, &w)) in self.rdir.iter_mut().zip(head.iter().zip(&self.w)) {
            *h = d.sqrt() * w;
        }
        let xs = &mut self.slide_scratch[..vectors.len() * n_u];
        for (x, v) in xs.chunks_exact_mut(n_u.max(1)).zip(vectors) {
            for ((xi, &vi), &w) in x.iter_mut().zip(*v).zip(&self.w) {
                *xi = vi * w;
            }
        }
        if let Err((column, pivot)) = self.factor.slide(n_u, b, &self.rdir[..b], &self.z[..n], xs) {
            return Err(InputError {
                field: "p",
                problem: InputProblem::NotPositiveDefinite { column, pivot },
            });
        }
        self.scale.copy_from_slice(&self.w);
        Ok(())
    }

    /// Solves with the Hessian of the last successful [`Self::set_hessian`] (or `solve`).
    pub fn solve_same_hessian(
        &mut self,
        q: &[f64],
        a: &[f64],
        lower: &[f64],
        upper: &[f64],
        warm_start: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        self.checked_run(
            q,
            warm_start,
            |s| s.check_problem(q, a, lower, upper),
            |s| s.load_rows(a, lower, upper),
        )
    }

    /// [`Self::solve_same_hessian`] with the rows given row-compressed: the same rows with
    /// their nonzeros in the same order give the same result bit for bit, without the
    /// O(m·n) scans of a dense `a`.
    pub fn solve_same_hessian_sparse(
        &mut self,
        q: &[f64],
        rows: SparseRows<'_>,
        lower: &[f64],
        upper: &[f64],
        warm_start: Option<&[ActiveRow]>,
    ) -> ActiveSetOutcome {
        self.checked_run(
            q,
            warm_start,
            |s| s.check_sparse_problem(q, rows, lower, upper),
            |s| s.load_sparse_rows(rows, lower, upper),
        )
    }

    /// Refuses a call before any Hessian or with bad rows (changing nothing the solve reads
    /// or returns, scratch aside), else loads the rows and solves.
    pub(super) fn checked_run(
        &mut self,
        q: &[f64],
        warm_start: Option<&[ActiveRow]>,
        check: impl FnOnce(&mut Self) -> Result<(), InputError>,
        load: impl FnOnce(&mut Self) -> bool,
    ) -> ActiveSetOutcome {
        if !self.hessian_set {
            return ActiveSetOutcome::refused(InputError {
                field: "p",
                problem: InputProblem::NoHessian,
            });
        }
        if let Err(e) = check(self) {
            return ActiveSetOutcome::refused(e);
        }
        self.run(q, warm_start.unwrap_or(&[]), load)
    }

    /// The primal solution `z` of the last solve (the last iterate unless it was solved).
    pub fn solution(&self) -> &[f64] {
        &self.solution
    }

    /// One multiplier per row of the last solve, with `P z + q + Aᵀ y = 0`: `y_i ≤ 0` at a
    /// lower bound, `y_i ≥ 0` at an upper bound, 0 for an inactive row. Written when the
    /// solve ended `Solved`, `MaxIterations` or `MaxTime` (then those of the last iterate), zero
    /// otherwise.
    pub fn multipliers(&self) -> &[f64] {
        &self.multipliers[..self.m]
    }

    /// The active rows of the last solve: equalities first, then in the order they entered.
    /// An equality row is listed at the side its multiplier's sign points to. After
    /// `MaxIterations` or `MaxTime` it is the last iterate's set, a warm start for a retry; empty after
    /// any other status but `Solved`.
    pub fn active_set(&self) -> &[ActiveRow] {
        &self.active_rows
    }
}
