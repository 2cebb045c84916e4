//! One step of the estimator: the prediction from the last step's estimate, the gate on the
//! innovations and the update, or a fresh start from the measurement.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use super::{Estimator, FRESH_START_SCALE};
use crate::error::Result;
use crate::reference::robot::{wrap_angle, Reference};
use crate::stages::ltv::LtvModel;

/// Samples a value may be rejected in a row before its gate widens (doubling per sample),
/// and the most doublings: a jump the robot really made (moved by hand, a new position fix)
/// is taken in three samples later, while a gate never wider than 10⁶ times its setting keeps
/// out what no state could produce.
const GATE_PATIENCE: u32 = 2;
const GATE_MAX_DOUBLINGS: u32 = 20;

impl Estimator {
    /// One step at `k` from the measured deviations from the reference `y_dev` (heading
    /// wrapped); `du_prev` is the input deviation applied over the previous sample when step
    /// `k − 1` ran, `None` to start afresh. On error nothing changes.
    pub fn step(
        &mut self,
        k: usize,
        y_dev: &[f64],
        du_prev: Option<[f64; 2]>,
        model: &LtvModel,
        reference: &Reference,
    ) -> Result<()> {
        let nx = self.nx;
        let prior = du_prev.filter(|_| k > 0).and_then(|du| {
            [&self.last, &self.before_last]
                .into_iter()
                .position(|s| s.k == Some(k - 1))
                .map(|i| (i, du))
        });
        match prior {
            Some((i, du)) => {
                let base = if i == 0 {
                    &self.last
                } else {
                    &self.before_last
                };
                self.z.copy_from_slice(base.x.as_slice());
                self.p.copy_from_slice(base.p.as_slice());
                self.load_transition(model, reference, k - 1, du);
                let (a, _) = self.filter_model.stage(model, k - 1);
                self.filter
                    .predict(&mut self.z, &mut self.p, a, &self.b_d, &self.w);
                for (row, &s) in self.measured_states.iter().enumerate() {
                    self.e[row] = y_dev[row] - self.z[s];
                }
                self.e[self.heading] = wrap_angle(self.e[self.heading]);
                self.fresh_start_rejected = false;
                self.load_measurement_noise(reference, k);
                self.gate_innovation(i);
                self.filter
                    .update(&mut self.z, &mut self.p, &mut self.e, &self.skip)?;
                if i == 0 {
                    std::mem::swap(&mut self.last, &mut self.before_last);
                }
                // the prior is now `before_last`: its levels, one up where rejected
                for ((level, &prior), &skipped) in self
                    .last
                    .gate_level
                    .iter_mut()
                    .zip(&self.before_last.gate_level)
                    .zip(&self.skip)
                {
                    *level = if skipped {
                        prior.saturating_add(1)
                    } else {
                        prior.saturating_sub(1)
                    };
                }
                self.last.rejected.copy_from_slice(&self.skip);
            }
            None => {
                self.z.fill(0.0);
                self.p.copy_from_slice(self.p0.as_slice());
                // a second fresh start in a row takes what it is given: the robot is there
                let gate = self.gate.filter(|_| !self.fresh_start_rejected);
                for (row, &s) in self.measured_states.iter().enumerate() {
                    // NaN is rejected too
                    let implausible = gate.is_some_and(|g| {
                        let v = y_dev[row].abs();
                        v.is_nan() || v > g * self.fresh_start_scale(s)
                    });
                    self.skip[row] = implausible;
                    self.last.gate_level[row] = 0;
                    // a rejected value stays at the reference's
                    if !implausible {
                        self.z[s] = y_dev[row];
                    }
                }
                self.fresh_start_rejected = self.skip.iter().any(|&r| r);
                if self.pose_offset > 4 {
                    // the paper model's delayed velocity: assume it held over the last sample
                    let v = self.c_d * nalgebra::Vector4::from_column_slice(&self.z[..4]);
                    self.z[4] = v[0];
                    self.z[5] = v[1];
                }
                self.last.rejected.copy_from_slice(&self.skip);
                self.before_last.k = None;
            }
        }
        // after a rejected fresh start the next step starts afresh too, from its own values
        self.last.k = Some(k).filter(|_| !self.fresh_start_rejected);
        self.last.x.copy_from_slice(&self.z);
        self.last.p.copy_from_slice(&self.p);
        // B_d(k+j) d̂ along the horizon
        let nd = self.disturbances.len();
        for j in 0..self.horizon {
            let out = &mut self.extra_affine[j * nx..(j + 1) * nx];
            out.fill(0.0);
            if nd == 0 {
                continue;
            }
            self.disturbances
                .fill(model, reference, k + j, &mut self.b_d);
            for (col, &d) in self.z[nx..].iter().enumerate() {
                for (o, &b) in out.iter_mut().zip(&self.b_d[col * nx..(col + 1) * nx]) {
                    *o += b * d;
                }
            }
        }
        Ok(())
    }

    /// [`FRESH_START_SCALE`] of state `s`.
    fn fresh_start_scale(&self, s: usize) -> f64 {
        match s {
            0 | 1 => FRESH_START_SCALE[0],
            2 | 3 => FRESH_START_SCALE[1],
            s if s == self.pose_offset + 2 => FRESH_START_SCALE[3],
            _ => FRESH_START_SCALE[2],
        }
    }

    /// Sets `skip` from the normalised innovations against the gate, widened by the prior's
    /// gate level (`last` for `prior == 0`, else `before_last`).
    fn gate_innovation(&mut self, prior: usize) {
        let Some(gate) = self.gate else {
            return;
        };
        let levels = if prior == 0 {
            &self.last.gate_level
        } else {
            &self.before_last.gate_level
        };
        self.filter
            .normalised_innovation(&self.p, &self.e, &mut self.nis);
        for (row, (&nis, &level)) in self.nis.iter().zip(levels).enumerate() {
            let doublings = level.saturating_sub(GATE_PATIENCE).min(GATE_MAX_DOUBLINGS);
            // NaN is rejected too
            let skip = nis.is_nan() || nis > gate * f64::from(1u32 << doublings);
            self.skip[row] = skip;
        }
    }
}
