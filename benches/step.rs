#![allow(clippy::expect_used)] // a bench whose set-up fails has nothing to measure
//! Per-stage cost of the controller at N ∈ {5, 10, 20, 50}. Every iteration moves along the
//! paper scenario's closed loop (next sample `k`, the plant's state there), so no stage is
//! timed on a cached answer.
//!
//! `step*` groups print the share of the loop's steps that took each solver path.
//!
//! `cargo bench -p ddmpc --bench step`; one group: `cargo bench -p ddmpc --bench step -- step/`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ddmpc::internals;
use ddmpc::internals::{ClarabelQp, CondensedQp, LtvModel, Prediction};
use ddmpc::{
    dynamics_matrices, simulate, Controller, DiscreteModel, Formulation, ModelKind, MpcConfig,
    MpcSettings, PaperSCurve, PathPoint, Reference, RobotParams, SimulationOptions, SolvePath,
    Solver, Trajectory,
};

const HORIZONS: [usize; 4] = [5, 10, 20, 50];

/// The paper's S started `t0` seconds in: the window an online reference update would sample.
#[derive(Debug)]
struct Shifted {
    t0: f64,
}

impl Trajectory for Shifted {
    fn eval(&self, t: f64) -> PathPoint {
        PaperSCurve.eval(self.t0 + t)
    }
    fn duration_s(&self) -> f64 {
        PaperSCurve.duration_s() - self.t0
    }
}

/// Clarabel on the given form (the groups that predate the active set).
fn config(n: usize, formulation: Formulation) -> MpcConfig {
    MpcConfig::new(MpcSettings {
        N: n,
        formulation,
        solver: Solver::Clarabel,
        ..Default::default()
    })
    .expect("valid config")
}

/// Plant states of the closed loop at every sample.
fn closed_loop_states(cfg: &MpcConfig) -> Vec<[f64; 7]> {
    simulate(
        RobotParams::default(),
        cfg.clone(),
        &PaperSCurve,
        &SimulationOptions::default(),
    )
    .map(|r| r.state)
    .unwrap_or_default()
}

/// Zero-order hold of the motor model (independent of N; repeated per N for the table).
fn discretisation(c: &mut Criterion) {
    let cont = dynamics_matrices(&RobotParams::default()).expect("default robot");
    let mut g = c.benchmark_group("discretisation");
    for n in HORIZONS {
        let mut i = 0u32;
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                i = i.wrapping_add(1);
                let t = 0.1 + 1e-6 * f64::from(i % 64);
                black_box(DiscreteModel::new(black_box(&cont), black_box(t)))
            })
        });
    }
    g.finish();
}

/// Reference over one horizon (eqs 14–16 and the discrete inversion) and its stage models
/// (eq 20), from a start that moves along the path.
fn reference_update(c: &mut Criterion) {
    let params = RobotParams::default();
    let cont = dynamics_matrices(&params).expect("default robot");
    let disc = DiscreteModel::new(&cont, 0.1).expect("default robot");
    let mut g = c.benchmark_group("reference_update");
    for n in HORIZONS {
        let mut k = 0usize;
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, &n| {
            b.iter(|| {
                k = (k + 1) % 32;
                let traj = Shifted { t0: 0.1 * k as f64 };
                let r = Reference::new(black_box(&traj), &params, &cont, &disc, n + 1)
                    .expect("reference");
                black_box(LtvModel::paper(&r, &disc))
            })
        });
    }
    g.finish();
}

/// A measured incremental state `x_p(k)` off the reference, moving with `k`.
fn moving_xp(xp: &mut [f64], pose_offset: usize, k: usize) {
    let d = 1e-3 * (k % 32) as f64;
    xp[0] = 0.1 * d;
    xp[pose_offset] = d;
    xp[pose_offset + 1] = -0.5 * d;
    xp[pose_offset + 2] = -d;
}

/// `S_j, F_j` of eq (24) from the time-varying `M(k+j)`.
fn prediction_build(c: &mut Criterion) {
    let mut g = c.benchmark_group("ltv_prediction");
    for n in HORIZONS {
        let cfg = config(n, Formulation::Condensed);
        let ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).expect("ctrl");
        let model = internals::model(&ctrl);
        let mut pred = Prediction::new(model.np(), n);
        let mut xp = vec![0.0; model.np()];
        let mut k = 0usize;
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                k = (k + 1) % ctrl.n_steps();
                moving_xp(&mut xp, model.pose_offset, k);
                pred.build(model, black_box(k), black_box(&xp));
                black_box(pred.f(n)[0])
            })
        });
    }
    g.finish();
}

