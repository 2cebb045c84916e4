//! The Hessian's two updates: a new one factored afresh, or the last one slid one stage on.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use super::factor::PivotError;
use super::input::{check_finite, check_len};
use super::{ActiveSetQp, InputError, InputProblem};

/// A failed pivot of the factor, as the refusal of `p`.
fn not_positive_definite(PivotError { column, pivot }: PivotError) -> InputError {
    InputError {
        field: "p",
        problem: InputProblem::NotPositiveDefinite { column, pivot },
    }
}

impl ActiveSetQp {
    /// Checks and factors the Hessian `p` (dense `n × n`, column-major, symmetric: only the
    /// lower triangle is read) for the following solves: O(n³), so a caller whose `P` is
    /// constant pays it once. On an error the previous Hessian stays.
    pub fn set_hessian(&mut self, p: &[f64]) -> Result<(), InputError> {
        check_len("p", p.len(), self.n * self.n)?;
        check_finite("p", p)?;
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
            self.next_scale[k] = 1.0 / pkk.sqrt();
        }
        // Scaled in a copy first: the factor keeps the last `L` on a refusal.
        let h = &mut self.scaled_hessian;
        for c in 0..n {
            let wc = self.next_scale[c];
            let col = c * n + c..(c + 1) * n;
            for ((hv, &pv), &wr) in h[col.clone()]
                .iter_mut()
                .zip(&p[col])
                .zip(&self.next_scale[c..])
            {
                *hv = pv * wr * wc;
            }
        }
        self.factor
            .set_hessian(&self.scaled_hessian)
            .map_err(not_positive_definite)?;
        self.accept_scale();
        self.has_hessian = true;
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
        if !self.has_hessian {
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
            check_len("vectors", v.len(), n_u)?;
            check_finite("vectors", v)?;
        }
        check_len("diag", diag.len(), n)?;
        for (field, d) in [("diag", diag), ("head", head)] {
            check_finite(field, d)?;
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
        for (w, &d) in self.next_scale.iter_mut().zip(diag) {
            *w = 1.0 / d.sqrt();
        }
        // row i of the moved factor: from the scaling of its old place to the new one's
        let row_scale = &mut self.slide_row_scale;
        for i in 0..n {
            let old = if i < n_u { i.checked_sub(b) } else { Some(i) };
            row_scale[i] = old.map_or(0.0, |o| self.next_scale[i] / self.scale[o]);
        }
        let head_root = &mut self.slide_head;
        for (h, (&d, &w)) in head_root.iter_mut().zip(head.iter().zip(&self.next_scale)) {
            *h = d.sqrt() * w;
        }
        let xs = &mut self.slide_vectors[..vectors.len() * n_u];
        for (x, v) in xs.chunks_exact_mut(n_u.max(1)).zip(vectors) {
            for ((xi, &vi), &w) in x.iter_mut().zip(*v).zip(&self.next_scale) {
                *xi = vi * w;
            }
        }
        self.factor
            .slide(n_u, b, &self.slide_head[..b], &self.slide_row_scale, xs)
            .map_err(not_positive_definite)?;
        self.accept_scale();
        Ok(())
    }

    /// Makes the scaling of the Hessian just factored the current one: the rows set from
    /// here on are scaled by it, those set before must be set again.
    fn accept_scale(&mut self) {
        self.scale.copy_from_slice(&self.next_scale);
        self.hessian_revision = self.hessian_revision.wrapping_add(1);
    }
}
