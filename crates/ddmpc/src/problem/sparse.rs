//! The same QP as the condensed one without condensing: the predicted states are variables and the
//! stage models (eq 23) equality rows, so the KKT system is banded and a solve costs O(N)
//! instead of the condensed O(N³). Variables `[Δu(0), x_p(1), Δu(1), x_p(2), …, x_p(N); slacks]`.
//! Its optimum in `Δu` is the condensed one; only `A`'s model entries and `b` change per step.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::config::MpcConfig;
use crate::problem::constraints::{ConstraintSet, RowSpec, SLACK_QUADRATIC};
use crate::problem::{csc_pattern, QpData, StepData};
use crate::stages::ltv::{LtvModel, NU};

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
    /// Row `i` of the constraint set.
    Constraint(usize),
}

/// The sparse QP's data, filled in place each step.
#[derive(Debug, Clone)]
pub struct SparseQp {
    nx: usize,
    rhs: Vec<Rhs>,
    /// `(nz index, source)` of the entries that follow the stage models.
    model_entries: Vec<(usize, Source)>,
    data: QpData,
}

impl SparseQp {
    /// Lays out the rows; the model entries' pattern is the stage models' structure (every
    /// entry any stage may fill), so it is fixed for the whole run. Call [`Self::fill`], then build the solver on [`Self::data`].
    pub fn new(config: &MpcConfig, model: &LtvModel, constraints: &ConstraintSet) -> Self {
        let (n, nx, np) = (config.N, model.nx, model.np());
        let stride = NU + np;
        let col_du = |j: usize| j * stride;
        let col_x = |j: usize| (j - 1) * stride + NU; // j ≥ 1
        let n_slack = constraints.n_slack();
        let n_var = n * stride + n_slack;
        // every entry any stage may fill, so the pattern holds for the whole run
        let (a_used, b_used) = (model.a_structure(), model.b_structure());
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
        let slack_col = |s: usize| n * stride + s;
        for (ci, row) in constraints.rows.iter().enumerate() {
            let spec = constraints.spec(row);
            let (j, r_i) = (row.stage, rhs.len());
            if next_input_block(spec, nx, j < n) {
                // ū(k+j−1) + Δu(k+j) is ū(k+j), the input block of x_p(j+1) (eq 23)
                for (i, &dv) in spec.du.iter().enumerate() {
                    if dv != 0.0 {
                        entries.push((r_i, col_x(j + 1) + nx + i, Value::Const(row.sign * dv)));
                    }
                }
            } else if j > 0 {
                for (c, &cv) in spec.coeffs.iter().enumerate() {
                    if cv != 0.0 {
                        entries.push((r_i, col_x(j) + c, Value::Const(row.sign * cv)));
                    }
                }
            }
            if j < n && !next_input_block(spec, nx, true) {
                for (i, &dv) in spec.du.iter().enumerate() {
                    if dv != 0.0 {
                        entries.push((r_i, col_du(j) + i, Value::Const(row.sign * dv)));
                    }
                }
            }
            if let Some(s) = row.slack {
                entries.push((r_i, slack_col(s), Value::Const(-1.0)));
            }
            rhs.push(Rhs::Constraint(ci));
        }
        let slack_rows: Vec<usize> = (0..n_slack).map(slack_col).collect();
        for col in slack_rows {
            entries.push((rhs.len(), col, Value::Const(-1.0)));
            rhs.push(Rhs::Zero);
        }

        entries.sort_by_key(|&(r, c, _)| (c, r));
        let pairs: Vec<(usize, usize)> = entries.iter().map(|&(r, c, _)| (r, c)).collect();
        let (a_colptr, a_rowval, index) = csc_pattern(n_var, &pairs);
        let mut a_nz = vec![0.0; entries.len()];
        let mut model_entries = Vec::new();
        for (&nz, &(_, _, v)) in index.iter().zip(&entries) {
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
                p_diag[col_du(j) + i] = 2.0 * config.Rdu[i];
            }
            for r in 0..3 {
                p_diag[col_x(j + 1) + model.pose_offset + r] = 2.0 * config.Qy[r];
            }
        }
        for s in n * stride..n_var {
            p_diag[s] = 2.0 * SLACK_QUADRATIC;
            q[s] = config.soft_constraint_weight;
        }
        let m = rhs.len();
        Self {
            nx,
            rhs,
            model_entries,
            data: QpData {
                n: n_var,
                m,
                n_eq,
                p_colptr: (0..=n_var).collect(),
                p_rowval: (0..n_var).collect(),
                p_nz: p_diag,
                q,
                a_colptr,
                a_rowval,
                a_nz,
                b: vec![0.0; m],
            },
        }
    }

    /// Number of constraint rows (equalities first) and of decision variables.
    pub fn dimensions(&self) -> (usize, usize) {
        (self.data.m, self.data.n)
    }

    /// The data as last filled.
    pub fn data(&self) -> &QpData {
        &self.data
    }

    /// Writes the stage models of `k..k+N` and the right-hand sides from the measured
    /// `x_p(k)` (whose last block is `ū(k−1)`). Allocation-free.
    pub fn fill(&mut self, step: &StepData<'_>) {
        let StepData {
            model,
            constraints,
            reference,
            k,
            xp0,
            ..
        } = *step;
        let d = &mut self.data;
        for &(nz, src) in &self.model_entries {
            d.a_nz[nz] = match src {
                Source::A { j, idx } => -model.a(k + j)[idx],
                Source::B { j, idx } => -model.b(k + j)[idx],
            };
        }
        let nx = self.nx;
        for (ri, &rhs) in self.rhs.iter().enumerate() {
            d.b[ri] = match rhs {
                Rhs::Zero => 0.0,
                Rhs::FirstStage { r } if r < nx => {
                    let (a, b) = (model.a(k), model.b(k));
                    let mut v = step.affine(0, r);
                    for c in 0..nx {
                        v += a[c * nx + r] * xp0[c];
                    }
                    for i in 0..NU {
                        v += b[i * nx + r] * xp0[nx + i];
                    }
                    v
                }
                Rhs::FirstStage { r } => xp0[r],
                Rhs::Affine { j, r } => step.affine(j, r),
                Rhs::Constraint(ci) => {
                    let row = &constraints.rows[ci];
                    // x_p(0) is measured: its part of the row is fixed
                    let spec = constraints.spec(row);
                    let on_next = next_input_block(spec, nx, row.stage < constraints.horizon);
                    let fixed = if row.stage == 0 && !on_next {
                        spec.coeffs.iter().zip(xp0).map(|(a, b)| a * b).sum()
                    } else {
                        0.0
                    };
                    constraints.rhs(row, reference, k, fixed)
                }
            };
        }
    }
}

/// Whether a row reads only `ū(k+j−1) + Δu(k+j)` with equal weights, so that it can be written
/// on the next state's input block instead (one entry per input, not two).
fn next_input_block(spec: &RowSpec, nx: usize, has_next: bool) -> bool {
    has_next
        && spec.coeffs[..nx].iter().all(|&c| c == 0.0)
        && spec.coeffs[nx..] == spec.du
        && spec.du.iter().any(|&d| d != 0.0)
}
