//! The condensed QP of eqs (25)–(26), solved by Clarabel:
//! `min ½ zᵀ P z + qᵀ z  s.t.  A z ≤ b`, `z = [U; slacks]`, `P = 2(GᵀQy G + Rdu)`, `q = 2 Gᵀ Qy f`.
//! The sparsity pattern depends only on the horizon and the constraint set, so the solver is
//! built once and only its data are overwritten each step.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::Vector2;

use crate::config::MpcConfig;
use crate::error::{Error, Result};
use crate::ltv::NU;
use crate::prediction::Prediction;

/// Quadratic weight on each slack, so `P` stays positive definite in the slack block.
pub(crate) const SLACK_QUADRATIC: f64 = 1e-6;

/// `u_r(k) − u_r(k−1)` for input `i`, the reference's part of a voltage change; none is known
/// before `k = 0`. The rate rows of both QPs and the fast path's check use it.
pub(crate) fn reference_input_change(u_ref: &[Vector2<f64>], k: usize, i: usize) -> f64 {
    if k >= 1 {
        u_ref[k][i] - u_ref[k - 1][i]
    } else {
        0.0
    }
}

/// Builds a resident solver; `what` names the problem in the error.
#[allow(clippy::too_many_arguments)]
pub(crate) fn new_solver(
    p: &CscMatrix<f64>,
    q: &[f64],
    a: &CscMatrix<f64>,
    b: &[f64],
    cones: &[SupportedConeT<f64>],
    max_iter: u32,
    time_limit_s: Option<f64>,
    what: &str,
) -> Result<DefaultSolver<f64>> {
    DefaultSolver::new(p, q, a, b, cones, settings(max_iter, time_limit_s)?)
        .map_err(|e| Error::Solver(format!("setup of a {what} failed: {e}")))
}

/// Overwrites the solver's data (`P`, `q` only when given: they may be constant) and solves.
pub(crate) fn update_and_solve(
    solver: Option<&mut DefaultSolver<f64>>,
    p_q: Option<(&Vec<f64>, &Vec<f64>)>,
    a: &Vec<f64>,
    b: &Vec<f64>,
) -> Result<QpSolution> {
    let solver = solver.ok_or_else(|| Error::Solver("solver not initialised".into()))?;
    let upd =
        |e: clarabel::solver::DataUpdateError| Error::Solver(format!("data update refused: {e}"));
    if let Some((p, q)) = p_q {
        solver.update_P(p).map_err(upd)?;
        solver.update_q(q).map_err(upd)?;
    }
    solver.update_A(a).map_err(upd)?;
    solver.update_b(b).map_err(upd)?;
    solver.solve();
    let sol = &solver.solution;
    Ok(QpSolution {
        status: sol.status,
        iterations: sol.iterations,
        du0: [sol.x[0], sol.x[1]],
        objective: sol.obj_val,
    })
}

/// The primal solution of a solver's last solve (empty before one exists).
pub(crate) fn primal(solver: Option<&DefaultSolver<f64>>) -> &[f64] {
    solver.map_or(&[], |s| s.solution.x.as_slice())
}

/// A soft-constrained linear function of the prediction:
/// `z_ρ(k+j) = c_ρ · x_p(k+j) + d_ρ · Δu(k+j) + offset_ρ(k+j)`, `lower_ρ ≤ z_ρ ≤ upper_ρ`,
/// for stages `j ∈ first_stage..=last_stage`. Each row `ρ` has one slack shared over the horizon.
#[derive(Debug, Clone)]
pub struct SoftFamily {
    pub name: &'static str,
    pub n_rows: usize,
    /// `n_rows × np`, row-major.
    pub coeffs: Vec<f64>,
    pub du_coeffs: Vec<[f64; 2]>,
    /// `n_reference × n_rows`, row-major: the reference part of `z` (e.g. `i_r`).
    pub offsets: Vec<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub first_stage: usize,
    pub last_stage: usize,
}

#[derive(Debug, Clone, Copy)]
enum RowKind {
    InputUpper {
        j: usize,
        i: usize,
    },
    InputLower {
        j: usize,
        i: usize,
    },
    /// `±(u(k+j) − u(k+j−1)) ≤ max_du` with `u = u_r + ū`.
    DuUpper {
        j: usize,
        i: usize,
    },
    DuLower {
        j: usize,
        i: usize,
    },
    Soft {
        family: usize,
        row: usize,
        j: usize,
        sign: f64,
    },
    Slack,
}

