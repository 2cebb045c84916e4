//! The dual iteration of Goldfarb and Idnani (1983), section 3, on the scaled problem.
//!
//! Constraint `c = 2·row + side` reads `n_cᵀ x ≥ b_c` with `n_c = a_row`, `b_c = lower_row`
//! for the lower side and `n_c = −a_row`, `b_c = −upper_row` for the upper side. Stationarity
//! of the iterate is `H x + q = Σ u_c n_c` over the active constraints.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use super::rows::sparse_dot;
use super::{
    ActiveRow, ActiveSetOutcome, ActiveSetQp, ActiveSetStatus, Side, AT_LOWER, AT_UPPER, EQUALITY,
    INACTIVE,
};
use crate::clock::Deadline;

#[inline]
fn row_of(c: usize) -> usize {
    c >> 1
}

#[inline]
fn is_upper(c: usize) -> bool {
    c & 1 == 1
}

#[inline]
fn sign(c: usize) -> f64 {
    if is_upper(c) {
        -1.0
    } else {
        1.0
    }
}

impl ActiveSetQp {
    /// `a_rowᵀ x` on the scaled rows.
    #[inline]
    fn row_dot(&self, row: usize) -> f64 {
        let (s, e) = (self.row_start[row], self.row_start[row + 1]);
        sparse_dot(&self.row_cols[s..e], &self.row_vals[s..e], &self.x)
    }

    #[inline]
    fn bound(&self, c: usize) -> f64 {
        let row = row_of(c);
        if is_upper(c) {
            -self.upper[row]
        } else {
            self.lower[row]
        }
    }

    /// Whether the deadline of [`ActiveSetQp::set_deadline`] has passed.
    #[inline]
    pub(crate) fn past_deadline(&self) -> bool {
        self.deadline.as_ref().is_some_and(Deadline::passed)
    }

    /// Projects `n_c` for the factor's next direction or addition.
    fn project(&mut self, c: usize) {
        let row = row_of(c);
        let (s, e) = (self.row_start[row], self.row_start[row + 1]);
        self.factor
            .project(&self.row_cols[s..e], &self.row_vals[s..e], sign(c));
    }

    /// Whether the projected normal lies outside the span of the active normals (never with
    /// `n` active: what is left of it then is rounding, and the factor has no column for it).
    fn independent(&self) -> (bool, f64) {
        let (v2_norm_sq, v_norm_sq) = self.factor.projected_norms_sq();
        let tol = self.settings.dependence_tolerance;
        let room = self.factor.nact() < self.n;
        (
            room && v2_norm_sq > tol * tol * v_norm_sq && v2_norm_sq > 0.0,
            v2_norm_sq,
        )
    }

    /// `x` and `u` straight from the factorisation (`Factor::minimiser`).
    fn refresh(&mut self) {
        let nact = self.factor.nact();
        for k in 0..nact {
            self.active_bounds[k] = self.bound(self.active[k]);
        }
        self.factor.minimiser(
            &self.q_scaled,
            &mut self.active_bounds,
            &mut self.x,
            &mut self.u,
        );
    }

    /// Makes constraint `c` active if it is independent of the active ones, with row state
    /// `state`; otherwise leaves its row inactive. Returns whether it was added.
    fn try_activate(&mut self, c: usize, state: u8) -> bool {
        self.project(c);
        if self.independent().0 {
            let nact = self.factor.nact();
            self.factor.add();
            self.active[nact] = c;
            self.row_state[row_of(c)] = state;
            true
        } else {
            self.row_state[row_of(c)] = INACTIVE;
            false
        }
    }

    /// Factorises the active constraints again from `L` (leaving out any that became
    /// dependent on the ones before them) and recomputes the iterate.
    fn rebuild(&mut self) {
        let len = self.factor.nact();
        self.factor.reset();
        for pos in 0..len {
            let c = self.active[pos];
            let state = self.row_state[row_of(c)];
            self.try_activate(c, state);
        }
        self.refresh();
    }

