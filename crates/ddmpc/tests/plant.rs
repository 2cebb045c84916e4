//! The plant against an independent integration of the full nonlinear model, eqs (10)–(11):
//! plain RK4 on all seven states with a 10 µs step.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use ddmpc::{dynamics_matrices, Plant, RobotParams};
use nalgebra::{SVector, Vector2, Vector4};

fn reference_rk4(p: &RobotParams, s0: [f64; 7], u: [f64; 2], t: f64) -> [f64; 7] {
    let m = dynamics_matrices(p).unwrap();
    let u = Vector2::new(u[0], u[1]);
    let f = |s: &SVector<f64, 7>| {
        let xd = Vector4::new(s[0], s[1], s[2], s[3]);
        let dx = m.a * xd + m.b * u;
        let vw = m.c * xd;
        SVector::<f64, 7>::from_column_slice(&[
            dx[0],
            dx[1],
            dx[2],
            dx[3],
            vw[0] * s[6].cos(),
            vw[0] * s[6].sin(),
            vw[1],
        ])
    };
    common::rk4_fine(s0, t, f)
}

#[test]
fn plant_matches_an_independent_fine_integration() {
    let p = RobotParams::default();
    let plant = Plant::new(&p, 0.1, 1e-3).unwrap();
    let mut s = [0.3, -0.2, 30.0, 45.0, 0.5, -1.0, 2.9];
    let mut s_ref = s;
    for (k, u) in [[0.9, 0.1], [0.2, 0.8], [0.5, 0.5], [1.0, 0.0]]
        .iter()
        .enumerate()
    {
        plant.advance(&mut s, *u);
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
}

#[test]
fn the_current_peaks_between_samples_after_a_voltage_step() {
    let p = RobotParams::default();
    let plant = Plant::new(&p, 0.1, 1e-4).unwrap();
    let mut s = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let ext = plant.advance(&mut s, [1.0, 1.0]);
    // full voltage on a motor at rest: the inrush peaks early, back-EMF then lowers it
    assert!(
        ext.max_abs_current_a > 1.1 * s[0].abs(),
        "{} vs {}",
        ext.max_abs_current_a,
        s[0]
    );
    assert!(ext.max_abs_current_a < p.U0 / (p.R + 2.0 * p.Rz) * 1.01);
}
