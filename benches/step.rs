#![allow(clippy::expect_used)] // a bench whose set-up fails has nothing to measure
//! Per-stage cost of the controller at N ∈ {5, 10, 20, 50}. Every iteration moves along the
//! paper scenario's closed loop (next sample `k`, the plant's state there), so no stage is
//! timed on a cached answer.
//!
//! `step*` groups print the share of the loop's steps that took each solver path.
//!
//! `cargo bench -p ddmpc-bench --bench step`; one group: `cargo bench -p ddmpc-bench --bench step -- step/`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ddmpc::internals;
use ddmpc::internals::{ClarabelQp, CondensedQp, LtvModel, Prediction};
use ddmpc::{
    dynamics_matrices, simulate, Circle, Controller, DiscreteModel, Formulation, ModelKind,
    MpcConfig, MpcSettings, PaperSCurve, PathPoint, Reference, RobotParams, SimulationOptions,
    SolvePath, Solver, Trajectory,
};

const HORIZONS: [usize; 4] = [5, 10, 20, 50];

/// The paper's S started `t0` seconds in: the window an online reference update would sample.
#[derive(Debug, Clone)]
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
        let params = RobotParams::default();
        let ctrl = Controller::new(params, cfg.clone(), &PaperSCurve).expect("ctrl");
        let (_, model) =
            internals::precomputed(&params, &cfg, &PaperSCurve, ctrl.n_steps() + n + 1)
                .expect("reference");
        let model = &model;
        let mut pred = Prediction::new(model.np(), n);
        let mut xp = vec![0.0; model.np()];
        let mut k = 0usize;
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                k = (k + 1) % ctrl.n_steps();
                moving_xp(&mut xp, model.pose_offset, k);
                pred.build(model, black_box(k), black_box(&xp), &[]);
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
        let params = RobotParams::default();
        let ctrl = Controller::new(params, cfg.clone(), &PaperSCurve).expect("ctrl");
        let (reference, model) =
            internals::precomputed(&params, &cfg, &PaperSCurve, ctrl.n_steps() + n + 1)
                .expect("reference");
        let (model, reference) = (&model, &reference);
        let mut pred = Prediction::new(model.np(), n);
        let constraints = internals::constraints(&ctrl);
        let mut qp = CondensedQp::new(&cfg, constraints, model.pose_offset);
        let mut xp = vec![0.0; model.np()];
        pred.build(model, 0, &xp, &[]);
        qp.fill(&pred, constraints, reference, 0);
        let mut solver = ClarabelQp::new(qp.data(), &cfg, "condensed", true).expect("solver");
        // predictions prepared outside the timed loop, one per sample
        let preds: Vec<Prediction> = (0..ctrl.n_steps())
            .map(|k| {
                moving_xp(&mut xp, model.pose_offset, k);
                // ū(k−1), the input block of x_p
                xp[model.nx] = 1e-3 * (k % 7) as f64;
                xp[model.nx + 1] = -1e-3 * (k % 5) as f64;
                pred.build(model, k, &xp, &[]);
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

/// The whole step with Clarabel as the QP solver: fast path first with Clarabel behind it, and
/// Clarabel at every step in each formulation (`fast_path: false`). The default solver (the
/// active set) is timed by `constrained_step*` and `cold_step`.
fn whole_step(c: &mut Criterion) {
    bench_step(c, "fast_path_then_clarabel", &HORIZONS, |n| {
        config(n, Formulation::Auto)
    });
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

/// The default scenario (nothing binds, so no QP is solved): the unconstrained optimum by the
/// Riccati recursion (the fast path in front of Clarabel), or as the active set's first
/// iterate on the condensed data, to place the horizon up to which the active set is the
/// faster first try (`Solver::ACTIVE_SET_FIRST_UP_TO_HORIZON`).
fn first_try(c: &mut Criterion) {
    for (name, solver, fast_path) in [
        ("first_try_riccati", Solver::Clarabel, true),
        ("first_try_active_set", Solver::ActiveSet, false),
    ] {
        bench_step(c, name, &[5, 10, 20, 30, 40, 50, 60, 70], |n| {
            MpcConfig::new(MpcSettings {
                N: n,
                solver,
                fast_path,
                ..Default::default()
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

/// Paper against exact model, whole step, with and without the fast path (the exact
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

/// The steps after the first where a row binds: the unconstrained optimum violates one
/// (Clarabel's controller tries it at every step; the active set's skips it after a
/// constrained step).
fn binding_steps(n: usize, between: bool, states: &[[f64; 7]]) -> Vec<usize> {
    let mut probe = Controller::new(
        RobotParams::default(),
        limited(n, between, Solver::Clarabel),
        &PaperSCurve,
    )
    .expect("ctrl");
    (0..states.len())
        .filter(|&k| probe.step(k, &states[k]).expect("step").path != SolvePath::Unconstrained)
        .filter(|&k| k > 0)
        .collect()
}

/// Times the steps `binding` in turn (`i` the last one timed), each right after its
/// predecessor was stepped untimed (and, with `prepare`, after an untimed
/// [`Controller::prepare`] of it), so the memory and warm start are those of the closed loop.
fn time_binding_steps(
    b: &mut criterion::Bencher<'_>,
    ctrl: &mut Controller,
    binding: &[usize],
    states: &[[f64; 7]],
    i: &mut usize,
    prepare: bool,
) {
    b.iter_custom(|iters| {
        let mut total = Duration::ZERO;
        for _ in 0..iters {
            *i = (*i + 1) % binding.len();
            let k = binding[*i];
            let _ = black_box(ctrl.step(k - 1, &states[k - 1]));
            if prepare {
                ctrl.prepare(k).expect("prepare");
            }
            let t = Instant::now();
            black_box(ctrl.step(black_box(k), black_box(&states[k])).map(|o| o.u)).expect("step");
            total += t.elapsed();
        }
        total
    })
}

/// The binding steps of `constrained_step` with the active set, each prepared
/// ([`Controller::prepare`], untimed) after its predecessor was stepped: the feedback phase
/// of a real-time iteration, where the prediction, the Hessian and its factor are built
/// while the last input is applied.
fn prepared_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("prepared_step");
    for (between, n) in [(false, 5), (false, 20), (true, 5), (true, 20)] {
        let cfg = limited(n, between, Solver::ActiveSet);
        let states = closed_loop_states(&cfg);
        let binding = binding_steps(n, between, &states);
        let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).expect("ctrl");
        let id = if between { "between" } else { "at_samples" };
        let mut i = 0usize;
        g.bench_with_input(BenchmarkId::new(id, n), &n, |b, _| {
            time_binding_steps(b, &mut ctrl, &binding, &states, &mut i, true)
        });
    }
    g.finish();
}

/// Times only the steps where a constraint binds (the fast path declines), each after its
/// predecessor ([`time_binding_steps`]).
fn bench_binding_steps(c: &mut Criterion, name: &str, horizons: &[usize], between: bool) {
    let mut g = c.benchmark_group(name);
    for &n in horizons {
        for solver in [Solver::ActiveSet, Solver::Clarabel] {
            let cfg = limited(n, between, solver);
            let states = closed_loop_states(&cfg);
            let binding = binding_steps(n, between, &states);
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
                time_binding_steps(b, &mut ctrl, &binding, &states, &mut i, false)
            });
        }
    }
    g.finish();
}

/// Constrained steps, 4 A limit at the samples (N = 5…50) and between them (N = 5, 20):
/// the active set against Clarabel.
fn constrained_step(c: &mut Criterion) {
    bench_binding_steps(
        c,
        "constrained_step",
        &[5, 10, 20, 50, 100, 200, 300, 400],
        false,
    );
    bench_binding_steps(c, "constrained_step_between", &[5, 20, 200], true);
}

/// The step at `k = 0` right after one at the last sample: a jump back, so the prediction,
/// the condensed problem and the active set all start from scratch (ids `at_samples`,
/// `between`); and the same step after [`Controller::reset`] (untimed), which prepares
/// `k = 0` as construction does, so only the active set starts cold (ids `after_reset/…`:
/// the first step of `compare.py`'s passes, where `k = 0` binds).
fn cold_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("cold_step");
    for between in [false, true] {
        for n in [5, 20] {
            let cfg = limited(n, between, Solver::ActiveSet);
            let states = closed_loop_states(&cfg);
            let last = states.len() - 1;
            let mut ctrl =
                Controller::new(RobotParams::default(), cfg, &PaperSCurve).expect("ctrl");
            let id = if between { "between" } else { "at_samples" };
            for reset in [false, true] {
                let name = if reset {
                    format!("after_reset/{id}")
                } else {
                    id.to_string()
                };
                g.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                    b.iter_custom(|iters| {
                        let mut total = Duration::ZERO;
                        for _ in 0..iters {
                            let _ = black_box(ctrl.step(last, &states[last]));
                            if reset {
                                ctrl.reset();
                            }
                            let t = Instant::now();
                            black_box(ctrl.step(black_box(0), black_box(&states[0])).map(|o| o.u))
                                .expect("step");
                            total += t.elapsed();
                        }
                        total
                    })
                });
            }
        }
    }
    g.finish();
}

/// `Controller::new` for trajectories of any duration: the S (π s), a circle of 600 s and one
/// without end, paper and exact model, at `T = 0.01` and `T = 0.1`.
fn construction(c: &mut Criterion) {
    let mut g = c.benchmark_group("construction");
    let circle = Circle::new(1.5, 1.5, [0.0, 0.0], 0.0).expect("circle");
    for (model, t_s) in [
        (ModelKind::Paper, 0.01),
        (ModelKind::Paper, 0.1),
        (ModelKind::Exact, 0.01),
        (ModelKind::Exact, 0.1),
    ] {
        let cfg = MpcConfig::new(MpcSettings {
            model,
            T: t_s,
            ..Default::default()
        })
        .expect("valid config");
        let paths: [(&str, Box<dyn Trajectory>); 3] = [
            ("s_curve", Box::new(PaperSCurve)),
            (
                "circle_600s",
                Box::new(circle.with_duration(600.0).expect("d")),
            ),
            (
                "circle_endless",
                Box::new(circle.with_duration(f64::INFINITY).expect("d")),
            ),
        ];
        for (name, traj) in paths {
            let id = format!("{}/T={t_s}/{name}", model.as_str());
            g.bench_function(id, |b| {
                b.iter(|| {
                    black_box(Controller::new(
                        RobotParams::default(),
                        cfg.clone(),
                        black_box(traj.as_ref()),
                    ))
                    .is_ok()
                })
            });
        }
    }
    g.finish();
}

/// `set_trajectory` between two steps (N = 20, exact and paper model): two paths in turn, so
/// each call computes the new window.
fn replace_path(c: &mut Criterion) {
    let mut g = c.benchmark_group("set_trajectory");
    for model in [ModelKind::Exact, ModelKind::Paper] {
        let cfg = MpcConfig::new(MpcSettings {
            model,
            N: 20,
            ..Default::default()
        })
        .expect("valid config");
        let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).expect("ctrl");
        let s = ctrl.reference_state(0).expect("state");
        ctrl.step(0, &s).expect("step");
        let paths = [Shifted { t0: 0.0 }, Shifted { t0: 0.05 }];
        let mut i = 0usize;
        g.bench_function(format!("{}/20", model.as_str()), |b| {
            b.iter(|| {
                i += 1;
                black_box(ctrl.set_trajectory(black_box(&paths[i % 2]), 1)).is_ok()
            })
        });
    }
    g.finish();
}

/// A step with the estimator against one without (≤ 1.3×): both models, N = 5, the paper
/// scenario, default config otherwise. The configs run interleaved, twice each, so a change of
/// load on the shared machine hits all of them; the group also prints a paired ratio: the
/// median over many rounds of one 32-step loop per config, back to back, against the same
/// model's config without the estimator.
fn estimator_step(c: &mut Criterion) {
    use ddmpc::Measured;
    let (exact, paper) = (ModelKind::Exact, ModelKind::Paper);
    let configs = [
        (
            "exact,offset_free=false,measured=full",
            exact,
            false,
            Measured::Full,
        ),
        (
            "exact,offset_free=true,measured=full",
            exact,
            true,
            Measured::Full,
        ),
        (
            "exact,offset_free=false,measured=no_currents",
            exact,
            false,
            Measured::NoCurrents,
        ),
        (
            "exact,offset_free=true,measured=no_currents",
            exact,
            true,
            Measured::NoCurrents,
        ),
        (
            "paper,offset_free=false,measured=full",
            paper,
            false,
            Measured::Full,
        ),
        (
            "paper,offset_free=true,measured=full",
            paper,
            true,
            Measured::Full,
        ),
    ];
    // controller and its loop's measurements per config
    let mut loops: Vec<(&str, Controller, Vec<Vec<f64>>)> = configs
        .iter()
        .map(|&(name, model, offset_free, measured)| {
            let cfg = MpcConfig::new(MpcSettings {
                model,
                offset_free,
                measured,
                ..config(5, Formulation::Auto).settings().clone()
            })
            .expect("valid config");
            let ys: Vec<Vec<f64>> = closed_loop_states(&cfg)
                .iter()
                .map(|x| measured.plant_indices().iter().map(|&i| x[i]).collect())
                .collect();
            let ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).expect("ctrl");
            (name, ctrl, ys)
        })
        .collect();
    // one whole loop from a reset: the unit both measurements are made of
    fn run_loop(ctrl: &mut Controller, ys: &[Vec<f64>]) -> SolvePath {
        ctrl.reset();
        let mut path = SolvePath::Unconstrained;
        for (k, y) in ys.iter().enumerate() {
            path = ctrl.step(k, black_box(y)).map_or(path, |o| o.path);
        }
        path
    }
    let rounds = 400;
    let mut per_step = vec![Vec::with_capacity(rounds); loops.len()];
    for _ in 0..rounds {
        for (i, (_, ctrl, ys)) in loops.iter_mut().enumerate() {
            let t = std::time::Instant::now();
            black_box(run_loop(ctrl, ys));
            per_step[i].push(t.elapsed().as_secs_f64() * 1e6 / ys.len().max(1) as f64);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let medians: Vec<f64> = per_step.iter_mut().map(median).collect();
    for (i, (name, _, ys)) in loops.iter().enumerate() {
        // the same model's config without the estimator: the first of its model
        let base = medians[configs
            .iter()
            .position(|c| c.1 == configs[i].1)
            .unwrap_or(0)];
        eprintln!(
            "step_estimator paired, {rounds} rounds of {} steps: {name}: median {:.2} µs/step, \
             {:.2}× the model's without the estimator",
            ys.len(),
            medians[i],
            medians[i] / base
        );
    }
    let mut g = c.benchmark_group("step_estimator");
    for round in 1..=2 {
        for (name, ctrl, ys) in loops.iter_mut() {
            let mut k = 0usize;
            g.bench_function(BenchmarkId::new(*name, round), |b| {
                b.iter(|| {
                    k += 1;
                    if k >= ys.len() {
                        k = 0;
                        ctrl.reset();
                    }
                    black_box(ctrl.step(black_box(k), black_box(&ys[k])).map(|o| o.u))
                })
            });
        }
    }
    g.finish();
}

criterion_group!(
    benches,
    construction,
    replace_path,
    constrained_step,
    prepared_step,
    cold_step,
    first_try,
    discretisation,
    reference_update,
    prediction_build,
    qp_update_solve,
    whole_step,
    binding_step,
    model_step,
    estimator_step
);
criterion_main!(benches);
