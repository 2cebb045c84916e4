//! The Goldfarb–Idnani factorisation in range-space form, and its updates.
//!
//! With the (scaled) Hessian `H = L Lᵀ` and the active normals `N` (one column per active
//! constraint), the method of Goldfarb and Idnani keeps `J = L⁻ᵀ Q` and the upper triangular
//! `R` of `L⁻¹ N = Q [R; 0]`. Only `J₁ = L⁻ᵀ Q₁`, the columns spanning the active normals, is
//! ever needed: the null-space part enters through the projector `Q₂ Q₂ᵀ = I − Q₁ Q₁ᵀ`. So this
//! factor keeps `L` itself, the orthonormal `Q₁` (`n × nact`) and `R`, and applies `L⁻¹`,
//! `L⁻ᵀ` by triangular solves. A new Hessian costs its Cholesky factorisation alone (no
//! inverse, no `n × n` copy at every solve); a normal `a` is projected as `v = L⁻¹ a` (a
//! forward solve that starts at the normal's first entry), split into `d₁ = Q₁ᵀ v` and
//! `v₂ = v − Q₁ d₁` by classical Gram–Schmidt with one reorthogonalisation when the first
//! pass cancels (so `‖v₂‖` is exact to rounding, as the dependence test needs), and its
//! addition appends the column `v₂ / ‖v₂‖` to `Q₁` and `[d₁; ‖v₂‖]` to `R`: O(n · nact),
//! no rotation. A removal restores `R`'s triangle by Givens rotations, applied to the
//! columns of `Q₁` too.
//!
//! In the notation of the method, `d = Jᵀ a` splits into `d₁` and `‖d₂‖ = ‖v₂‖`; the primal
//! direction `J₂ d₂` is `L⁻ᵀ v₂` and the dual direction `R⁻¹ d₁`.
//!
//! One file per operation: [`cholesky`] factors a new Hessian, [`slide`] moves the last
//! factor one stage on, [`project`] projects a normal and solves with the factor, and
//! [`add_drop`] adds or drops an active normal. All matrices are dense, column-major, `n × n`.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::kernels::dot;

mod add_drop;
mod cholesky;
mod project;
mod slide;

/// A Cholesky pivot that is not safely positive: the Hessian (or the slid one) is not
/// positive definite to working precision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PivotError {
    /// The column whose pivot failed.
    pub(super) column: usize,
    /// The pivot (`L_kk²` before its root).
    pub(super) pivot: f64,
}

/// `L`, `Q₁`, `R` and the last projected normal, for one problem size.
#[derive(Debug, Clone)]
pub(super) struct Factor {
    /// Number of variables.
    n: usize,
    // Kept across steps: the Hessian's factor.
    /// `n × n`, column-major, lower triangle: the Cholesky factor `L` of the last accepted
    /// (scaled) Hessian.
    l: Vec<f64>,
    /// `n`: `1 / L_ii`, so the triangular solves multiply.
    l_inv_diag: Vec<f64>,
    // Kept across the iterations of one solve: the active normals' part.
    /// `n × n`, column-major: `Q₁`, orthonormal columns, the first `nact` in use. While a
    /// new `L` is computed ([`Self::set_hessian`], [`Self::slide`]) it holds that `L`, then
    /// is swapped with [`Self::l`]: no normal is active then.
    q1: Vec<f64>,
    /// `n`: rows of column `k` of `Q₁` before `q1_start[k]` are 0.
    q1_start: Vec<usize>,
    /// `n × n`, column-major, upper triangle: `R`, the first `nact` columns in use.
    r: Vec<f64>,
    /// Number of active normals.
    nact: usize,
    // The last projected normal, kept for the direction and the addition that follow it.
    /// `n`: `v = L⁻¹ a`, then `v₂ = v − Q₁ d₁` once orthogonalised; rows before `v_start`
    /// are 0.
    v: Vec<f64>,
    /// The first row of `v` that may be nonzero.
    v_start: usize,
    /// `n`, the first `nact` in use: `d₁ = Q₁ᵀ v`.
    d1: Vec<f64>,
    /// `‖v₂‖²`: the squared norm of the normal's part outside the active span.
    v2_norm_sq: f64,
    /// `‖v‖²`: the squared norm of the whole projected normal.
    v_norm_sq: f64,
    // Scratch for one operation.
    /// `n`: the coefficients of one Gram–Schmidt pass.
    gs_coef: Vec<f64>,
    /// `n`: `L⁻¹ q`, then `Q₁ v − y₂`, in [`Self::minimiser`].
    l_inv_q: Vec<f64>,
}

impl Factor {
    pub(super) fn new(n: usize) -> Self {
        Self {
            n,
            l: vec![0.0; n * n],
            l_inv_diag: vec![0.0; n],
            q1: vec![0.0; n * n],
            q1_start: vec![0; n],
            r: vec![0.0; n * n],
            nact: 0,
            v: vec![0.0; n],
            v_start: n,
            d1: vec![0.0; n],
            v2_norm_sq: 0.0,
            v_norm_sq: 0.0,
            gs_coef: vec![0.0; n],
            l_inv_q: vec![0.0; n],
        }
    }

    /// Number of active normals in the factorisation.
    pub(super) fn nact(&self) -> usize {
        self.nact
    }

    /// Back to no active normal.
    pub(super) fn reset(&mut self) {
        self.nact = 0;
    }

    /// Makes the factor just computed in `Q₁`'s place the current one.
    fn accept(&mut self) {
        let n = self.n;
        std::mem::swap(&mut self.l, &mut self.q1);
        for (k, d) in self.l_inv_diag.iter_mut().enumerate() {
            *d = 1.0 / self.l[k + k * n];
        }
        self.nact = 0;
    }

    /// `½ xᵀ L Lᵀ x`, the Hessian's quadratic form from its factor.
    pub(super) fn half_quadratic(&self, x: &[f64]) -> f64 {
        let n = self.n;
        let mut s = 0.0;
        for j in 0..n {
            let y = dot(&self.l[j * n + j..(j + 1) * n], &x[j..n]);
            s += y * y;
        }
        0.5 * s
    }

    /// The column-major `L` of the last successful `set_hessian`.
    #[cfg(test)]
    pub(super) fn lower(&self) -> &[f64] {
        &self.l
    }
}
