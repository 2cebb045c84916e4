#![allow(clippy::unwrap_used)] // a test fails loudly on an unexpected error
//! Heap allocations per steady-state `Controller::step`, counted by a global allocator.
//! ddmpc's own stages (measurement, prediction, QP fill) must allocate nothing; what the
//! Clarabel solve allocates is reported and bounded, so a regression (or a solver rebuilt per
//! step, hundreds of allocations) fails the test.
//!
//! Clarabel 0.11 allocates once per solve: its always-on timers clear their nested map at the
//! start of `solve` and re-insert into it (`SubTimersMap::start_subtimer`). No setting turns
//! the timers off.

mod common;
#[path = "common/counting.rs"]
mod counting;

use common::ClosedLoop;
use counting::allocs;
use ddmpc::internals;
use ddmpc::internals::{ClarabelQp, CondensedQp, Prediction};
use ddmpc::{
    Controller, Formulation, Measured, ModelKind, MpcConfig, MpcSettings, PaperSCurve, RobotParams,
    SolvePath, Solver, StepStatus,
};

/// Allocations made by `f`.
fn count<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = allocs();
    let r = f();
    (allocs() - before, r)
}

/// Allocations of each `step` in the closed loop on the plant, with the path it took.
fn closed_loop_counts(cfg: MpcConfig) -> Vec<(usize, SolvePath)> {
    let mut lp = ClosedLoop::nominal(RobotParams::default(), &cfg, &PaperSCurve, 1e-3);
    (0..lp.ctrl.n_steps())
        .map(|k| {
            let mut n = 0;
            let out = lp.step_by(|ctrl, y| {
                let (c, out) = count(|| ctrl.step(k, y));
                n = c;
                out
            });
            assert!(out.status.is_solved(), "k = {k}: {:?}", out.status);
            (n, out.path)
        })
        .collect()
}

/// Allocations of each stage of the step, run by hand on the controller's model:
/// `(prediction build, QP fill, Clarabel update + solve)` per step after the first.
fn stage_counts(cfg: MpcConfig) -> Vec<(usize, usize, usize)> {
    let params = RobotParams::default();
    let ctrl = Controller::new(params, cfg.clone(), &PaperSCurve).unwrap();
    let n_steps = ctrl.n_steps();
    let (reference, model) =
        internals::precomputed(&params, &cfg, &PaperSCurve, n_steps + cfg.N + 1).unwrap();
    let (reference, model) = (&reference, &model);
    let constraints = internals::constraints(&ctrl);
    let mut pred = Prediction::new(model.np(), cfg.N);
    let mut qp = CondensedQp::new(&cfg, constraints, model.pose_offset);
    let mut xp = vec![0.0; model.np()];
    pred.build(model, 0, &xp, &[]);
    qp.fill(&pred, constraints, reference, 0);
    let mut solver = ClarabelQp::new(qp.data(), &cfg, "condensed", true).unwrap();
    let mut out = Vec::new();
    for k in 0..n_steps {
        // a state off the reference that moves with k, so every QP differs
        let d = 1e-3 * (k as f64 + 1.0);
        xp[0] = 0.1 * d;
        xp[model.pose_offset] = d;
        xp[model.pose_offset + 2] = -d;
        // ū(k−1), the last block of x_p
        xp[model.nx] = 0.01 * d;
        xp[model.nx + 1] = -0.01 * d;
        let (nb, ()) = count(|| pred.build(model, k, &xp, &[]));
        let (nf, ()) = count(|| qp.fill(&pred, constraints, reference, k));
        let (ns, sol) = count(|| solver.solve(qp.data()));
        assert_eq!(sol.unwrap().status, StepStatus::Solved);
        out.push((nb, nf, ns));
    }
    out
}

/// Clarabel 0.11's per-solve allocation (its timers), see the file comment.
const CLARABEL_ALLOCS_PER_SOLVE: usize = 1;

