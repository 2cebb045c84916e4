//! The real-time controller: reference, stage models and solver built once in `new`;
//! `step` measures the deviation, fills the prediction and the QP in place and solves.

use std::time::Instant;

use clarabel::solver::SolverStatus;
use nalgebra::Vector4;

use crate::config::{ModelKind, MpcConfig};
use crate::discretize::DiscreteModel;
use crate::dynamics::{dynamics_matrices, ContinuousModel};
use crate::error::{Error, Result};
use crate::exact;
use crate::ltv::{LtvModel, NU};
use crate::params::RobotParams;
use crate::prediction::Prediction;
use crate::qp::{CondensedQp, QpSolution, SoftFamily};
use crate::reference::{wrap_angle, Reference};
use crate::riccati::RiccatiPath;
use crate::sparse_qp::SparseQp;
use crate::trajectory::Trajectory;

/// Most control steps one controller precomputes its reference for.
pub const MAX_STEPS: usize = 100_000;

/// Length of the measured state `[i_L, i_R, ω_L, ω_R, x, y, α]`.
pub const STATE_LEN: usize = 7;

/// What a step reports about its solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepStatus {
    Solved,
    AlmostSolved,
    /// The following are solver failures: the applied input is the feed-forward, clamped.
    MaxIterations,
    MaxTime,
    NumericalError,
    Infeasible,
    InsufficientProgress,
    /// The solver returned a solution with non-finite entries.
    NonFiniteSolution,
    Unsolved,
}

impl StepStatus {
    pub fn from_solver(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Solved => StepStatus::Solved,
            SolverStatus::AlmostSolved => StepStatus::AlmostSolved,
            SolverStatus::MaxIterations => StepStatus::MaxIterations,
            SolverStatus::MaxTime => StepStatus::MaxTime,
            SolverStatus::NumericalError => StepStatus::NumericalError,
            SolverStatus::PrimalInfeasible
            | SolverStatus::DualInfeasible
            | SolverStatus::AlmostPrimalInfeasible
            | SolverStatus::AlmostDualInfeasible => StepStatus::Infeasible,
            SolverStatus::InsufficientProgress => StepStatus::InsufficientProgress,
            SolverStatus::Unsolved | SolverStatus::CallbackTerminated => StepStatus::Unsolved,
        }
    }

    /// True when the QP solution was applied, false when the fallback input was.
    pub fn is_solved(self) -> bool {
        matches!(self, StepStatus::Solved | StepStatus::AlmostSolved)
    }

    pub fn as_str(self) -> &'static str {
        match self {
            StepStatus::Solved => "solved",
            StepStatus::AlmostSolved => "almost_solved",
            StepStatus::MaxIterations => "fallback:max_iterations",
            StepStatus::MaxTime => "fallback:max_time",
            StepStatus::NumericalError => "fallback:numerical_error",
            StepStatus::Infeasible => "fallback:infeasible",
            StepStatus::InsufficientProgress => "fallback:insufficient_progress",
            StepStatus::NonFiniteSolution => "fallback:non_finite_solution",
            StepStatus::Unsolved => "fallback:unsolved",
        }
    }
}

/// Which solver produced the step's input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolvePath {
    /// The unconstrained optimum (Riccati) satisfied every constraint: no QP solve was needed.
    Unconstrained,
    /// Clarabel on the condensed QP.
    Condensed,
    /// Clarabel on the sparse QP.
    Sparse,
}

impl SolvePath {
    pub fn as_str(self) -> &'static str {
        match self {
            SolvePath::Unconstrained => "unconstrained",
            SolvePath::Condensed => "condensed",
            SolvePath::Sparse => "sparse",
        }
    }
}

