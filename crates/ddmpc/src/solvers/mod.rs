//! The solvers of the MPC problem behind one interface: the Riccati fast path for steps where
//! no constraint binds, and a QP solver (the warm-started active set on the condensed form, or
//! Clarabel on the condensed or the sparse form) for the rest. Every solver reads the same
//! [`ConstraintSet`]; the controller builds only the one its config asks for.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

pub(crate) mod active_set;
pub(crate) mod active_set_path;
#[cfg(feature = "std")]
pub(crate) mod clarabel;
#[cfg(not(feature = "std"))]
#[path = "clarabel_absent.rs"]
pub(crate) mod clarabel;
pub(crate) mod riccati;

use crate::config::MpcConfig;
use crate::error::Result;
use crate::problem::condensed::CondensedQp;
use crate::problem::constraints::ConstraintSet;
use crate::problem::prediction::Prediction;
use crate::problem::sparse::SparseQp;
use crate::problem::{QpData, StepData};
use crate::reference::Reference;
use crate::stages::ltv::LtvModel;
use active_set_path::ActiveSetPath;
use clarabel::ClarabelQp;

/// What a step reports about its solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepStatus {
    /// The solver certified the optimum.
    Solved,
    /// The solver reached reduced accuracy; its input is applied.
    AlmostSolved,
    /// The solver hit its iteration limit; the clamped feed-forward is applied (as for every
    /// status below).
    MaxIterations,
    /// The solver hit its time limit.
    MaxTime,
    /// The solver failed numerically.
    NumericalError,
    /// The hard constraints cannot all hold.
    Infeasible,
    /// The solver stopped making progress.
    InsufficientProgress,
    /// The solver returned a solution with non-finite entries.
    NonFiniteSolution,
    /// The solver refused the step's data; [`crate::StepOutput::error`] says why.
    SolverError,
    /// The solver gave no answer.
    Unsolved,
    /// The step needed Clarabel behind the active set, and a build without `std` has none.
    SolverUnavailable,
}

impl StepStatus {
    /// Every status, in declaration order.
    pub const ALL: [StepStatus; 11] = [
        StepStatus::Solved,
        StepStatus::AlmostSolved,
        StepStatus::MaxIterations,
        StepStatus::MaxTime,
        StepStatus::NumericalError,
        StepStatus::Infeasible,
        StepStatus::InsufficientProgress,
        StepStatus::NonFiniteSolution,
        StepStatus::SolverError,
        StepStatus::Unsolved,
        StepStatus::SolverUnavailable,
    ];

    /// True when the QP solution was applied, false when the fallback input was.
    pub fn is_solved(self) -> bool {
        matches!(self, StepStatus::Solved | StepStatus::AlmostSolved)
    }

    /// `"solved"`, `"almost_solved"`, or `"fallback:…"` for the rest.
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
            StepStatus::SolverError => "fallback:solver_error",
            StepStatus::Unsolved => "fallback:unsolved",
            StepStatus::SolverUnavailable => "fallback:solver_unavailable",
        }
    }
}

/// Which solver produced the step's input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolvePath {
    /// The unconstrained optimum satisfied every constraint: the Riccati recursion's, or the
    /// active set's first iterate (up to [`crate::Solver::ACTIVE_SET_FIRST_UP_TO_HORIZON`]).
    Unconstrained,
    /// Clarabel on the condensed QP.
    Condensed,
    /// Clarabel on the sparse QP.
    Sparse,
    /// The dual active set on the condensed QP.
    ActiveSet,
}

impl SolvePath {
    /// `"unconstrained"`, `"condensed"`, `"sparse"` or `"active_set"`.
    pub fn as_str(self) -> &'static str {
        match self {
            SolvePath::Unconstrained => "unconstrained",
            SolvePath::ActiveSet => "active_set",
            SolvePath::Condensed => "condensed",
            SolvePath::Sparse => "sparse",
        }
    }
}