/// Condensed `P, q, A, b` written in place, pushed into the resident Clarabel solver, solved.
fn qp_update_solve(c: &mut Criterion) {
    let mut g = c.benchmark_group("qp_update_solve");
    for n in HORIZONS {
        let cfg = config(n, Formulation::Condensed);
        let ctrl =
            Controller::new(RobotParams::default(), cfg.clone(), &PaperSCurve).expect("ctrl");
        let (model, reference) = (internals::model(&ctrl), ctrl.reference());
        let mut pred = Prediction::new(model.np(), n);
        let constraints = internals::constraints(&ctrl);
        let mut qp = CondensedQp::new(&cfg, constraints, model.pose_offset);
        let mut xp = vec![0.0; model.np()];
        pred.build(model, 0, &xp);
        qp.fill(&pred, constraints, reference, 0);
        let mut solver = ClarabelQp::new(qp.data(), &cfg, "condensed", true).expect("solver");
        // predictions prepared outside the timed loop, one per sample
        let preds: Vec<Prediction> = (0..ctrl.n_steps())
            .map(|k| {
                moving_xp(&mut xp, model.pose_offset, k);
                // ū(k−1), the input block of x_p
                xp[model.nx] = 1e-3 * (k % 7) as f64;
                xp[model.nx + 1] = -1e-3 * (k % 5) as f64;
                pred.build(model, k, &xp);
                pred.clone()
            })
            .collect();
        let mut k = 0usize;
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                k = (k + 1) % preds.len();
                qp.fill(black_box(&preds[k]), constraints, reference, k);
                black_box(solver.solve(qp.data()).map(|s| s.du0))
            })
        });
    }
    g.finish();
}

/// Share of the loop's steps that took each path, printed with the group so a mixed cost can
/// be read against it.
fn path_shares(cfg: &MpcConfig, states: &[[f64; 7]]) -> String {
    let mut ctrl =
        Controller::new(RobotParams::default(), cfg.clone(), &PaperSCurve).expect("ctrl");
    let [mut unconstrained, mut condensed, mut sparse, mut active_set] = [0usize; 4];
    for (k, x) in states.iter().enumerate() {
        match ctrl.step(k, x).expect("step").path {
            SolvePath::Unconstrained => unconstrained += 1,
            SolvePath::Condensed => condensed += 1,
            SolvePath::Sparse => sparse += 1,
            SolvePath::ActiveSet => active_set += 1,
        }
    }
    let pct = |c: usize| 100.0 * c as f64 / states.len().max(1) as f64;
    format!(
        "paths: unconstrained {:.0}%, active set {:.0}%, condensed {:.0}%, sparse {:.0}%",
        pct(unconstrained),
        pct(active_set),
        pct(condensed),
        pct(sparse)
    )
}

/// Times the whole `Controller::step` at each horizon, moving along the closed loop's states
/// of that same config (the controller's memory then matches the state it is given).
fn bench_step(
    c: &mut Criterion,
    name: &str,
    horizons: &[usize],
    make: impl Fn(usize) -> MpcConfig,
) {
    let mut g = c.benchmark_group(name);
    for &n in horizons {
        let cfg = make(n);
        let states = closed_loop_states(&cfg);
        eprintln!("{name}/{n}: {}", path_shares(&cfg, &states));
        let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).expect("ctrl");
        let mut k = 0usize;
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                k += 1;
                if k >= states.len() {
                    k = 0;
                    ctrl.reset();
                }
                black_box(ctrl.step(black_box(k), black_box(&states[k])).map(|o| o.u))
            })
        });
    }
    g.finish();
}

/// The whole step: fast path first with Clarabel behind it (as recorded before the active
/// set), and Clarabel at every step in each formulation (`fast_path: false`); the active set
/// is timed by `constrained_step*`.
fn whole_step(c: &mut Criterion) {
    bench_step(c, "step", &HORIZONS, |n| config(n, Formulation::Auto));
    for (name, formulation) in [
        ("step_qp", Formulation::Auto),
        ("step_qp_condensed", Formulation::Condensed),
        ("step_qp_sparse", Formulation::Sparse),
    ] {
        bench_step(c, name, &HORIZONS, |n| {
            MpcConfig::new(MpcSettings {
                fast_path: false,
                ..config(n, formulation).settings().clone()
            })
            .expect("valid config")
        });
    }
}

