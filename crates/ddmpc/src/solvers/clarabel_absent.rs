//! Without `std` there is no Clarabel. Where it would solve a step (behind the active set,
//! when that fails numerically) the step ends with [`StepStatus::SolverUnavailable`] and the
//! clamped feed-forward; `solver = "clarabel"` is refused by the config.

use crate::config::MpcConfig;
use crate::error::Result;
use crate::problem::QpData;
use crate::solvers::{QpSolution, StepStatus};

/// Clarabel's place, empty.
#[derive(Debug)]
pub struct ClarabelQp;

impl ClarabelQp {
    /// Nothing to build.
    pub fn new(
        _data: &QpData,
        _config: &MpcConfig,
        _form: &str,
        _update_cost: bool,
    ) -> Result<Self> {
        Ok(Self)
    }

    /// No solve: [`StepStatus::SolverUnavailable`].
    pub fn solve(&mut self, _data: &QpData) -> Result<QpSolution> {
        Ok(QpSolution {
            status: StepStatus::SolverUnavailable,
            iterations: 0,
            du0: [f64::NAN; 2],
        })
    }

    /// No solution.
    pub fn primal(&self) -> &[f64] {
        &[]
    }
}
