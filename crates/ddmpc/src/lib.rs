//! # ddmpc
//!
//! Trajectory tracking of a differential-drive robot by constrained linear time-varying MPC
//! that sets the two motor voltages (Sharma, Dušek, Honc: *Predictive control of differential
//! drive mobile robot considering dynamics and kinematics*). The model includes the DC motors'
//! electrical dynamics, the chassis dynamics and the kinematics; the QP is solved by Clarabel.
//!
//! ```no_run
//! use ddmpc::{Controller, MpcConfig, PaperSCurve, RobotParams};
//! let mut ctrl = Controller::new(RobotParams::default(), MpcConfig::default(), &PaperSCurve)?;
//! let out = ctrl.step(0, &[0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 0.0])?;
//! println!("u = {:?} ({})", out.u, out.status.as_str());
//! # Ok::<(), ddmpc::Error>(())
//! ```

pub mod config;
pub mod controller;
pub mod discretize;
pub mod dynamics;
pub mod error;
pub mod exact;
pub mod jet;
pub mod ltv;
pub mod params;
pub mod plant;
pub mod prediction;
pub mod qp;
pub mod reference;
pub mod riccati;
pub mod robustness;
pub mod simulation;
mod solvers;
pub mod sparse_qp;
pub mod trajectory;

/// Solver internals reachable by the integration tests and benches; not a stable API.
#[doc(hidden)]
pub mod internals {
    pub use crate::solvers::active_set::*;
}

pub use config::{Formulation, ModelKind, MpcConfig};
pub use controller::{Controller, SolvePath, StepOutput, StepStatus, STATE_LEN};
pub use discretize::{zoh, DiscreteModel};
pub use dynamics::{dynamics_matrices, steady_state, ContinuousModel};
pub use error::{Error, Result};
pub use params::RobotParams;
pub use plant::Plant;
pub use reference::{Reference, ReferencePoint};
pub use simulation::{simulate, MeasurementNoise, SimulationOptions, SimulationResult};
pub use trajectory::{
    Circle, FigureEight, Lemniscate, PaperSCurve, PathPoint, PiecewisePolynomial, Trajectory,
};
