//! The real-time controller: reference, stage models and solver built once in `new`;
//! `step` measures the deviation, fills the prediction and the QP in place and solves.

use std::time::Instant;

use nalgebra::Vector4;

use crate::config::{ModelKind, MpcConfig};
use crate::error::{Error, Result};
use crate::model::discretize::DiscreteModel;
use crate::model::dynamics::dynamics_matrices;
use crate::model::exact;
use crate::model::params::RobotParams;
use crate::model::stage::{LtvModel, NU};
use crate::problem::constraints::ConstraintSet;
use crate::problem::StepData;
use crate::reference::robot::{wrap_angle, Reference};
use crate::reference::trajectory::Trajectory;
use crate::solvers::riccati::RiccatiPath;
use crate::solvers::{QpSolution, QpSolver, SolvePath, StepStatus};

/// Most control steps one controller precomputes its reference for.
pub const MAX_STEPS: usize = 100_000;

/// Length of the measured state `[i_L, i_R, ω_L, ω_R, x, y, α]`.
pub const STATE_LEN: usize = 7;

/// Result of one control step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutput {
    /// Applied input `[u_L, u_R]` (fractions of `U0`), always within `[u_min, u_max]`.
    pub u: [f64; 2],
    /// How the solve went; on a fallback the clamped feed-forward is applied.
    pub status: StepStatus,
    /// Iterations of the QP solver (0 on the fast path).
    pub iterations: u32,
    /// Wall time of the QP data update and solve [µs].
    pub solve_time_us: f64,
    /// Wall time of the whole step [µs].
    pub step_time_us: f64,
    /// Which solver produced the input.
    pub path: SolvePath,
    /// The solver's error behind a [`StepStatus::SolverError`] fallback.
    pub error: Option<Error>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Memory {
    k: usize,
    /// Applied input deviation `ū(k) = u(k) − u_r(k)`.
    du: [f64; 2],
    /// Applied absolute input.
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
    reference: Reference,
    model: LtvModel,
    constraints: ConstraintSet,
    solver: QpSolver,
    /// Set when `config.fast_path`.
    fast: Option<RiccatiPath>,
    n_steps: usize,
    xp0: Vec<f64>,
    last: Option<Memory>,
    before_last: Option<Memory>,
}

impl Controller {
    /// Validates everything, samples the reference for every step plus one horizon, builds
    /// the stage models and the resident solver.
    pub fn new(
        params: RobotParams,
        config: MpcConfig,
        trajectory: &dyn Trajectory,
    ) -> Result<Self> {
        params.validate()?;
        config.validate()?;
        let duration = trajectory.duration_s();
        if !duration.is_finite() || duration <= 0.0 {
            return Err(Error::invalid(
                "trajectory duration",
                duration,
                "must be finite and > 0",
            ));
        }
        let t_s = config.T;
        let steps_f = (duration / t_s + 1e-9).floor() + 1.0;
        // Stage models are stored per step (~1 kB each): bound the memory a reference may take.
        if steps_f > MAX_STEPS as f64 {
            return Err(Error::invalid(
                "trajectory duration",
                duration,
                &format!("needs {steps_f} steps at T = {t_s}; at most {MAX_STEPS}"),
            ));
        }
        let n_steps = steps_f as usize;
        let n = config.N;
        let continuous = dynamics_matrices(&params)?;
        let discrete = DiscreteModel::new(&continuous, t_s)?;
        let reference =
            Reference::new(trajectory, &params, &continuous, &discrete, n_steps + n + 1)?;
        let model = match config.model {
            ModelKind::Paper => LtvModel::paper(&reference, &discrete),
            ModelKind::Exact => {
                exact::exact_model(&reference, &continuous, &discrete.a_d, &discrete.b_d)?
            }
        };
        let constraints = ConstraintSet::new(&config, &model, &continuous)?;
        let fast = config.fast_path.then(|| RiccatiPath::new(&config, &model));
        let solver = QpSolver::new(&config, &model, &constraints, &reference)?;
        let xp0 = vec![0.0; model.np()];
        Ok(Self {
            params,
            config,
            discrete,
            reference,
            model,
            constraints,
            solver,
            fast,
            n_steps,
            xp0,
            last: None,
            before_last: None,
        })
    }

    /// Number of control steps `k = 0..n_steps()`.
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

    /// The reference sampled at every step plus one horizon.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    pub(crate) fn model(&self) -> &LtvModel {
        &self.model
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

    /// Forgets the previous step (the next step assumes it follows the feed-forward).
    pub fn reset(&mut self) {
        self.last = None;
        self.before_last = None;
    }

