//! The real-time controller: solver built once in `new`; `step` moves the rolling window of
//! reference and stage models to its sample, measures the deviation, fills the prediction and
//! the QP in place and solves. `set_trajectory` replaces the path between two steps.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use alloc::sync::Arc;

use nalgebra::Vector4;

use crate::clock::{default_clock, Clock};
use crate::config::{Measured, ModelKind, MpcConfig};
use crate::error::{Error, Result};
use crate::estimation::disturbance::DisturbanceModel;
use crate::estimation::{default_disturbances, Estimate, Estimator};
use crate::limits::MAX_SAMPLES;
use crate::model::discretize::DiscreteModel;
use crate::model::dynamics::{dynamics_matrices, load_torque_matrix};
use crate::model::params::RobotParams;
use crate::problem::constraints::ConstraintSet;
use crate::problem::StepData;
use crate::reference::robot::{wrap_angle, Reference};
use crate::reference::trajectory::Trajectory;
use crate::solvers::riccati::RiccatiPath;
use crate::solvers::{QpSolution, QpSolver, SolvePath, StepStatus};
use crate::stages::ltv::{LtvModel, NU};
use crate::stages::window::{Parts, Window};

/// Length of the measured state `[i_L, i_R, ω_L, ω_R, x, y, α]`.
pub const STATE_LEN: usize = 7;

/// Result of one control step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutput {
    /// Applied input `[u_L, u_R]` (fractions of `U0`), always within `[u_min, u_max]`.
    pub u: [f64; 2],
    /// How the solve went; on a fallback the clamped feed-forward is applied.
    pub status: StepStatus,
    /// Iterations of the QP solver: 0 when the Riccati recursion gave the input; the active
    /// set counts its changes, the warm-start rows it dropped included.
    pub iterations: u32,
    /// Wall time of the QP data update and solve \[µs\].
    pub solve_time_us: f64,
    /// Wall time of the whole step \[µs\].
    pub step_time_us: f64,
    /// Which solver produced the input.
    pub path: SolvePath,
    /// The solver's error behind a [`StepStatus::SolverError`] fallback.
    pub error: Option<Error>,
    /// The state and disturbances the estimator holds after this step (`None` without one).
    pub estimate: Option<Estimate>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Memory {
    k: usize,
    /// Applied absolute input; its deviation `ū(k) = u(k) − u_r(k)` is taken from the window,
    /// so that it follows a replaced path's `u_r(k)`.
    u: [f64; 2],
    /// Velocity deviation `C_D x_D(k) − [v_r, ω_r](k)`.
    vel_dev: [f64; 2],
}

/// Constrained LTV-MPC for one robot, configuration and trajectory.
#[derive(Debug)]
pub struct Controller {
    params: RobotParams,
    config: MpcConfig,
    discrete: DiscreteModel,
    window: Window,
    constraints: ConstraintSet,
    solver: QpSolver,
    /// Set when `config.fast_path` and the solver does not find the unconstrained optimum
    /// itself first ([`crate::Solver::tries_active_set_first`]).
    fast: Option<RiccatiPath>,
    /// Set when `offset_free` or the state is not fully measured.
    estimator: Option<Estimator>,
    n_steps: usize,
    xp0: Vec<f64>,
    last: Option<Memory>,
    before_last: Option<Memory>,
    /// What the step times and the time limit are read on.
    clock: Arc<dyn Clock>,
}

impl Controller {
    /// Validates everything, computes the reference and stage models of the first horizon and
    /// builds the resident solver; the cost does not depend on the trajectory's duration. The
    /// controller keeps its own copy of the trajectory.
    pub fn new(
        params: RobotParams,
        config: MpcConfig,
        trajectory: &dyn Trajectory,
    ) -> Result<Self> {
        params.validate()?;
        config.validate()?;
        let t_s = config.T;
        let n_steps = steps_of(trajectory, t_s)?;
        let Parts {
            continuous,
            discrete,
            inversion,
            builder,
        } = Parts::new(&params, &config)?;
        let own: Arc<dyn Trajectory> = Arc::from(trajectory.clone_box());
        let mut window = Window::new(inversion, builder, config.N, t_s, own);
        window.prepare(0)?;
        let model = window.model();
        let constraints = ConstraintSet::new(&config, model, &continuous)?;
        // up to a measured horizon the active set's first iterate is the cheaper fast path
        let fast = (config.fast_path && !config.solver.tries_active_set_first(config.N))
            .then(|| RiccatiPath::new(&config, model));
        let solver = QpSolver::new(&config, model, &constraints, window.reference())?;
        let estimator = if config.offset_free || config.measured != Measured::Full {
            let kinds = default_disturbances(config.offset_free, config.measured);
            Some(Self::estimator(
                &config,
                &params,
                model,
                window.reference(),
                kinds,
            )?)
        } else {
            None
        };
        let xp0 = vec![0.0; model.np()];
        Ok(Self {
            params,
            config,
            discrete,
            window,
            constraints,
            solver,
            fast,
            estimator,
            n_steps,
            xp0,
            last: None,
            before_last: None,
            clock: default_clock(),
        })
    }

