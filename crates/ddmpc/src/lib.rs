//! # ddmpc
//!
//! Trajectory tracking of a differential-drive robot by constrained linear time-varying MPC
//! that sets the two motor voltages (Sharma, Dušek, Honc: *Predictive control of differential
//! drive mobile robot considering dynamics and kinematics*). The model includes the DC motors'
//! electrical dynamics, the chassis dynamics and the kinematics. Each step's QP is solved by
//! the unconstrained optimum when it meets every row, else by the crate's warm-started dual
//! active set, with Clarabel behind it (`MpcConfig::solver`).
//!
//! The crate is layered: each layer uses only the ones before it in this list
//! (`tests/layers.rs` checks it), and no two files use each other.
//! - base: `error`, `limits`, `config`, `clock`, `kernels`, `ring`;
//! - [`model`](crate::RobotParams): the robot — parameters, dynamics (eqs 1–10),
//!   discretisation, the response inside a sample, the centre-of-mass terms, the plant;
//! - reference: trajectories and the reference robot (eqs 14–16) with its dynamic states;
//! - stages: the stage models along the reference (eqs 19–20 or the exact error model), their
//!   ring and the rolling window a step reads;
//! - problem: the prediction (eq 24), one constraint set (eq 26 and the physical limits) and
//!   the QP forms built from it;
//! - solvers: the fast path (the unconstrained optimum), the dual active set and Clarabel,
//!   behind one interface;
//! - estimation: the offset-free Kalman filter on the stage models;
//! - [`Controller`], then (with `std`) `simulate` and `robustness`.
//!
//! ```no_run
//! use ddmpc::{Controller, MpcConfig, PaperSCurve, RobotParams};
//! let mut ctrl = Controller::new(RobotParams::default(), MpcConfig::default(), &PaperSCurve)?;
//! let out = ctrl.step(0, &[0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 0.0])?;
//! println!("u = {:?} ({})", out.u, out.status.as_str());
//! # Ok::<(), ddmpc::Error>(())
//! ```

#![warn(missing_docs)]
#![cfg_attr(not(any(feature = "std", test)), no_std)]

extern crate alloc;
// Without std, `std::` paths in the modules name `core`'s items (`mem`, `fmt`, `f64::consts`).
#[cfg(not(any(feature = "std", test)))]
extern crate core as std;

mod clock;
#[cfg(not(feature = "std"))]
mod prelude;

mod config;
mod controller;
mod error;
mod estimation;
mod kernels;
mod limits;
mod model;
mod problem;
mod reference;
mod ring;
#[cfg(feature = "std")]
pub mod robustness;
#[cfg(feature = "std")]
mod simulation;
mod solvers;
mod stages;

#[cfg(feature = "std")]
pub use clock::MonotonicClock;
pub use clock::{Clock, Deadline, NoClock};
pub use config::{
    Bounds, FieldInfo, FieldKind, FieldValue, Formulation, HonouredBy, Measured, ModelKind,
    MpcConfig, MpcSettings, Solver, MAX_HORIZON, MAX_INTRA_SAMPLE_POINTS, MAX_SAMPLE_TIME_S,
    MIN_SAMPLE_TIME_S,
};
pub use controller::{Controller, StepOutput, STATE_LEN};
pub use error::{Error, Result};
pub use estimation::{Estimate, DISTURBANCE_NAMES};
#[cfg(feature = "std")]
pub use limits::INTERRUPT_CHECK_INTERVAL;
pub use limits::{MAX_NOISE, MAX_SAMPLES, MIN_MEASUREMENT_NOISE, PARAM_RANGE};
pub use model::discretize::{zoh, DiscreteModel};
pub use model::dynamics::{
    chassis_force_matrix, com_coupling_forces, dynamics_matrices, load_torque_matrix, steady_state,
    ContinuousModel,
};
pub use model::params::RobotParams;
pub use model::plant::{Plant, PlantState, SampleExtremes};
pub use reference::robot::{reference_point, wrap_angle, Reference, ReferencePoint, Sample};
pub use reference::trajectory::{
    sample_phase, Circle, CloneTrajectory, FigureEight, Lemniscate, PaperSCurve, PathPoint,
    PiecewisePolynomial, Trajectory,
};
pub use reference::waypoints::Waypoints;
#[cfg(feature = "std")]
pub use simulation::{
    simulate, simulate_with, MeasurementNoise, SimulationOptions, SimulationResult,
};
pub use solvers::{SolvePath, StepStatus};

