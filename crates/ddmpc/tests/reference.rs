//! The reference robot, eqs (14)–(16), and the dynamic reference by discrete inversion.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use ddmpc::{
    dynamics_matrices, Circle, DiscreteModel, FigureEight, Lemniscate, PaperSCurve, Plant,
    RobotParams, Trajectory,
};
use ddmpc::{reference_point, wrap_angle, Reference};
use std::f64::consts::PI;

fn trajectories() -> Vec<Box<dyn Trajectory>> {
    vec![
        Box::new(PaperSCurve),
        Box::new(
            Circle::new(1.5, 1.5, [0.3, -0.2], 0.4)
                .unwrap()
                .with_duration(2.0 * 2.0 * PI / 1.5)
                .unwrap(),
        ),
        Box::new(Circle::new(1.0, -1.0, [0.0, 0.0], 0.0).unwrap()),
        Box::new(FigureEight::new(2.0, 0.8).unwrap()),
        Box::new(Lemniscate::new(2.0, 0.7).unwrap()),
    ]
}

#[test]
fn omega_r_is_the_derivative_of_the_unwrapped_heading() {
    for traj in trajectories() {
        let h = 1e-5;
        let n = 200;
        let dt = traj.duration_s() / n as f64;
        let mut prev: Option<f64> = None;
        for i in 1..n {
            let t = i as f64 * dt;
            let rp = reference_point(traj.as_ref(), t).unwrap();
            let a1 = reference_point(traj.as_ref(), t + h).unwrap().alpha;
            let a0 = reference_point(traj.as_ref(), t - h).unwrap().alpha;
            let fd = wrap_angle(a1 - a0) / (2.0 * h);
            assert!(
                (fd - rp.omega).abs() < 1e-5 * (1.0 + rp.omega.abs()),
                "{traj:?} t = {t}: {fd} vs {}",
                rp.omega
            );
            // v_r from eq (14) against the displacement over a short interval
            let p1 = traj.eval(t + h);
            let p0 = traj.eval(t - h);
            let v_fd =
                ((p1.x[0] - p0.x[0]).powi(2) + (p1.y[0] - p0.y[0]).powi(2)).sqrt() / (2.0 * h);
            assert!(
                (v_fd - rp.v).abs() < 1e-5 * (1.0 + rp.v),
                "{traj:?} t = {t}: {v_fd} vs {}",
                rp.v
            );
            // dv, dω against differences of v, ω
            let r1 = reference_point(traj.as_ref(), t + h).unwrap();
            let r0 = reference_point(traj.as_ref(), t - h).unwrap();
            assert!(((r1.v - r0.v) / (2.0 * h) - rp.dv).abs() < 1e-4 * (1.0 + rp.dv.abs()));
            assert!(
                ((r1.omega - r0.omega) / (2.0 * h) - rp.domega).abs()
                    < 1e-4 * (1.0 + rp.domega.abs())
            );
            prev = Some(rp.alpha);
        }
        assert!(prev.is_some());
    }
}

#[test]
fn heading_is_unwrapped_on_two_laps_of_a_circle() {
    let p = RobotParams::default();
    let cont = dynamics_matrices(&p).unwrap();
    let disc = DiscreteModel::new(&cont, 0.1).unwrap();
    let c = Circle::new(1.5, 1.5, [0.0, 0.0], 0.0).unwrap();
    let laps = c.with_duration(2.0 * 2.0 * PI / 1.5).unwrap();
    let n = (laps.duration_s() / 0.1) as usize + 1;
    let r = Reference::new(&laps, &p, &cont, &disc, n).unwrap();
    let alphas: Vec<f64> = (0..r.len()).map(|k| r.pose(k)[2]).collect();
    for w in alphas.windows(2) {
        let d = w[1] - w[0];
        assert!((d - 1.5 * 0.1).abs() < 1e-9, "heading step {d}");
    }
    // two laps: the unwrapped heading has turned 4π
    assert!((alphas[alphas.len() - 1] - alphas[0] - 1.5 * 0.1 * (n - 1) as f64).abs() < 1e-9);
    assert!(alphas[alphas.len() - 1] - alphas[0] > 4.0 * PI - 0.2);
}