/// Steps before the steady state: the first solve fills Clarabel's timer maps.
const WARM_UP: usize = 2;

#[test]
fn ddmpc_stages_allocate_nothing_per_step() {
    for n in [5, 10, 20, 50] {
        let counts = stage_counts(
            MpcConfig::new(MpcSettings {
                N: n,
                ..Default::default()
            })
            .unwrap(),
        );
        let solve: Vec<usize> = counts.iter().map(|c| c.2).collect();
        eprintln!("N = {n}: Clarabel update + solve allocations per step: {solve:?}");
        for (k, &(build, fill, solve)) in counts.iter().enumerate() {
            assert_eq!(build, 0, "N = {n}, k = {k}: prediction build allocated");
            assert_eq!(fill, 0, "N = {n}, k = {k}: QP fill allocated");
            if k >= WARM_UP {
                assert_eq!(solve, CLARABEL_ALLOCS_PER_SOLVE, "N = {n}, k = {k}");
            }
        }
    }
}

#[test]
fn steady_state_step_allocates_only_what_clarabel_does() {
    // Clarabel on every step here; the fast path is counted below.
    let configs = [
        MpcConfig::default(),
        MpcConfig::new(MpcSettings {
            N: 50,
            formulation: Formulation::Condensed,
            ..Default::default()
        })
        .unwrap(),
        MpcConfig::new(MpcSettings {
            N: 50,
            formulation: Formulation::Sparse,
            ..Default::default()
        })
        .unwrap(),
        MpcConfig::new(MpcSettings {
            N: 10,
            formulation: Formulation::Sparse,
            max_current: Some(4.0),
            max_du: Some(0.3),
            ..Default::default()
        })
        .unwrap(),
        // soft current limits at and between the samples, and a rate bound
        MpcConfig::new(MpcSettings {
            N: 10,
            formulation: Formulation::Condensed,
            max_current: Some(4.0),
            current_limit_between_samples: true,
            max_du: Some(0.3),
            ..Default::default()
        })
        .unwrap(),
    ];
    for cfg in configs.map(|c| {
        c.with(|s| {
            s.fast_path = false;
            s.solver = Solver::Clarabel;
        })
        .unwrap()
    }) {
        let counts = closed_loop_counts(cfg.clone());
        eprintln!(
            "N = {} ({}): allocations per step {counts:?}",
            cfg.N,
            cfg.formulation.as_str()
        );
        for (k, &(c, _)) in counts.iter().enumerate().skip(WARM_UP) {
            assert_eq!(
                c,
                CLARABEL_ALLOCS_PER_SOLVE,
                "N = {}, k = {k}: ddmpc allocated {} times besides Clarabel",
                cfg.N,
                c as isize - CLARABEL_ALLOCS_PER_SOLVE as isize
            );
        }
    }
}

#[test]
fn active_set_steps_allocate_nothing_at_all() {
    // binding current limits at and between the samples, with and without the fast path
    let base = MpcSettings {
        max_current: Some(4.0),
        solver: Solver::ActiveSet,
        ..Default::default()
    };
    let mut active_set_steps = 0;
    for (n, between, fast_path) in [
        (5, false, false),
        (20, false, true),
        (5, true, false),
        (20, true, true),
        (50, false, false),
    ] {
        let cfg = MpcConfig::new(MpcSettings {
            N: n,
            current_limit_between_samples: between,
            fast_path,
            max_du: Some(0.3),
            ..base.clone()
        })
        .unwrap();
        let counts = closed_loop_counts(cfg);
        eprintln!("N = {n}, between = {between}: (allocations, path) per step {counts:?}");
        for (k, &(c, path)) in counts.iter().enumerate() {
            assert_ne!(
                path,
                SolvePath::Condensed,
                "N = {n}, k = {k}: Clarabel fallback"
            );
            if path == SolvePath::ActiveSet {
                active_set_steps += 1;
            }
            assert_eq!(c, 0, "N = {n}, k = {k} ({path:?}): {c} allocations");
        }
    }
    assert!(active_set_steps > 50, "{active_set_steps} active-set steps");
}

