//! Bad input gets an error naming the field and value and leaves the controller as it was;
//! solver trouble gives a bounded fallback, never NaN.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ddmpc::{
    robustness::scaled_params, simulate, Circle, Controller, Error, FigureEight, MeasurementNoise,
    ModelKind, MpcConfig, MpcSettings, PaperSCurve, PiecewisePolynomial, RobotParams,
    SimulationOptions, SolvePath, Solver, StepOutput, StepStatus, Trajectory,
};

fn on_reference(ctrl: &Controller, k: usize) -> [f64; 7] {
    let r = ctrl.reference_state(k).unwrap();
    let (x, q) = (&r[..4], &r[4..]);
    [
        x[0],
        x[1],
        x[2],
        x[3],
        q[0] + 0.02,
        q[1] - 0.01,
        q[2] + 0.01,
    ]
}

fn msg(e: Error) -> String {
    e.to_string()
}

#[test]
fn bad_step_arguments_are_named_and_change_nothing() {
    let mut a =
        Controller::new(RobotParams::default(), MpcConfig::default(), &PaperSCurve).unwrap();
    let mut b =
        Controller::new(RobotParams::default(), MpcConfig::default(), &PaperSCurve).unwrap();
    for k in 0..4 {
        let s = on_reference(&a, k);
        assert_eq!(a.step(k, &s).unwrap().u, b.step(k, &s).unwrap().u);
    }
    let good = on_reference(&a, 4);
    let n = a.n_steps();
    let past_end = format!("`k` = {n}: past the end");
    let cases: Vec<(usize, Vec<f64>, &str)> = vec![
        (4, good[..6].to_vec(), "`state` has shape 6"),
        (4, [good.as_slice(), &[0.0]].concat(), "`state` has shape 8"),
        (
            4,
            {
                let mut s = good.to_vec();
                s[2] = f64::NAN;
                s
            },
            "`state[2] (wL)` = NaN",
        ),
        (
            4,
            {
                let mut s = good.to_vec();
                s[6] = f64::INFINITY;
                s
            },
            "`state[6] (alpha)` = inf",
        ),
        (n, good.to_vec(), past_end.as_str()),
        (usize::MAX, good.to_vec(), "`k` ="),
    ];
    for (k, s, expect) in cases {
        let e = msg(a.step(k, &s).unwrap_err());
        assert!(e.contains(expect), "{e:?} lacks {expect:?}");
    }
    // the next valid step is the one the untouched controller computes
    let ua = a.step(4, &good).unwrap();
    let ub = b.step(4, &good).unwrap();
    assert_eq!(ua.u, ub.u);
}