/// Outcome of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpSolution {
    /// How the solve ended.
    pub status: StepStatus,
    /// Solver iterations.
    pub iterations: u32,
    /// `Δu*(k)`, the first increment.
    pub du0: [f64; 2],
}

/// The QP solver a controller holds, with the form it solves.
#[derive(Debug)]
pub(crate) enum QpSolver {
    /// Clarabel on the condensed form (eq 24 eliminates the states).
    Condensed {
        prediction: Prediction,
        qp: CondensedQp,
        clarabel: ClarabelQp,
    },
    /// Clarabel on the sparse form (the stage models as equalities).
    Sparse { qp: SparseQp, clarabel: ClarabelQp },
    /// The active set on the condensed form, Clarabel on the same data behind it.
    ActiveSet {
        prediction: Prediction,
        qp: CondensedQp,
        clarabel: ClarabelQp,
        active_set: Box<ActiveSetPath>,
        /// The step last filled.
        k: usize,
    },
}

impl QpSolver {
    /// The form the config picks for its horizon. The solver is set up from the data of
    /// step 0 at zero deviation, so its equilibration sees representative values.
    pub fn new(
        config: &MpcConfig,
        model: &LtvModel,
        constraints: &ConstraintSet,
        reference: &Reference,
    ) -> Result<Self> {
        let xp0 = vec![0.0; model.np()];
        Ok(if config.solver.is_active_set(config.N) {
            let mut prediction = Prediction::new(model.np(), config.N);
            prediction.build(model, 0, &xp0, &[]);
            let mut qp = CondensedQp::new(config, constraints, model.pose_offset);
            qp.fill(&prediction, constraints, reference, 0);
            let clarabel = ClarabelQp::new(qp.data(), config, "condensed", true)?;
            let active_set = Box::new(ActiveSetPath::new(config, constraints, qp.data())?);
            QpSolver::ActiveSet {
                prediction,
                qp,
                clarabel,
                active_set,
                k: 0,
            }
        } else if config.formulation.is_sparse(config.N) {
            let mut qp = SparseQp::new(config, model, constraints);
            qp.fill(&StepData {
                model,
                constraints,
                reference,
                k: 0,
                xp0: &xp0,
                extra_affine: &[],
            });
            let clarabel = ClarabelQp::new(qp.data(), config, "sparse", false)?;
            QpSolver::Sparse { qp, clarabel }
        } else {
            let mut prediction = Prediction::new(model.np(), config.N);
            prediction.build(model, 0, &xp0, &[]);
            let mut qp = CondensedQp::new(config, constraints, model.pose_offset);
            qp.fill(&prediction, constraints, reference, 0);
            let clarabel = ClarabelQp::new(qp.data(), config, "condensed", true)?;
            QpSolver::Condensed {
                prediction,
                qp,
                clarabel,
            }
        })
    }

    /// Which path the last solve here reports (the active set, or Clarabel behind it).
    pub fn path(&self) -> SolvePath {
        match self {
            QpSolver::Condensed { .. } => SolvePath::Condensed,
            QpSolver::Sparse { .. } => SolvePath::Sparse,
            QpSolver::ActiveSet { active_set, .. } => active_set.path(),
        }
    }

    /// Writes the step's QP from the measured `x_p(k)`. Allocation-free.
    pub fn fill(&mut self, step: &StepData<'_>) {
        match self {
            QpSolver::Condensed { prediction, qp, .. } => {
                prediction.build(step.model, step.k, step.xp0, step.extra_affine);
                qp.fill(prediction, step.constraints, step.reference, step.k);
            }
            QpSolver::Sparse { qp, .. } => qp.fill(step),
            QpSolver::ActiveSet {
                prediction, qp, k, ..
            } => {
                prediction.build(step.model, step.k, step.xp0, step.extra_affine);
                qp.fill(prediction, step.constraints, step.reference, step.k);
                *k = step.k;
            }
        }
    }