    /// Reads the step times and the active set's `time_limit` on `clock` from now on (without
    /// `std` a controller has none: its times read 0 and no time limit fires).
    pub fn set_clock(&mut self, clock: Arc<dyn Clock>) {
        self.solver.set_clock(Arc::clone(&clock));
        self.clock = clock;
    }

    /// The estimator for the given disturbances on this controller's stage models; fails when
    /// they cannot be offset-free (the rank condition, see the estimation module).
    pub(crate) fn estimator(
        config: &MpcConfig,
        params: &RobotParams,
        model: &LtvModel,
        reference: &Reference,
        kinds: Vec<crate::estimation::disturbance::Disturbance>,
    ) -> Result<Estimator> {
        let continuous = dynamics_matrices(params)?;
        let torque = load_torque_matrix(&continuous, params);
        let mut ab = nalgebra::DMatrix::zeros(4, 4);
        ab.view_mut((0, 0), (4, 2)).copy_from(&continuous.b);
        ab.view_mut((0, 2), (4, 2)).copy_from(&torque);
        let a = nalgebra::DMatrix::from_column_slice(4, 4, continuous.a.as_slice());
        let (_, g) = crate::model::discretize::zoh(&a, &ab, config.T)?;
        let torque_d = nalgebra::Matrix4x2::from_column_slice(&g.as_slice()[8..]);
        let dm = DisturbanceModel::new(kinds, torque_d);
        Estimator::new(config, model, reference, continuous.c, dm)
    }

    /// The estimator, when the configuration runs one.
    pub(crate) fn state_estimator(&self) -> Option<&Estimator> {
        self.estimator.as_ref()
    }

    pub(crate) fn state_estimator_mut(&mut self) -> Option<&mut Estimator> {
        self.estimator.as_mut()
    }

    /// Length of the measurement vector `step` takes (`measured`: 7 or 5).
    pub fn measurement_len(&self) -> usize {
        self.config.measured.count()
    }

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

