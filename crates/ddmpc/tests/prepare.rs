//! `Controller::prepare` (the preparation phase of a real-time iteration) and `reset`, which
//! prepares the first step: the inputs are those of a loop that never prepares, bit for bit,
//! for every solver and form, and what is prepared is the step asked for. A prepared step that
//! is not taken next changes the next inputs by rounding at most: from N = 6 the active set
//! slides the last step's factor one stage on, and the step after an unused preparation
//! factors afresh.
#![allow(clippy::expect_used)] // a test fails loudly on an unexpected error

use ddmpc::internals;
use ddmpc::{
    simulate, Controller, Formulation, Measured, MpcConfig, MpcSettings, PaperSCurve, RobotParams,
    SimulationOptions, SolvePath, Solver, StepOutput,
};

fn config(settings: MpcSettings) -> MpcConfig {
    MpcConfig::new(settings).expect("valid config")
}

/// The paper scenario with the 4 A current limit, at the samples or also between them.
fn limited(n: usize, between: bool, solver: Solver) -> MpcSettings {
    MpcSettings {
        N: n,
        max_current: Some(4.0),
        current_limit_between_samples: between,
        solver,
        ..Default::default()
    }
}

/// Every family of controller the prepared step goes through: the active set at and between
/// the samples, Clarabel on the condensed and the sparse form, and an estimator (its
/// disturbance enters the prediction's affine term).
fn configs() -> Vec<(&'static str, MpcConfig)> {
    vec![
        (
            "active set N = 5",
            config(limited(5, false, Solver::ActiveSet)),
        ),
        (
            "active set N = 20",
            config(limited(20, false, Solver::ActiveSet)),
        ),
        (
            "active set between, N = 5",
            config(limited(5, true, Solver::ActiveSet)),
        ),
        (
            "clarabel condensed",
            config(limited(8, false, Solver::Clarabel)),
        ),
        (
            "clarabel sparse",
            config(MpcSettings {
                formulation: Formulation::Sparse,
                ..limited(8, false, Solver::Clarabel)
            }),
        ),
        (
            "offset-free, no currents",
            config(MpcSettings {
                offset_free: true,
                measured: Measured::NoCurrents,
                ..limited(10, false, Solver::ActiveSet)
            }),
        ),
    ]
}

fn measurement(cfg: &MpcConfig, x: &[f64; 7]) -> Vec<f64> {
    match cfg.measured {
        Measured::Full => x.to_vec(),
        Measured::NoCurrents => x[2..].to_vec(),
    }
}

fn same(a: &StepOutput, b: &StepOutput, what: &str) {
    assert_eq!(a.u.map(f64::to_bits), b.u.map(f64::to_bits), "{what}: u");
    assert_eq!(a.status, b.status, "{what}: status");
    assert_eq!(a.iterations, b.iterations, "{what}: iterations");
    assert_eq!(a.path, b.path, "{what}: path");
}

/// As [`same`], the inputs to rounding (a factor slid or computed afresh).
fn close(a: &StepOutput, b: &StepOutput, what: &str) {
    for (x, y) in a.u.iter().zip(&b.u) {
        assert!(
            (x - y).abs() <= 1e-12,
            "{what}: u {:?} against {:?}",
            a.u,
            b.u
        );
    }
    assert_eq!(a.status, b.status, "{what}: status");
    assert_eq!(a.iterations, b.iterations, "{what}: iterations");
    assert_eq!(a.path, b.path, "{what}: path");
}

/// The closed loop's plant states of `cfg`, perturbed so that rows bind at many steps.
fn states(cfg: &MpcConfig) -> Vec<[f64; 7]> {
    let run = simulate(
        RobotParams::default(),
        cfg.clone(),
        &PaperSCurve,
        &SimulationOptions::default(),
    )
    .expect("simulation");
    run.state
        .iter()
        .enumerate()
        .map(|(k, x)| {
            let mut x = *x;
            let s = if k % 3 == 0 { 1.0 } else { -0.5 };
            x[0] += 0.8 * s;
            x[2] += 3.0 * s;
            x[6] += 0.05 * s;
            x
        })
        .collect()
}

#[test]
fn a_loop_that_prepares_the_next_step_gives_the_inputs_of_one_that_does_not() {
    for (what, cfg) in configs() {
        let xs = states(&cfg);
        let p = RobotParams::default();
        let mut plain = Controller::new(p, cfg.clone(), &PaperSCurve).expect("controller");
        let mut prepared = Controller::new(p, cfg.clone(), &PaperSCurve).expect("controller");
        let mut solved = 0;
        // twice through the loop: the second pass starts after a reset (which prepares k = 0)
        for pass in 0..2 {
            plain.reset();
            prepared.reset();
            for (k, x) in xs.iter().enumerate() {
                let y = measurement(&cfg, x);
                let a = plain.step(k, &y).expect("step");
                let b = prepared.step(k, &y).expect("step");
                same(&a, &b, &format!("{what}, pass {pass}, k = {k}"));
                solved += usize::from(a.path != SolvePath::Unconstrained);
                if k + 1 < xs.len() {
                    prepared.prepare(k + 1).expect("prepare");
                }
            }
        }
        // the QP path, not only the unconstrained optimum, went through the prepared data
        assert!(solved >= 4, "{what}: {solved} steps solved a QP");
    }
}

