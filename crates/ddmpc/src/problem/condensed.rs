//! The condensed QP of eqs (25)–(26): the states are eliminated through the prediction
//! `x_p(k+j) = S_j U + F_j` (eq 24), leaving `z = [U; slacks]`:
//! `min ½ zᵀ P z + qᵀ z  s.t.  A z ≤ b`, `P = 2(GᵀQy G + Rdu)`, `q = 2 Gᵀ Qy f`, plus the slacks'
//! linear penalty. The rows are those of the [`ConstraintSet`]; the pattern depends only on the
//! horizon and the constraint set, so each step only overwrites values.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use alloc::collections::BTreeMap;

use crate::config::MpcConfig;
use crate::problem::constraints::{ConstraintSet, SLACK_QUADRATIC};
use crate::problem::prediction::Prediction;
use crate::problem::{csc_pattern, QpData, Sliding};
use crate::reference::Reference;
use crate::stages::ltv::NU;

/// Where a row's values go: `(column, index into A's values)`, `U` columns first, four bytes
/// each since every step reads them (below 2³² for any horizon up to `MAX_HORIZON`).
#[derive(Debug, Clone)]
struct RowEntries {
    entries: Vec<(u32, u32)>,
    n_u_entries: usize,
    /// The nonzero `(index, value)` of the row's `c`: most rows read one state, so the
    /// products with the prediction's columns skip the zeros.
    coeffs: Vec<(usize, f64)>,
}

/// The condensed QP's data, filled in place each step.
#[derive(Debug, Clone)]
pub struct CondensedQp {
    horizon: usize,
    n_u: usize,
    n_slack: usize,
    qy: [f64; 3],
    rdu: [f64; 2],
    pose_offset: usize,
    /// One per constraint row, then one per slack (`−s ≤ 0`).
    rows: Vec<RowEntries>,
    data: QpData,
    /// Row `ri` is the other side (same quantity and stage, opposite sign) of row `ri − 1`.
    mirrors_previous: Vec<bool>,
    /// Whether row `ri` takes its `U` entries from the same quantity and side one stage and
    /// one increment later at the step before.
    steps_on: Vec<bool>,
    /// Those rows' entries as runs `(to, from, len)` of `A`'s values in increasing `to`:
    /// values `to..to + len` are the last step's `from..from + len`. Each `from` lies in a
    /// later column than its `to`, so one forward pass reads every value before it is
    /// overwritten.
    step_on_runs: Vec<(u32, u32, u32)>,
    /// The other sides' entries, flat: `A`'s value `mirror_to[t]` is `−mirror_from[t]`; the
    /// first `mirrors_not_on` are those of rows that do not step on.
    mirror_to: Vec<u32>,
    mirror_from: Vec<u32>,
    mirrors_not_on: usize,
    h: Sliding,
    /// The prediction's step and model revision `h` was summed for.
    hessian_key: Option<(usize, u64)>,
}

/// How the Hessian of step `k` follows from that of step `k − 1` of the same model revision
/// (`S` moves one stage on, [`Prediction::build`]): `P` restricted to `U` is
/// `blockdiag(diag(head), P₋ without its first increment)` in the increments shifted one
/// stage, plus `Σ_r weights[r] · g_r g_rᵀ` with `g_r` the pose rows of stage `N`. The slack
/// block does not change. This holds however either Hessian was summed.
#[derive(Debug, Clone, Copy)]
pub struct HessianSlide<'a> {
    /// The `(step, model revision)` of the Hessian it follows from.
    pub from: (usize, u64),
    /// `P`'s diagonal at `Δu(N − 1)` without stage `N`'s term: `2·Rdu`.
    pub head: [f64; NU],
    /// `2·Qy`.
    pub weights: [f64; 3],
    /// Stage `N`'s pose rows `G_N` (over every increment, `z`'s order).
    pub rows: [&'a [f64]; 3],
}