    /// Builds ahead what step `step.k`'s [`Self::fill`] reads without the measurement: the
    /// condensed forms' `S` and Hessian, which depend on the stages alone and are kept for
    /// that step, and the active set's factor of it (the sparse form has nothing to build
    /// ahead). `step.xp0` may be any state;
    /// the fill recomputes what depends on it. Allocation-free.
    pub fn prepare(&mut self, step: &StepData<'_>) {
        match self {
            QpSolver::Condensed { prediction, qp, .. } => {
                prediction.build(step.model, step.k, step.xp0, step.extra_affine);
                qp.fill(prediction, step.constraints, step.reference, step.k);
            }
            QpSolver::ActiveSet {
                prediction,
                qp,
                active_set,
                ..
            } => {
                prediction.build(step.model, step.k, step.xp0, step.extra_affine);
                qp.fill(prediction, step.constraints, step.reference, step.k);
                active_set.prepare(qp.data(), qp.hessian_key(), qp.slide(prediction).as_ref());
            }
            QpSolver::Sparse { .. } => {}
        }
    }

    /// The clock the active set's time limit is read on.
    pub fn set_clock(&mut self, clock: alloc::sync::Arc<dyn crate::clock::Clock>) {
        if let QpSolver::ActiveSet { active_set, .. } = self {
            active_set.set_clock(clock);
        }
    }

    /// Solves the QP last filled.
    pub fn solve(&mut self) -> Result<QpSolution> {
        match self {
            QpSolver::Condensed { qp, clarabel, .. } => clarabel.solve(qp.data()),
            QpSolver::Sparse { qp, clarabel } => clarabel.solve(qp.data()),
            QpSolver::ActiveSet {
                prediction,
                qp,
                clarabel,
                active_set,
                k,
            } => active_set.solve(
                qp.data(),
                *k,
                qp.hessian_key(),
                clarabel,
                qp.slide(prediction).as_ref(),
            ),
        }
    }

    /// The data last filled.
    pub fn data(&self) -> &QpData {
        match self {
            QpSolver::Condensed { qp, .. } | QpSolver::ActiveSet { qp, .. } => qp.data(),
            QpSolver::Sparse { qp, .. } => qp.data(),
        }
    }

    /// The full primal solution of the last solve.
    pub fn solution(&self) -> &[f64] {
        match self {
            QpSolver::Condensed { clarabel, .. } | QpSolver::Sparse { clarabel, .. } => {
                clarabel.primal()
            }
            QpSolver::ActiveSet {
                clarabel,
                active_set,
                ..
            } => match active_set.path() {
                SolvePath::ActiveSet => active_set.solution(),
                _ => clarabel.primal(),
            },
        }
    }

    /// Whether step `k` should skip the fast path: the active set solved step `k − 1` with
    /// rows active (it finds the unconstrained optimum too, should nothing bind).
    pub fn skips_fast_path(&self, k: usize) -> bool {
        match self {
            QpSolver::ActiveSet { active_set, .. } => active_set.binds_before(k),
            _ => false,
        }
    }

    /// Whether the last solve was the active set's and ended with no row active but the
    /// slacks' `s ≥ 0`, so its optimum is the unconstrained one.
    pub fn found_unconstrained(&self) -> bool {
        match self {
            QpSolver::ActiveSet { active_set, .. } => {
                active_set.path() == SolvePath::ActiveSet && active_set.solved_unconstrained()
            }
            _ => false,
        }
    }

    /// The active-set path, when this solver has one.
    pub fn active_set(&self) -> Option<&ActiveSetPath> {
        match self {
            QpSolver::ActiveSet { active_set, .. } => Some(active_set),
            _ => None,
        }
    }

    /// The prediction of the last condensed fill.
    pub fn prediction(&self) -> Option<&Prediction> {
        match self {
            QpSolver::Condensed { prediction, .. } | QpSolver::ActiveSet { prediction, .. } => {
                Some(prediction)
            }
            QpSolver::Sparse { .. } => None,
        }
    }
}