    /// Feed-forward `u_D,r(k)`.
    pub fn feedforward(&self, k: usize) -> Result<[f64; 2]> {
        self.check_k(k)?;
        let u = self.reference.u_d[k];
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
        Ok(())
    }

    /// One control step at sample `k` from the measured state `[i_L, i_R, ω_L, ω_R, x, y, α]`.
    /// On invalid input the controller is unchanged.
    pub fn step(&mut self, k: usize, state: &[f64]) -> Result<StepOutput> {
        let start = Instant::now();
        self.check_k(k)?;
        if state.len() != STATE_LEN {
            return Err(Error::shape("state", STATE_LEN, state.len()));
        }
        const NAMES: [&str; STATE_LEN] = ["iL", "iR", "wL", "wR", "x", "y", "alpha"];
        for (i, &v) in state.iter().enumerate() {
            if !v.is_finite() {
                return Err(Error::invalid(
                    &format!("state[{i}] ({})", NAMES[i]),
                    v,
                    "must be finite",
                ));
            }
        }
        // A repeated k re-uses the memory that step k saw, so the answer is the same.
        let prev = match (self.last, self.before_last) {
            (Some(m), _) if m.k + 1 == k => Some(m),
            (Some(m), b) if m.k == k => b.filter(|b| b.k + 1 == k),
            _ => None,
        };
        let x_d = Vector4::new(state[0], state[1], state[2], state[3]);
        let xr = self.reference.x_d[k];
        let pose_r = self.reference.pose[k];
        let y_now = self.discrete.c_d * x_d;
        let vel_dev_now = [
            y_now[0] - self.reference.v[k],
            y_now[1] - self.reference.omega[k],
        ];
        let du_prev = prev.map_or([0.0; 2], |m| m.du);
        let pose_err = [
            state[4] - pose_r[0],
            state[5] - pose_r[1],
            wrap_angle(state[6] - pose_r[2]),
        ];
        let xp = &mut self.xp0;
        for i in 0..4 {
            xp[i] = x_d[i] - xr[i];
        }
        let po = self.model.pose_offset;
        if self.model.kind == ModelKind::Paper {
            // ū_K(k) = C_D x_D(k−1) − [v_r, ω_r](k−1): the paper's one-step velocity delay.
            let vd = prev.map_or(vel_dev_now, |m| m.vel_dev);
            xp[4] = vd[0];
            xp[5] = vd[1];
        }
        xp[po..po + 3].copy_from_slice(&pose_err);
        let nx = self.model.nx;
        xp[nx] = du_prev[0];
        xp[nx + 1] = du_prev[1];

        let t_solve;
        let t_fast = Instant::now();
        let data = StepData {
            model: &self.model,
            constraints: &self.constraints,
            reference: &self.reference,
            k,
            xp0: &self.xp0,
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
            t_solve = Instant::now();
            let sol = self.solver.solve();
            path = self.solver.path();
            sol
        };
        let solve_time_us = t_solve.elapsed().as_secs_f64() * 1e6;
        let u_r = self.reference.u_d[k];
        let prev_u = prev.map(|m| m.u);
        let (status, du0, iterations, error) = match sol {
            Ok(s) => (s.status, s.du0, s.iterations, None),
            Err(e) => (StepStatus::SolverError, [f64::NAN; 2], 0, Some(e)),
        };
        let (u, status) = self.choose_input(status, du0, [u_r[0], u_r[1]], du_prev, prev_u);
        let du = [u[0] - u_r[0], u[1] - u_r[1]];
        self.before_last = prev;
        self.last = Some(Memory {
            k,
            du,
            u,
            vel_dev: vel_dev_now,
        });
        Ok(StepOutput {
            u,
            status,
            iterations,
            solve_time_us,
            step_time_us: start.elapsed().as_secs_f64() * 1e6,
            path,
            error,
        })
    }

    /// The applied input `u_r(k) + ū(k−1) + Δu*(k)` when solved; otherwise the feed-forward.
    /// Either way projected onto the bounds, so it is finite and admissible.
    fn choose_input(
        &self,
        status: StepStatus,
        du0: [f64; 2],
        u_r: [f64; 2],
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
            u_r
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
                    let (u, status) = ctrl.choose_input(st, du0, [0.9, 0.1], [0.0, 0.0], prev);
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
        let r = ctrl.reference().clone();
        let (x, p) = (r.x_d[3], r.pose[3]);
        let out = ctrl
            .step(3, &[x[0], x[1], x[2], x[3], p[0] + 0.1, p[1], p[2]])
            .unwrap();
        assert_eq!(out.status, StepStatus::SolverError);
        assert_eq!(
            out.u,
            [r.u_d[3][0], r.u_d[3][1]],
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
