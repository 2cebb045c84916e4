//! The active-set path: the condensed QP as the dense problem of [`ActiveSetQp`], warm-started
//! from the previous step's active set shifted one stage, with Clarabel on the same data when
//! the active set cannot certify the optimum.
//!
//! The dense rows are those of the condensed form (so of the `ConstraintSet`) read in `z`
//! orientation: row `sign · z ≤ b` becomes `z ≤ b` or `z ≥ −b`. The two sides of a hard
//! quantity at one stage are one two-sided row; a soft side keeps its own row, since its
//! slack enters the two sides with opposite signs. The slacks' `s ≥ 0` are rows too, so the
//! optimum is that of Clarabel on the same data.
//!
//! The solver sees the inputs' increments in reverse order (`Δu(N − 1)` first, `Δu(0)` last,
//! then the slacks). A row at stage `j` reads `Δu(0..=j)`, so reversed its entries are the
//! last columns of the `U` block and its slack's. The solver projects a row `a` as `L⁻¹ a`
//! with `L` lower triangular (the Cholesky factor of the `P` whose slack block is diagonal):
//! the solve starts at the row's first entry and leaves zeros before it, so an early-stage
//! row costs a short solve and its basis column is short too. In `z`'s own order every row
//! starts at `Δu(0)` and every solve runs the full length.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use alloc::sync::Arc;

use crate::clock::{Clock, Deadline};

use crate::error::Result;
use crate::problem::condensed::HessianSlide;
use crate::problem::QpData;
use crate::solvers::active_set::{ActiveRow, ActiveSetOutcome, ActiveSetQp, ActiveSetStatus, Side};
use crate::solvers::clarabel::ClarabelQp;
use crate::solvers::{QpSolution, SolvePath, StepStatus};
use crate::stages::ltv::NU;

/// The shortest horizon whose factor is slid from the last step's rather than computed
/// afresh: the rank-three update costs O(n_u²) against the Cholesky's O(n³/6), so it wins
/// only past a few stages.
const SLIDE_FROM_HORIZON: usize = 6;

mod layout;

use layout::{DenseRow, Source, NONE};

/// The dense copy of the condensed data, the active-set solver and its warm start, for `n`
/// variables (`n_u` increments, then the slacks) and `m_d` dense rows.
#[derive(Debug)]
pub struct ActiveSetPath {
    /// The solver, with the Hessian's factor kept across steps.
    solver: ActiveSetQp,

    // Fixed by the layout.
    /// `n`: the solver's index of each variable of `z` (its own inverse).
    perm: Vec<usize>,
    /// Increments in `z`: `N · 2`.
    n_u: usize,
    /// `m_d`: the condensed rows each dense row is made of.
    dense_rows: Vec<DenseRow>,
    /// The dense rows from here on are the slacks' `s ≥ 0`.
    first_slack_row: usize,
    /// `m_d`: the dense row of the same quantity and side one stage earlier, or [`NONE`].
    shift: Vec<usize>,
    /// `m_d + 1`: the rows' pattern in the solver's order, row-compressed (columns
    /// ascending), fixed in the solver once.
    a_start: Vec<usize>,
    /// One per entry of the pattern: its column in the solver's order.
    a_cols: Vec<usize>,
    /// One per entry of the pattern: its value's source in `A`'s values (one side of each
    /// two-sided row), read straight into the solver's rows at each solve.
    a_src: Vec<Source>,
    /// One per entry of `P`'s values: `(index into them, position in the dense P)`, four
    /// bytes each.
    p_scatter: Vec<(u32, u32)>,
    /// `n`: index into `P`'s values of each variable's diagonal, in the solver's order.
    p_diag: Vec<u32>,
    /// The config's `time_limit` \[s\], from the start of [`Self::solve`] on `clock`.
    time_limit: Option<f64>,
    /// The clock the time limit is read on.
    clock: Arc<dyn Clock>,

