#![allow(clippy::expect_used)] // a bench whose set-up fails has nothing to measure
//! Per-stage cost of the controller at N ∈ {5, 10, 20, 50}. Every iteration moves along the
//! paper scenario's closed loop (next sample `k`, the plant's state there), so no stage is
//! timed on a cached answer.
//!
//! `cargo bench -p ddmpc --bench step`; one group: `cargo bench -p ddmpc --bench step -- step/`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ddmpc::ltv::LtvModel;
use ddmpc::prediction::Prediction;
use ddmpc::qp::CondensedQp;
use ddmpc::{
    dynamics_matrices, simulate, Controller, DiscreteModel, Formulation, MpcConfig, PaperSCurve,
    PathPoint, Reference, RobotParams, SimulationOptions, Trajectory,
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

fn config(n: usize, formulation: Formulation) -> MpcConfig {
    MpcConfig {
        horizon: n,
        formulation,
        ..Default::default()
    }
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
        let model = ctrl.model();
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
        let (model, reference) = (ctrl.model(), ctrl.reference());
        let mut pred = Prediction::new(model.np(), n);
        let mut qp = CondensedQp::new(&cfg, Vec::new(), model.pose_offset);
        let mut xp = vec![0.0; model.np()];
        pred.build(model, 0, &xp);
        qp.fill(&pred, 0, &reference.u_d, [0.0; 2]);
        qp.init_solver(cfg.max_iterations, None).expect("solver");
        // predictions prepared outside the timed loop, one per sample
        let preds: Vec<Prediction> = (0..ctrl.n_steps())
            .map(|k| {
                moving_xp(&mut xp, model.pose_offset, k);
                pred.build(model, k, &xp);
                pred.clone()
            })
            .collect();
        let mut k = 0usize;
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                k = (k + 1) % preds.len();
                let du = [1e-3 * (k % 7) as f64, -1e-3 * (k % 5) as f64];
                qp.fill(black_box(&preds[k]), k, &reference.u_d, black_box(du));
                black_box(qp.solve().map(|s| s.du0))
            })
        });
    }
    g.finish();
}

/// The whole `Controller::step` on the closed loop's states, for each formulation.
fn whole_step(c: &mut Criterion) {
    for (name, formulation) in [
        ("step", Formulation::Condensed),
        ("step_sparse", Formulation::Sparse),
    ] {
        let mut g = c.benchmark_group(name);
        for n in HORIZONS {
            let cfg = config(n, formulation);
            let states = closed_loop_states(&cfg);
            let mut ctrl =
                Controller::new(RobotParams::default(), cfg, &PaperSCurve).expect("ctrl");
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
}

criterion_group!(
    benches,
    discretisation,
    reference_update,
    prediction_build,
    qp_update_solve,
    whole_step
);
criterion_main!(benches);