/// Result of one control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// Applied input `[u_L, u_R]` (fractions of `U0`), always within `[u_min, u_max]`.
    pub u: [f64; 2],
    pub status: StepStatus,
    pub iterations: u32,
    /// Wall time of the QP data update and solve [µs].
    pub solve_time_us: f64,
    /// Wall time of the whole step [µs].
    pub step_time_us: f64,
    pub path: SolvePath,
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
    continuous: ContinuousModel,
    discrete: DiscreteModel,
    reference: Reference,
    model: LtvModel,
    prediction: Prediction,
    qp: CondensedQp,
    /// Set when the config picks the sparse formulation; then `qp` has no solver.
    sparse: Option<SparseQp>,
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
        let t_s = config.sample_time_s;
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
        let n = config.horizon;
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
        let np = model.np();
        let families = soft_families(&config, &model, &reference, &continuous)?;
        let fast = config
            .fast_path
            .then(|| RiccatiPath::new(&config, &model, families.clone()));
        let mut qp = CondensedQp::new(&config, families.clone(), model.pose_offset);
        let mut prediction = Prediction::new(np, n);
        let xp0 = vec![0.0; np];
        prediction.build(&model, 0, &xp0);
        qp.fill(&prediction, 0, &reference.u_d, [0.0; 2]);
        let sparse = if config.formulation.is_sparse(n) {
            let mut sp = SparseQp::new(&config, &model, families);
            sp.fill(&model, 0, &xp0, &reference.u_d);
            sp.init_solver(config.max_iterations, config.time_limit_s)?;
            Some(sp)
        } else {
            qp.init_solver(config.max_iterations, config.time_limit_s)?;
            None
        };
        Ok(Self {
            params,
            config,
            continuous,
            discrete,
            reference,
            model,
            prediction,
            qp,
            sparse,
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

    pub fn config(&self) -> &MpcConfig {
        &self.config
    }

    pub fn params(&self) -> &RobotParams {
        &self.params
    }

    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    pub fn model(&self) -> &LtvModel {
        &self.model
    }

    pub fn continuous_model(&self) -> &ContinuousModel {
        &self.continuous
    }

    pub fn discrete_model(&self) -> &DiscreteModel {
        &self.discrete
    }

    pub fn prediction(&self) -> &Prediction {
        &self.prediction
    }

    /// The condensed QP (its data are those of the last step only when it is the one solved).
    pub fn qp(&self) -> &CondensedQp {
        &self.qp
    }

    /// The sparse QP, when the config's formulation picked it for this horizon.
    pub fn sparse_qp(&self) -> Option<&SparseQp> {
        self.sparse.as_ref()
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
        let fast = self
            .fast
            .as_mut()
            .and_then(|f| f.solve(&self.model, k, &self.xp0, &self.reference.u_d));
        let path;
        let sol = if let Some(du0) = fast {
            t_solve = t_fast;
            path = SolvePath::Unconstrained;
            Ok(QpSolution {
                status: SolverStatus::Solved,
                iterations: 0,
                du0,
                objective: f64::NAN,
            })
        } else if let Some(sp) = self.sparse.as_mut() {
            path = SolvePath::Sparse;
            sp.fill(&self.model, k, &self.xp0, &self.reference.u_d);
            t_solve = Instant::now();
            sp.solve()
        } else {
            path = SolvePath::Condensed;
            self.prediction.build(&self.model, k, &self.xp0);
            self.qp
                .fill(&self.prediction, k, &self.reference.u_d, du_prev);
            t_solve = Instant::now();
            self.qp.solve()
        };
        let solve_time_us = t_solve.elapsed().as_secs_f64() * 1e6;
        let u_r = self.reference.u_d[k];
        let prev_u = prev.map(|m| m.u);
        let (status, du0, iterations) = match sol {
            Ok(s) => (StepStatus::from_solver(s.status), s.du0, s.iterations),
            Err(_) => (StepStatus::NumericalError, [f64::NAN; 2], 0),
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

/// Soft constraints from the config: currents and wheel speeds at the samples, the outputs of
/// eq (26), and currents inside the samples.
fn soft_families(
    config: &MpcConfig,
    model: &LtvModel,
    reference: &Reference,
    continuous: &ContinuousModel,
) -> Result<Vec<SoftFamily>> {
    let np = model.np();
    let n = config.horizon;
    let n_ref = reference.len();
    let mut fams = Vec::new();
    let state_rows = |name: &'static str, first: usize, limit: f64| {
        let mut coeffs = vec![0.0; 2 * np];
        coeffs[first] = 1.0;
        coeffs[np + first + 1] = 1.0;
        let offsets = reference
            .x_d
            .iter()
            .flat_map(|x| [x[first], x[first + 1]])
            .collect();
        SoftFamily {
            name,
            n_rows: 2,
            coeffs,
            du_coeffs: vec![[0.0; 2]; 2],
            offsets,
            lower: vec![-limit; 2],
            upper: vec![limit; 2],
            first_stage: 1,
            last_stage: n,
        }
    };
    if let Some(i_max) = config.max_current_a {
        fams.push(state_rows("current", 0, i_max));
        if config.current_limit_between_samples {
            fams.push(exact::intra_sample_current_family(
                config, model, reference, continuous, i_max,
            )?);
        }
    }
    if let Some(w_max) = config.max_wheel_speed_rad_s {
        fams.push(state_rows("wheel_speed", 2, w_max));
    }
    if config
        .output_min
        .iter()
        .chain(&config.output_max)
        .any(|v| v.is_finite())
    {
        let po = model.pose_offset;
        let mut coeffs = vec![0.0; 3 * np];
        for r in 0..3 {
            coeffs[r * np + po + r] = 1.0;
        }
        fams.push(SoftFamily {
            name: "output",
            n_rows: 3,
            coeffs,
            du_coeffs: vec![[0.0; 2]; 3],
            offsets: reference.pose.iter().flatten().copied().collect(),
            lower: config.output_min.to_vec(),
            upper: config.output_max.to_vec(),
            first_stage: 1,
            last_stage: n,
        });
    }
    debug_assert!(fams.iter().all(|f| f.offsets.len() == n_ref * f.n_rows));
    Ok(fams)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::PaperSCurve;

    #[test]
    fn every_solver_status_gives_a_bounded_finite_input() {
        let cfg = MpcConfig {
            u_min: 0.2,
            u_max: 0.7,
            max_du: Some(0.05),
            ..Default::default()
        };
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
                    let st = StepStatus::from_solver(s);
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
}
