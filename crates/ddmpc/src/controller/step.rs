//! One control step: the measured deviation from the reference, the estimator, the fast path
//! or the QP, and the input projected onto its bounds.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::Vector4;

use super::{Controller, Memory, StepOutput, STATE_LEN};
use crate::config::{Measured, ModelKind};
use crate::error::{Error, Result};
use crate::problem::StepData;
use crate::reference::robot::wrap_angle;
use crate::solvers::{QpSolution, SolvePath, StepStatus};
use crate::stages::ltv::NU;

impl Controller {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{MpcConfig, MpcSettings};
    use crate::model::params::RobotParams;
    use crate::reference::trajectory::PaperSCurve;
    use crate::solvers::clarabel::status;
    use crate::solvers::QpSolver;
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