    // Kept across steps.
    /// The condensed Hessian's `(step, model revision)` the solver's factor is of (set by
    /// [`Self::prepare`] or a solve), so a solve of the same Hessian skips the O(n³) factor.
    factored_hessian: Option<(usize, u64)>,
    /// Whether the last factor was slid from the one before ([`ActiveSetQp::slide_hessian`]).
    slid: bool,
    /// At most `n` rows: the warm start of the next solve.
    warm_start: Vec<ActiveRow>,
    /// The step `warm_start` was found at.
    warm_start_step: Option<usize>,
    /// Which solver produced the last solution.
    last_path: SolvePath,
    /// `n`: the last solution by the active set, in `z`'s order.
    solution: Vec<f64>,

    // Scratch for one step, in the solver's order.
    /// `n × n`, column-major, lower triangle written: the dense `P`.
    p_dense: Vec<f64>,
    /// `n`: `q`.
    q: Vec<f64>,
    /// `m_d`: the dense rows' lower bounds.
    lower: Vec<f64>,
    /// `m_d`: the dense rows' upper bounds.
    upper: Vec<f64>,
    /// `n`: a slide's diagonal.
    slide_diag: Vec<f64>,
    /// `3 · n_u`: a slide's three rank-one vectors, one after the other.
    slide_vectors: Vec<f64>,
}

impl ActiveSetPath {
    /// The clock the time limit is read on.
    pub fn set_clock(&mut self, clock: Arc<dyn Clock>) {
        self.clock = clock;
    }

    /// Whether step `k` follows a step this solver solved with rows active: the unconstrained
    /// optimum would then most likely violate a row, and the warm start is the better guess.
    pub fn binds_before(&self, k: usize) -> bool {
        self.warm_start_step.is_some_and(|w| w + 1 == k) && self.warm_binds()
    }

    /// Whether the last optimum has a row active other than the slacks' `s ≥ 0` (which are
    /// active whenever nothing binds).
    fn warm_binds(&self) -> bool {
        self.warm_start.iter().any(|r| r.row < self.first_slack_row)
    }

    /// Whether the last solve by the active set certified an optimum with no row active but
    /// the slacks' `s ≥ 0`: the unconstrained optimum.
    pub fn solved_unconstrained(&self) -> bool {
        self.warm_start_step.is_some() && !self.warm_binds()
    }

    /// Which solver produced the last solution: the active set, or Clarabel after it.
    pub fn path(&self) -> SolvePath {
        self.last_path
    }

    /// The primal solution of the last solve by the active set, in `z`'s order.
    pub fn solution(&self) -> &[f64] {
        &self.solution
    }

    /// The solver with its multipliers and active set of the last solve.
    pub fn solver(&self) -> &ActiveSetQp {
        &self.solver
    }

    /// Factors `data`'s Hessian ahead of the solve, `hessian` being its `(step, model
    /// revision)` ([`crate::problem::condensed::CondensedQp::hessian_key`]); a later
    /// [`Self::solve`] of the same Hessian reuses the factor. Allocation-free.
    pub fn prepare(
        &mut self,
        data: &QpData,
        hessian: Option<(usize, u64)>,
        slide: Option<&HessianSlide<'_>>,
    ) {
        self.factor(data, hessian, slide);
    }

    /// Whether the last factor was slid from the one before rather than computed afresh.
    pub fn slid(&self) -> bool {
        self.slid
    }