    /// Number of control steps `k = 0..n_steps()` of the path in force; `usize::MAX` for a
    /// trajectory without end.
    pub fn n_steps(&self) -> usize {
        self.n_steps
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &MpcConfig {
        &self.config
    }

    /// The robot it was built for.
    pub fn params(&self) -> &RobotParams {
        &self.params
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

    pub(crate) fn model(&self) -> &LtvModel {
        self.window.model()
    }

    pub(crate) fn constraints(&self) -> &ConstraintSet {
        &self.constraints
    }

    pub(crate) fn solver(&self) -> &QpSolver {
        &self.solver
    }

    /// The incremental state `x_p(k)` measured by the last step.
    pub(crate) fn measured_xp(&self) -> &[f64] {
        &self.xp0
    }

    /// Forgets the previous step (the next step assumes it follows the feed-forward) and,
    /// as [`Self::new`] does, prepares the first step the controller can take
    /// ([`Self::prepare`]), so a loop that resets before it starts does not rebuild its
    /// first horizon inside its first step. A loop that resets and goes on elsewhere pays
    /// that rebuild in its next step instead, as after any jump. Should the preparation fail
    /// (a replaced path that stops ahead), the step reports the error.
    pub fn reset(&mut self) {
        self.last = None;
        self.before_last = None;
        if let Some(e) = self.estimator.as_mut() {
            e.reset();
        }
        self.prepare(self.window.first_step()).ok();
    }

    /// Builds ahead what step `k` computes without its measurement: the reference and stage
    /// models of its horizon, for the condensed forms the prediction matrix `S` and the
    /// Hessian, and for the active set the Hessian's factor. A loop that calls it for `k + 1` once step `k` has returned its input (the
    /// preparation phase of a real-time iteration) leaves step `k + 1` the measured part
    /// alone: its result is the same bit for bit, prepared or not. Preparing a step that is
    /// not taken next changes the next step's result by rounding at most (from a horizon of
    /// 6 the active set slides the last step's factor one stage on; after an unused
    /// preparation the step factors afresh). Allocation-free.
    /// On an error (`k` out of range, a path that stops or turns too fast ahead) nothing the
    /// next step relies on is lost: it rebuilds what it needs.
    pub fn prepare(&mut self, k: usize) -> Result<()> {
        self.check_k(k)?;
        self.window.prepare(k)?;
        let data = StepData {
            model: self.window.model(),
            constraints: &self.constraints,
            reference: self.window.reference(),
            k,
            xp0: &self.xp0,
            extra_affine: self.estimator.as_ref().map_or(&[], |e| e.extra_affine()),
        };
        self.solver.prepare(&data);
        Ok(())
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

    fn check_k(&self, k: usize) -> Result<()> {
        if k >= self.n_steps {
            return Err(Error::invalid(
                "k",
                k,
                &format!("past the end of the reference (steps 0..{})", self.n_steps),
            ));
        }
        let first = self.window.first_step();
        if k < first {
            return Err(Error::invalid(
                "k",
                k,
                &format!("precedes the oldest path kept, which starts at step {first}"),
            ));
        }
        Ok(())
    }

    /// One control step at sample `k` from the measured state `[i_L, i_R, ω_L, ω_R, x, y, α]`.
    /// On invalid input the controller is unchanged.
    pub fn step(&mut self, k: usize, y: &[f64]) -> Result<StepOutput> {
        let start = self.clock.now_s();
        self.check_k(k)?;
        let measured = self.config.measured;
        let idx = measured.plant_indices();
        if y.len() != idx.len() {
            let expected = match measured {
                Measured::Full => idx.len().to_string(),
                _ => format!("{} (measured = \"{}\")", idx.len(), measured.as_str()),
            };
            return Err(Error::shape("state", expected, y.len()));
        }
        const NAMES: [&str; STATE_LEN] = ["iL", "iR", "wL", "wR", "x", "y", "alpha"];
        for (pos, (&i, &v)) in idx.iter().zip(y).enumerate() {
            if !v.is_finite() {
                return Err(Error::invalid(
                    &format!("state[{pos}] ({})", NAMES[i]),
                    v,
                    "must be finite",
                ));
            }
        }
        self.window.prepare(k)?;
        let reference = self.window.reference();
        // A repeated k re-uses the memory that step k saw, so the answer is the same.
        let prev = match (self.last, self.before_last) {
            (Some(m), _) if m.k + 1 == k => Some(m),
            (Some(m), b) if m.k == k => b.filter(|b| b.k + 1 == k),
            _ => None,
        }
        .filter(|m| reference.contains(m.k));
        let xr = reference.x_d(k);
        let pose_r = reference.pose(k);
        // deviations from the reference of the measured values, heading wrapped
        let mut y_dev = [0.0; STATE_LEN];
        for (o, (&i, &v)) in y_dev.iter_mut().zip(idx.iter().zip(y)) {
            *o = match i {
                0..=3 => v - xr[i],
                6 => wrap_angle(v - pose_r[2]),
                _ => v - pose_r[i - 4],
            };
        }
        let du_prev = prev.map_or([0.0; 2], |m| {
            let u_r = reference.u_d(m.k);
            [m.u[0] - u_r[0], m.u[1] - u_r[1]]
        });
        let model = self.window.model();
        let (nx, po) = (model.nx, model.pose_offset);
        let xp = &mut self.xp0;
        let vel_dev_now;
        if let Some(est) = self.estimator.as_mut() {
            est.step(
                k,
                &y_dev[..idx.len()],
                prev.map(|_| du_prev),
                model,
                reference,
            )?;
            xp[..nx].copy_from_slice(est.state_deviation());
            let v = self.discrete.c_d * Vector4::from_column_slice(&xp[..4]);
            vel_dev_now = [v[0], v[1]];
        } else {
            xp[..4].copy_from_slice(&y_dev[..4]);
            let x_d = Vector4::new(y[0], y[1], y[2], y[3]);
            let y_now = self.discrete.c_d * x_d;
            vel_dev_now = [y_now[0] - reference.v(k), y_now[1] - reference.omega(k)];
            if model.kind == ModelKind::Paper {
                // ū_K(k) = C_D x_D(k−1) − [v_r, ω_r](k−1): the paper's one-step velocity delay.
                let vd = prev.map_or(vel_dev_now, |m| m.vel_dev);
                xp[4] = vd[0];
                xp[5] = vd[1];
            }
            xp[po..po + 3].copy_from_slice(&y_dev[4..7]);
        }
        xp[nx] = du_prev[0];
        xp[nx + 1] = du_prev[1];

        let t_solve;
        let t_fast = self.clock.now_s();
        let data = StepData {
            model,
            constraints: &self.constraints,
            reference,
            k,
            xp0: &self.xp0,
            extra_affine: self.estimator.as_ref().map_or(&[], |e| e.extra_affine()),
        };
        let fast = match self.fast.as_mut() {
            Some(f) if !self.solver.skips_fast_path(k) => f.solve(&data),
            _ => None,
        };
        let path;
        let sol = if let Some(du0) = fast {
            t_solve = t_fast;
            path = SolvePath::Unconstrained;
            Ok(QpSolution {
                status: StepStatus::Solved,
                iterations: 0,
                du0,
            })
        } else {
            self.solver.fill(&data);
            t_solve = self.clock.now_s();
            let sol = self.solver.solve();
            path = if self.config.fast_path && self.solver.found_unconstrained() {
                SolvePath::Unconstrained
            } else {
                self.solver.path()
            };
            sol
        };
        let solve_time_us = (self.clock.now_s() - t_solve) * 1e6;
        let u_r = reference.u_d(k);
        let prev_u = prev.map(|m| m.u);
        let (status, du0, iterations, error) = match sol {
            Ok(s) => (s.status, s.du0, s.iterations, None),
            Err(e) => (StepStatus::SolverError, [f64::NAN; 2], 0, Some(e)),
        };
        // the fallback feed-forward cancels the estimated voltage offset
        let d_u = self.estimator.as_ref().map_or([0.0; 2], |e| e.voltage());
        let u_ff = [u_r[0] - d_u[0], u_r[1] - d_u[1]];
        let (u, status) = self.choose_input(status, du0, [u_r[0], u_r[1]], u_ff, du_prev, prev_u);
        self.before_last = prev;
        self.last = Some(Memory {
            k,
            u,
            vel_dev: vel_dev_now,
        });
        Ok(StepOutput {
            u,
            status,
            iterations,
            solve_time_us,
            step_time_us: (self.clock.now_s() - start) * 1e6,
            path,
            error,
            estimate: self.estimator.as_ref().map(|e| e.estimate(reference, k)),
        })
    }

    /// The applied input `u_r(k) + ū(k−1) + Δu*(k)` when solved; otherwise the feed-forward.
    /// Either way projected onto the bounds, so it is finite and admissible.
    fn choose_input(
        &self,
        status: StepStatus,
        du0: [f64; 2],
        u_r: [f64; 2],
        u_ff: [f64; 2],
        du_prev: [f64; 2],
        prev_u: Option<[f64; 2]>,
    ) -> ([f64; 2], StepStatus) {
        let mut status = status;
        if status.is_solved() && !(du0[0].is_finite() && du0[1].is_finite()) {
            status = StepStatus::NonFiniteSolution;
        }
        let u = if status.is_solved() {
            [u_r[0] + du_prev[0] + du0[0], u_r[1] + du_prev[1] + du0[1]]
        } else {
            u_ff
        };
        (self.clamp_input(u, prev_u), status)
    }

    /// Projects onto the hard input bounds (and the rate bound around the previous input):
    /// the interior-point solution may sit outside them by the solver tolerance.
    fn clamp_input(&self, u: [f64; 2], prev_u: Option<[f64; 2]>) -> [f64; 2] {
        let mut out = [0.0; NU];
        for i in 0..NU {
            let (mut lo, mut hi) = (self.config.u_min, self.config.u_max);
            if let (Some(d), Some(p)) = (self.config.max_du, prev_u) {
                lo = lo.max(p[i] - d);
                hi = hi.min(p[i] + d);
                if lo > hi {
                    (lo, hi) = (self.config.u_min, self.config.u_max);
                }
            }
            let v = if u[i].is_finite() {
                u[i]
            } else {
                0.5 * (lo + hi)
            };
            out[i] = v.clamp(lo, hi);
        }
        out
    }
}

/// Steps `0..n` of a trajectory's duration at sample time `t_s`; `usize::MAX` without end.
fn steps_of(trajectory: &dyn Trajectory, t_s: f64) -> Result<usize> {
    let duration = trajectory.duration_s();
    if duration.is_nan() || duration <= 0.0 {
        return Err(Error::invalid(
            "trajectory duration",
            duration,
            "must be > 0 (infinite for a trajectory without end)",
        ));
    }
    // saturates to usize::MAX for an infinite (or astronomically long) duration
    Ok(((duration / t_s + 1e-9).floor() + 1.0) as usize)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MpcSettings;
    use crate::reference::trajectory::PaperSCurve;
    use crate::solvers::clarabel::status;
    use clarabel::solver::SolverStatus;

    #[test]
    fn every_solver_status_gives_a_bounded_finite_input() {
        let cfg = MpcConfig::new(MpcSettings {
            u_min: 0.2,
            u_max: 0.7,
            max_du: Some(0.05),
            ..Default::default()
        })
        .unwrap();
        let ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap();
        let all = [
            SolverStatus::Unsolved,
            SolverStatus::Solved,
            SolverStatus::PrimalInfeasible,
            SolverStatus::DualInfeasible,
            SolverStatus::AlmostSolved,
            SolverStatus::AlmostPrimalInfeasible,
            SolverStatus::AlmostDualInfeasible,
            SolverStatus::MaxIterations,
            SolverStatus::MaxTime,
            SolverStatus::NumericalError,
            SolverStatus::InsufficientProgress,
            SolverStatus::CallbackTerminated,
        ];
        for s in all {
            for du0 in [
                [0.01, -0.02],
                [f64::NAN, 0.0],
                [f64::INFINITY, f64::NEG_INFINITY],
                [5.0, -5.0],
            ] {
                for prev in [None, Some([0.6, 0.25])] {
                    let st = status(s);
                    let (u, status) =
                        ctrl.choose_input(st, du0, [0.9, 0.1], [0.9, 0.1], [0.0, 0.0], prev);
                    assert!(
                        u.iter().all(|v| v.is_finite() && (0.2..=0.7).contains(v)),
                        "{s:?} {du0:?}: {u:?}"
                    );
                    if let Some(p) = prev {
                        assert!(
                            (u[0] - p[0]).abs() <= 0.05 + 1e-12
                                && (u[1] - p[1]).abs() <= 0.05 + 1e-12
                        );
                    }
                    if !status.is_solved() {
                        assert!(status.as_str().starts_with("fallback:"));
                        if prev.is_none() {
                            assert_eq!(
                                u,
                                [0.7, 0.2],
                                "{s:?}: the fallback is the clamped feed-forward"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn a_solver_that_refuses_its_data_falls_back_and_says_why() {
        let settings = MpcSettings {
            fast_path: false,
            solver: crate::config::Solver::Clarabel,
            ..Default::default()
        };
        let cfg = MpcConfig::new(settings.clone()).unwrap();
        let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap();
        // a resident solver of another size refuses this controller's data
        let other = MpcConfig::new(MpcSettings { N: 6, ..settings }).unwrap();
        let other = Controller::new(RobotParams::default(), other, &PaperSCurve).unwrap();
        match (&mut ctrl.solver, other.solver) {
            (QpSolver::Condensed { clarabel, .. }, QpSolver::Condensed { clarabel: c6, .. }) => {
                *clarabel = c6
            }
            _ => panic!("both controllers solve the condensed form"),
        }
        let r = ctrl.sample_reference(0, 10).unwrap();
        let (x, p) = (r.x_d(3), r.pose(3));
        let out = ctrl
            .step(3, &[x[0], x[1], x[2], x[3], p[0] + 0.1, p[1], p[2]])
            .unwrap();
        assert_eq!(out.status, StepStatus::SolverError);
        assert_eq!(
            out.u,
            [r.u_d(3)[0], r.u_d(3)[1]],
            "the feed-forward is applied"
        );
        match out.error {
            Some(Error::DataUpdate { data, ref reason }) => {
                assert_eq!(data, "P");
                assert!(!reason.is_empty());
            }
            ref e => panic!("expected a refused data update, got {e:?}"),
        }
        assert!(out
            .error
            .unwrap()
            .to_string()
            .contains("refused the new `P`"));
    }
}