    /// Removes the active constraint at `pos` from the factorisation and the lists.
    fn remove_at(&mut self, pos: usize) {
        let nact = self.factor.nact();
        self.row_state[row_of(self.active[pos])] = INACTIVE;
        self.factor.remove(pos);
        self.active.copy_within(pos + 1..nact, pos);
        self.u.copy_within(pos + 1..nact, pos);
    }

    /// Drops the most negative inequality multiplier until none is below the tolerance;
    /// returns how many were dropped, or, as the error, how many when the deadline stopped
    /// the drops with a negative multiplier left (the iterate is then not verified).
    fn drop_negative(&mut self) -> Result<usize, usize> {
        let mut dropped = 0;
        loop {
            let nact = self.factor.nact();
            let mut largest: f64 = 1.0;
            let mut worst: Option<(usize, f64)> = None;
            for k in 0..nact {
                largest = largest.max(self.u[k].abs());
                if self.row_state[row_of(self.active[k])] == EQUALITY {
                    continue;
                }
                if worst.is_none_or(|(_, v)| self.u[k] < v) {
                    worst = Some((k, self.u[k]));
                }
            }
            match worst {
                Some((k, v)) if v < -self.settings.dual_tolerance * largest => {
                    // Each drop is an O(n²) update and a warm start far from this step's
                    // set can drop many: from the second on, each waits for the deadline.
                    if dropped > 0 && self.past_deadline() {
                        return Err(dropped);
                    }
                    self.remove_at(k);
                    self.refresh();
                    dropped += 1;
                }
                _ => return Ok(dropped),
            }
        }
    }

    /// The inactive constraint with the largest scaled violation above the tolerance
    /// (the lowest index among equals), and the largest scaled violation of any inactive
    /// constraint (−∞ if none has a finite bound).
    pub(super) fn most_violated(&self) -> (Option<usize>, f64) {
        let mut top = f64::NEG_INFINITY;
        let mut found = None;
        for i in 0..self.m {
            if self.row_state[i] != INACTIVE {
                continue;
            }
            let s = self.row_dot(i);
            let (lo, up) = (self.lower[i], self.upper[i]);
            if lo > f64::NEG_INFINITY {
                let v = (lo - s) * self.lower_weight[i];
                if v > top {
                    top = v;
                    found = Some(2 * i);
                }
            }
            if up < f64::INFINITY {
                let v = (s - up) * self.upper_weight[i];
                if v > top {
                    top = v;
                    found = Some(2 * i + 1);
                }
            }
        }
        (found.filter(|_| top > self.settings.primal_tolerance), top)
    }

    /// Whether moving the iterate from `before` to `x` keeps every inactive constraint's
    /// scaled violation within half the tolerance, given `top`, the largest before the move:
    /// a row's violation `(l − a·z) / (‖a‖ + |l|)` changes by at most `‖a‖ ‖Δz‖ / (‖a‖ + |l|)
    /// ≤ ‖Δz‖`, `Δz = D Δx` (the rows' norms are of the unscaled rows). A non-finite move
    /// is never within.
    pub(super) fn moved_within(&self, before: &[f64], top: f64) -> bool {
        let dz2: f64 = self
            .x
            .iter()
            .zip(before)
            .zip(&self.scale)
            .map(|((&x, &b), &d)| ((x - b) * d) * ((x - b) * d))
            .sum();
        top + dz2.sqrt() <= 0.5 * self.settings.primal_tolerance
    }

