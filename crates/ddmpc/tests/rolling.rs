//! The rolling reference: trajectories without end, any step on them, replacing the path
//! while the loop runs, and streamed waypoints.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::PI;

use common::ClosedLoop;

use ddmpc::{
    reference_point, wrap_angle, Circle, Controller, Error, ModelKind, MpcConfig, MpcSettings,
    PaperSCurve, PiecewisePolynomial, RobotParams, Trajectory, Waypoints,
};

fn config(model: ModelKind, max_du: Option<f64>) -> MpcConfig {
    MpcConfig::new(MpcSettings {
        model,
        max_du,
        ..Default::default()
    })
    .unwrap()
}

/// The paper's S moved sideways by `dy` metres.
#[derive(Debug, Clone)]
struct Moved {
    dy: f64,
}

impl Trajectory for Moved {
    fn eval(&self, t: f64) -> ddmpc::PathPoint {
        let mut p = PaperSCurve.eval(t);
        p.y[0] += self.dy;
        p
    }
    fn duration_s(&self) -> f64 {
        PaperSCurve.duration_s()
    }
}

fn distance(s: &[f64; 7], traj: &dyn Trajectory, t: f64) -> f64 {
    let p = traj.eval(t);
    (s[4] - p.x[0]).hypot(s[5] - p.y[0])
}

#[test]
fn switching_paths_mid_run_respects_the_rate_limit_and_follows_the_new_path() {
    for model in [ModelKind::Paper, ModelKind::Exact] {
        // the S's own feed-forward changes by up to 0.07 per step
        let max_du = 0.08;
        let cfg = config(model, Some(max_du));
        let mut binds = false;
        let params = RobotParams::default();
        let mut lp = ClosedLoop::nominal(params, &cfg, &PaperSCurve, 1e-4);
        let new_path = Moved { dy: 0.3 };
        let k_switch = 10;
        // a controller built on the new path, stepped at the same states from the switch on
        let mut fresh = Controller::new(params, cfg.clone(), &new_path).unwrap();
        let mut prev_u: Option<[f64; 2]> = None;
        let mut at_switch = 0.0;
        let mut closest = f64::INFINITY;
        for k in 0..lp.ctrl.n_steps() {
            if k == k_switch {
                lp.ctrl.set_trajectory(&new_path, k).unwrap();
                at_switch = distance(&lp.state, &new_path, k as f64 * cfg.T);
                // the window now reads the new path from k on
                let q = lp.ctrl.reference().pose(k);
                let direct = reference_point(&new_path, k as f64 * cfg.T).unwrap();
                assert!((q[1] - direct.y).abs() < 1e-12, "{model:?}");
            }
            let state = lp.state;
            let out = lp.step(k);
            assert!(
                out.status.is_solved(),
                "{model:?} k = {k}: {:?}",
                out.status
            );
            if k >= k_switch {
                let f = fresh.step(k, &state).unwrap().u;
                for i in 0..2 {
                    assert!(
                        (out.u[i] - f[i]).abs() < 0.01,
                        "{model:?} k = {k}: {:?} vs {f:?} from a controller built on the new path",
                        out.u
                    );
                }
                closest = closest.min(distance(&state, &new_path, k as f64 * cfg.T));
            }
            if let Some(p) = prev_u {
                for i in 0..2 {
                    let du = (out.u[i] - p[i]).abs();
                    assert!(du <= max_du + 1e-9, "{model:?} k = {k}: Δu = {du}");
                    binds |= k >= k_switch && du > max_du - 1e-6;
                }
            }
            prev_u = Some(out.u);
        }
        assert!(at_switch > 0.25, "{model:?}: {at_switch}");
        assert!(
            binds,
            "{model:?}: the rate limit never binds after the switch"
        );
        assert!(
            closest < 0.5 * at_switch,
            "{model:?}: {closest} m from the new path at best, {at_switch} m at the switch"
        );
    }
}

/// The window computes, one stage per step, exactly what computing the whole trajectory's
/// reference and stage models at once gives, so the closed loop is that of a precomputed
/// controller bit for bit: every step of the paper scenario, both models, with a current
/// limit and a rate limit so that the QP path runs too.
#[test]
fn the_window_holds_the_precomputed_reference_and_stages_bit_for_bit() {
    for (model, n) in [
        (ModelKind::Paper, 5),
        (ModelKind::Exact, 5),
        (ModelKind::Exact, 20),
    ] {
        let cfg = MpcConfig::new(MpcSettings {
            model,
            N: n,
            max_current: Some(3.0),
            max_du: Some(0.05),
            ..Default::default()
        })
        .unwrap();
        let params = RobotParams::default();
        let mut lp = ClosedLoop::nominal(params, &cfg, &PaperSCurve, 1e-4);
        let steps = lp.ctrl.n_steps();
        let (r_all, m_all) =
            ddmpc::internals::precomputed(&params, &cfg, &PaperSCurve, steps + n + 1).unwrap();
        for k in 0..steps {
            lp.step(k);
            let (r, m) = (lp.ctrl.reference(), ddmpc::internals::model(&lp.ctrl));
            for s in k..k + n {
                assert_eq!(
                    r.sample(s),
                    r_all.sample(s),
                    "{model:?} N = {n}, k = {k}: sample {s}"
                );
            }
            // the window's last sample has no input yet: that needs the sample after it
            let (last, want) = (r.sample(k + n), r_all.sample(k + n));
            assert!(
                last.pose == want.pose && last.x_d == want.x_d,
                "{model:?} k = {k}"
            );
            for s in k..k + n {
                assert!(
                    m.a(s) == m_all.a(s) && m.b(s) == m_all.b(s) && m.c(s) == m_all.c(s),
                    "{model:?} N = {n}, k = {k}: stage {s}"
                );
            }
        }
    }
}

