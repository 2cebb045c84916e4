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
//!   sparse, so a simple bound (a unit row) costs O(1) to check and O(n) to project. The
//!   pattern is fixed once ([`ActiveSetQp::set_row_pattern`]); each step brings only the
//!   values, checked and scaled in one pass (see [`pattern`]).
//! - **Warm start.** The given rows are made active together (those independent of the ones
//!   before them), the minimiser on that set is computed directly, and rows with a negative
//!   multiplier are dropped one by one until the set is dual feasible. From there the method
//!   runs as usual, so any list of rows (wrong, dependent, contradictory) gives the same
//!   optimum; a good list only saves iterations.
//! - **Termination.** Ties are broken by the lowest index, an iteration cap bounds the work,
//!   the factorisation is rebuilt every `refactor_every` iterations, and the answer is
//!   accepted only after `x` and the multipliers are recomputed from the factorisation and
//!   checked (the rows are scanned again only when the recomputation moved `x` by more than
//!   the rows' margin can take). A violated constraint that is dependent on the active set
//!   with no multiplier to decrease proves the problem infeasible.
//! - **Sliding Hessians.** A receding horizon's condensed Hessian at the next step is the
//!   last one with its first stage dropped, a new stage in front and a low-rank term of the
//!   new last stage. [`ActiveSetQp::slide_hessian`] takes it in that form: the last factor's
//!   leading block, rescaled, plus rank-one updates (O(n²), no Cholesky).
//!
//! Each part of the problem has its own update ([`ActiveSetQp::set_hessian`] or
//! [`ActiveSetQp::slide_hessian`], [`ActiveSetQp::set_gradient`], [`ActiveSetQp::set_rows`],
//! [`ActiveSetQp::set_warm_start`]), each checked as it is set, and
//! [`ActiveSetQp::solve`] solves what they hold. All workspace is allocated by [`ActiveSetQp::new`] and
//! [`ActiveSetQp::set_row_pattern`]; the updates and the solve allocate nothing.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

mod factor;
mod hessian;
mod input;
mod iterate;
mod pattern;
mod rows;

pub use input::{InputError, InputProblem};
#[cfg(test)]
mod tests;

use crate::clock::Deadline;

use factor::Factor;
use input::{check_finite, check_len};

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

/// Result of a solve ([`ActiveSetQp::solve`]).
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

    /// The outcome of a call refused for `e`.
    pub(crate) fn refused(e: InputError) -> Self {
        Self {
            status: ActiveSetStatus::InvalidInput(e),
            iterations: 0,
            objective: f64::INFINITY,
        }
    }
}

/// Row states (`ActiveSetQp::row_state`).
const INACTIVE: u8 = 0;
const AT_LOWER: u8 = 1;
const AT_UPPER: u8 = 2;
const EQUALITY: u8 = 3;
/// Never binding: both bounds infinite, or a zero row whose bounds hold 0.
const IGNORED: u8 = 4;

/// The solver and all its workspace, for `n` variables and up to `m_max` rows.
///
/// The method works on `x = D⁻¹ z`, `D = diag(1/√P_ii)`: the Hessian, the gradient and the
/// rows are scaled by `D` as they reach it, the solution scaled back.
#[derive(Debug, Clone)]
pub struct ActiveSetQp {
    /// Number of variables.
    n: usize,
    /// Most rows a problem may have.
    m_max: usize,
    /// Tolerances and limits, fixed by [`Self::new`].
    settings: ActiveSetSettings,
    /// Solves stop with [`ActiveSetStatus::MaxTime`] once this instant has passed.
    deadline: Option<Deadline>,
    /// Whether the last solve tried every row of its warm start ([`Self::warm_start_tried`]).
    warm_start_tried: bool,

