//! Stage models `x̄(k+1) = A(k) x̄(k) + B(k) ū(k) + c(k)` along the reference: the paper's
//! augmented model, eqs (19)–(20), or the exact error model. Stored flat (column-major) in a
//! ring that holds the horizon's stages: each step writes one new stage.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

#[cfg(target_has_atomic = "64")]
use std::sync::atomic::AtomicU64 as RevisionCounter;
use std::sync::atomic::Ordering;
// a 32-bit chip: revisions change on a restart or a truncation, not per step, so 2³² last
#[cfg(not(target_has_atomic = "64"))]
use std::sync::atomic::AtomicU32 as RevisionCounter;

use nalgebra::DMatrix;

use crate::config::ModelKind;
use crate::ring::RingStart;

/// Number of inputs.
pub const NU: usize = 2;

/// Source of [`LtvModel::revision`]: unique across every model of the process.
static REVISIONS: RevisionCounter = RevisionCounter::new(0);

fn next_revision() -> u64 {
    #[allow(clippy::useless_conversion)]
    u64::from(REVISIONS.fetch_add(1, Ordering::Relaxed))
}

/// Stage matrices for consecutive stages `first_stage()..first_stage() + n_stages()`, in a ring
/// of fixed capacity: stage `k` lives in slot `k mod capacity`.
#[derive(Debug, Clone)]
pub struct LtvModel {
    /// Which model the stages are.
    pub kind: ModelKind,
    /// State dimension of `x̄` (9 for the paper model).
    pub nx: usize,
    /// Index of `x̄_K = [x̄, ȳ, ᾱ]` inside `x̄`.
    pub pose_offset: usize,
    capacity: usize,
    start: RingStart,
    n_stages: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    /// Entries of `A(k)`, `B(k)` that any stage may fill (the rest are zero at every stage).
    a_structure: Vec<bool>,
    b_structure: Vec<bool>,
    /// See [`Self::revision`].
    revision: u64,
}

impl LtvModel {
    pub(crate) fn zeros(kind: ModelKind, nx: usize, pose_offset: usize, capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            kind,
            nx,
            pose_offset,
            capacity,
            start: RingStart::default(),
            n_stages: 0,
            a: vec![0.0; capacity * nx * nx],
            b: vec![0.0; capacity * nx * NU],
            c: vec![0.0; capacity * nx],
            a_structure: vec![true; nx * nx],
            b_structure: vec![true; nx * NU],
            revision: next_revision(),
        }
    }

    /// Empties the ring; the next stage pushed is `k`.
    pub(crate) fn restart(&mut self, k: usize) {
        self.start = RingStart::at(k, self.capacity);
        self.n_stages = 0;
        self.revision = next_revision();
    }

    /// Drops the stages from `end` on.
    pub(crate) fn truncate(&mut self, end: usize) {
        self.n_stages = end.saturating_sub(self.first_stage()).min(self.n_stages);
        self.revision = next_revision();
    }

    /// Stays the same as long as every stage written stays as it is (stages are only
    /// appended); a restart or a truncation changes it. Two models of one revision hold the
    /// same stage `k` wherever both hold it, so what was computed from stages of one
    /// revision can be reused at the next step.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Records stage `k` (just written) as held, dropping the oldest when full.
    pub(crate) fn commit(&mut self, k: usize) {
        debug_assert_eq!(k, self.first_stage() + self.n_stages);
        if self.n_stages == self.capacity {
            self.start.advance(self.capacity);
        } else {
            self.n_stages += 1;
        }
    }

    /// The slot of stage `k`, zeroed where a stage may write.
    pub(crate) fn slot_mut(&mut self, k: usize) -> (&mut [f64], &mut [f64], &mut [f64]) {
        let i = self.start.slot(k, self.capacity);
        let (na, nb, nc) = (self.nx * self.nx, self.nx * NU, self.nx);
        let a = &mut self.a[i * na..(i + 1) * na];
        let b = &mut self.b[i * nb..(i + 1) * nb];
        let c = &mut self.c[i * nc..(i + 1) * nc];
        a.fill(0.0);
        b.fill(0.0);
        c.fill(0.0);
        (a, b, c)
    }

    pub(crate) fn set_structure(&mut self, a: Vec<bool>, b: Vec<bool>) {
        self.a_structure = a;
        self.b_structure = b;
    }

    /// Entries of `A(k)` (column-major) that may be nonzero at some stage.
    pub fn a_structure(&self) -> &[bool] {
        &self.a_structure
    }

    /// Entries of `B(k)` that may be nonzero at some stage.
    pub fn b_structure(&self) -> &[bool] {
        &self.b_structure
    }

    /// The first stage held.
    pub fn first_stage(&self) -> usize {
        self.start.first()
    }

    /// Whether stage `k` is held.
    pub fn contains(&self, k: usize) -> bool {
        k >= self.first_stage() && k < self.first_stage() + self.n_stages
    }

    /// Number of stages held.
    pub fn n_stages(&self) -> usize {
        self.n_stages
    }

    #[inline]
    fn slot(&self, k: usize) -> usize {
        debug_assert!(
            self.contains(k),
            "stage {k} outside {}..{}",
            self.first_stage(),
            self.first_stage() + self.n_stages
        );
        self.start.slot(k, self.capacity)
    }

    /// Incremental state dimension, eq (23): `x_p = [x̄; ū(k−1)]`.
    pub fn np(&self) -> usize {
        self.nx + NU
    }

    /// `A(k)`, column-major `nx × nx`.
    #[inline]
    pub fn a(&self, k: usize) -> &[f64] {
        let (n, i) = (self.nx * self.nx, self.slot(k));
        &self.a[i * n..(i + 1) * n]
    }

    /// `B(k)`, column-major `nx × 2`.
    #[inline]
    pub fn b(&self, k: usize) -> &[f64] {
        let (n, i) = (self.nx * NU, self.slot(k));
        &self.b[i * n..(i + 1) * n]
    }

    /// Affine term `c(k)` (zero for the paper model).
    #[inline]
    pub fn c(&self, k: usize) -> &[f64] {
        let i = self.slot(k);
        &self.c[i * self.nx..(i + 1) * self.nx]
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