#[derive(Debug, Clone)]
struct RowSpec {
    kind: RowKind,
    /// `(column, index into A's nzval)`; U columns first, then the slack column.
    entries: Vec<(usize, usize)>,
    /// Number of leading entries that are U columns.
    n_u_entries: usize,
}

/// Outcome of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpSolution {
    pub status: SolverStatus,
    pub iterations: u32,
    pub du0: [f64; 2],
    pub objective: f64,
}

/// The QP data and the resident Clarabel solver.
pub struct CondensedQp {
    horizon: usize,
    n_u: usize,
    n_slack: usize,
    qy: [f64; 3],
    rdu: [f64; 2],
    u_min: f64,
    u_max: f64,
    max_du: f64,
    pose_offset: usize,
    rho: f64,
    families: Vec<SoftFamily>,
    rows: Vec<RowSpec>,
    p_nz: Vec<f64>,
    q: Vec<f64>,
    a_nz: Vec<f64>,
    b: Vec<f64>,
    h: Vec<f64>,
    solver: Option<DefaultSolver<f64>>,
}

impl std::fmt::Debug for CondensedQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CondensedQp")
            .field("horizon", &self.horizon)
            .field("n_slack", &self.n_slack)
            .field("n_constraints", &self.rows.len())
            .finish()
    }
}

pub(crate) fn settings(max_iter: u32, time_limit_s: Option<f64>) -> Result<DefaultSettings<f64>> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .max_iter(max_iter)
        .time_limit(time_limit_s.unwrap_or(f64::INFINITY))
        .build()
        .map_err(|e| Error::Solver(format!("settings: {e}")))
}

impl CondensedQp {
    /// Lays out the rows and the sparsity pattern. Call [`Self::fill`] then [`Self::init_solver`].
    pub fn new(config: &MpcConfig, families: Vec<SoftFamily>, pose_offset: usize) -> Self {
        let n = config.horizon;
        let n_u = NU * n;
        let mut rows: Vec<(RowKind, Vec<usize>)> = Vec::new();
        for j in 0..n {
            for i in 0..NU {
                let cols: Vec<usize> = (0..=j).map(|s| NU * s + i).collect();
                rows.push((RowKind::InputUpper { j, i }, cols.clone()));
                rows.push((RowKind::InputLower { j, i }, cols));
            }
        }
        if config.max_du.is_some() {
            for j in 0..n {
                for i in 0..NU {
                    rows.push((RowKind::DuUpper { j, i }, vec![NU * j + i]));
                    rows.push((RowKind::DuLower { j, i }, vec![NU * j + i]));
                }
            }
        }
        let mut n_slack = 0;
        let mut slack_rows = Vec::new();
        for (fi, fam) in families.iter().enumerate() {
            let uses_du = fam.du_coeffs.iter().any(|d| d[0] != 0.0 || d[1] != 0.0);
            for row in 0..fam.n_rows {
                let slack_col = n_u + n_slack;
                n_slack += 1;
                for j in fam.first_stage..=fam.last_stage.min(n) {
                    let n_cols = NU * j + if uses_du && j < n { NU } else { 0 };
                    if n_cols == 0 {
                        continue;
                    }
                    let mut cols: Vec<usize> = (0..n_cols).collect();
                    cols.push(slack_col);
                    for (sign, bound) in [(1.0, fam.upper[row]), (-1.0, -fam.lower[row])] {
                        if bound.is_finite() {
                            rows.push((
                                RowKind::Soft {
                                    family: fi,
                                    row,
                                    j,
                                    sign,
                                },
                                cols.clone(),
                            ));
                        }
                    }
                }
                slack_rows.push((RowKind::Slack, vec![slack_col]));
            }
        }
        rows.extend(slack_rows);

        // nz index of every (row, col), in column-major order.
        let n_cols_total = n_u + n_slack;
        let mut count = vec![0usize; n_cols_total];
        for (_, cols) in &rows {
            for &c in cols {
                count[c] += 1;
            }
        }
        let mut colptr = vec![0usize; n_cols_total + 1];
        for c in 0..n_cols_total {
            colptr[c + 1] = colptr[c] + count[c];
        }
        let mut next = colptr.clone();
        let mut specs = Vec::with_capacity(rows.len());
        for (kind, cols) in rows {
            let n_u_entries = cols.iter().filter(|&&c| c < n_u).count();
            let entries = cols
                .into_iter()
                .map(|c| {
                    let nz = next[c];
                    next[c] += 1;
                    (c, nz)
                })
                .collect();
            specs.push(RowSpec {
                kind,
                entries,
                n_u_entries,
            });
        }
        let nnz_a = colptr[n_cols_total];
        let m = specs.len();
        let nnz_p = n_u * (n_u + 1) / 2 + n_slack;
        let mut qp = Self {
            horizon: n,
            n_u,
            n_slack,
            qy: config.qy,
            rdu: config.rdu,
            u_min: config.u_min,
            u_max: config.u_max,
            max_du: config.max_du.unwrap_or(f64::INFINITY),
            pose_offset,
            rho: config.soft_constraint_weight,
            families,
            rows: specs,
            p_nz: vec![0.0; nnz_p],
            q: vec![0.0; n_u + n_slack],
            a_nz: vec![0.0; nnz_a],
            b: vec![0.0; m],
            h: vec![0.0; n_u * n_u],
            solver: None,
        };
        qp.fill_constant_parts();
        qp
    }