#[test]
fn replacing_the_path_by_itself_changes_no_bit() {
    for model in [ModelKind::Paper, ModelKind::Exact] {
        let cfg = config(model, Some(0.05));
        let params = RobotParams::default();
        let mut a = ClosedLoop::nominal(params, &cfg, &PaperSCurve, 1e-4);
        let mut b = Controller::new(params, cfg.clone(), &PaperSCurve).unwrap();
        a.state[4] += 0.05;
        for k in 0..a.ctrl.n_steps() {
            if k % 7 == 3 {
                b.set_trajectory(&PaperSCurve, k).unwrap();
            }
            let ub = b.step(k, &a.state).unwrap().u;
            let ua = a.step(k).u;
            assert_eq!(
                ua.map(f64::to_bits),
                ub.map(f64::to_bits),
                "{model:?} k = {k}"
            );
        }
    }
}

#[test]
fn bad_replacements_are_errors_that_leave_the_old_path() {
    let cfg = config(ModelKind::Paper, Some(0.05));
    let params = RobotParams::default();
    let mut a = Controller::new(params, cfg.clone(), &PaperSCurve).unwrap();
    let mut b = Controller::new(params, cfg.clone(), &PaperSCurve).unwrap();
    let run = |c: &mut Controller, k: usize| {
        let mut s = c.reference_state(k).unwrap();
        s[5] += 0.02;
        c.step(k, &s).unwrap().u
    };
    for k in 0..6 {
        assert_eq!(run(&mut a, k), run(&mut b, k));
    }
    // a path that stops where its first horizon reads it
    let still = PiecewisePolynomial::new(
        vec![0.0, 100.0],
        vec![[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]],
        vec![[2.0, 0.0, 0.0, 0.0, 0.0, 0.0]],
    )
    .unwrap();
    let e = b.set_trajectory(&still, 6).unwrap_err();
    assert!(matches!(e, Error::InvalidValue { .. }), "{e}");
    assert!(
        e.to_string().contains("v_r") && e.to_string().contains("stops"),
        "{e}"
    );
    // back in time: step 5 was taken
    let e = b.set_trajectory(&Moved { dy: 0.1 }, 5).unwrap_err();
    assert!(
        e.to_string().contains("k_start") && e.to_string().contains("back in time"),
        "{e}"
    );
    // after its own end: the S lasts π s, 32 steps
    let e = b.set_trajectory(&Moved { dy: 0.1 }, 40).unwrap_err();
    assert!(
        e.to_string().contains("k_start") && e.to_string().contains("after the trajectory's end"),
        "{e}"
    );
    // a duration that is not one
    #[derive(Debug, Clone)]
    struct NoTime;
    impl Trajectory for NoTime {
        fn eval(&self, t: f64) -> ddmpc::PathPoint {
            PaperSCurve.eval(t)
        }
        fn duration_s(&self) -> f64 {
            f64::NAN
        }
    }
    let e = b.set_trajectory(&NoTime, 6).unwrap_err();
    assert!(e.to_string().contains("duration"), "{e}");
    assert_eq!(b.n_steps(), a.n_steps());
    // the old path is still in force, bit for bit
    for k in 6..a.n_steps() {
        assert_eq!(
            run(&mut a, k).map(f64::to_bits),
            run(&mut b, k).map(f64::to_bits),
            "k = {k}"
        );
    }
}

#[test]
fn periodic_trajectories_run_for_ever_when_asked_and_one_lap_by_default() {
    let c = Circle::new(1.5, 1.5, [0.0, 0.0], 0.0).unwrap();
    assert!((c.duration_s() - 2.0 * PI / 1.5).abs() < 1e-15);
    let cfg = MpcConfig::default();
    let one_lap = Controller::new(RobotParams::default(), cfg.clone(), &c).unwrap();
    assert_eq!(one_lap.n_steps(), 42);
    let endless = c.with_duration(f64::INFINITY).unwrap();
    let mut ctrl = Controller::new(RobotParams::default(), cfg.clone(), &endless).unwrap();
    assert_eq!(ctrl.n_steps(), usize::MAX);
    for bad in [f64::NAN, -1.0, 0.0, f64::NEG_INFINITY] {
        assert!(c.with_duration(bad).is_err(), "{bad}");
    }
    // any step, far ahead, back again: the same answer as a controller started there
    let k_far = 1_234_567;
    for k in [3, k_far, 5, k_far + 1, 3] {
        let s = ctrl.reference_state(k).unwrap();
        ctrl.reset();
        let u = ctrl.step(k, &s).unwrap().u;
        let mut fresh = Controller::new(RobotParams::default(), cfg.clone(), &endless).unwrap();
        let v = fresh.step(k, &s).unwrap().u;
        for i in 0..2 {
            assert!((u[i] - v[i]).abs() < 1e-10, "k = {k}: {u:?} vs {v:?}");
        }
    }
}

