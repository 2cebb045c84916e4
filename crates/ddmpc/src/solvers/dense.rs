//! The active-set path: the condensed QP as the dense problem of [`ActiveSetQp`], warm-started
//! from the previous step's active set shifted one stage, with Clarabel on the same data when
//! the active set cannot certify the optimum.
//!
//! The dense rows are those of the condensed form (so of the [`ConstraintSet`]) read in `z`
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

use alloc::collections::BTreeMap;
use alloc::sync::Arc;

use crate::clock::{default_clock, Clock, Deadline};

use crate::config::MpcConfig;
use crate::error::Result;
use crate::problem::condensed::HessianSlide;
use crate::problem::constraints::ConstraintSet;
use crate::problem::QpData;
use crate::solvers::active_set::{
    ActiveRow, ActiveSetQp, ActiveSetSettings, ActiveSetStatus, Side,
};
use crate::solvers::clarabel::ClarabelQp;
use crate::solvers::{QpSolution, SolvePath, StepStatus};
use crate::stages::ltv::NU;

/// The shortest horizon whose factor is slid from the last step's rather than computed
/// afresh: the rank-three update costs O(n_u²) against the Cholesky's O(n³/6), so it wins
/// only past a few stages (instructions per pass of `replay_steps limit N`, slid against
/// afresh: +0.7 % at N = 5, −0.7 % at 6, −2.4 % at 8, −4.1 % at 10, −11.5 % at 20).
const SLIDE_FROM_HORIZON: usize = 6;

/// No row: a side that does not exist, a row with no counterpart one stage earlier.
const NONE: usize = usize::MAX;

/// Where a solver entry's value comes from: an index into `A`'s values and whether it is
/// negated (the top bit), in four bytes, since every solve reads one per entry.
#[derive(Debug, Clone, Copy)]
struct Source(u32);

impl Source {
    const NEGATE: u32 = 1 << 31;

    fn new(nz: usize, negate: bool) -> Result<Self> {
        match index32(nz)? {
            i if i < Self::NEGATE => Ok(Self(if negate { i | Self::NEGATE } else { i })),
            _ => Err(too_large(nz)),
        }
    }

    /// The entry's value: `±a_nz[index]`.
    #[inline]
    fn value(self, a_nz: &[f64]) -> f64 {
        const SIGN: [f64; 2] = [1.0, -1.0];
        SIGN[(self.0 >> 31) as usize] * a_nz[(self.0 & !Self::NEGATE) as usize]
    }
}

/// `i` as a four-byte index of the active-set path's tables.
fn index32(i: usize) -> Result<u32> {
    u32::try_from(i).map_err(|_| too_large(i))
}

fn too_large(i: usize) -> crate::Error {
    crate::Error::invalid(
        "N",
        i,
        "gives the active-set path more entries than its four-byte indices hold",
    )
}

/// What a dense row is made of.
#[derive(Debug, Clone, Copy)]
struct DenseRow {
    /// Row of the condensed data giving the upper bound (`sign = +1`), or [`NONE`].
    upper: usize,
    /// Row giving the lower bound (`sign = −1`), or [`NONE`].
    lower: usize,
}