#[test]
fn fast_path_steps_allocate_nothing_at_all() {
    for cfg in [
        MpcConfig::default(),
        // past the active set's first iterate: the Riccati recursion
        MpcConfig::new(MpcSettings {
            N: 70,
            ..Default::default()
        })
        .unwrap(),
        MpcConfig::new(MpcSettings {
            u_max: 0.8,
            max_du: Some(0.3),
            ..Default::default()
        })
        .unwrap(),
    ] {
        let cfg = cfg.with(|s| s.solver = Solver::Clarabel).unwrap();
        let counts = closed_loop_counts(cfg.clone());
        eprintln!(
            "N = {} with the fast path: (allocations, path) per step {counts:?}",
            cfg.N
        );
        assert!(counts.iter().any(|&(_, p)| p == SolvePath::Unconstrained));
        // the first Clarabel solve of a run also fills its timer maps
        let first_qp = counts
            .iter()
            .position(|&(_, p)| p != SolvePath::Unconstrained);
        for (k, &(c, path)) in counts.iter().enumerate() {
            let expected = match path {
                SolvePath::Unconstrained => 0,
                _ if Some(k) == first_qp => 2,
                _ => CLARABEL_ALLOCS_PER_SOLVE,
            };
            assert!(
                c <= expected,
                "N = {}, k = {k} ({path:?}): {c} allocations",
                cfg.N
            );
        }
    }
}

#[test]
fn estimator_steps_allocate_nothing_at_all() {
    // the Kalman filter on [x̄; d] every step, from the first (its prior) on, with binding
    // current limits so the active set runs too
    for (model, offset_free, measured) in [
        (ModelKind::Exact, true, Measured::Full),
        (ModelKind::Exact, true, Measured::NoCurrents),
        (ModelKind::Exact, false, Measured::NoCurrents),
        (ModelKind::Paper, true, Measured::Full),
        (ModelKind::Paper, true, Measured::NoCurrents),
    ] {
        let cfg = MpcConfig::new(MpcSettings {
            model,
            offset_free,
            measured,
            max_current: Some(4.0),
            solver: Solver::ActiveSet,
            ..Default::default()
        })
        .unwrap();
        let counts = closed_loop_counts(cfg);
        eprintln!("{model:?}, offset_free = {offset_free}, {measured:?}: {counts:?}");
        for (k, &(c, path)) in counts.iter().enumerate() {
            assert_ne!(path, SolvePath::Condensed, "k = {k}: Clarabel fallback");
            assert_eq!(
                c, 0,
                "{model:?}, {measured:?}, k = {k} ({path:?}): {c} allocations"
            );
        }
    }
}

#[test]
fn prepare_and_reset_allocate_nothing() {
    // the preparation phase runs in the same loop as the step: it must not allocate either
    for (solver, offset_free) in [
        (Solver::ActiveSet, false),
        (Solver::Clarabel, false),
        (Solver::ActiveSet, true),
    ] {
        let cfg = MpcConfig::new(MpcSettings {
            N: 20,
            max_current: Some(4.0),
            solver,
            offset_free,
            ..Default::default()
        })
        .unwrap();
        let mut lp = ClosedLoop::nominal(RobotParams::default(), &cfg, &PaperSCurve, 1e-3);
        let n = lp.ctrl.n_steps();
        for k in 0..n {
            lp.step(k);
            if k + 1 < n {
                let (c, r) = count(|| lp.ctrl.prepare(k + 1));
                r.unwrap();
                assert_eq!(c, 0, "{solver:?}, prepare({}): {c} allocations", k + 1);
            }
        }
        // a reset jumps back to k = 0: the window and the prediction are rebuilt in place
        let (c, ()) = count(|| lp.ctrl.reset());
        assert_eq!(c, 0, "{solver:?}: reset made {c} allocations");
    }
}