    fn fill_constant_parts(&mut self) {
        for (ri, spec) in self.rows.iter().enumerate() {
            match spec.kind {
                RowKind::InputUpper { .. } => {
                    spec.entries.iter().for_each(|&(_, nz)| self.a_nz[nz] = 1.0)
                }
                RowKind::InputLower { .. } => spec
                    .entries
                    .iter()
                    .for_each(|&(_, nz)| self.a_nz[nz] = -1.0),
                RowKind::DuUpper { .. } => self.a_nz[spec.entries[0].1] = 1.0,
                RowKind::DuLower { .. } => self.a_nz[spec.entries[0].1] = -1.0,
                RowKind::Soft { .. } => {
                    if let Some(&(_, nz)) = spec.entries.last() {
                        self.a_nz[nz] = -1.0;
                    }
                }
                RowKind::Slack => {
                    self.a_nz[spec.entries[0].1] = -1.0;
                    self.b[ri] = 0.0;
                }
            }
        }
        let base = self.n_u * (self.n_u + 1) / 2;
        for s in 0..self.n_slack {
            self.p_nz[base + s] = 2.0 * SLACK_QUADRATIC;
            self.q[self.n_u + s] = self.rho;
        }
    }

    /// Number of constraint rows and of decision variables.
    pub fn dimensions(&self) -> (usize, usize) {
        (self.rows.len(), self.n_u + self.n_slack)
    }

    /// Writes P, q, A, b for step `k` from the prediction; `u_ref[k+j]` is `u_D,r`, `du_prev`
    /// is `ū(k−1)`. Allocation-free.
    pub fn fill(&mut self, pred: &Prediction, k: usize, u_ref: &[Vector2<f64>], du_prev: [f64; 2]) {
        let (n, n_u, po) = (self.horizon, self.n_u, self.pose_offset);
        // H = Σ_j G_jᵀ Qy G_j + Rdu (upper triangle used), g = Σ_j G_jᵀ Qy f_j.
        self.h.fill(0.0);
        self.q[..n_u].fill(0.0);
        for j in 1..=n {
            let f = pred.f(j);
            let n_cols = NU * j;
            for r in 0..3 {
                let w = self.qy[r];
                if w == 0.0 {
                    continue;
                }
                let fr = f[po + r];
                for c2 in 0..n_cols {
                    let g2 = pred.s(j, po + r, c2);
                    if g2 == 0.0 {
                        continue;
                    }
                    self.q[c2] += 2.0 * w * g2 * fr;
                    let wg2 = w * g2;
                    let hcol = &mut self.h[c2 * n_u..c2 * n_u + c2 + 1];
                    for (c1, hv) in hcol.iter_mut().enumerate() {
                        *hv += wg2 * pred.s(j, po + r, c1);
                    }
                }
            }
        }
        let mut nz = 0;
        for c in 0..n_u {
            for r in 0..=c {
                let mut v = self.h[c * n_u + r];
                if r == c {
                    v += self.rdu[c % NU];
                }
                self.p_nz[nz] = 2.0 * v;
                nz += 1;
            }
        }
        for ri in 0..self.rows.len() {
            let kind = self.rows[ri].kind;
            match kind {
                RowKind::InputUpper { j, i } => {
                    self.b[ri] = self.u_max - u_ref[k + j][i] - du_prev[i];
                }
                RowKind::InputLower { j, i } => {
                    self.b[ri] = -self.u_min + u_ref[k + j][i] + du_prev[i];
                }
                RowKind::DuUpper { j, i } | RowKind::DuLower { j, i } => {
                    // reference change over the step; none is known before k = 0
                    let dr = reference_input_change(u_ref, k + j, i);
                    let upper = matches!(kind, RowKind::DuUpper { .. });
                    self.b[ri] = if upper {
                        self.max_du - dr
                    } else {
                        self.max_du + dr
                    };
                }
                RowKind::Soft {
                    family,
                    row,
                    j,
                    sign,
                } => {
                    let fam = &self.families[family];
                    let np = pred.np;
                    let c = &fam.coeffs[row * np..(row + 1) * np];
                    let d = fam.du_coeffs[row];
                    let spec = &self.rows[ri];
                    for &(col, nzi) in &spec.entries[..spec.n_u_entries] {
                        let mut v: f64 = c.iter().zip(pred.s_col(j, col)).map(|(a, b)| a * b).sum();
                        if col >= NU * j && col < NU * (j + 1) {
                            v += d[col - NU * j];
                        }
                        self.a_nz[nzi] = sign * v;
                    }
                    let free: f64 = c.iter().zip(pred.f(j)).map(|(a, b)| a * b).sum::<f64>()
                        + fam.offsets[(k + j) * fam.n_rows + row];
                    self.b[ri] = if sign > 0.0 {
                        fam.upper[row] - free
                    } else {
                        -fam.lower[row] + free
                    };
                }
                RowKind::Slack => {}
            }
        }
    }