impl CondensedQp {
    /// Lays out the rows and the sparsity pattern; the values are written by [`Self::fill`].
    pub fn new(config: &MpcConfig, constraints: &ConstraintSet, pose_offset: usize) -> Self {
        let n = config.N;
        let n_u = NU * n;
        let n_slack = constraints.n_slack();
        let mut pairs = Vec::new();
        let mut cols = Vec::new();
        let mut row_cols = Vec::new();
        for (ri, row) in constraints.rows.iter().enumerate() {
            constraints.condensed_columns(row, &mut cols);
            if let Some(s) = row.slack {
                cols.push(n_u + s);
            }
            pairs.extend(cols.iter().map(|&c| (ri, c)));
            row_cols.push(cols.clone());
        }
        let m0 = constraints.len();
        for s in 0..n_slack {
            pairs.push((m0 + s, n_u + s));
            row_cols.push(vec![n_u + s]);
        }
        let n_var = n_u + n_slack;
        let (a_colptr, a_rowval, index) = csc_pattern(n_var, &pairs);
        let mut next = index.into_iter();
        let row_coeffs = constraints.rows.iter().map(|row| {
            let spec = constraints.spec(row);
            spec.coeffs
                .iter()
                .enumerate()
                .filter(|(_, &c)| c != 0.0)
                .map(|(i, &c)| (i, c))
                .collect::<Vec<_>>()
        });
        let rows = row_cols
            .into_iter()
            .zip(row_coeffs.chain(std::iter::repeat_with(Vec::new)))
            .map(|(cols, coeffs)| RowEntries {
                coeffs,
                n_u_entries: cols.iter().filter(|&&c| c < n_u).count(),
                entries: cols
                    .into_iter()
                    .map(|c| (index32(c), index32(next.next().unwrap_or(0))))
                    .collect(),
            })
            .collect::<Vec<_>>();
        // P: dense upper triangle of the U block, diagonal slack block
        let mut p_colptr = vec![0];
        let mut p_rowval = Vec::new();
        for c in 0..n_u {
            p_rowval.extend(0..=c);
            p_colptr.push(p_rowval.len());
        }
        for s in 0..n_slack {
            p_rowval.push(n_u + s);
            p_colptr.push(p_rowval.len());
        }
        let m = rows.len();
        let mut data = QpData {
            n: n_var,
            m,
            n_eq: 0,
            p_nz: vec![0.0; p_rowval.len()],
            p_colptr,
            p_rowval,
            q: vec![0.0; n_var],
            a_nz: vec![0.0; a_rowval.len()],
            a_colptr,
            a_rowval,
            b: vec![0.0; m],
        };
        // constant parts: the slack columns, the slacks' own rows and their penalty
        for re in &rows {
            for &(c, nz) in &re.entries[re.n_u_entries..] {
                debug_assert!(c as usize >= n_u);
                data.a_nz[nz as usize] = -1.0;
            }
        }
        let base = n_u * (n_u + 1) / 2;
        for s in 0..n_slack {
            data.p_nz[base + s] = 2.0 * SLACK_QUADRATIC;
            data.q[n_u + s] = constraints.slack_weight;
        }
        let mirrors_previous: Vec<bool> = (0..m0)
            .map(|ri| {
                ri > 0 && {
                    let (a, b) = (&constraints.rows[ri - 1], &constraints.rows[ri]);
                    (a.family, a.spec, a.stage) == (b.family, b.spec, b.stage)
                        && a.sign == -b.sign
                        && rows[ri - 1].entries[..rows[ri - 1].n_u_entries]
                            .iter()
                            .map(|e| e.0)
                            .eq(rows[ri].entries[..rows[ri].n_u_entries].iter().map(|e| e.0))
                }
            })
            .collect();
        // the same quantity and side one stage later, with every column two increments on
        let later: BTreeMap<_, usize> = constraints
            .rows
            .iter()
            .enumerate()
            .map(|(ri, r)| ((r.family, r.spec, r.stage, r.sign > 0.0), ri))
            .collect();
        let mut steps_on = vec![false; m0];
        // (to, from) of every entry that steps on; the other sides too, so that whole columns
        // of `A` step on as runs
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for (ri, r) in constraints.rows.iter().enumerate() {
            let src = later
                .get(&(r.family, r.spec, r.stage + 1, r.sign > 0.0))
                .filter(|&&rs| rs > ri);
            if let Some(&rs) = src {
                let theirs = &rows[rs].entries[..rows[rs].n_u_entries];
                let found: Option<Vec<u32>> = rows[ri].entries[..rows[ri].n_u_entries]
                    .iter()
                    .map(|&(c, _)| {
                        theirs
                            .iter()
                            .find(|e| e.0 as usize == c as usize + NU)
                            .map(|e| e.1)
                    })
                    .collect();
                if let Some(f) = found {
                    let to = rows[ri].entries[..rows[ri].n_u_entries].iter().map(|e| e.1);
                    pairs.extend(to.zip(f));
                    steps_on[ri] = true;
                }
            }
        }
        pairs.sort_unstable();
        // `from` is in column `c + NU` when `to` is in column `c`, so after `to` in `A`'s
        // column-major order; were it not, the rows would be summed afresh instead
        if pairs.iter().any(|&(to, from)| from <= to) {
            pairs.clear();
            steps_on.fill(false);
        }
        let mut step_on_runs: Vec<(u32, u32, u32)> = Vec::new();
        for (to, from) in pairs {
            match step_on_runs.last_mut() {
                Some((t, f, len)) if *t + *len == to && *f + *len == from => *len += 1,
                _ => step_on_runs.push((to, from, 1)),
            }
        }
        let (mut mirror_to, mut mirror_from) = (Vec::new(), Vec::new());
        let mut mirrors_not_on = 0;
        // the other sides of rows that do not step on first, then the rest
        for stepping in [false, true] {
            for ri in (0..m0).filter(|&ri| mirrors_previous[ri] && steps_on[ri] == stepping) {
                let (re, prev) = (&rows[ri], &rows[ri - 1]);
                for (&(_, to), &(_, from)) in re.entries[..re.n_u_entries]
                    .iter()
                    .zip(&prev.entries[..prev.n_u_entries])
                {
                    mirror_to.push(to);
                    mirror_from.push(from);
                }
            }
            if !stepping {
                mirrors_not_on = mirror_to.len();
            }
        }
        Self {
            mirrors_previous,
            steps_on,
            step_on_runs,
            mirror_to,
            mirror_from,
            mirrors_not_on,
            horizon: n,
            n_u,
            n_slack,
            qy: config.Qy,
            rdu: config.Rdu,
            pose_offset,
            rows,
            data,
            h: Sliding::zeros(n_u * n_u),
            hessian_key: None,
        }
    }

