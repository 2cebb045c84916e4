//! The same QP as [`crate::qp`] without condensing: the predicted states are variables and the
//! stage models (eq 23) equality rows, so the KKT system is banded and a solve costs O(N)
//! instead of the condensed O(N³). Variables `[Δu(0), x_p(1), Δu(1), x_p(2), …, x_p(N); slacks]`.
//! Its optimum in `Δu` is the condensed one; only `A`'s model entries and `b` change per step.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSolver, SupportedConeT};
use nalgebra::Vector2;

use crate::config::MpcConfig;
use crate::error::Result;
use crate::ltv::{LtvModel, NU};
use crate::qp::{
    new_solver, primal, reference_input_change, update_and_solve, QpSolution, SoftFamily,
    SLACK_QUADRATIC,
};

/// Where a constraint-matrix entry comes from each step.
#[derive(Debug, Clone, Copy)]
enum Source {
    /// `−A(k+j)[idx]`.
    A { j: usize, idx: usize },
    /// `−B(k+j)[idx]`.
    B { j: usize, idx: usize },
}

/// A constraint-matrix entry: fixed, or taken from the stage models each step.
#[derive(Debug, Clone, Copy)]
enum Value {
    Const(f64),
    Model(Source),
}

/// Right-hand side of a row.
#[derive(Debug, Clone, Copy)]
enum Rhs {
    Zero,
    /// Row `r` of `M(k) x_p(0) + c(k)` (the stage whose start is measured).
    FirstStage {
        r: usize,
    },
    /// `c(k+j)[r]`.
    Affine {
        j: usize,
        r: usize,
    },
    InputUpper {
        j: usize,
        i: usize,
    },
    InputLower {
        j: usize,
        i: usize,
    },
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
}

/// The sparse QP and its resident Clarabel solver.
pub struct SparseQp {
    horizon: usize,
    nx: usize,
    np: usize,
    n_eq: usize,
    u_min: f64,
    u_max: f64,
    max_du: f64,
    families: Vec<SoftFamily>,
    rhs: Vec<Rhs>,
    /// `(nz index, source)` of the entries that follow the stage models.
    model_entries: Vec<(usize, Source)>,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    a_nz: Vec<f64>,
    b: Vec<f64>,
    p_diag: Vec<f64>,
    q: Vec<f64>,
    solver: Option<DefaultSolver<f64>>,
}

impl std::fmt::Debug for SparseQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseQp")
            .field("horizon", &self.horizon)
            .field("dimensions", &self.dimensions())
            .finish()
    }
}