#[test]
fn bad_parameters_configs_and_trajectories_are_named() {
    let p = RobotParams {
        L: -1e-3,
        ..Default::default()
    };
    assert!(
        msg(Controller::new(p, MpcConfig::default(), &PaperSCurve).unwrap_err())
            .contains("`L` = -0.001")
    );
    let p = RobotParams {
        m: f64::NAN,
        ..Default::default()
    };
    assert!(
        msg(Controller::new(p, MpcConfig::default(), &PaperSCurve).unwrap_err())
            .contains("`m` = NaN")
    );
    // an invalid config cannot be made, so no controller gets one
    let e = MpcConfig::new(MpcSettings {
        N: 0,
        ..Default::default()
    })
    .unwrap_err();
    assert!(msg(e).contains("`N` = 0"));
    // an invalid config cannot be made, so no controller gets one
    let e = MpcConfig::new(MpcSettings {
        u_min: 0.8,
        u_max: 0.2,
        ..Default::default()
    })
    .unwrap_err();
    assert!(msg(e).contains("`u_min` = 0.8"));
    // an invalid config cannot be made, so no controller gets one
    let e = MpcConfig::new(MpcSettings {
        Qy: [1.0, f64::INFINITY, 1.0],
        ..Default::default()
    })
    .unwrap_err();
    assert!(msg(e).contains("`Qy[1]` = inf"));
    // an invalid config cannot be made, so no controller gets one
    let e = MpcConfig::new(MpcSettings {
        T: -0.1,
        ..Default::default()
    })
    .unwrap_err();
    assert!(msg(e).contains("`T` = -0.1"));
    // non-increasing breakpoints, non-finite coefficients, a trajectory that stops
    let e = PiecewisePolynomial::new(vec![0.0, 1.0, 1.0], vec![[0.0; 6]; 2], vec![[0.0; 6]; 2])
        .unwrap_err();
    assert!(msg(e).contains("`breaks[2]` = 1"));
    let e = PiecewisePolynomial::new(
        vec![0.0, 1.0],
        vec![[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0]],
        vec![[0.0; 6]],
    )
    .unwrap_err();
    assert!(msg(e).contains("`coeffs_x[0][1]` = NaN"));
    let still = PiecewisePolynomial::new(
        vec![0.0, 3.0],
        vec![[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]],
        vec![[2.0, 0.0, 0.0, 0.0, 0.0, 0.0]],
    )
    .unwrap();
    let e = msg(Controller::new(RobotParams::default(), MpcConfig::default(), &still).unwrap_err());
    assert!(e.contains("v_r") && e.contains("stops"), "{e}");
    assert!(msg(Circle::new(0.0, 1.0, [0.0, 0.0], 0.0).unwrap_err()).contains("`radius` = 0"));
    // simulation options
    let o = SimulationOptions {
        t_end_s: Some(100.0),
        ..Default::default()
    };
    assert!(msg(simulate(
        RobotParams::default(),
        MpcConfig::default(),
        &PaperSCurve,
        &o
    )
    .unwrap_err())
    .contains("`t_end` = 100"));
    let o = SimulationOptions {
        plant_substep_s: 0.0,
        ..Default::default()
    };
    assert!(msg(simulate(
        RobotParams::default(),
        MpcConfig::default(),
        &PaperSCurve,
        &o
    )
    .unwrap_err())
    .contains("`plant_substep` = 0"));
}

#[test]
fn iteration_limit_falls_back_to_the_clamped_feedforward() {
    let cfg = MpcConfig::new(MpcSettings {
        max_iterations: 1,
        // force the interior-point solve on every step
        fast_path: false,
        solver: Solver::Clarabel,
        u_max: 0.8,
        ..Default::default()
    })
    .unwrap();
    let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap();
    for k in 0..ctrl.n_steps() {
        let s = on_reference(&ctrl, k);
        let out = ctrl.step(k, &s).unwrap();
        assert_eq!(out.status, StepStatus::MaxIterations);
        let ff = ctrl.feedforward(k).unwrap();
        assert_eq!(out.u, [ff[0].clamp(0.0, 0.8), ff[1].clamp(0.0, 0.8)]);
    }
}

