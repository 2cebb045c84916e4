//! Sensor faults: one implausible measured value is rejected by the estimator's innovation
//! gate, the controller keeps tracking, and gating changes nothing when nothing is wrong.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{position_error, ClosedLoop};
use ddmpc::robustness::{scaled_params, table_trajectories};
use ddmpc::{
    Circle, Controller, Measured, ModelKind, MpcConfig, MpcSettings, Plant, RobotParams, StepOutput,
};

fn config(model: ModelKind, offset_free: bool, measured: Measured, gate: Option<f64>) -> MpcConfig {
    MpcConfig::new(MpcSettings {
        model,
        offset_free,
        measured,
        innovation_gate: gate,
        ..Default::default()
    })
    .unwrap()
}

/// The closed loop on the circle with the +20 % plant; at step `at` the measured value of
/// plant index `which` is `bad(true value)`. Per step: the output and the position error.
fn run(cfg: &MpcConfig, at: usize, which: usize, bad: fn(f64) -> f64) -> Vec<(StepOutput, f64)> {
    let p = RobotParams::default();
    let circle = Circle::new(1.0, 0.5, [0.0, 0.0], 0.0)
        .unwrap()
        .with_duration(30.0)
        .unwrap();
    let plant = Plant::new(&scaled_params(&p, 1.2), cfg.T, 1e-3).unwrap();
    let mut lp = ClosedLoop::new(Controller::new(p, cfg.clone(), &circle).unwrap(), plant);
    let idx = cfg.measured.plant_indices();
    (0..lp.ctrl.n_steps())
        .map(|k| {
            let x = lp.state;
            let out = lp.step_by(|ctrl, y| {
                let mut y = y.to_vec();
                if k == at {
                    let row = idx.iter().position(|&i| i == which).unwrap();
                    y[row] = bad(y[row]);
                }
                ctrl.step(k, &y)
            });
            (out, position_error(&lp.ctrl, &x, k))
        })
        .collect()
}

