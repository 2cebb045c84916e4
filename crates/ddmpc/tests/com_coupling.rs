//! The chassis terms of a centre of mass ahead of the axle (`com_coupling`): the force matrix
//! against a numerical solve of the force and moment balances, the plant against an
//! independent fine integration, the exact model's stages against central differences of the
//! coupled plant, the reference's feed-forward on that plant, and the closed loops.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::Rng;
use ddmpc::{
    chassis_force_matrix, dynamics_matrices, simulate, Circle, FigureEight, ModelKind, MpcConfig,
    MpcSettings, PaperSCurve, Plant, RobotParams, SimulationOptions, Trajectory,
};
use nalgebra::{SMatrix, SVector, Vector4};

fn coupled(p: RobotParams) -> RobotParams {
    RobotParams {
        com_coupling: true,
        ..p
    }
}

/// `[dω_L, dω_R]` from the wheels' torque balances and the chassis' Newton–Euler equations
/// about B with the centre of mass `lT` ahead: `m (v̇ − lT ω²) = F_wheels − kv v + f` and
/// `(JT + m lT²) ω̇ + m lT v ω = τ_wheels − kw ω + t`, for extra force `f` and moment `t`.
fn wheel_accelerations(
    p: &RobotParams,
    x: &Vector4<f64>,
    f: f64,
    t: f64,
    coupling: bool,
) -> [f64; 2] {
    let rg = p.r / p.pG;
    let l = p.lL + p.lR;
    let (il, ir, wl, wr) = (x[0], x[1], x[2], x[3]);
    let v = rg / l * (p.lR * wl + p.lL * wr);
    let w = rg / l * (wr - wl);
    let (f, t) = if coupling {
        (f + p.m * p.lT * w * w, t - p.m * p.lT * v * w)
    } else {
        (f, t)
    };
    // unknowns [dω_L, dω_R, M_L, M_R]; v̇ = rg/l (lR dω_L + lL dω_R), ω̇ = rg/l (dω_R − dω_L)
    let jb = p.JT + p.m * p.lT * p.lT;
    #[rustfmt::skip]
    let m = SMatrix::<f64, 4, 4>::from_row_slice(&[
        p.J, 0.0, 1.0, 0.0,
        0.0, p.J, 0.0, 1.0,
        p.m * rg / l * p.lR, p.m * rg / l * p.lL, -1.0 / rg, -1.0 / rg,
        -jb * rg / l, jb * rg / l, p.lL / rg, -p.lR / rg,
    ]);
    let rhs = SVector::<f64, 4>::new(
        p.K * il - p.kr * wl,
        p.K * ir - p.kr * wr,
        -p.kv * v + f,
        -p.kw * w + t,
    );
    let d = m.lu().solve(&rhs).unwrap();
    [d[0], d[1]]
}

#[test]
fn the_force_matrix_matches_a_solve_of_the_balances() {
    let mut rng = Rng(11);
    for _ in 0..50 {
        let p = rng.params();
        let g = chassis_force_matrix(&p);
        let x = Vector4::new(0.3, -0.2, 20.0, 35.0);
        let base = wheel_accelerations(&p, &x, 0.0, 0.0, false);
        for (col, (f, t)) in [(1.0, 0.0), (0.0, 1.0)].into_iter().enumerate() {
            let d = wheel_accelerations(&p, &x, f, t, false);
            assert_eq!((g[(0, col)], g[(1, col)]), (0.0, 0.0));
            for r in 0..2 {
                let want = d[r] - base[r];
                assert!(
                    (g[(2 + r, col)] - want).abs() <= 1e-9 * want.abs().max(1e-300),
                    "G[{}, {col}] = {} vs {want} for {p:?}",
                    2 + r,
                    g[(2 + r, col)]
                );
            }
        }
        // and the balances reproduce A_D's mechanical rows: the same equations as eq (10)
        let a = dynamics_matrices(&p).unwrap().a;
        let ax = a * x;
        for r in 0..2 {
            assert!((ax[2 + r] - base[r]).abs() <= 1e-9 * ax[2 + r].abs().max(1.0));
        }
    }
}