#[test]
fn the_reference_at_step_1e8_matches_a_direct_evaluation() {
    // one lap in exactly 200 steps of T = 0.01 (up to the rounding of π and 0.01)
    let circle = Circle::new(1.0, PI, [0.5, -0.5], 0.2)
        .unwrap()
        .with_duration(f64::INFINITY)
        .unwrap();
    let cfg = MpcConfig::new(MpcSettings {
        T: 0.01,
        N: 10,
        ..Default::default()
    })
    .unwrap();
    let mut ctrl = Controller::new(RobotParams::default(), cfg, &circle).unwrap();
    let k = 100_000_000usize;
    let far = ctrl.sample_reference(k, k + 2).unwrap();
    // the same phase early in the run, where k·T is small and exact to the last bit
    let near = ctrl.sample_reference(400, 402).unwrap();
    let direct = reference_point(&circle, k as f64 * 0.01).unwrap();
    let q = far.pose(k);
    assert!(
        (q[0] - direct.x).abs() < 1e-9 && (q[1] - direct.y).abs() < 1e-9,
        "{q:?} vs {direct:?}"
    );
    assert!(wrap_angle(q[2] - direct.alpha).abs() < 1e-9);
    assert!((far.v(k) - direct.v).abs() < 1e-12 && (far.omega(k) - direct.omega).abs() < 1e-12);
    let nq = near.pose(400);
    assert!((q[0] - nq[0]).abs() < 1e-9 && (q[1] - nq[1]).abs() < 1e-9);
    let (xf, xn) = (far.x_d(k), near.x_d(400));
    let (uf, un) = (far.u_d(k), near.u_d(400));
    assert!(
        (xf - xn).abs().max() < 1e-8 * (1.0 + xn.abs().max()),
        "{xf} vs {xn}"
    );
    assert!((uf - un).abs().max() < 1e-9, "{uf} vs {un}");
    // and a step there works
    let s = ctrl.reference_state(k).unwrap();
    let out = ctrl.step(k, &s).unwrap();
    assert!(out.status.is_solved());
    for i in 0..2 {
        assert!(
            (out.u[i] - uf[i]).abs() < 1e-6,
            "on the reference the input is the feed-forward"
        );
    }
}

#[test]
fn streamed_waypoints_are_followed_without_rebuilding_the_controller() {
    let max_du = 0.05;
    let cfg = config(ModelKind::Paper, Some(max_du));
    let params = RobotParams::default();
    // a planner streams a point on a wave every second, 3 s ahead of the robot
    let point = |t: f64| (0.5 * t, 0.4 * (0.6 * t).sin());
    let (t0, t1, t2) = (0.0, 1.0, 2.0);
    let ((x0, y0), (x1, y1), (x2, y2)) = (point(t0), point(t1), point(t2));
    let mut path = Waypoints::new(&[t0, t1, t2], &[x0, x1, x2], &[y0, y1, y2]).unwrap();
    let mut next_t = 3.0;
    let mut lp = ClosedLoop::nominal(params, &cfg, &path, 1e-4);
    let mut prev_u: Option<[f64; 2]> = None;
    let mut worst: f64 = 0.0;
    for k in 0..200 {
        let t = k as f64 * cfg.T;
        if t + 2.0 >= next_t {
            let (x, y) = point(next_t);
            path.append(next_t, x, y).unwrap();
            lp.ctrl.set_trajectory(&path, k).unwrap();
            next_t += 1.0;
        }
        let out = lp.step(k);
        assert!(out.status.is_solved(), "k = {k}: {:?}", out.status);
        if let Some(p) = prev_u {
            assert!((out.u[0] - p[0]).abs() <= max_du + 1e-9);
            assert!((out.u[1] - p[1]).abs() <= max_du + 1e-9);
        }
        prev_u = Some(out.u);
        worst = worst.max(distance(&lp.state, &path, t + cfg.T));
    }
    assert_eq!(path.times().len(), 22);
    assert!(
        worst < 0.02,
        "worst distance to the streamed path {worst} m"
    );
    // a point before the last one is refused and changes nothing
    let before = path.clone();
    assert!(path.append(next_t - 1.5, 0.0, 0.0).is_err());
    assert_eq!(before, path);
}