/// The dense copy of the condensed data, the active-set solver and its warm start.
#[derive(Debug)]
pub struct ActiveSetPath {
    solver: ActiveSetQp,
    /// Dense `P` in the solver's order, column-major, lower triangle written.
    p: Vec<f64>,
    /// The solver's index of each variable of `z` (its own inverse).
    perm: Vec<usize>,
    /// `q` in the solver's order.
    q: Vec<f64>,
    /// The last solution in `z`'s order.
    z: Vec<f64>,
    /// The rows' pattern in the solver's order, row-compressed (columns ascending), fixed in
    /// the solver once; `a_src[t]` is entry `t`'s source in `A`'s values, one side of each
    /// two-sided row, read straight into the solver's rows at each solve.
    a_start: Vec<usize>,
    a_cols: Vec<usize>,
    a_src: Vec<Source>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    rows: Vec<DenseRow>,
    /// `(index into P's values, dense position)`, four bytes each.
    p_scatter: Vec<(u32, u32)>,
    /// Index into `P`'s values of each variable's diagonal, in the solver's order.
    p_diag: Vec<u32>,
    /// A slide's diagonal and vectors in the solver's order.
    slide_diag: Vec<f64>,
    slide_vectors: Vec<f64>,
    /// Whether the last factor was slid from the one before ([`ActiveSetQp::slide_hessian`]).
    slid: bool,
    n_u: usize,
    /// The dense row of the same quantity and side one stage earlier, or [`NONE`].
    shift: Vec<usize>,
    /// The warm start of the next solve, and the step it was found at.
    warm: Vec<ActiveRow>,
    warm_k: Option<usize>,
    /// Which solver produced the last solution.
    last_path: SolvePath,
    /// The condensed Hessian's `(step, model revision)` the solver's factor is of (set by
    /// [`Self::prepare`] or a solve), so a solve of the same Hessian skips the O(n³) factor.
    factored: Option<(usize, u64)>,
    /// The dense rows from here on are the slacks' `s ≥ 0`.
    first_slack_row: usize,
    /// The config's `time_limit` \[s\], from the start of [`Self::solve`] on `clock`.
    time_limit: Option<f64>,
    clock: Arc<dyn Clock>,
}

/// Position in the solver's column-major lower triangle of `P`'s entry `(r, c)` of `z`'s
/// order (either triangle), `perm` giving each variable's index in the solver's order.
fn lower_position(perm: &[usize], r: usize, c: usize) -> usize {
    let (a, b) = (perm[r], perm[c]);
    a.max(b) + a.min(b) * perm.len()
}

/// The active set's settings: the config's iteration cap as given (an iteration adds or
/// drops one row).
fn settings(config: &MpcConfig) -> ActiveSetSettings {
    ActiveSetSettings {
        max_iterations: config.max_iterations as usize,
        ..ActiveSetSettings::default()
    }
}