    /// Number of constraint rows and of decision variables.
    pub fn dimensions(&self) -> (usize, usize) {
        (self.data.m, self.n_u + self.n_slack)
    }

    /// The data as last filled.
    pub fn data(&self) -> &QpData {
        &self.data
    }

    /// Adds stage `j`'s `G_jᵀ Qy G_j` to the upper triangle of `h`: the three weighted pose
    /// rows in one pass over each column (one load and store of `h` per entry, not three).
    fn add_stage(&mut self, pred: &Prediction, j: usize) {
        let n_u = self.n_u;
        let h = self.h.get_mut();
        let [w0, w1, w2] = self.qy;
        let (g0, g1, g2) = (
            pred.pose_row(j, 0),
            pred.pose_row(j, 1),
            pred.pose_row(j, 2),
        );
        for c2 in 0..NU * j {
            let (a, b, c) = (w0 * g0[c2], w1 * g1[c2], w2 * g2[c2]);
            if a == 0.0 && b == 0.0 && c == 0.0 {
                continue;
            }
            let hcol = &mut h[c2 * n_u..c2 * n_u + c2 + 1];
            for (((hv, &x), &y), &z) in hcol
                .iter_mut()
                .zip(&g0[..=c2])
                .zip(&g1[..=c2])
                .zip(&g2[..=c2])
            {
                *hv += (a * x + b * y) + c * z;
            }
        }
    }

    /// The `(step, model revision)` of the prediction the Hessian in [`Self::data`] was
    /// written from: equal keys, equal Hessians.
    pub fn hessian_key(&self) -> Option<(usize, u64)> {
        self.hessian_key
    }