#[test]
fn time_limit_falls_back() {
    let cfg = MpcConfig::new(MpcSettings {
        time_limit: Some(1e-12),
        fast_path: false,
        solver: Solver::Clarabel,
        N: 20,
        ..Default::default()
    })
    .unwrap();
    let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap();
    let s = on_reference(&ctrl, 3);
    let out = ctrl.step(3, &s).unwrap();
    assert_eq!(out.status, StepStatus::MaxTime);
    assert!(out
        .u
        .iter()
        .all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
}

/// Every step of the S-curve with the 4 A limit on the active set (no fast path), 2 cm off
/// the reference: `(output, clamped feed-forward)`.
fn active_set_steps(max_iterations: u32, time_limit: Option<f64>) -> Vec<(StepOutput, [f64; 2])> {
    let cfg = MpcConfig::new(MpcSettings {
        max_iterations,
        time_limit,
        max_current: Some(4.0),
        fast_path: false,
        solver: Solver::ActiveSet,
        N: 20,
        ..Default::default()
    })
    .unwrap();
    let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap();
    (0..ctrl.n_steps())
        .map(|k| {
            let out = ctrl.step(k, &on_reference(&ctrl, k)).unwrap();
            let ff = ctrl.feedforward(k).unwrap();
            (out, [ff[0].clamp(0.0, 1.0), ff[1].clamp(0.0, 1.0)])
        })
        .collect()
}

#[test]
fn the_active_set_honours_the_iteration_limit() {
    let free = active_set_steps(1000, None);
    let most = free.iter().map(|(o, _)| o.iterations).max().unwrap();
    assert!(
        most >= 2,
        "the limit must bind somewhere: {most} iterations at most"
    );
    assert!(free.iter().all(|(o, _)| o.status == StepStatus::Solved));
    let cut = active_set_steps(1, None);
    let mut hit = 0;
    for (k, (out, ff)) in cut.iter().enumerate() {
        assert!(
            out.iterations <= 1,
            "k = {k}: {} iterations",
            out.iterations
        );
        match out.status {
            StepStatus::Solved => {}
            StepStatus::MaxIterations => {
                hit += 1;
                assert_eq!(
                    out.path,
                    SolvePath::ActiveSet,
                    "k = {k}: no Clarabel after a limit"
                );
                assert_eq!(
                    out.u, *ff,
                    "k = {k}: the fallback is the clamped feed-forward"
                );
            }
            s => panic!("k = {k}: {s:?}"),
        }
    }
    assert!(hit > 0);
}

/// The option matrix of `time_limit`: both models, offset-free on and off, no limit and the
/// 4 A limit at and between the samples, the S-curve, a circle and a figure eight, the
/// nominal plant and a +20 % plant with noise. A limit that never fires changes no input, bit
/// for bit; one that fires before any iteration leaves every step solved or cut (`MaxTime`,
/// no other fallback) with its input in `[0, 1]`.
#[test]
fn time_limits_across_the_option_matrix() {
    let circle = Circle::new(1.0, 0.5, [0.0, 0.0], 0.0)
        .unwrap()
        .with_duration(4.0)
        .unwrap();
    let eight = FigureEight {
        amplitude_m: 2.0,
        angular_rate_rad_s: 0.8,
        duration_s: 4.0,
    };
    let trajectories: [&dyn Trajectory; 3] = [&PaperSCurve, &circle, &eight];
    let nominal = SimulationOptions::default();
    let perturbed = SimulationOptions {
        plant_params: Some(scaled_params(&RobotParams::default(), 1.2)),
        noise: Some(MeasurementNoise {
            position_m: 0.01,
            angle_rad: 0.01,
            relative_speed: 0.02,
            relative_current: 0.02,
            seed: 1,
        }),
        ..Default::default()
    };
    let mut runs = 0;
    let mut cut = 0;
    for model in [ModelKind::Paper, ModelKind::Exact] {
        for offset_free in [false, true] {
            for (max_current, between) in [(None, false), (Some(4.0), false), (Some(4.0), true)] {
                for traj in trajectories {
                    for opts in [&nominal, &perturbed] {
                        let run = |time_limit| {
                            let cfg = MpcConfig::new(MpcSettings {
                                model,
                                offset_free,
                                max_current,
                                current_limit_between_samples: between,
                                time_limit,
                                ..Default::default()
                            })
                            .unwrap();
                            simulate(RobotParams::default(), cfg, traj, opts).unwrap()
                        };
                        let what = format!("{model:?}, offset-free {offset_free}, {max_current:?} (between {between})");
                        let free = run(None);
                        let loose = run(Some(1e3));
                        assert_eq!(loose.u, free.u, "{what}");
                        assert_eq!(loose.status, free.status, "{what}");
                        let tight = run(Some(1e-12));
                        for (k, (u, status)) in tight.u.iter().zip(&tight.status).enumerate() {
                            assert!(
                                matches!(status, StepStatus::Solved | StepStatus::MaxTime),
                                "{what}, k = {k}: {status:?}"
                            );
                            assert!(u.iter().all(|v| (0.0..=1.0).contains(v)), "{what}: {u:?}");
                        }
                        cut += tight
                            .status
                            .iter()
                            .filter(|s| **s == StepStatus::MaxTime)
                            .count();
                        runs += 1;
                    }
                }
            }
        }
    }
    assert_eq!(runs, 72);
    assert!(cut > 0);
}

#[test]
fn the_active_set_honours_the_time_limit() {
    let free = active_set_steps(1000, None);
    // a limit that passes before the first iteration: every step that iterates stops
    let cut = active_set_steps(1000, Some(1e-12));
    let mut hit = 0;
    for (k, ((out, ff), (f, _))) in cut.iter().zip(&free).enumerate() {
        match out.status {
            StepStatus::Solved => assert_eq!(out.iterations, 0, "k = {k}"),
            StepStatus::MaxTime => {
                hit += 1;
                assert_eq!(out.path, SolvePath::ActiveSet, "k = {k}");
                assert_eq!(out.u, *ff, "k = {k}");
                assert!(f.iterations > 0 || k > 0, "k = {k}");
            }
            s => panic!("k = {k}: {s:?}"),
        }
    }
    assert!(hit > 0);
    // a limit that never binds changes nothing, bit for bit
    let loose = active_set_steps(1000, Some(1e3));
    for (k, ((a, _), (b, _))) in loose.iter().zip(&free).enumerate() {
        assert_eq!(
            (a.u, a.status, a.iterations),
            (b.u, b.status, b.iterations),
            "k = {k}"
        );
    }
}

#[test]
fn infeasible_hard_constraints_fall_back() {
    // u fixed at 0.9 but the rate limit from the feed-forward (~0.5) forbids reaching it at k = 0
    let cfg = MpcConfig::new(MpcSettings {
        u_min: 0.9,
        u_max: 0.9,
        max_du: Some(0.01),
        ..Default::default()
    })
    .unwrap();
    let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap();
    let s = on_reference(&ctrl, 0);
    let out = ctrl.step(0, &s).unwrap();
    assert_eq!(out.status, StepStatus::Infeasible, "{out:?}");
    assert_eq!(out.u, [0.9, 0.9]);
    // from then on the previous input is admissible and the QP is feasible again
    let s = on_reference(&ctrl, 1);
    assert!(ctrl.step(1, &s).unwrap().status.is_solved());
}

#[test]
fn far_off_states_stay_bounded_and_finite() {
    let mut ctrl = Controller::new(
        RobotParams::default(),
        MpcConfig::new(MpcSettings {
            max_current: Some(4.0),
            ..Default::default()
        })
        .unwrap(),
        &PaperSCurve,
    )
    .unwrap();
    for (k, s) in [
        (2, [1e6, -1e6, 1e9, -1e9, 1e8, -1e8, 1e3]),
        (3, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        (4, [-50.0, 50.0, -1e4, 1e4, -30.0, 30.0, -20.0]),
    ] {
        let out = ctrl.step(k, &s).unwrap();
        assert!(
            out.u
                .iter()
                .all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
            "{out:?}"
        );
    }
}

#[test]
fn numerical_trouble_from_extreme_weights_is_reported_and_bounded() {
    // Valid but absurd weights drive Clarabel itself into trouble; each status is forced here
    // by real solves, not mocked.
    let cases = [
        ([1.0; 3], [1e-300; 2], 1e300, StepStatus::NumericalError),
        (
            [1e150; 3],
            [1e-150; 2],
            1e4,
            StepStatus::InsufficientProgress,
        ),
    ];
    for (qy, rdu, w, expected) in cases {
        let cfg = MpcConfig::new(MpcSettings {
            Qy: qy,
            Rdu: rdu,
            soft_constraint_weight: w,
            max_current: Some(4.0),
            fast_path: false,
            solver: Solver::Clarabel,
            ..Default::default()
        })
        .unwrap();
        let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap();
        let mut seen = 0;
        for k in 0..ctrl.n_steps() {
            let s = on_reference(&ctrl, k);
            let out = ctrl.step(k, &s).unwrap();
            assert!(
                out.u
                    .iter()
                    .all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
                "{out:?}"
            );
            if out.status == expected {
                seen += 1;
                let ff = ctrl.feedforward(k).unwrap();
                assert_eq!(out.u, [ff[0].clamp(0.0, 1.0), ff[1].clamp(0.0, 1.0)]);
            }
        }
        assert!(seen > 0, "{expected:?} never occurred");
    }
}
