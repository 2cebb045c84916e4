//! The dense rows' layout: which condensed rows make each dense row, where each entry's
//! value comes from, and where `P`'s entries go in the solver's order.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use alloc::collections::BTreeMap;

use crate::clock::default_clock;
use crate::config::MpcConfig;
use crate::error::Result;
use crate::problem::constraints::ConstraintSet;
use crate::problem::QpData;
use crate::solvers::active_set::{ActiveSetQp, ActiveSetSettings};
use crate::solvers::SolvePath;

use super::ActiveSetPath;

/// No row: a side that does not exist, a row with no counterpart one stage earlier.
pub(super) const NONE: usize = usize::MAX;

/// Where a solver entry's value comes from: an index into `A`'s values and whether it is
/// negated (the top bit), in four bytes, since every solve reads one per entry.
#[derive(Debug, Clone, Copy)]
pub(super) struct Source(u32);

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
    pub(super) fn value(self, a_nz: &[f64]) -> f64 {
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
pub(super) struct DenseRow {
    /// Row of the condensed data giving the upper bound (`sign = +1`), or [`NONE`].
    pub(super) upper: usize,
    /// Row giving the lower bound (`sign = −1`), or [`NONE`].
    pub(super) lower: usize,
}

/// Position in the solver's column-major lower triangle of `P`'s entry `(r, c)` of `z`'s
/// order (either triangle), `perm` giving each variable's index in the solver's order.
pub(super) fn lower_position(perm: &[usize], r: usize, c: usize) -> usize {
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
            p_dense: vec![0.0; n * n],
            perm,
            q: vec![0.0; n],
            solution: vec![0.0; n],
            a_start,
            a_cols,
            a_src,
            lower: vec![f64::NEG_INFINITY; md],
            upper: vec![f64::INFINITY; md],
            dense_rows: rows,
            p_scatter,
            p_diag,
            slide_diag: vec![0.0; n],
            slide_vectors: vec![0.0; 3 * n_u],
            slid: false,
            n_u,
            shift,
            warm_start: Vec::with_capacity(n),
            warm_start_step: None,
            factored_hessian: None,
            last_path: SolvePath::ActiveSet,
            first_slack_row,
            time_limit: config.time_limit,
            clock: default_clock(),
        })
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
}