    // The problem's parts, kept across steps until updated.
    /// The Hessian's Cholesky factor and the active rows' basis.
    factor: Factor,
    /// Whether a Hessian was accepted.
    has_hessian: bool,
    /// Counts the Hessians accepted, so a solve can tell rows scaled by an older one.
    hessian_revision: u64,
    /// `n`: the diagonal of `D`.
    scale: Vec<f64>,
    /// `n`: the gradient `q` as given (scaled by `D` at each solve).
    q: Vec<f64>,
    /// Rows of the loaded problem (at most `m_max`).
    m: usize,
    /// `m_max + 1`: row `i`'s entries are `row_start[i]..row_start[i + 1]` of `row_cols`
    /// and `row_vals`.
    row_start: Vec<usize>,
    /// `m_max · n`, the first `row_start[m]` in use: each entry's column, in four bytes
    /// since the scan at every iteration reads them all.
    row_cols: Vec<u32>,
    /// `m_max · n`, as `row_cols`: each entry's value, scaled by `D`.
    row_vals: Vec<f64>,
    /// `m_max`: `1 / (‖a_i‖ + |l_i|)` of the unscaled row, so the scan of the rows at every
    /// iteration multiplies instead of dividing.
    lower_weight: Vec<f64>,
    /// `m_max`: `1 / (‖a_i‖ + |u_i|)`, as `lower_weight`.
    upper_weight: Vec<f64>,
    /// `m_max`: the rows' lower bounds.
    lower: Vec<f64>,
    /// `m_max`: the rows' upper bounds.
    upper: Vec<f64>,
    /// The Hessian revision the loaded rows were scaled by; `None` before any rows.
    rows_revision: Option<u64>,
    /// Whether each loaded row can hold on its own (bounds not crossed, a zero row's
    /// bounds holding 0).
    rows_feasible: bool,
    /// The pattern of [`Self::set_rows`], and the values it checks before they are loaded.
    pattern: pattern::RowPattern,
    /// The rows to start active, any list (see the module docs).
    warm_start: Vec<ActiveRow>,

    // The iterate, kept across the iterations of one solve.
    /// `m_max`: each row's state (`INACTIVE`, `AT_LOWER`, …); `INACTIVE`, `EQUALITY` or
    /// `IGNORED` once loaded.
    row_state: Vec<u8>,
    /// `n`: the iterate `x`.
    x: Vec<f64>,
    /// `n`, the first `nact` in use: the active constraints, `2·row + side`.
    active: Vec<usize>,
    /// `n`, the first `nact` in use: the active constraints' multipliers `u`.
    u: Vec<f64>,
    /// `n`: `D q`.
    q_scaled: Vec<f64>,

    // Scratch for one operation.
    /// `n`: the primal direction of a step.
    primal_dir: Vec<f64>,
    /// `n`, the first `nact` in use: the dual direction of a step.
    dual_dir: Vec<f64>,
    /// `n`, the first `nact` in use: the active constraints' bounds, for the minimiser.
    active_bounds: Vec<f64>,
    /// `n`: the iterate before the closing refresh, to bound how far it moved.
    x_before_refresh: Vec<f64>,
    /// `n`: the next Hessian's `D` until the factor accepts it.
    next_scale: Vec<f64>,
    /// `n × n`, column-major, lower triangle: the next Hessian's `D P D` until the factor
    /// accepts it.
    scaled_hessian: Vec<f64>,
    /// `n`: a slide's factor of each moved row, from its old scaling to its new.
    slide_row_scale: Vec<f64>,
    /// `n`, the first `head.len()` in use: the roots of a slide's new diagonal, scaled.
    slide_head: Vec<f64>,
    /// `3 · n`: a slide's rank-one vectors, scaled.
    slide_vectors: Vec<f64>,

    // Outputs of the last solve.
    /// Rows of the last solve.
    solved_m: usize,
    /// `n`: the primal solution `z`.
    solution: Vec<f64>,
    /// `m_max`, the first `solved_m` in use: one multiplier per row.
    multipliers: Vec<f64>,
    /// At most `n`: the active rows.
    active_rows: Vec<ActiveRow>,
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
            deadline: None,
            warm_start_tried: false,
            factor: Factor::new(n),
            has_hessian: false,
            hessian_revision: 0,
            scale: vec![1.0; n],
            q: vec![0.0; n],
            m: 0,
            row_start: vec![0; m_max + 1],
            row_cols: vec![0; m_max * n],
            row_vals: vec![0.0; m_max * n],
            lower_weight: vec![0.0; m_max],
            upper_weight: vec![0.0; m_max],
            lower: vec![0.0; m_max],
            upper: vec![0.0; m_max],
            rows_revision: None,
            rows_feasible: true,
            pattern: pattern::RowPattern::default(),
            warm_start: Vec::with_capacity(n),
            row_state: vec![INACTIVE; m_max],
            x: vec![0.0; n],
            active: vec![0; n],
            u: vec![0.0; n],
            q_scaled: vec![0.0; n],
            primal_dir: vec![0.0; n],
            dual_dir: vec![0.0; n],
            active_bounds: vec![0.0; n],
            x_before_refresh: vec![0.0; n],
            next_scale: vec![0.0; n],
            scaled_hessian: vec![0.0; n * n],
            slide_row_scale: vec![0.0; n],
            slide_head: vec![0.0; n],
            slide_vectors: vec![0.0; 3 * n],
            solved_m: 0,
            solution: vec![0.0; n],
            multipliers: vec![0.0; m_max],
            active_rows: Vec::with_capacity(n),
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
    /// checked before each warm-start activation, between the drops of warm-start rows with a
    /// negative multiplier and before each iteration; `None` (the default) for no deadline.
    pub fn set_deadline(&mut self, deadline: Option<Deadline>) {
        self.deadline = deadline;
    }