/// Plain RK4 on all seven states with 10 µs steps, the wheel accelerations from the balances.
fn reference_rk4(p: &RobotParams, s0: [f64; 7], u: [f64; 2], t: f64) -> [f64; 7] {
    let f = |s: &SVector<f64, 7>| {
        let x = Vector4::new(s[0], s[1], s[2], s[3]);
        let (il, ir, wl, wr) = (x[0], x[1], x[2], x[3]);
        let dil = (u[0] * p.U0 - (p.R + p.Rz) * il - p.Rz * ir - p.K * wl) / p.L;
        let dir = (u[1] * p.U0 - (p.R + p.Rz) * ir - p.Rz * il - p.K * wr) / p.L;
        let dw = wheel_accelerations(p, &x, 0.0, 0.0, p.com_coupling);
        let rg = p.r / p.pG;
        let l = p.lL + p.lR;
        let v = rg / l * (p.lR * wl + p.lL * wr);
        let w = rg / l * (wr - wl);
        SVector::<f64, 7>::from_column_slice(&[
            dil,
            dir,
            dw[0],
            dw[1],
            v * s[6].cos(),
            v * s[6].sin(),
            w,
        ])
    };
    common::rk4_fine(s0, t, f)
}

#[test]
fn the_coupled_plant_matches_an_independent_fine_integration() {
    let p = coupled(RobotParams::default());
    let plant = Plant::new(&p, 0.1, 1e-3).unwrap();
    let uncoupled = Plant::new(&RobotParams::default(), 0.1, 1e-3).unwrap();
    let mut s = [0.3, -0.2, 30.0, 45.0, 0.5, -1.0, 2.9];
    let (mut s_ref, mut s_lin) = (s, s);
    for (k, u) in [[0.9, 0.1], [0.2, 0.8], [0.5, 0.5], [1.0, 0.0], [0.0, 1.0]]
        .iter()
        .enumerate()
    {
        plant.advance(&mut s, *u);
        uncoupled.advance(&mut s_lin, *u);
        s_ref = reference_rk4(&p, s_ref, *u, 0.1);
        for i in 0..7 {
            let scale = if i < 4 { 1.0 + s_ref[i].abs() } else { 1.0 };
            assert!(
                (s[i] - s_ref[i]).abs() / scale < 1e-7,
                "sample {k}, state {i}: {} vs {}",
                s[i],
                s_ref[i]
            );
        }
    }
    // the terms are not negligible: the robot without them ends elsewhere
    let apart = ((s[4] - s_lin[4]).powi(2) + (s[5] - s_lin[5]).powi(2)).sqrt();
    assert!(apart > 0.01, "coupled and uncoupled plants {apart} m apart");
}

#[test]
fn coupled_exact_stages_match_central_differences_of_the_coupled_plant() {
    let p = coupled(RobotParams::default());
    let cfg = MpcConfig::new(MpcSettings {
        model: ModelKind::Exact,
        ..Default::default()
    })
    .unwrap();
    let eight = FigureEight::new(2.0, 0.8).unwrap();
    let trajs: [(&str, &dyn Trajectory); 2] = [("S-curve", &PaperSCurve), ("eight", &eight)];
    for (name, traj) in trajs {
        let ks = [0, 7, 15, 30];
        let worst = common::stages_against_plant(&p, &cfg, traj, &ks);
        println!("{name}: worst entry at {worst} of its tolerance");
        assert!(
            worst <= 1.0,
            "{name}: worst entry at {worst} of its tolerance"
        );
        // the same check fails for the stages that leave the terms out
        let plain = RobotParams {
            com_coupling: false,
            ..p
        };
        let (r_plain, m_plain) = ddmpc::internals::precomputed(&plain, &cfg, traj, 32).unwrap();
        let (r, m) = ddmpc::internals::precomputed(&p, &cfg, traj, 32).unwrap();
        let differs = ks.iter().any(|&k| {
            m.a(k)
                .iter()
                .zip(m_plain.a(k))
                .any(|(a, b)| (a - b).abs() > 1e-3 * (1.0 + a.abs()))
        });
        assert!(differs, "{name}: the coupling changes no stage");
        // the reference's feed-forward differs too: it carries the terms
        let du = (0..30)
            .map(|k| (r.u_d(k) - r_plain.u_d(k)).abs().max())
            .fold(0.0, f64::max);
        assert!(du > 1e-3, "{name}: feed-forward changed by {du}");
    }
}