    /// Loads and factors `P` unless the factor is already of `hessian`; whether the factor
    /// is usable. A refused `P` (not positive definite) leaves no factor to reuse. From
    /// [`SLIDE_FROM_HORIZON`] on, when the factor is of the step before (same model
    /// revision), it is slid one stage on (`slide`) instead of a Cholesky factorisation.
    fn factor(
        &mut self,
        data: &QpData,
        hessian: Option<(usize, u64)>,
        slide: Option<&HessianSlide<'_>>,
    ) -> bool {
        if hessian.is_some() && self.factored_hessian == hessian {
            return true;
        }
        self.slid = false;
        let long = self.n_u >= NU * SLIDE_FROM_HORIZON;
        if let Some(s) =
            slide.filter(|s| long && hessian.is_some() && self.factored_hessian == Some(s.from))
        {
            if self.slide_factor(data, s) {
                self.slid = true;
                self.factored_hessian = hessian;
                return true;
            }
        }
        for &(nz, pos) in &self.p_scatter {
            self.p_dense[pos as usize] = data.p_nz[nz as usize];
        }
        let ok = self.solver.set_hessian(&self.p_dense).is_ok();
        self.factored_hessian = hessian.filter(|_| ok);
        ok
    }

    /// The factor of `data`'s `P` from the last one by [`ActiveSetQp::slide_hessian`];
    /// whether the solver accepted it.
    fn slide_factor(&mut self, data: &QpData, s: &HessianSlide<'_>) -> bool {
        let (n_u, perm) = (self.n_u, &self.perm);
        for (d, &nz) in self.slide_diag.iter_mut().zip(&self.p_diag) {
            *d = data.p_nz[nz as usize];
        }
        let mut head = [0.0; NU];
        for (i, &h) in s.head.iter().enumerate() {
            head[perm[n_u - NU + i]] = h;
        }
        for ((v, row), &w) in self
            .slide_vectors
            .chunks_exact_mut(n_u)
            .zip(s.rows)
            .zip(&s.weights)
        {
            let root = w.sqrt();
            for (c, &g) in row.iter().enumerate() {
                v[perm[c]] = root * g;
            }
        }
        let v = &self.slide_vectors;
        let vectors = [&v[..n_u], &v[n_u..2 * n_u], &v[2 * n_u..3 * n_u]];
        self.solver
            .slide_hessian(n_u, &head, &vectors, &self.slide_diag)
            .is_ok()
    }

    /// Copies `q` and the bounds into the dense arrays (the rows' values go straight into
    /// the solver, `P` into the factor). Allocation-free.
    fn load(&mut self, data: &QpData) {
        for (&i, &qi) in self.perm.iter().zip(&data.q) {
            self.q[i] = qi;
        }
        for (d, dr) in self.dense_rows.iter().enumerate() {
            if dr.upper != NONE {
                self.upper[d] = data.b[dr.upper];
            }
            if dr.lower != NONE {
                self.lower[d] = -data.b[dr.lower];
            }
        }
    }

    /// Moves the last active set one stage on for step `k` (or keeps it for a repeated `k`);
    /// rows without a counterpart are dropped, any other step starts cold (from the slacks).
    fn shift_warm_start(&mut self, k: usize) {
        match self.warm_start_step {
            Some(w) if w == k => {}
            Some(w) if w + 1 == k => {
                let shift = &self.shift;
                self.warm_start.retain_mut(|r| {
                    r.row = shift[r.row];
                    r.row != NONE
                });
            }
            _ => {
                // Cold: the slacks' `s ≥ 0`, active whenever a soft row does not bind; each
                // would otherwise take an iteration (a scan of every row) to enter.
                self.warm_start.clear();
                self.warm_start
                    .extend(
                        (self.first_slack_row..self.dense_rows.len()).map(|row| ActiveRow {
                            row,
                            side: Side::Upper,
                        }),
                    );
            }
        }
    }

    /// Hands the loaded step to the solver and solves it; a refused part (a non-finite
    /// entry) is an `InvalidInput` outcome, which leaves the step to Clarabel.
    fn solve_loaded(&mut self, data: &QpData) -> ActiveSetOutcome {
        let solver = &mut self.solver;
        if let Err(e) = solver.set_gradient(&self.q) {
            return ActiveSetOutcome::refused(e);
        }
        // slices captured by value: each entry's read needs no reload of them
        let (a_src, a_nz): (&[Source], &[f64]) = (&self.a_src, &data.a_nz);
        if let Err(e) = solver.set_rows(move |t| a_src[t].value(a_nz), &self.lower, &self.upper) {
            return ActiveSetOutcome::refused(e);
        }
        solver.set_warm_start(&self.warm_start);
        solver.solve()
    }