impl SparseQp {
    /// Lays out the rows; the model entries' pattern is the union of the nonzeros of every
    /// stage, so it is fixed for the whole run. Call [`Self::fill`] then [`Self::init_solver`].
    pub fn new(config: &MpcConfig, model: &LtvModel, families: Vec<SoftFamily>) -> Self {
        let (n, nx, np) = (config.horizon, model.nx, model.np());
        let stride = NU + np;
        let col_du = |j: usize| j * stride;
        let col_x = |j: usize| (j - 1) * stride + NU; // j ≥ 1
        let n_slack: usize = families.iter().map(|f| f.n_rows).sum();
        let n_var = n * stride + n_slack;
        let mut a_used = vec![false; nx * nx];
        let mut b_used = vec![false; nx * NU];
        for s in 0..model.n_stages() {
            for (u, &v) in a_used.iter_mut().zip(model.a(s)) {
                *u |= v != 0.0;
            }
            for (u, &v) in b_used.iter_mut().zip(model.b(s)) {
                *u |= v != 0.0;
            }
        }
        // (row, col, constant value or model source)
        let mut entries: Vec<(usize, usize, Value)> = Vec::new();
        let mut rhs = Vec::new();
        // x_p(j+1) − M(k+j) x_p(j) − P Δu(j) = c(k+j), M = [[A, B], [0, I]], P = [B; I]
        for j in 0..n {
            for r in 0..np {
                let row = rhs.len();
                entries.push((row, col_x(j + 1) + r, Value::Const(1.0)));
                if r < nx {
                    for i in 0..NU {
                        let idx = i * nx + r;
                        if b_used[idx] {
                            entries.push((row, col_du(j) + i, Value::Model(Source::B { j, idx })));
                            if j > 0 {
                                entries.push((
                                    row,
                                    col_x(j) + nx + i,
                                    Value::Model(Source::B { j, idx }),
                                ));
                            }
                        }
                    }
                    if j > 0 {
                        for c in 0..nx {
                            let idx = c * nx + r;
                            if a_used[idx] {
                                entries.push((
                                    row,
                                    col_x(j) + c,
                                    Value::Model(Source::A { j, idx }),
                                ));
                            }
                        }
                    }
                    rhs.push(if j == 0 {
                        Rhs::FirstStage { r }
                    } else {
                        Rhs::Affine { j, r }
                    });
                } else {
                    let i = r - nx;
                    entries.push((row, col_du(j) + i, Value::Const(-1.0)));
                    if j > 0 {
                        entries.push((row, col_x(j) + r, Value::Const(-1.0)));
                    }
                    rhs.push(if j == 0 {
                        Rhs::FirstStage { r }
                    } else {
                        Rhs::Zero
                    });
                }
            }
        }
        let n_eq = rhs.len();
        // eq (26) on u(k+j) = u_r(k+j) + ū(k+j), and ū(k+j) is the last block of x_p(j+1)
        for j in 0..n {
            for i in 0..NU {
                let col = col_x(j + 1) + nx + i;
                entries.push((rhs.len(), col, Value::Const(1.0)));
                rhs.push(Rhs::InputUpper { j, i });
                entries.push((rhs.len(), col, Value::Const(-1.0)));
                rhs.push(Rhs::InputLower { j, i });
            }
        }
        if config.max_du.is_some() {
            for j in 0..n {
                for i in 0..NU {
                    entries.push((rhs.len(), col_du(j) + i, Value::Const(1.0)));
                    rhs.push(Rhs::DuUpper { j, i });
                    entries.push((rhs.len(), col_du(j) + i, Value::Const(-1.0)));
                    rhs.push(Rhs::DuLower { j, i });
                }
            }
        }
        let mut slack_col = n * stride;
        let mut slack_rows = Vec::new();
        for (fi, fam) in families.iter().enumerate() {
            for row in 0..fam.n_rows {
                let c = &fam.coeffs[row * np..(row + 1) * np];
                let d = fam.du_coeffs[row];
                for j in fam.first_stage..=fam.last_stage.min(n) {
                    let du_cols: Vec<usize> = (0..NU).filter(|&i| j < n && d[i] != 0.0).collect();
                    // the condensed QP drops the row that depends on nothing to optimise
                    if j == 0 && du_cols.is_empty() {
                        continue;
                    }
                    for (sign, bound) in [(1.0, fam.upper[row]), (-1.0, -fam.lower[row])] {
                        if !bound.is_finite() {
                            continue;
                        }
                        let r_i = rhs.len();
                        if j > 0 {
                            for (ci, &cv) in c.iter().enumerate() {
                                if cv != 0.0 {
                                    entries.push((r_i, col_x(j) + ci, Value::Const(sign * cv)));
                                }
                            }
                        }
                        for &i in &du_cols {
                            entries.push((r_i, col_du(j) + i, Value::Const(sign * d[i])));
                        }
                        entries.push((r_i, slack_col, Value::Const(-1.0)));
                        rhs.push(Rhs::Soft {
                            family: fi,
                            row,
                            j,
                            sign,
                        });
                    }
                }
                slack_rows.push(slack_col);
                slack_col += 1;
            }
        }
        for col in slack_rows {
            entries.push((rhs.len(), col, Value::Const(-1.0)));
            rhs.push(Rhs::Zero);
        }

        entries.sort_by_key(|&(r, c, _)| (c, r));
        let mut colptr = vec![0usize; n_var + 1];
        for &(_, c, _) in &entries {
            colptr[c + 1] += 1;
        }
        for c in 0..n_var {
            colptr[c + 1] += colptr[c];
        }
        let rowval = entries.iter().map(|e| e.0).collect();
        let mut a_nz = vec![0.0; entries.len()];
        let mut model_entries = Vec::new();
        for (nz, &(_, _, v)) in entries.iter().enumerate() {
            match v {
                Value::Const(v) => a_nz[nz] = v,
                Value::Model(src) => model_entries.push((nz, src)),
            }
        }
        // ½ zᵀ P z: Qy on the predicted poses, Rdu on the increments (the condensed cost)
        let mut p_diag = vec![0.0; n_var];
        let mut q = vec![0.0; n_var];
        for j in 0..n {
            for i in 0..NU {
                p_diag[col_du(j) + i] = 2.0 * config.rdu[i];
            }
            for r in 0..3 {
                p_diag[col_x(j + 1) + model.pose_offset + r] = 2.0 * config.qy[r];
            }
        }
        for s in n * stride..n_var {
            p_diag[s] = 2.0 * SLACK_QUADRATIC;
            q[s] = config.soft_constraint_weight;
        }
        let m = rhs.len();
        Self {
            horizon: n,
            nx,
            np,
            n_eq,
            u_min: config.u_min,
            u_max: config.u_max,
            max_du: config.max_du.unwrap_or(f64::INFINITY),
            families,
            rhs,
            model_entries,
            colptr,
            rowval,
            a_nz,
            b: vec![0.0; m],
            p_diag,
            q,
            solver: None,
        }
    }