/// A binding input bound (`u_max = 0.8`), so part of the loop falls back to the QP: the mixed
/// cost of the default config, and Clarabel at every step for comparison.
fn binding_step(c: &mut Criterion) {
    for (name, fast_path) in [("step_binding", true), ("step_binding_qp", false)] {
        bench_step(c, name, &HORIZONS, |n| {
            MpcConfig::new(MpcSettings {
                u_max: 0.8,
                fast_path,
                ..config(n, Formulation::Auto).settings().clone()
            })
            .expect("valid config")
        });
    }
}

/// Paper against exact model, whole step, with and without the fast path (issue 6: the exact
/// model's step within 1.5× of the paper model's).
fn model_step(c: &mut Criterion) {
    for (name, model, fast_path) in [
        ("step_model_paper", ModelKind::Paper, true),
        ("step_model_exact", ModelKind::Exact, true),
        ("step_model_paper_qp", ModelKind::Paper, false),
        ("step_model_exact_qp", ModelKind::Exact, false),
    ] {
        bench_step(c, name, &[5, 20], |n| {
            MpcConfig::new(MpcSettings {
                model,
                fast_path,
                ..config(n, Formulation::Auto).settings().clone()
            })
            .expect("valid config")
        });
    }
}

/// The 4 A current limit of the paper scenario, at the samples (and between them), with the
/// fast path in front and the given QP solver behind it.
fn limited(n: usize, between: bool, solver: Solver) -> MpcConfig {
    MpcConfig::new(MpcSettings {
        N: n,
        max_current: Some(4.0),
        current_limit_between_samples: between,
        solver,
        ..Default::default()
    })
    .expect("valid config")
}

/// Times only the steps where a constraint binds (the fast path declines), each right after
/// its predecessor was stepped untimed, so the controller's memory and warm start are those
/// of the closed loop.
fn bench_binding_steps(c: &mut Criterion, name: &str, horizons: &[usize], between: bool) {
    let mut g = c.benchmark_group(name);
    for &n in horizons {
        for solver in [Solver::ActiveSet, Solver::Clarabel] {
            let cfg = limited(n, between, solver);
            let states = closed_loop_states(&cfg);
            // binding: the unconstrained optimum violates a row (Clarabel's controller tries
            // it at every step; the active set's skips it after a constrained step)
            let mut probe = Controller::new(
                RobotParams::default(),
                limited(n, between, Solver::Clarabel),
                &PaperSCurve,
            )
            .expect("ctrl");
            let binding: Vec<usize> = (0..states.len())
                .filter(|&k| {
                    probe.step(k, &states[k]).expect("step").path != SolvePath::Unconstrained
                })
                .filter(|&k| k > 0)
                .collect();
            let mut ctrl =
                Controller::new(RobotParams::default(), cfg, &PaperSCurve).expect("ctrl");
            eprintln!(
                "{name}/{}/{n}: {} of {} steps bind",
                solver.as_str(),
                binding.len(),
                states.len()
            );
            let mut i = 0usize;
            g.bench_with_input(BenchmarkId::new(solver.as_str(), n), &n, |b, _| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        i = (i + 1) % binding.len();
                        let k = binding[i];
                        let _ = black_box(ctrl.step(k - 1, &states[k - 1]));
                        let t = Instant::now();
                        black_box(ctrl.step(black_box(k), black_box(&states[k])).map(|o| o.u))
                            .expect("step");
                        total += t.elapsed();
                    }
                    total
                })
            });
        }
    }
    g.finish();
}

/// Constrained steps, 4 A limit at the samples (N = 5…50) and between them (N = 5, 20):
/// the active set against Clarabel.
fn constrained_step(c: &mut Criterion) {
    bench_binding_steps(c, "constrained_step", &HORIZONS, false);
    bench_binding_steps(c, "constrained_step_between", &[5, 20], true);
}

criterion_group!(
    benches,
    constrained_step,
    discretisation,
    reference_update,
    prediction_build,
    qp_update_solve,
    whole_step,
    binding_step,
    model_step
);
criterion_main!(benches);