impl ActiveSetPath {
    /// Lays out the dense rows from the condensed data's pattern and the constraint set.
    pub fn new(config: &MpcConfig, constraints: &ConstraintSet, data: &QpData) -> Result<Self> {
        let (n, m_csc) = (data.n, data.m);
        let m0 = constraints.len();
        // Dense row of each condensed row, and the quantity keys for the shift.
        let mut rows: Vec<DenseRow> = Vec::new();
        let mut dense_of = vec![NONE; m_csc];
        let mut key_of_dense = Vec::new();
        let mut ri = 0;
        while ri < m0 {
            let row = &constraints.rows[ri];
            let key = (row.family, row.spec, row.stage, row.slack.is_some());
            let pair = row.slack.is_none()
                && row.sign > 0.0
                && constraints.rows.get(ri + 1).is_some_and(|o| {
                    (o.family, o.spec, o.stage) == (row.family, row.spec, row.stage) && o.sign < 0.0
                });
            let d = rows.len();
            if pair {
                rows.push(DenseRow {
                    upper: ri,
                    lower: ri + 1,
                });
                dense_of[ri] = d;
                dense_of[ri + 1] = d;
                key_of_dense.push(Some((key, 1)));
                ri += 2;
            } else {
                let (upper, lower) = if row.sign > 0.0 {
                    (ri, NONE)
                } else {
                    (NONE, ri)
                };
                rows.push(DenseRow { upper, lower });
                dense_of[ri] = d;
                key_of_dense.push(Some((key, if row.sign > 0.0 { 1 } else { -1 })));
                ri += 1;
            }
        }
        // the slacks' `−s ≤ 0`: the same row at every step
        let first_slack_row = rows.len();
        for r in m0..m_csc {
            dense_of[r] = rows.len();
            rows.push(DenseRow {
                upper: r,
                lower: NONE,
            });
            key_of_dense.push(None);
        }
        let md = rows.len();
        let index: BTreeMap<_, usize> = key_of_dense
            .iter()
            .enumerate()
            .filter_map(|(d, k)| k.map(|k| (k, d)))
            .collect();
        let shift = key_of_dense
            .iter()
            .enumerate()
            .map(|(d, k)| match k {
                None => d,
                Some(((f, s, stage, soft), side)) => stage
                    .checked_sub(1)
                    .and_then(|st| index.get(&((*f, *s, st, *soft), *side)).copied())
                    .unwrap_or(NONE),
            })
            .collect();
        let n_u = n - constraints.n_slack();
        let perm: Vec<usize> = (0..n)
            .map(|i| if i < n_u { n_u - 1 - i } else { i })
            .collect();
        // entries per dense row, columns ascending in the solver's order
        let mut per_row: Vec<Vec<(usize, usize, bool)>> = vec![Vec::new(); md];
        for c in (0..n_u).rev().chain(n_u..n) {
            for nz in data.a_colptr[c]..data.a_colptr[c + 1] {
                let r = data.a_rowval[nz];
                let d = dense_of[r];
                let dr = rows[d];
                // a two-sided row is written from its upper side only
                if dr.upper != NONE && dr.upper != r {
                    continue;
                }
                per_row[d].push((perm[c], nz, dr.upper != r));
            }
        }
        let mut a_start = vec![0];
        let (mut a_cols, mut a_src) = (Vec::new(), Vec::new());
        for entries in &per_row {
            for &(c, nz, negate) in entries {
                a_cols.push(c);
                a_src.push(Source::new(nz, negate)?);
            }
            a_start.push(a_cols.len());
        }
        let mut p_scatter = Vec::new();
        let mut p_diag = vec![0; n];
        for c in 0..n {
            for nz in data.p_colptr[c]..data.p_colptr[c + 1] {
                let r = data.p_rowval[nz];
                p_scatter.push((index32(nz)?, index32(lower_position(&perm, r, c))?));
                if r == c {
                    p_diag[perm[c]] = index32(nz)?;
                }
            }
        }
        let mut solver = ActiveSetQp::new(n, md, settings(config)).map_err(crate::Error::from)?;
        solver
            .set_row_pattern(&a_start, &a_cols)
            .map_err(crate::Error::from)?;
        Ok(Self {
            solver,
            p: vec![0.0; n * n],
            perm,
            q: vec![0.0; n],
            z: vec![0.0; n],
            a_start,
            a_cols,
            a_src,
            lower: vec![f64::NEG_INFINITY; md],
            upper: vec![f64::INFINITY; md],
            rows,
            p_scatter,
            p_diag,
            slide_diag: vec![0.0; n],
            slide_vectors: vec![0.0; 3 * n_u],
            slid: false,
            n_u,
            shift,
            warm: Vec::with_capacity(n),
            warm_k: None,
            factored: None,
            last_path: SolvePath::ActiveSet,
            first_slack_row,
            time_limit: config.time_limit,
            clock: default_clock(),
        })
    }

    /// The clock the time limit is read on.
    pub fn set_clock(&mut self, clock: Arc<dyn Clock>) {
        self.clock = clock;
    }

    /// Whether step `k` follows a step this solver solved with rows active: the unconstrained
    /// optimum would then most likely violate a row, and the warm start is the better guess.
    pub fn binds_before(&self, k: usize) -> bool {
        self.warm_k.is_some_and(|w| w + 1 == k) && self.warm_binds()
    }

    /// Whether the last optimum has a row active other than the slacks' `s ≥ 0` (which are
    /// active whenever nothing binds).
    fn warm_binds(&self) -> bool {
        self.warm.iter().any(|r| r.row < self.first_slack_row)
    }

    /// Whether the last solve by the active set certified an optimum with no row active but
    /// the slacks' `s ≥ 0`: the unconstrained optimum.
    pub fn solved_unconstrained(&self) -> bool {
        self.warm_k.is_some() && !self.warm_binds()
    }

    /// Which solver produced the last solution: the active set, or Clarabel after it.
    pub fn path(&self) -> SolvePath {
        self.last_path
    }

    /// The primal solution of the last solve by the active set, in `z`'s order.
    pub fn solution(&self) -> &[f64] {
        &self.z
    }

