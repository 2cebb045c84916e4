//! Stage models `x̄(k+1) = A(k) x̄(k) + B(k) ū(k) + c(k)` along the reference: the paper's
//! augmented model, eqs (19)–(20). Stored flat (column-major) so `step` only looks them up.

use nalgebra::DMatrix;

use crate::config::ModelKind;
use crate::model::discretize::DiscreteModel;
use crate::reference::robot::Reference;

/// Number of inputs.
pub const NU: usize = 2;

/// Precomputed stage matrices for every reference sample.
#[derive(Debug, Clone)]
pub struct LtvModel {
    /// Which model the stages are.
    pub kind: ModelKind,
    /// State dimension of `x̄` (9 for the paper model).
    pub nx: usize,
    /// Index of `x̄_K = [x̄, ȳ, ᾱ]` inside `x̄`.
    pub pose_offset: usize,
    n_stages: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
}

impl LtvModel {
    /// Eq (20) with `x̄ = [x̄_D, ū_K, x̄_K]`: `x̄_D⁺ = A_d x̄_D + B_d ū`, `ū_K⁺ = C_D x̄_D`,
    /// `x̄_K⁺ = B_K(k) ū_K + A_K(k) x̄_K` (eq 19, forward Euler).
    pub fn paper(reference: &Reference, disc: &DiscreteModel) -> Self {
        let nx = 9;
        let n_stages = reference.len() - 1;
        let t = disc.sample_time_s;
        let mut model = Self::zeros(ModelKind::Paper, nx, 6, n_stages);
        for k in 0..n_stages {
            let [_, _, alpha] = reference.pose[k];
            let v = reference.v[k];
            let (s, c) = alpha.sin_cos();
            let a = model.a_mut(k);
            let mut set = |r: usize, col: usize, v: f64| a[col * nx + r] = v;
            for r in 0..4 {
                for col in 0..4 {
                    set(r, col, disc.a_d[(r, col)]);
                }
            }
            for r in 0..2 {
                for col in 0..4 {
                    set(4 + r, col, disc.c_d[(r, col)]);
                }
            }
            set(6, 4, c * t);
            set(7, 4, s * t);
            set(8, 5, t);
            set(6, 6, 1.0);
            set(7, 7, 1.0);
            set(8, 8, 1.0);
            set(6, 8, -v * s * t);
            set(7, 8, v * c * t);
            let b = model.b_mut(k);
            for r in 0..4 {
                for col in 0..2 {
                    b[col * nx + r] = disc.b_d[(r, col)];
                }
            }
        }
        model
    }

    pub(crate) fn zeros(kind: ModelKind, nx: usize, pose_offset: usize, n_stages: usize) -> Self {
        Self {
            kind,
            nx,
            pose_offset,
            n_stages,
            a: vec![0.0; n_stages * nx * nx],
            b: vec![0.0; n_stages * nx * NU],
            c: vec![0.0; n_stages * nx],
        }
    }

    /// Number of stages held.
    pub fn n_stages(&self) -> usize {
        self.n_stages
    }

    /// Incremental state dimension, eq (23): `x_p = [x̄; ū(k−1)]`.
    pub fn np(&self) -> usize {
        self.nx + NU
    }

    /// `A(k)`, column-major `nx × nx`.
    pub fn a(&self, k: usize) -> &[f64] {
        let n = self.nx * self.nx;
        &self.a[k * n..(k + 1) * n]
    }

    /// `B(k)`, column-major `nx × 2`.
    pub fn b(&self, k: usize) -> &[f64] {
        let n = self.nx * NU;
        &self.b[k * n..(k + 1) * n]
    }

    /// Affine term `c(k)` (zero for the paper model).
    pub fn c(&self, k: usize) -> &[f64] {
        &self.c[k * self.nx..(k + 1) * self.nx]
    }

    pub(crate) fn a_mut(&mut self, k: usize) -> &mut [f64] {
        let n = self.nx * self.nx;
        &mut self.a[k * n..(k + 1) * n]
    }

    pub(crate) fn b_mut(&mut self, k: usize) -> &mut [f64] {
        let n = self.nx * NU;
        &mut self.b[k * n..(k + 1) * n]
    }

    pub(crate) fn c_mut(&mut self, k: usize) -> &mut [f64] {
        &mut self.c[k * self.nx..(k + 1) * self.nx]
    }

    /// Eq (23) at stage `k`: `M = [[A, B], [0, I]]`, `P = [B; I]`, `O = [C̄, 0]`
    /// (allocates; for inspection and tests, not the hot path).
    pub fn incremental_matrices(&self, k: usize) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let (nx, np) = (self.nx, self.np());
        let a = DMatrix::from_column_slice(nx, nx, self.a(k));
        let b = DMatrix::from_column_slice(nx, NU, self.b(k));
        let mut m = DMatrix::zeros(np, np);
        m.view_mut((0, 0), (nx, nx)).copy_from(&a);
        m.view_mut((0, nx), (nx, NU)).copy_from(&b);
        m.view_mut((nx, nx), (NU, NU)).fill_with_identity();
        let mut p = DMatrix::zeros(np, NU);
        p.view_mut((0, 0), (nx, NU)).copy_from(&b);
        p.view_mut((nx, 0), (NU, NU)).fill_with_identity();
        let mut o = DMatrix::zeros(3, np);
        for r in 0..3 {
            o[(r, self.pose_offset + r)] = 1.0;
        }
        (m, p, o)
    }
}