#[test]
fn dynamic_reference_obeys_the_discrete_model_and_reproduces_v_and_omega() {
    let p = RobotParams::default();
    let cont = dynamics_matrices(&p).unwrap();
    for t_s in [0.01, 0.05, 0.1] {
        let disc = DiscreteModel::new(&cont, t_s).unwrap();
        for traj in trajectories() {
            let n = (traj.duration_s() / t_s) as usize + 6;
            let r = Reference::new(traj.as_ref(), &p, &cont, &disc, n).unwrap();
            for k in 0..n - 1 {
                let next = disc.a_d * r.x_d(k) + disc.b_d * r.u_d(k);
                let e = (next - r.x_d(k + 1)).abs().max();
                assert!(
                    e < 1e-10 * (1.0 + r.x_d(k + 1).abs().max()),
                    "k = {k}: model residual {e}"
                );
            }
            for k in 1..n {
                let y = disc.c_d * r.x_d(k);
                assert!(
                    (y[0] - r.v(k)).abs() < 1e-10 * (1.0 + r.v(k)),
                    "v at k = {k}"
                );
                assert!(
                    (y[1] - r.omega(k)).abs() < 1e-10 * (1.0 + r.omega(k).abs()),
                    "omega at k = {k}"
                );
            }
        }
    }
}

#[test]
fn feedforward_stays_in_the_input_range_and_open_loop_stays_near_the_path() {
    let p = RobotParams::default();
    let cont = dynamics_matrices(&p).unwrap();
    let disc = DiscreteModel::new(&cont, 0.1).unwrap();
    let n = 32;
    let r = Reference::new(&PaperSCurve, &p, &cont, &disc, n).unwrap();
    let u: Vec<f64> = (0..n - 1)
        .flat_map(|k| [r.u_d(k)[0], r.u_d(k)[1]])
        .collect();
    let (lo, hi) = u
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    assert!(lo > 0.1 && hi < 0.9, "feed-forward range [{lo}, {hi}]");
    // Fed open loop into the nonlinear plant, started on the reference.
    let plant = Plant::new(&p, 0.1, 1e-4).unwrap();
    let x0 = r.x_d(0);
    let q0 = r.pose(0);
    let mut s = [x0[0], x0[1], x0[2], x0[3], q0[0], q0[1], q0[2]];
    let mut worst: f64 = 0.0;
    for k in 0..n - 1 {
        plant.advance(&mut s, [r.u_d(k)[0], r.u_d(k)[1]]);
        let q = r.pose(k + 1);
        worst = worst.max(((s[4] - q[0]).powi(2) + (s[5] - q[1]).powi(2)).sqrt());
    }
    assert!(worst < 0.1, "open-loop drift {worst} m");
    assert!(
        worst > 1e-3,
        "open-loop drift {worst} m is implausibly small for Euler kinematics"
    );
}

#[test]
fn zero_dynamics_are_stable_over_the_sample_time_range() {
    let p = RobotParams::default();
    let cont = dynamics_matrices(&p).unwrap();
    for t_s in [0.001, 0.005, 0.02, 0.05, 0.1, 0.2] {
        let disc = DiscreteModel::new(&cont, t_s).unwrap();
        let rho = ddmpc::internals::zero_dynamics_radius(&disc).unwrap();
        assert!(rho < 0.85, "T = {t_s}: radius {rho}");
    }
}

#[test]
fn a_stopping_trajectory_is_an_error_naming_v_r() {
    let p = RobotParams::default();
    let cont = dynamics_matrices(&p).unwrap();
    let disc = DiscreteModel::new(&cont, 0.1).unwrap();
    // x = t³ stops at t = 0.
    let stop = ddmpc::PiecewisePolynomial::new(
        vec![0.0, 2.0],
        vec![[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]],
        vec![[0.0; 6]],
    )
    .unwrap();
    let err = Reference::new(&stop, &p, &cont, &disc, 10)
        .unwrap_err()
        .to_string();
    assert!(err.contains("v_r"), "{err}");
}