/// Feed-forward alone on the coupled plant for `seconds`, from the reference robot's state:
/// the largest error of the plant's `[v_B, ω_B]` against `[v_r, ω_r]` at the samples.
fn open_loop_velocity_error(p_model: &RobotParams, traj: &dyn Trajectory, seconds: f64) -> f64 {
    let cfg = MpcConfig::default();
    let n = (seconds / cfg.T).round() as usize;
    let (r, _) = ddmpc::internals::precomputed(p_model, &cfg, traj, n + 1).unwrap();
    let plant = Plant::new(&coupled(*p_model), cfg.T, 1e-4).unwrap();
    let c = dynamics_matrices(p_model).unwrap().c;
    let (x, q) = (r.x_d(0), r.pose(0));
    let mut s = [x[0], x[1], x[2], x[3], q[0], q[1], q[2]];
    let mut worst: f64 = 0.0;
    for k in 0..n {
        plant.advance(&mut s, [r.u_d(k)[0], r.u_d(k)[1]]);
        let y = c * Vector4::new(s[0], s[1], s[2], s[3]);
        worst = worst
            .max((y[0] - r.v(k + 1)).abs())
            .max((y[1] - r.omega(k + 1)).abs());
    }
    worst
}

#[test]
fn the_coupled_feed_forward_gives_the_coupled_plant_the_reference_velocities() {
    let p = RobotParams::default();
    let circle = Circle::new(1.0, 0.5, [0.0, 0.0], 0.0).unwrap();
    let eight = FigureEight::new(2.0, 0.8).unwrap();
    let trajs: [(&str, &dyn Trajectory, f64); 3] = [
        ("S-curve", &PaperSCurve, 3.0),
        ("circle", &circle, 10.0),
        ("eight", &eight, 5.0),
    ];
    for (name, traj, seconds) in trajs {
        let with = open_loop_velocity_error(&coupled(p), traj, seconds);
        let without = open_loop_velocity_error(&p, traj, seconds);
        // the model's sample map is the plant's to its sub-step rule
        assert!(with < 1e-6, "{name}: {with} off with the terms");
        assert!(
            without > 1e3 * with.max(1e-9),
            "{name}: {without} without, {with} with"
        );
    }
}

fn closed_loop(
    model: ModelKind,
    offset_free: bool,
    controller: bool,
    traj: &dyn Trajectory,
) -> f64 {
    let cfg = MpcConfig::new(MpcSettings {
        model,
        offset_free,
        ..Default::default()
    })
    .unwrap();
    let p = RobotParams {
        com_coupling: controller,
        ..Default::default()
    };
    let r = simulate(
        p,
        cfg,
        traj,
        &SimulationOptions {
            plant_params: Some(coupled(p)),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(r.fallback_steps(), 0, "{model:?} offset_free={offset_free}");
    assert!(r.u_min() >= 0.0 && r.u_max() <= 1.0);
    r.rms_position_error()
}

#[test]
fn modelling_the_terms_tracks_the_coupled_plant_better_with_every_model() {
    // (the figure eight's lobes would need u < 0 from the coupled robot: no input in [0, 1]
    // follows it exactly, so it is no test of the model)
    let circle = Circle::new(1.0, 0.5, [0.0, 0.0], 0.0)
        .unwrap()
        .with_duration(20.0)
        .unwrap();
    let trajs: [(&str, &dyn Trajectory); 2] = [("S-curve", &PaperSCurve), ("circle", &circle)];
    for (name, traj) in trajs {
        for model in [ModelKind::Paper, ModelKind::Exact] {
            for offset_free in [false, true] {
                let with = closed_loop(model, offset_free, true, traj);
                let without = closed_loop(model, offset_free, false, traj);
                println!("{name} {model:?} offset_free={offset_free}: {without:.5} -> {with:.5} m");
                assert!(
                    with <= without,
                    "{name} {model:?} offset_free={offset_free}: {with} with, {without} without"
                );
            }
        }
    }
}