    /// Sets the gradient `q` (`n` entries) for the following solves. On an error the
    /// previous one stays.
    pub fn set_gradient(&mut self, q: &[f64]) -> Result<(), InputError> {
        check_len("q", q.len(), self.n)?;
        check_finite("q", q)?;
        self.q.copy_from_slice(q);
        Ok(())
    }

    /// Sets the rows to start the following solves from active: any list is accepted (see
    /// the module docs). Allocates only for a list longer than `n`.
    pub fn set_warm_start(&mut self, rows: &[ActiveRow]) {
        self.warm_start.clear();
        self.warm_start.extend_from_slice(rows);
    }

    /// Solves the problem its parts were last set to: the Hessian ([`Self::set_hessian`] or
    /// [`Self::slide_hessian`]), the gradient ([`Self::set_gradient`], zero until set), the
    /// rows and their bounds ([`Self::set_rows`], set after the Hessian, which scales them)
    /// and the warm start ([`Self::set_warm_start`], none until set). Refused, changing
    /// nothing, before a Hessian or rows are set, or when the rows were set before the last
    /// Hessian. Allocation-free.
    pub fn solve(&mut self) -> ActiveSetOutcome {
        let warm_start = std::mem::take(&mut self.warm_start);
        let out = self.solve_checked(&warm_start);
        self.warm_start = warm_start;
        out
    }

    /// Solves from `warm_start` unless a Hessian or the rows are missing, or the rows were
    /// scaled by an older Hessian.
    fn solve_checked(&mut self, warm_start: &[ActiveRow]) -> ActiveSetOutcome {
        if !self.has_hessian {
            return ActiveSetOutcome::refused(InputError {
                field: "p",
                problem: InputProblem::NoHessian,
            });
        }
        let problem = match self.rows_revision {
            None => InputProblem::NoRows,
            Some(r) if r != self.hessian_revision => InputProblem::RowsBeforeHessian,
            Some(_) => return self.run(warm_start),
        };
        ActiveSetOutcome::refused(InputError {
            field: "rows",
            problem,
        })
    }

    /// The primal solution `z` of the last solve (the last iterate unless it was solved).
    pub fn solution(&self) -> &[f64] {
        &self.solution
    }

    /// One multiplier per row of the last solve, with `P z + q + Aᵀ y = 0`: `y_i ≤ 0` at a
    /// lower bound, `y_i ≥ 0` at an upper bound, 0 for an inactive row. Written when the
    /// solve ended `Solved`, `MaxIterations` or `MaxTime` (then those of the last iterate),
    /// zero otherwise.
    pub fn multipliers(&self) -> &[f64] {
        &self.multipliers[..self.solved_m]
    }

    /// The active rows of the last solve: equalities first, then in the order they entered.
    /// An equality row is listed at the side its multiplier's sign points to. After
    /// `MaxIterations` or `MaxTime` it is the last iterate's set, a warm start for a retry;
    /// empty after any other status but `Solved`.
    pub fn active_set(&self) -> &[ActiveRow] {
        &self.active_rows
    }

    /// Whether the last solve tried every row of its warm start before it ended: after a
    /// limit, [`Self::active_set`] is then nearer this problem's optimum than the warm start
    /// was (the rows it dropped had negative multipliers), and the better start for a retry.
    pub fn warm_start_tried(&self) -> bool {
        self.warm_start_tried
    }
}