    /// Solves the data of step `k` by the active set; when it neither certifies the optimum
    /// nor infeasibility nor hits a limit, by `clarabel` on the same data. A limit (the
    /// config's `max_iterations` or `time_limit`, counted from this call) ends the step with
    /// its status: the active set's iterates are not feasible before the last, and Clarabel
    /// would overrun the limit. `hessian` as in [`Self::prepare`]
    /// (`None`: factor whatever `P` holds).
    pub fn solve(
        &mut self,
        data: &QpData,
        k: usize,
        hessian: Option<(usize, u64)>,
        clarabel: &mut ClarabelQp,
        slide: Option<&HessianSlide<'_>>,
    ) -> Result<QpSolution> {
        let deadline = self
            .time_limit
            .map(|t| Deadline::after(Arc::clone(&self.clock), t));
        self.solver.set_deadline(deadline);
        let factored = self.factor(data, hessian, slide);
        // A factor that outlasted the limit ends the step before the rows are loaded; the
        // last active set, moved to this step, stays the next step's warm start.
        if factored && self.solver.past_deadline() {
            self.shift_warm_start(k);
            self.warm_start_step = Some(k);
            self.last_path = SolvePath::ActiveSet;
            return Ok(QpSolution {
                status: StepStatus::MaxTime,
                iterations: 0,
                du0: [f64::NAN; 2],
            });
        }
        self.load(data);
        self.shift_warm_start(k);
        let out = factored.then(|| self.solve_loaded(data));
        let zs = self.solver.solution();
        for (z, &i) in self.solution.iter_mut().zip(&self.perm) {
            *z = zs[i];
        }
        // A certified infeasibility (a violated row dependent on the active ones with no
        // multiplier left to decrease) needs no second opinion: Clarabel can report such a
        // problem `Solved` at a point that violates the rows. Nor does a limit: Clarabel
        // would overrun it.
        let limit = out.and_then(|o| match o.status {
            ActiveSetStatus::Infeasible => Some(StepStatus::Infeasible),
            ActiveSetStatus::MaxIterations => Some(StepStatus::MaxIterations),
            ActiveSetStatus::MaxTime => Some(StepStatus::MaxTime),
            _ => None,
        });
        if let Some(status) = limit {
            // The next step starts from the last iterate's set, or, when the limit cut the
            // warm start itself, from this step's whole warm start: a loop whose steps keep
            // hitting a limit still moves towards the optimum and loses no rows.
            if status == StepStatus::Infeasible {
                self.warm_start.clear();
                self.warm_start_step = None;
            } else {
                // an iteration comes only after the whole warm start was tried
                if self.solver.warm_start_tried() {
                    self.warm_start.clear();
                    self.warm_start.extend_from_slice(self.solver.active_set());
                }
                self.warm_start_step = Some(k);
            }
            self.last_path = SolvePath::ActiveSet;
            return Ok(QpSolution {
                status,
                iterations: u32::try_from(out.map_or(0, |o| o.iterations)).unwrap_or(u32::MAX),
                du0: [f64::NAN; 2],
            });
        }
        self.warm_start.clear();
        self.warm_start_step = None;
        if let Some(out) = out.filter(|o| o.status == ActiveSetStatus::Solved) {
            self.warm_start.extend_from_slice(self.solver.active_set());
            self.warm_start_step = Some(k);
            self.last_path = SolvePath::ActiveSet;
            let z = &self.solution;
            return Ok(QpSolution {
                status: StepStatus::Solved,
                iterations: u32::try_from(out.iterations).unwrap_or(u32::MAX),
                du0: [z[0], z[1]],
            });
        }
        self.last_path = SolvePath::Condensed;
        clarabel.solve(data)
    }
}