/// The engine's inner pieces, for the crate's own tests and benchmarks only: no stability
/// promise, not part of the API.
#[doc(hidden)]
pub mod internals {
    pub use crate::estimation::disturbance::{offset_free_rank, Disturbance, DisturbanceModel};
    pub use crate::estimation::kalman::{run_kalman_filter, KalmanFilter};
    pub use crate::estimation::{default_disturbances, Estimator};
    pub use crate::problem::condensed::CondensedQp;
    pub use crate::problem::constraints::{Bounded, ConstraintSet};
    pub use crate::problem::prediction::Prediction;
    pub use crate::problem::sparse::SparseQp;
    pub use crate::problem::{QpData, StepData};
    pub use crate::reference::inversion::zero_dynamics_radius;
    #[cfg(feature = "std")]
    pub use crate::simulation::median;
    pub use crate::solvers::active_set::*;
    pub use crate::solvers::active_set_path::ActiveSetPath;
    #[cfg(feature = "std")]
    pub use crate::solvers::clarabel::ClarabelQp;
    pub use crate::solvers::riccati::RiccatiPath;
    pub use crate::solvers::QpSolution;
    pub use crate::stages::ltv::{LtvModel, NU};
    use crate::{Controller, MpcConfig, Reference, Result, RobotParams, Trajectory};

    /// The reference at samples `0..n_samples` and the stage models `0..n_samples − 1` of a
    /// controller of this robot and config, all held at once.
    pub fn precomputed(
        params: &RobotParams,
        config: &MpcConfig,
        trajectory: &dyn Trajectory,
        n_samples: usize,
    ) -> Result<(Reference, LtvModel)> {
        crate::stages::window::precomputed(params, config, trajectory, n_samples)
    }

    /// The controller's stage models.
    pub fn model(ctrl: &Controller) -> &LtvModel {
        ctrl.model()
    }

    /// The controller's constraint set.
    pub fn constraints(ctrl: &Controller) -> &ConstraintSet {
        ctrl.constraints()
    }

    /// The data of the QP the controller last filled (any form).
    pub fn qp_data(ctrl: &Controller) -> &QpData {
        ctrl.solver().data()
    }

    /// The primal solution of the controller's last QP solve.
    pub fn qp_solution(ctrl: &Controller) -> &[f64] {
        ctrl.solver().solution()
    }

    /// The prediction of the last condensed fill (`None` for the sparse form).
    pub fn prediction(ctrl: &Controller) -> Option<&Prediction> {
        ctrl.solver().prediction()
    }

    /// The controller's active-set path (`None` when it solves by Clarabel alone).
    pub fn active_set(ctrl: &Controller) -> Option<&ActiveSetPath> {
        ctrl.solver().active_set()
    }

    /// `x_p(k)` as measured by the last step.
    pub fn measured_xp(ctrl: &Controller) -> &[f64] {
        ctrl.measured_xp()
    }

    /// The controller's estimator, when it runs one.
    pub fn estimator(ctrl: &Controller) -> Option<&Estimator> {
        ctrl.state_estimator()
    }

    /// The controller's estimator, mutable (for the filter's matrices).
    pub fn estimator_mut(ctrl: &mut Controller) -> Option<&mut Estimator> {
        ctrl.state_estimator_mut()
    }

    /// An estimator for `kinds` on the controller's stage models: fails when the rank
    /// condition does.
    pub fn estimator_for(
        ctrl: &Controller,
        kinds: alloc::vec::Vec<Disturbance>,
    ) -> crate::Result<Estimator> {
        Controller::estimator(
            ctrl.config(),
            ctrl.params(),
            ctrl.model(),
            ctrl.reference(),
            kinds,
        )
    }

    /// The estimator's `(F, w, Q, H, R, P0)` at stage `k` under the input deviation `du`.
    #[allow(clippy::type_complexity)]
    pub fn estimator_matrices(
        ctrl: &mut Controller,
        k: usize,
        du: [f64; 2],
    ) -> Option<(
        nalgebra::DMatrix<f64>,
        nalgebra::DVector<f64>,
        nalgebra::DMatrix<f64>,
        nalgebra::DMatrix<f64>,
        nalgebra::DMatrix<f64>,
        nalgebra::DMatrix<f64>,
    )> {
        let (model, reference) = (ctrl.model().clone(), ctrl.reference().clone());
        ctrl.state_estimator_mut()
            .map(|e| e.matrices(&model, &reference, k, du))
    }

    /// Whether the controller solves the sparse form.
    pub fn is_sparse(ctrl: &Controller) -> bool {
        ctrl.solver().path() == crate::SolvePath::Sparse
    }
}

/// The README's Rust quick start, compiled and run as a doc test.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
