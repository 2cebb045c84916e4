//! Clarabel's interior-point method on a QP form's data. The solver is built once (presolve
//! off, so the pattern stays) and each step only overwrites its data (`update_P/q/A/b`).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use crate::config::MpcConfig;
use crate::error::{Error, Result};
use crate::problem::QpData;
use crate::solvers::{QpSolution, StepStatus};

/// A resident Clarabel solver for one QP form.
pub struct ClarabelQp {
    /// Kept across steps: the solver, its pattern fixed by the first step's data.
    solver: DefaultSolver<f64>,
    /// Whether `P` and `q` change per step (the condensed form) or stay (the sparse form).
    update_cost: bool,
}

impl std::fmt::Debug for ClarabelQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClarabelQp")
            .field("update_cost", &self.update_cost)
            .finish_non_exhaustive()
    }
}

fn settings(config: &MpcConfig) -> Result<DefaultSettings<f64>> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .max_iter(config.max_iterations)
        .time_limit(config.time_limit.unwrap_or(f64::INFINITY))
        .build()
        .map_err(|e| Error::SolverSetup {
            problem: "settings".into(),
            reason: e.to_string(),
        })
}

impl ClarabelQp {
    /// Builds the solver from the data currently filled in; `form` names it in errors.
    pub fn new(data: &QpData, config: &MpcConfig, form: &str, update_cost: bool) -> Result<Self> {
        let p = CscMatrix::new(
            data.n,
            data.n,
            data.p_colptr.clone(),
            data.p_rowval.clone(),
            data.p_nz.clone(),
        );
        let a = CscMatrix::new(
            data.m,
            data.n,
            data.a_colptr.clone(),
            data.a_rowval.clone(),
            data.a_nz.clone(),
        );
        let mut cones = Vec::new();
        if data.n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(data.n_eq));
        }
        cones.push(SupportedConeT::NonnegativeConeT(data.m - data.n_eq));
        let solver = DefaultSolver::new(&p, &data.q, &a, &data.b, &cones, settings(config)?)
            .map_err(|e| Error::SolverSetup {
                problem: format!("{form} {}×{} QP", data.m, data.n),
                reason: e.to_string(),
            })?;
        Ok(Self {
            solver,
            update_cost,
        })
    }

    /// Overwrites the solver's data and solves.
    pub fn solve(&mut self, data: &QpData) -> Result<QpSolution> {
        let refused = |data: &'static str| {
            move |e: clarabel::solver::DataUpdateError| Error::DataUpdate {
                data,
                reason: e.to_string(),
            }
        };
        if self.update_cost {
            self.solver.update_P(&data.p_nz).map_err(refused("P"))?;
            self.solver.update_q(&data.q).map_err(refused("q"))?;
        }
        self.solver.update_A(&data.a_nz).map_err(refused("A"))?;
        self.solver.update_b(&data.b).map_err(refused("b"))?;
        self.solver.solve();
        let sol = &self.solver.solution;
        let du0 = match sol.x.as_slice() {
            [a, b, ..] => [*a, *b],
            _ => [f64::NAN; 2],
        };
        Ok(QpSolution {
            status: status(sol.status),
            iterations: sol.iterations,
            du0,
        })
    }

    /// The full primal solution of the last solve.
    pub fn primal(&self) -> &[f64] {
        self.solver.solution.x.as_slice()
    }
}

/// Clarabel's status as the step's.
pub(crate) fn status(s: SolverStatus) -> StepStatus {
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