    /// Number of constraint rows (equalities first) and of decision variables.
    pub fn dimensions(&self) -> (usize, usize) {
        (self.rhs.len(), self.p_diag.len())
    }

    /// Writes the stage models of `k..k+N` and the right-hand sides from the measured
    /// `x_p(k)` (whose last block is `ū(k−1)`). Allocation-free.
    pub fn fill(&mut self, model: &LtvModel, k: usize, xp0: &[f64], u_ref: &[Vector2<f64>]) {
        for &(nz, src) in &self.model_entries {
            self.a_nz[nz] = match src {
                Source::A { j, idx } => -model.a(k + j)[idx],
                Source::B { j, idx } => -model.b(k + j)[idx],
            };
        }
        let (nx, np) = (self.nx, self.np);
        for (ri, &rhs) in self.rhs.iter().enumerate() {
            self.b[ri] = match rhs {
                Rhs::Zero => 0.0,
                Rhs::FirstStage { r } if r < nx => {
                    let (a, b) = (model.a(k), model.b(k));
                    let mut v = model.c(k)[r];
                    for c in 0..nx {
                        v += a[c * nx + r] * xp0[c];
                    }
                    for i in 0..NU {
                        v += b[i * nx + r] * xp0[nx + i];
                    }
                    v
                }
                Rhs::FirstStage { r } => xp0[r],
                Rhs::Affine { j, r } => model.c(k + j)[r],
                Rhs::InputUpper { j, i } => self.u_max - u_ref[k + j][i],
                Rhs::InputLower { j, i } => -self.u_min + u_ref[k + j][i],
                Rhs::DuUpper { j, i } | Rhs::DuLower { j, i } => {
                    // reference change over the step; none is known before k = 0
                    let dr = reference_input_change(u_ref, k + j, i);
                    if matches!(rhs, Rhs::DuUpper { .. }) {
                        self.max_du - dr
                    } else {
                        self.max_du + dr
                    }
                }
                Rhs::Soft {
                    family,
                    row,
                    j,
                    sign,
                } => {
                    let fam = &self.families[family];
                    let mut free = fam.offsets[(k + j) * fam.n_rows + row];
                    if j == 0 {
                        let c = &fam.coeffs[row * np..(row + 1) * np];
                        free += c.iter().zip(xp0).map(|(a, b)| a * b).sum::<f64>();
                    }
                    if sign > 0.0 {
                        fam.upper[row] - free
                    } else {
                        -fam.lower[row] + free
                    }
                }
            };
        }
    }

    /// Builds the resident solver from the data currently filled in.
    pub fn init_solver(&mut self, max_iter: u32, time_limit_s: Option<f64>) -> Result<()> {
        let (m, n) = self.dimensions();
        let p = CscMatrix::new(
            n,
            n,
            (0..=n).collect(),
            (0..n).collect(),
            self.p_diag.clone(),
        );
        let a = CscMatrix::new(
            m,
            n,
            self.colptr.clone(),
            self.rowval.clone(),
            self.a_nz.clone(),
        );
        let cones = [
            SupportedConeT::ZeroConeT(self.n_eq),
            SupportedConeT::NonnegativeConeT(m - self.n_eq),
        ];
        let what = format!("sparse {m}×{n} QP");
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

    /// Pushes `A` and `b` into the resident solver (`P`, `q` are constant) and solves.
    pub fn solve(&mut self) -> Result<QpSolution> {
        update_and_solve(self.solver.as_mut(), None, &self.a_nz, &self.b)
    }

    /// The full primal solution of the last solve.
    pub fn solution(&self) -> &[f64] {
        primal(self.solver.as_ref())
    }
}