    /// The dense problem last solved, `data` being the data it was solved on, in `z`'s order:
    /// `(P` lower triangle, `A` row-major, `lower, upper)` (allocates `P` and `A`).
    pub fn problem(&self, data: &QpData) -> (Vec<f64>, Vec<f64>, &[f64], &[f64]) {
        let n = self.solver.n();
        let mut solver_p = vec![0.0; n * n];
        for &(nz, pos) in &self.p_scatter {
            solver_p[pos as usize] = data.p_nz[nz as usize];
        }
        let mut p = vec![0.0; n * n];
        for c in 0..n {
            for r in c..n {
                p[r + c * n] = solver_p[lower_position(&self.perm, r, c)];
            }
        }
        let mut a = vec![0.0; self.lower.len() * n];
        for (d, w) in self.a_start.windows(2).enumerate() {
            for t in w[0]..w[1] {
                a[d * n + self.perm[self.a_cols[t]]] = self.a_src[t].value(&data.a_nz);
            }
        }
        (p, a, &self.lower, &self.upper)
    }

    /// The solver with its multipliers and active set of the last solve.
    pub fn solver(&self) -> &ActiveSetQp {
        &self.solver
    }

    /// Factors `data`'s Hessian ahead of the solve, `hessian` being its `(step, model
    /// revision)` ([`crate::problem::condensed::CondensedQp::hessian_for`]); a later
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
        if hessian.is_some() && self.factored == hessian {
            return true;
        }
        self.slid = false;
        let long = self.n_u >= NU * SLIDE_FROM_HORIZON;
        if let Some(s) =
            slide.filter(|s| long && hessian.is_some() && self.factored == Some(s.from))
        {
            if self.slide_factor(data, s) {
                self.slid = true;
                self.factored = hessian;
                return true;
            }
        }
        for &(nz, pos) in &self.p_scatter {
            self.p[pos as usize] = data.p_nz[nz as usize];
        }
        let ok = self.solver.set_hessian(&self.p).is_ok();
        self.factored = hessian.filter(|_| ok);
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
        for (d, dr) in self.rows.iter().enumerate() {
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
        match self.warm_k {
            Some(w) if w == k => {}
            Some(w) if w + 1 == k => {
                let shift = &self.shift;
                self.warm.retain_mut(|r| {
                    r.row = shift[r.row];
                    r.row != NONE
                });
            }
            _ => {
                // Cold: the slacks' `s ≥ 0`, active whenever a soft row does not bind; each
                // would otherwise take an iteration (a scan of every row) to enter.
                self.warm.clear();
                self.warm.extend(
                    (self.first_slack_row..self.rows.len()).map(|row| ActiveRow {
                        row,
                        side: Side::Upper,
                    }),
                );
            }
        }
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
            self.warm_k = Some(k);
            self.last_path = SolvePath::ActiveSet;
            return Ok(QpSolution {
                status: StepStatus::MaxTime,
                iterations: 0,
                du0: [f64::NAN; 2],
            });
        }
        self.load(data);
        self.shift_warm_start(k);
        let (a_src, a_nz) = (&self.a_src, &data.a_nz);
        let out = factored.then(|| {
            self.solver.solve_same_hessian_pattern_with(
                &self.q,
                |t| a_src[t].value(a_nz),
                &self.lower,
                &self.upper,
                Some(&self.warm),
            )
        });
        let zs = self.solver.solution();
        for (z, &i) in self.z.iter_mut().zip(&self.perm) {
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
        let iterated = out.is_some_and(|o| o.iterations > 0);
        if let Some(status) = limit {
            // The next step starts from the last iterate's set, or, when the limit cut the
            // warm start itself, from this step's whole warm start: a loop whose steps keep
            // hitting a limit still moves towards the optimum and loses no rows.
            if status == StepStatus::Infeasible {
                self.warm.clear();
                self.warm_k = None;
            } else {
                if iterated {
                    self.warm.clear();
                    self.warm.extend_from_slice(self.solver.active_set());
                }
                self.warm_k = Some(k);
            }
            self.last_path = SolvePath::ActiveSet;
            return Ok(QpSolution {
                status,
                iterations: u32::try_from(out.map_or(0, |o| o.iterations)).unwrap_or(u32::MAX),
                du0: [f64::NAN; 2],
            });
        }
        self.warm.clear();
        self.warm_k = None;
        if let Some(out) = out.filter(|o| o.status == ActiveSetStatus::Solved) {
            self.warm.extend_from_slice(self.solver.active_set());
            self.warm_k = Some(k);
            self.last_path = SolvePath::ActiveSet;
            let z = &self.z;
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