#[test]
fn a_prepared_step_that_is_not_taken_changes_nothing() {
    // prepare a step far ahead, then take another one: the one taken rebuilds what it needs
    for (what, cfg) in configs() {
        let xs = states(&cfg);
        let p = RobotParams::default();
        let mut plain = Controller::new(p, cfg.clone(), &PaperSCurve).expect("controller");
        let mut other = Controller::new(p, cfg.clone(), &PaperSCurve).expect("controller");
        for (k, x) in xs.iter().enumerate() {
            other.prepare((k * 7 + 5) % xs.len()).expect("prepare");
            let y = measurement(&cfg, x);
            let a = plain.step(k, &y).expect("step");
            let b = other.step(k, &y).expect("step");
            close(&a, &b, &format!("{what}, k = {k}"));
        }
    }
}

#[test]
fn reset_prepares_the_first_step_as_construction_does() {
    let cfg = config(limited(20, false, Solver::ActiveSet));
    let xs = states(&cfg);
    let p = RobotParams::default();
    let fresh = Controller::new(p, cfg.clone(), &PaperSCurve).expect("controller");
    let built = |c: &Controller| {
        internals::prediction(c)
            .and_then(|pr| pr.built_for())
            .map(|(k, _)| k)
    };
    assert_eq!(built(&fresh), Some(0));
    let mut ctrl = Controller::new(p, cfg.clone(), &PaperSCurve).expect("controller");
    for (k, x) in xs.iter().enumerate() {
        ctrl.step(k, x).expect("step");
    }
    assert_eq!(built(&ctrl), Some(xs.len() - 1));
    ctrl.reset();
    assert_eq!(built(&ctrl), Some(0));
    ctrl.prepare(9).expect("prepare");
    assert_eq!(built(&ctrl), Some(9));
    // after the reset the loop repeats a fresh controller's inputs
    let mut fresh = fresh;
    ctrl.reset();
    for (k, x) in xs.iter().enumerate() {
        let a = fresh.step(k, x).expect("step");
        let b = ctrl.step(k, x).expect("step");
        same(&a, &b, &format!("after reset, k = {k}"));
    }
}

#[test]
fn prepare_refuses_a_step_past_the_end_and_leaves_the_controller_as_it_was() {
    let cfg = config(limited(10, false, Solver::ActiveSet));
    let xs = states(&cfg);
    let p = RobotParams::default();
    let mut plain = Controller::new(p, cfg.clone(), &PaperSCurve).expect("controller");
    let mut ctrl = Controller::new(p, cfg, &PaperSCurve).expect("controller");
    let n = ctrl.n_steps();
    for (k, x) in xs.iter().enumerate() {
        if k == 4 {
            let err = ctrl.prepare(n).expect_err("past the end");
            let msg = err.to_string();
            assert!(msg.contains("`k`") && msg.contains(&n.to_string()), "{msg}");
            ctrl.prepare(k + 1).expect("prepare");
            // prepared for k + 1, but step k comes first: it is rebuilt for k
        }
        let a = plain.step(k, x).expect("step");
        let b = ctrl.step(k, x).expect("step");
        close(&a, &b, &format!("k = {k}"));
    }
}

/// The paper's S moved sideways by `dy` metres.
#[derive(Debug, Clone)]
struct Moved {
    dy: f64,
}

impl ddmpc::Trajectory for Moved {
    fn eval(&self, t: f64) -> ddmpc::PathPoint {
        let mut p = PaperSCurve.eval(t);
        p.y[0] += self.dy;
        p
    }
    fn duration_s(&self) -> f64 {
        PaperSCurve.duration_s()
    }
}

#[test]
fn a_path_replaced_after_prepare_is_the_one_the_step_follows() {
    // prepared on the old path, then the path changes at that very step: the prepared data
    // are of the old stages and must not be used
    let cfg = config(limited(10, false, Solver::ActiveSet));
    let xs = states(&cfg);
    let p = RobotParams::default();
    let mut plain = Controller::new(p, cfg.clone(), &PaperSCurve).expect("controller");
    let mut ctrl = Controller::new(p, cfg.clone(), &PaperSCurve).expect("controller");
    let (switch, moved) = (12, Moved { dy: 0.2 });
    let mut at_switch = [0.0; 2];
    for (k, x) in xs.iter().enumerate() {
        if k == switch {
            plain.set_trajectory(&moved, k).expect("replace");
            ctrl.set_trajectory(&moved, k).expect("replace");
        }
        let a = plain.step(k, x).expect("step");
        let b = ctrl.step(k, x).expect("step");
        same(&a, &b, &format!("k = {k}"));
        if k + 1 < xs.len() {
            ctrl.prepare(k + 1).expect("prepare");
        }
        if k == switch {
            at_switch = b.u;
        }
    }
    // the stale data would have given the old path's input
    assert_ne!(at_switch, ctrl_on_old_path(&cfg, &xs, switch));
}

/// The input at step `k` of a controller that stays on the S, stepped at `xs` up to `k`.
fn ctrl_on_old_path(cfg: &MpcConfig, xs: &[[f64; 7]], k: usize) -> [f64; 2] {
    let mut c =
        Controller::new(RobotParams::default(), cfg.clone(), &PaperSCurve).expect("controller");
    let mut u = [0.0; 2];
    for (i, x) in xs.iter().enumerate().take(k + 1) {
        u = c.step(i, x).expect("step").u;
    }
    u
}
