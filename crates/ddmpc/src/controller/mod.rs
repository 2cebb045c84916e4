//! The real-time controller: solver built once in `new`; `step` moves the rolling window of
//! reference and stage models to its sample, measures the deviation, fills the prediction and
//! the QP in place and solves. `set_trajectory` replaces the path between two steps.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

mod step;
mod trajectory;

use alloc::sync::Arc;

use crate::clock::{default_clock, Clock};
use crate::config::{Measured, MpcConfig};
use crate::error::{Error, Result};
use crate::estimation::disturbance::DisturbanceModel;
use crate::estimation::{default_disturbances, Estimate, Estimator};
use crate::model::discretize::DiscreteModel;
use crate::model::dynamics::{dynamics_matrices, load_torque_matrix};
use crate::model::params::RobotParams;
use crate::problem::constraints::ConstraintSet;
use crate::problem::StepData;
use crate::reference::robot::Reference;
use crate::reference::trajectory::Trajectory;
use crate::solvers::riccati::RiccatiPath;
use crate::solvers::{QpSolver, SolvePath, StepStatus};
use crate::stages::ltv::LtvModel;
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
