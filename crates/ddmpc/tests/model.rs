//! The closed-form model against independent computations: eqs (1)–(8) solved numerically,
//! eq (9) solved as printed (row 6 corrected), the ZOH against fine RK4.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::Rng;
use ddmpc::{dynamics_matrices, steady_state, zoh, DiscreteModel, RobotParams};
use nalgebra::{DMatrix, DVector, Matrix4, SMatrix, SVector, Vector2, Vector4};

/// `[dω_L, dω_R, M_L, M_R]` from eqs (3)–(6) with eqs (7)–(8) differentiated, at a given state.
fn mech_solve(p: &RobotParams, x: &Vector4<f64>) -> SVector<f64, 4> {
    let rg = p.r / p.pG;
    let l = p.lL + p.lR;
    let jb = p.JT + p.m * p.lT * p.lT;
    let (il, ir, wl, wr) = (x[0], x[1], x[2], x[3]);
    let vb = rg / l * (p.lR * wl + p.lL * wr);
    let wb = rg / l * (-wl + wr);
    // dv_B = rg/l (lR dωL + lL dωR), dω_B = rg/l (−dωL + dωR)
    #[rustfmt::skip]
    let m = SMatrix::<f64, 4, 4>::from_row_slice(&[
        p.J, 0.0, 1.0, 0.0,
        0.0, p.J, 0.0, 1.0,
        -rg * p.m * rg / l * p.lR, -rg * p.m * rg / l * p.lL, 1.0, 1.0,
        rg * jb * rg / l, -rg * jb * rg / l, -p.lL, p.lR,
    ]);
    let rhs = SVector::<f64, 4>::new(
        p.K * il - p.kr * wl,
        p.K * ir - p.kr * wr,
        rg * p.kv * vb,
        rg * p.kw * wb,
    );
    m.lu().solve(&rhs).unwrap()
}

#[test]
fn closed_form_dynamics_match_a_numerical_solve_of_eqs_1_to_8() {
    let mut rng = Rng(7);
    for _ in 0..50 {
        let p = rng.params();
        let m = dynamics_matrices(&p).unwrap();
        // Column j of A: the derivative at the unit state e_j with u = 0.
        for j in 0..4 {
            let mut x = Vector4::zeros();
            x[j] = 1.0;
            let d = mech_solve(&p, &x);
            // electrical rows from eqs (1)–(2)
            let (il, ir, wl, wr) = (x[0], x[1], x[2], x[3]);
            let dil = (-(p.R + p.Rz) * il - p.Rz * ir - p.K * wl) / p.L;
            let dir = (-(p.R + p.Rz) * ir - p.Rz * il - p.K * wr) / p.L;
            let col = [dil, dir, d[0], d[1]];
            for i in 0..4 {
                let scale = m.a.column(j).abs().max();
                let e = (m.a[(i, j)] - col[i]).abs() / scale;
                assert!(
                    e < 1e-12,
                    "A[{i},{j}] = {} vs {} (rel {e:e}) for {p:?}",
                    m.a[(i, j)],
                    col[i]
                );
            }
        }
        // Columns of B: unit inputs at zero state.
        for j in 0..2 {
            let mut col = [0.0; 4];
            col[j] = p.U0 / p.L;
            for i in 0..4 {
                assert!((m.b[(i, j)] - col[i]).abs() <= 1e-12 * p.U0 / p.L);
            }
        }
    }
}