    /// How the last fill's Hessian follows from the one of the step before (none at step 0);
    /// `pred` the prediction it was filled from.
    pub fn slide<'a>(&self, pred: &'a Prediction) -> Option<HessianSlide<'a>> {
        let n = self.horizon;
        let (k, revision) = self.hessian_key?;
        Some(HessianSlide {
            from: (k.checked_sub(1)?, revision),
            head: [2.0 * self.rdu[0], 2.0 * self.rdu[1]],
            weights: self.qy.map(|w| 2.0 * w),
            rows: [0, 1, 2].map(|r| pred.pose_row(n, r)),
        })
    }

    /// Writes `P, q, A, b` for step `k` from the prediction. Allocation-free.
    pub fn fill(
        &mut self,
        pred: &Prediction,
        constraints: &ConstraintSet,
        reference: &Reference,
        k: usize,
    ) {
        let (n, n_u, po) = (self.horizon, self.n_u, self.pose_offset);
        // H = Σ_j G_jᵀ Qy G_j + Rdu (upper triangle used), g = Σ_j G_jᵀ Qy f_j.
        let key = pred.built_for();
        // how S relates to the one the values were last written from
        let same = key.is_some() && self.hessian_key == key;
        let step_on = matches!((self.hessian_key, key),
            (Some((kh, rh)), Some((kp, rp))) if rh == rp && kh + 1 == kp);
        match (self.hessian_key, key) {
            (Some(h), Some(p)) if h == p => {}
            // S at k is S at k − 1 one stage on (Prediction::build), so the sum over j is
            // the last one's shifted plus the new block N: the same terms in the same order.
            (Some((kh, rh)), Some((kp, rp))) if rh == rp && kh + 1 == kp => {
                self.h.advance(NU * n_u + NU);
                self.h.get_mut()[NU * (n - 1) * n_u..].fill(0.0);
                self.add_stage(pred, n);
            }
            _ => {
                self.h.get_mut().fill(0.0);
                for j in 1..=n {
                    self.add_stage(pred, j);
                }
            }
        }
        self.hessian_key = key;
        self.data.q[..n_u].fill(0.0);
        for j in 1..=n {
            let f = pred.f(j);
            for r in 0..3 {
                let w = self.qy[r];
                if w == 0.0 {
                    continue;
                }
                let coef = 2.0 * w * f[po + r];
                let g = pred.pose_row(j, r);
                // no test for zeros: the loop vectorises
                for (qc, &g2) in self.data.q[..NU * j].iter_mut().zip(&g[..NU * j]) {
                    *qc += coef * g2;
                }
            }
        }
        let d = &mut self.data;
        let h = self.h.get();
        let mut nz = 0;
        for c in 0..n_u {
            let col = &h[c * n_u..c * n_u + c + 1];
            let out = &mut d.p_nz[nz..nz + c + 1];
            for (o, &v) in out.iter_mut().zip(col) {
                *o = 2.0 * v;
            }
            out[c] = 2.0 * (col[c] + self.rdu[c % NU]);
            nz += c + 1;
        }
        // The rows' U entries in three passes, the same values as row by row in order: the
        // ones one stage on copy the last step's values of later rows (a forward pass over
        // `A`, so each is read before it is overwritten), the others are summed, then the
        // other sides not stepped on take the negated values of the sides they mirror.
        if step_on && !same {
            for &(to, from, len) in &self.step_on_runs {
                let (to, from) = (to as usize, from as usize);
                d.a_nz.copy_within(from..from + len as usize, to);
            }
        }
        // `fixed + o(k+j)` of the last row, which its other side shares
        let mut shared = 0.0;
        for (ri, row) in constraints.rows.iter().enumerate() {
            let spec = constraints.spec(row);
            let j = row.stage;
            let re = &self.rows[ri];
            // copied in the first pass, the last or not at all
            let copied = same || self.mirrors_previous[ri] || (step_on && self.steps_on[ri]);
            if !copied {
                for &(col, nzi) in &re.entries[..re.n_u_entries] {
                    let (col, nzi) = (col as usize, nzi as usize);
                    let s_col = pred.s_col(j, col);
                    let mut v: f64 = re.coeffs.iter().map(|&(i, c)| c * s_col[i]).sum();
                    if col >= NU * j && col < NU * (j + 1) {
                        v += spec.du[col - NU * j];
                    }
                    d.a_nz[nzi] = row.sign * v;
                }
            }
            if !self.mirrors_previous[ri] {
                let f = pred.f(j);
                let fixed: f64 = re.coeffs.iter().map(|&(i, c)| c * f[i]).sum();
                shared = fixed + constraints.offset(row, reference, k);
            }
            d.b[ri] = constraints.bound(row) - row.sign * shared;
        }
        if !same {
            let k = if step_on {
                self.mirrors_not_on
            } else {
                self.mirror_to.len()
            };
            for (&to, &from) in self.mirror_to[..k].iter().zip(&self.mirror_from[..k]) {
                d.a_nz[to as usize] = -d.a_nz[from as usize];
            }
        }
    }
}

/// `i` in four bytes: every column and entry index of a condensed problem is below 2³² for a
/// horizon up to `MAX_HORIZON` (the config refuses longer ones), so this never saturates.
fn index32(i: usize) -> u32 {
    u32::try_from(i).unwrap_or(u32::MAX)
}