    /// Builds the resident solver from the data currently filled in (sets its equilibration).
    pub fn init_solver(&mut self, max_iter: u32, time_limit_s: Option<f64>) -> Result<()> {
        let (m, n) = self.dimensions();
        let p = self.p_matrix();
        let a = self.a_matrix();
        let cones = [SupportedConeT::NonnegativeConeT(m)];
        let what = format!("{m}×{n} QP");
        let solver = new_solver(
            &p,
            &self.q,
            &a,
            &self.b,
            &cones,
            max_iter,
            time_limit_s,
            &what,
        )?;
        self.solver = Some(solver);
        Ok(())
    }

    fn p_matrix(&self) -> CscMatrix<f64> {
        let n = self.n_u + self.n_slack;
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::with_capacity(self.p_nz.len());
        colptr.push(0);
        for c in 0..self.n_u {
            rowval.extend(0..=c);
            colptr.push(rowval.len());
        }
        for s in 0..self.n_slack {
            rowval.push(self.n_u + s);
            colptr.push(rowval.len());
        }
        CscMatrix::new(n, n, colptr, rowval, self.p_nz.clone())
    }

    fn a_matrix(&self) -> CscMatrix<f64> {
        let (m, n) = self.dimensions();
        let mut colptr = vec![0usize; n + 1];
        let mut rowval = vec![0usize; self.a_nz.len()];
        for spec in &self.rows {
            for &(c, _) in &spec.entries {
                colptr[c + 1] += 1;
            }
        }
        for c in 0..n {
            colptr[c + 1] += colptr[c];
        }
        for (ri, spec) in self.rows.iter().enumerate() {
            for &(_, nz) in &spec.entries {
                rowval[nz] = ri;
            }
        }
        CscMatrix::new(m, n, colptr, rowval, self.a_nz.clone())
    }

    /// Pushes the filled data into the resident solver and solves.
    pub fn solve(&mut self) -> Result<QpSolution> {
        update_and_solve(
            self.solver.as_mut(),
            Some((&self.p_nz, &self.q)),
            &self.a_nz,
            &self.b,
        )
    }

    /// The full primal solution of the last solve (`[U; slacks]`).
    pub fn solution(&self) -> &[f64] {
        primal(self.solver.as_ref())
    }

    /// Dense copies of the current data (for checks with another solver).
    pub fn dense_data(
        &self,
    ) -> (
        nalgebra::DMatrix<f64>,
        Vec<f64>,
        nalgebra::DMatrix<f64>,
        Vec<f64>,
    ) {
        let (m, n) = self.dimensions();
        let mut p = nalgebra::DMatrix::zeros(n, n);
        let pm = self.p_matrix();
        for c in 0..n {
            for nz in pm.colptr[c]..pm.colptr[c + 1] {
                let r = pm.rowval[nz];
                p[(r, c)] = pm.nzval[nz];
                p[(c, r)] = pm.nzval[nz];
            }
        }
        let mut a = nalgebra::DMatrix::zeros(m, n);
        let am = self.a_matrix();
        for c in 0..n {
            for nz in am.colptr[c]..am.colptr[c + 1] {
                a[(am.rowval[nz], c)] = am.nzval[nz];
            }
        }
        (p, self.q.clone(), a, self.b.clone())
    }
}
