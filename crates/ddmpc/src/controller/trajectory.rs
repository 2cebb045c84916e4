//! The path in force and the reference along it: replacing the trajectory between two steps,
//! and the reference, reference state and feed-forward at any step.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use alloc::sync::Arc;

use super::{steps_of, Controller};
use crate::error::{Error, Result};
use crate::limits::MAX_SAMPLES;
use crate::reference::robot::Reference;
use crate::reference::trajectory::Trajectory;

impl Controller {
    /// Follows `trajectory` from step `k_start` on, without rebuilding anything: the solver,
    /// the previous input and the memory of the last steps stay, so the next step's input
    /// change is bounded as on any other step (`max_du` included). `k_start` must not precede
    /// the next step (`last k + 1`; any step after construction or [`Self::reset`]); steps
    /// before `k_start` keep following the old path. Time stays the controller's: the new
    /// trajectory is evaluated at `t = k·T`. The dynamic reference continues from the old
    /// path's state at `k_start − 1`. On an error (the new path stops or turns too fast where
    /// its first horizon reads it, ends before `k_start`, or `k_start` goes back in time) the
    /// old path stays in force.
    pub fn set_trajectory(&mut self, trajectory: &dyn Trajectory, k_start: usize) -> Result<()> {
        let n_steps = steps_of(trajectory, self.config.T)?;
        if k_start >= n_steps {
            return Err(Error::invalid(
                "k_start",
                k_start,
                &format!(
                    "starts after the trajectory's end (duration {} s: steps 0..{n_steps})",
                    trajectory.duration_s()
                ),
            ));
        }
        if let Some(m) = self.last {
            if k_start <= m.k {
                return Err(Error::invalid(
                    "k_start",
                    k_start,
                    &format!(
                        "goes back in time: step {} was taken, so the new path can start at step {} at the earliest",
                        m.k,
                        m.k + 1
                    ),
                ));
            }
        }
        let next = self.last.map_or(k_start, |m| m.k + 1);
        let own: Arc<dyn Trajectory> = Arc::from(trajectory.clone_box());
        self.window.replace(own, k_start, next)?;
        self.n_steps = n_steps;
        Ok(())
    }

    /// The reference of the window the last step read: samples `k−1..=k+N` (after
    /// construction, `0..=N`). For other samples use [`Self::sample_reference`].
    pub fn reference(&self) -> &Reference {
        self.window.reference()
    }

    /// The reference at samples `first..end` of the paths in force, computed afresh by the
    /// same recursion as the window (exactly the same numbers when `first` is within
    /// `memory` samples of the path's start, else equal to rounding; see the window's notes).
    /// Allocates O(end − first).
    pub fn sample_reference(&self, first: usize, end: usize) -> Result<Reference> {
        self.sample_reference_with(first, end, &mut || false)
    }

    /// [`Self::sample_reference`], calling `interrupted` about every
    /// [`crate::INTERRUPT_CHECK_INTERVAL`]: when it returns true the computation stops with
    /// [`Error::Interrupted`]. A range of more than [`crate::MAX_SAMPLES`] is refused (as
    /// `stop`) before anything is allocated.
    pub fn sample_reference_with(
        &self,
        first: usize,
        end: usize,
        interrupted: &mut dyn FnMut() -> bool,
    ) -> Result<Reference> {
        if end > first && end - first > MAX_SAMPLES {
            return Err(Error::invalid(
                "stop",
                end,
                &format!(
                    "the range from start = {first} holds {} samples, more than the limit \
                     MAX_SAMPLES = {MAX_SAMPLES}",
                    end - first
                ),
            ));
        }
        self.window.sample(first, end, interrupted)
    }

    /// The reference robot's state `[i_L, i_R, ω_L, ω_R, x, y, α]` at step `k`.
    pub fn reference_state(&self, k: usize) -> Result<[f64; 7]> {
        self.check_k(k)?;
        let own;
        let r = if self.reference().contains(k) {
            self.reference()
        } else {
            own = self.sample_reference(k, k + 1)?;
            &own
        };
        let (x, p) = (r.x_d(k), r.pose(k));
        Ok([x[0], x[1], x[2], x[3], p[0], p[1], p[2]])
    }

    /// Feed-forward `u_D,r(k)`.
    pub fn feedforward(&self, k: usize) -> Result<[f64; 2]> {
        self.check_k(k)?;
        let r = self.reference();
        let u = if r.contains(k + 1) && r.contains(k) {
            r.u_d(k)
        } else {
            self.sample_reference(k, k + 2)?.u_d(k)
        };
        Ok([u[0], u[1]])
    }
}