#[test]
fn steady_state_matches_eq_9_and_the_state_space_model() {
    let mut rng = Rng(11);
    for _ in 0..50 {
        let p = rng.params();
        let (ul, ur) = (rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        let s = steady_state(&p, ul, ur).unwrap();
        let m = dynamics_matrices(&p).unwrap();
        let x = -m.a.lu().solve(&(m.b * Vector2::new(ul, ur))).unwrap();
        for i in 0..4 {
            let scale = x.abs().max().max(1e-9);
            assert!(
                (s[i] - x[i]).abs() / scale < 1e-10,
                "entry {i}: {} vs {}",
                s[i],
                x[i]
            );
        }
        // v_B, ω_B of eq (9) are eqs (7)–(8) applied to the wheel speeds.
        let y = m.c * x;
        assert!((s[6] - y[0]).abs() < 1e-10 * (1.0 + y[0].abs()));
        assert!((s[7] - y[1]).abs() < 1e-10 * (1.0 + y[1].abs()));
        // M_L from eq (3) at rest
        assert!((s[4] - (p.K * s[0] - p.kr * s[2])).abs() < 1e-10 * (1.0 + s[4].abs()));
    }
}

fn rk4_response(
    a: &Matrix4<f64>,
    b: &nalgebra::Matrix4x2<f64>,
    x0: Vector4<f64>,
    u: Vector2<f64>,
    t: f64,
    n: usize,
) -> Vector4<f64> {
    let h = t / n as f64;
    let f = |x: &Vector4<f64>| a * x + b * u;
    let mut x = x0;
    for _ in 0..n {
        let k1 = f(&x);
        let k2 = f(&(x + 0.5 * h * k1));
        let k3 = f(&(x + 0.5 * h * k2));
        let k4 = f(&(x + h * k3));
        x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    x
}

#[test]
fn zoh_matches_fine_rk4() {
    let mut rng = Rng(3);
    for t in [0.001, 0.01, 0.1, 0.2] {
        let p = rng.params();
        let m = dynamics_matrices(&p).unwrap();
        let d = DiscreteModel::new(&m, t).unwrap();
        let x0 = Vector4::new(
            rng.range(-2.0, 2.0),
            rng.range(-2.0, 2.0),
            rng.range(-50.0, 50.0),
            rng.range(-50.0, 50.0),
        );
        let u = Vector2::new(rng.range(0.0, 1.0), rng.range(0.0, 1.0));
        let n = (t / 1e-5).ceil() as usize;
        let x_rk = rk4_response(&m.a, &m.b, x0, u, t, n);
        let x_zoh = d.a_d * x0 + d.b_d * u;
        for i in 0..4 {
            let scale = x_rk.abs().max();
            assert!(
                (x_rk[i] - x_zoh[i]).abs() / scale < 1e-9,
                "T = {t}, entry {i}: {} vs {}",
                x_rk[i],
                x_zoh[i]
            );
        }
    }
}

#[test]
fn forward_euler_would_be_unstable_but_zoh_is_not() {
    let m = dynamics_matrices(&RobotParams::default()).unwrap();
    let euler = Matrix4::identity() + m.a * 0.1;
    let rho_euler = euler
        .complex_eigenvalues()
        .iter()
        .map(|e| e.norm())
        .fold(0.0, f64::max);
    let d = DiscreteModel::new(&m, 0.1).unwrap();
    let rho_zoh = d
        .a_d
        .complex_eigenvalues()
        .iter()
        .map(|e| e.norm())
        .fold(0.0, f64::max);
    assert!(rho_euler > 1.0, "{rho_euler}");
    assert!(rho_zoh < 1.0, "{rho_zoh}");
}

#[test]
fn generic_zoh_of_a_rotation_is_a_rotation() {
    // ẋ = [[0, w], [−w, 0]] x: e^{AT} is a rotation by wT.
    let w = 2.0;
    let a = DMatrix::from_row_slice(2, 2, &[0.0, w, -w, 0.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let (ad, bd) = zoh(&a, &b, 0.3).unwrap();
    let th: f64 = w * 0.3;
    assert!((ad[(0, 0)] - th.cos()).abs() < 1e-14 && (ad[(0, 1)] - th.sin()).abs() < 1e-14);
    // ∫₀ᵀ e^{As} b ds = [(1 − cos wT)/w, sin(wT)/w]
    let expect = DVector::from_vec(vec![(1.0 - th.cos()) / w, th.sin() / w]);
    assert!((bd.column(0) - expect).norm() < 1e-14);
}