/// A name, the plant index of the faulty value, and the value measured from the true one.
type Fault = (&'static str, usize, fn(f64) -> f64);

const FAULTS: [Fault; 6] = [
    ("x = 1e300 m", 4, |_| 1e300),
    ("x off by 10 m", 4, |v| v + 10.0),
    ("x off by -1e4 m", 4, |v| v - 1e4),
    ("heading off by 3 rad", 6, |v| v + 3.0),
    ("ω_L = 1e6 rad/s", 2, |_| 1e6),
    ("i_R = -1e300 A", 1, |_| -1e300),
];

#[test]
fn one_implausible_value_is_rejected_and_tracking_recovers() {
    let at = 100;
    for model in [ModelKind::Paper, ModelKind::Exact] {
        for (offset_free, measured) in [
            (true, Measured::Full),
            (true, Measured::NoCurrents),
            (false, Measured::NoCurrents),
        ] {
            let cfg = config(model, offset_free, measured, Some(100.0));
            let clean = run(&cfg, usize::MAX, 0, |v| v);
            for (name, which, bad) in FAULTS {
                if measured == Measured::NoCurrents && which < 2 {
                    continue;
                }
                let case = format!(
                    "{} offset_free={offset_free} {measured:?}: {name}",
                    model.as_str()
                );
                let faulty = run(&cfg, at, which, bad);
                let est = faulty[at].0.estimate.expect("an estimator runs");
                assert!(est.rejected[which], "{case}: not rejected");
                assert_eq!(est.rejected.iter().filter(|&&r| r).count(), 1, "{case}");
                for (k, (out, _)) in faulty.iter().enumerate().skip(at).take(100) {
                    assert!(out.status.is_solved(), "{case}: k = {k}: {:?}", out.status);
                    let e = out.estimate.unwrap();
                    assert!(
                        e.state.iter().all(|v| v.is_finite() && v.abs() < 1e3),
                        "{case}: k = {k}"
                    );
                }
                // within 5 s (50 samples) back within 1.1× of the run without the fault
                for (k, ((_, a), (_, b))) in faulty.iter().zip(&clean).enumerate().skip(at + 50) {
                    assert!(*a <= 1.1 * b + 1e-4, "{case}: k = {k}: {a} m against {b} m");
                }
                // and the rejection is of that one step: nothing rejected later
                assert!(
                    faulty[at + 1..].iter().all(|(o, _)| !o
                        .estimate
                        .unwrap()
                        .rejected
                        .iter()
                        .any(|&r| r)),
                    "{case}"
                );
            }
        }
    }
}

/// At the first step the only prior is the reference: each glitch is dropped there too, and
/// the next measurement is taken in.
#[test]
fn a_glitch_at_the_first_step_is_dropped() {
    for model in [ModelKind::Paper, ModelKind::Exact] {
        for measured in [Measured::Full, Measured::NoCurrents] {
            let cfg = config(model, true, measured, Some(100.0));
            let clean = run(&cfg, usize::MAX, 0, |v| v);
            for (name, which, bad) in FAULTS {
                if measured == Measured::NoCurrents && which < 2 {
                    continue;
                }
                let case = format!("{} {measured:?}: {name} at k = 0", model.as_str());
                let faulty = run(&cfg, 0, which, bad);
                let est = faulty[0].0.estimate.expect("an estimator runs");
                assert!(est.rejected[which], "{case}: not rejected");
                assert!(!faulty[1].0.estimate.unwrap().rejected[which], "{case}");
                for (k, (out, _)) in faulty.iter().enumerate().take(100) {
                    assert!(out.status.is_solved(), "{case}: k = {k}: {:?}", out.status);
                }
                // the estimator starts a sample later than in the clean run, whose own
                // start transient (below 1 mm) is still decaying: within 1 mm of 1.1× its
                for (k, ((_, a), (_, b))) in faulty.iter().zip(&clean).enumerate().skip(50) {
                    assert!(*a <= 1.1 * b + 1e-3, "{case}: k = {k}: {a} m against {b} m");
                }
            }
        }
    }
}

/// A robot that really starts 8 m and 2 rad off the reference: beyond the fresh start's gate,
/// so dropped at first, then taken in at the next sample; 10 s later the run is as close to
/// the path as without a gate.
#[test]
fn a_start_far_off_the_path_is_taken_in() {
    const DX: f64 = 8.0;
    const DA: f64 = 2.0;
    let p = RobotParams::default();
    let circle = Circle::new(1.0, 0.5, [0.0, 0.0], 0.0)
        .unwrap()
        .with_duration(30.0)
        .unwrap();
    let run = |gate| {
        let cfg = config(ModelKind::Exact, true, Measured::Full, gate);
        let mut lp = ClosedLoop::nominal(p, &cfg, &circle, 1e-3);
        lp.state[4] += DX;
        lp.state[6] += DA;
        (0..lp.ctrl.n_steps())
            .map(|k| {
                let x = lp.state;
                let out = lp.step(k);
                assert!(out.status.is_solved(), "k = {k}");
                let err = position_error(&lp.ctrl, &x, k);
                (out.estimate.unwrap().rejected, err)
            })
            .collect::<Vec<_>>()
    };
    let (gated, free) = (run(Some(100.0)), run(None));
    assert!(gated[0].0[4] && gated[0].0[6], "{:?}", gated[0].0);
    for i in [4, 6] {
        let taken = gated.iter().position(|(r, _)| !r[i]).unwrap();
        assert!(taken <= 1, "state {i} taken in at k = {taken}");
    }
    let tail = |v: &[([bool; 7], f64)]| v[100..].iter().map(|(_, e)| *e).fold(0.0, f64::max);
    let (a, b) = (tail(&gated), tail(&free));
    assert!(
        a <= 1.1 * b + 1e-3,
        "after 10 s: {a} m gated, {b} m without a gate"
    );
}

#[test]
fn without_the_gate_an_outlier_disables_the_offset_free_controller() {
    // the failure the gate exists for: the estimate takes in 1e300 and the steps fall back
    let cfg = config(ModelKind::Paper, true, Measured::Full, None);
    let faulty = run(&cfg, 100, 4, |_| 1e300);
    let fallbacks = faulty[100..]
        .iter()
        .filter(|(o, _)| !o.status.is_solved())
        .count();
    assert!(fallbacks > 50, "{fallbacks} fallbacks");
}

/// The circle with the robot moved 0.5 m at step 100: per step, whether the gate rejected
/// x, and the position error.
fn moved(gate: Option<f64>) -> Vec<(bool, f64)> {
    let p = RobotParams::default();
    let circle = Circle::new(1.0, 0.5, [0.0, 0.0], 0.0)
        .unwrap()
        .with_duration(30.0)
        .unwrap();
    let cfg = config(ModelKind::Paper, true, Measured::Full, gate);
    let mut lp = ClosedLoop::nominal(p, &cfg, &circle, 1e-3);
    (0..lp.ctrl.n_steps())
        .map(|k| {
            if k == 100 {
                lp.state[4] += 0.5;
            }
            let x = lp.state;
            let out = lp.step(k);
            assert!(out.status.is_solved(), "k = {k}");
            let err = position_error(&lp.ctrl, &x, k);
            (out.estimate.unwrap().rejected[4], err)
        })
        .collect()
}

#[test]
fn a_jump_the_robot_really_made_is_taken_in() {
    // rejected for a few samples, then the gate widens and the filter follows; the run ends
    // as it does without a gate
    let (gated, free) = (moved(Some(100.0)), moved(None));
    let taken = (100..gated.len()).find(|&k| !gated[k].0).unwrap();
    assert!(
        gated[100].0 && (101..=110).contains(&taken),
        "taken in at {taken}"
    );
    let rms =
        |v: &[(bool, f64)]| (v.iter().map(|(_, e)| e * e).sum::<f64>() / v.len() as f64).sqrt();
    let (a, b) = (rms(&gated[200..]), rms(&free[200..]));
    assert!(
        a <= 1.2 * b + 1e-3,
        "last 20 s: {a} m gated, {b} m without a gate"
    );
}

#[test]
fn without_outliers_the_gate_changes_no_input() {
    let p = RobotParams::default();
    for t in table_trajectories().unwrap() {
        for model in [ModelKind::Paper, ModelKind::Exact] {
            let run = |gate| {
                let cfg = config(model, true, Measured::Full, gate);
                ddmpc::simulate(p, cfg, &*t.trajectory, &Default::default()).unwrap()
            };
            let (on, off) = (run(Some(100.0)), run(None));
            let worst =
                on.u.iter()
                    .zip(&off.u)
                    .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
                    .fold(0.0, f64::max);
            assert!(worst <= 1e-12, "{} {}: {worst}", t.name, model.as_str());
        }
    }
}