    /// Scales the gradient, warm-starts and iterates; the parts are already checked and the
    /// rows loaded.
    pub(super) fn run(&mut self, warm_start: &[ActiveRow]) -> ActiveSetOutcome {
        for ((qs, &qi), &s) in self.q_scaled.iter_mut().zip(&self.q).zip(&self.scale) {
            *qs = qi * s;
        }
        self.warm_start_tried = false;
        if !self.rows_feasible {
            return self.finish(ActiveSetStatus::Infeasible, 0);
        }
        // Equalities first (never dropped), then the warm start; each kept only if it is
        // independent of those before it, so any list fits the n columns of the factor.
        self.factor.reset();
        for i in 0..self.m {
            if self.row_state[i] == EQUALITY {
                self.try_activate(2 * i, EQUALITY);
            }
        }
        for wr in warm_start {
            // Each activation is an O(n²) update: a long warm start can outlast the deadline
            // before the first iteration.
            if self.past_deadline() {
                self.refresh();
                return self.finish(ActiveSetStatus::MaxTime, 0);
            }
            let (row, upper_side) = (wr.row, wr.side == Side::Upper);
            if row >= self.m || self.row_state[row] != INACTIVE {
                continue;
            }
            let bound = if upper_side {
                self.upper[row]
            } else {
                self.lower[row]
            };
            if bound.is_finite() {
                let state = if upper_side { AT_UPPER } else { AT_LOWER };
                self.try_activate(2 * row + usize::from(upper_side), state);
            }
        }
        self.warm_start_tried = true;
        self.refresh();
        // Drops the deadline stopped leave the iterate unverified. Finished drops leave the
        // one scan for a violated row, which certifies the optimum or meets the deadline.
        if self.drop_negative().is_err() {
            return self.finish(ActiveSetStatus::MaxTime, 0);
        }
        self.iterate()
    }

    /// The main loop: add the most violated constraint, dropping blocking ones on the way.
    fn iterate(&mut self) -> ActiveSetOutcome {
        let max_iter = self.settings.max_iterations;
        let refactor_every = self.settings.refactor_every;
        let mut iter = 0;
        let mut next_refactor = refactor_every;
        // Whether x and u come straight from the factorisation with no negative multiplier;
        // the warm start leaves them so.
        let mut verified = true;
        loop {
            if refactor_every > 0 && iter >= next_refactor {
                self.rebuild();
                if self.drop_negative().is_err() {
                    return self.finish(ActiveSetStatus::MaxTime, iter);
                }
                verified = true;
                next_refactor = iter + refactor_every;
            }
            let (violated, top) = self.most_violated();
            let Some(c) = violated else {
                if !self.x.iter().all(|v| v.is_finite()) {
                    return self.finish(ActiveSetStatus::NumericalError, iter);
                }
                if verified {
                    return self.finish(ActiveSetStatus::Solved, iter);
                }
                // Accept only what the factorisation itself gives, not the updated iterate.
                // When the refresh moves the updated one too little to make any row
                // violated, that is certified without scanning the rows again.
                self.x_before_refresh.copy_from_slice(&self.x);
                self.refresh();
                verified = self.drop_negative() == Ok(0);
                let within = verified && self.moved_within(&self.x_before_refresh, top);
                if within {
                    return self.finish(ActiveSetStatus::Solved, iter);
                }
                continue;
            };
            verified = false;
            let row = row_of(c);
            let mut u_new = 0.0;
            loop {
                if iter >= max_iter {
                    return self.finish(ActiveSetStatus::MaxIterations, iter);
                }
                if self.past_deadline() {
                    return self.finish(ActiveSetStatus::MaxTime, iter);
                }
                iter += 1;
                self.project(c);
                self.factor
                    .directions(&mut self.primal_dir, &mut self.dual_dir);
                let (independent, z_dot_n) = self.independent();
                let nact = self.factor.nact();
                // Largest step the active multipliers allow (ties: lowest position).
                let r_max = self.dual_dir[..nact]
                    .iter()
                    .fold(0.0_f64, |m, v| m.max(v.abs()));
                let mut t_dual = f64::INFINITY;
                let mut blocking = None;
                for k in 0..nact {
                    if self.row_state[row_of(self.active[k])] == EQUALITY {
                        continue;
                    }
                    if self.dual_dir[k] > 1e-13 * r_max {
                        let t = self.u[k].max(0.0) / self.dual_dir[k];
                        if t < t_dual {
                            t_dual = t;
                            blocking = Some(k);
                        }
                    }
                }
                if !independent && blocking.is_none() {
                    return self.finish(ActiveSetStatus::Infeasible, iter);
                }
                // Full step: the primal step that makes constraint c active.
                let t_primal = if independent {
                    let slack = sign(c) * self.row_dot(row) - self.bound(c);
                    (-slack / z_dot_n).max(0.0)
                } else {
                    f64::INFINITY
                };
                let t = t_dual.min(t_primal);
                if independent {
                    for (xi, &zi) in self.x.iter_mut().zip(&self.primal_dir) {
                        *xi += t * zi;
                    }
                }
                for k in 0..nact {
                    self.u[k] -= t * self.dual_dir[k];
                }
                u_new += t;
                match blocking {
                    Some(k) if t_dual < t_primal => {
                        self.u[k] = 0.0;
                        self.remove_at(k);
                    }
                    _ => {
                        self.factor.add();
                        self.active[nact] = c;
                        self.u[nact] = u_new;
                        self.row_state[row] = if is_upper(c) { AT_UPPER } else { AT_LOWER };
                        break;
                    }
                }
            }
        }
    }

    /// Writes the outputs of the iterate and builds the outcome, and leaves the loaded rows'
    /// states as loading set them, so the next solve may reuse the rows.
    fn finish(&mut self, status: ActiveSetStatus, iterations: usize) -> ActiveSetOutcome {
        let out = self.write_outputs(status, iterations);
        for &c in &self.active[..self.factor.nact()] {
            let state = &mut self.row_state[row_of(c)];
            if matches!(*state, AT_LOWER | AT_UPPER) {
                *state = INACTIVE;
            }
        }
        out
    }

    /// Writes the outputs of the iterate and builds the outcome.
    fn write_outputs(&mut self, status: ActiveSetStatus, iterations: usize) -> ActiveSetOutcome {
        let m = self.m;
        self.solved_m = m;
        let finite = self.x.iter().all(|v| v.is_finite())
            && self.u[..self.factor.nact()].iter().all(|v| v.is_finite());
        let status = if finite || status == ActiveSetStatus::Infeasible {
            status
        } else {
            ActiveSetStatus::NumericalError
        };
        self.multipliers[..m].iter_mut().for_each(|v| *v = 0.0);
        self.active_rows.clear();
        if !finite {
            self.solution.iter_mut().for_each(|v| *v = 0.0);
            return ActiveSetOutcome {
                status,
                iterations,
                objective: f64::INFINITY,
            };
        }
        for ((s, &x), &d) in self.solution.iter_mut().zip(&self.x).zip(&self.scale) {
            *s = x * d;
        }
        if matches!(
            status,
            ActiveSetStatus::Solved | ActiveSetStatus::MaxIterations | ActiveSetStatus::MaxTime
        ) {
            for k in 0..self.factor.nact() {
                let c = self.active[k];
                let row = row_of(c);
                let y = match self.row_state[row] {
                    EQUALITY => -self.u[k],
                    AT_UPPER => self.u[k].max(0.0),
                    _ => -self.u[k].max(0.0),
                };
                self.multipliers[row] = y;
                let side = if y > 0.0 || (y == 0.0 && is_upper(c)) {
                    Side::Upper
                } else {
                    Side::Lower
                };
                self.active_rows.push(ActiveRow { row, side });
            }
        }
        let mut objective = f64::INFINITY;
        if status != ActiveSetStatus::Infeasible {
            let quad = self.factor.half_quadratic(&self.x);
            let lin: f64 = self.q_scaled.iter().zip(&self.x).map(|(a, b)| a * b).sum();
            objective = quad + lin;
        }
        // Finite data whose optimum overflows (|z| ~ 1e300).
        let status = if !objective.is_finite() && status != ActiveSetStatus::Infeasible {
            objective = f64::INFINITY;
            ActiveSetStatus::NumericalError
        } else {
            status
        };
        ActiveSetOutcome {
            status,
            iterations,
            objective,
        }
    }
}
