//! Continuous motor + chassis dynamics, eqs (1)–(10), and the steady state of eq (9).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

#[cfg(test)]
use nalgebra::Vector4;
use nalgebra::{Matrix2x4, Matrix4, Matrix4x2, SMatrix, SVector, Vector2};

use crate::error::{finite, Error, Result};
use crate::model::params::RobotParams;

/// `dx_D/dt = A x_D + B u`, `y_D = C x_D` with `x_D = [i_L, i_R, ω_L, ω_R]`, `u = [u_L, u_R]`,
/// `y_D = [v_B, ω_B]` (eq 10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuousModel {
    /// `A_D`.
    pub a: Matrix4<f64>,
    /// `B_D` (inputs as fractions of `U0`).
    pub b: Matrix4x2<f64>,
    /// `C_D`: `[v_B, ω_B]` from the state.
    pub c: Matrix2x4<f64>,
}

/// `C_D` of eq (10): wheel speeds to chassis velocities, eqs (7)–(8).
pub fn output_matrix(p: &RobotParams) -> Matrix2x4<f64> {
    let k = p.r_g() / (p.lL + p.lR);
    Matrix2x4::new(0.0, 0.0, p.lR * k, p.lL * k, 0.0, 0.0, -k, k)
}

/// The closed-form `A_D, B_D, C_D` of eq (10) with the coefficients `a_L … d_R`.
pub fn dynamics_matrices(p: &RobotParams) -> Result<ContinuousModel> {
    p.validate()?;
    let rg = p.r_g();
    let l = p.lL + p.lR;
    let q = rg * rg / l;
    let a_l = p.kr + p.kv * p.lR * q;
    let a_r = p.kr + p.kv * p.lL * q;
    let b_l = p.J + p.m * p.lR * q;
    let b_r = p.J + p.m * p.lL * q;
    let c_l = p.kr * p.lL + p.kw * q;
    let c_r = p.kr * p.lR + p.kw * q;
    let d_l = p.J * p.lL + p.j_b() * q;
    let d_r = p.J * p.lR + p.j_b() * q;
    let den = b_l * d_r + b_r * d_l;
    let (rr, rz, ll, kk) = (p.R, p.Rz, p.L, p.K);
    #[rustfmt::skip]
    let a = Matrix4::new(
        -(rr + rz) / ll, -rz / ll, -kk / ll, 0.0,
        -rz / ll, -(rr + rz) / ll, 0.0, -kk / ll,
        kk * (d_r + b_r * p.lL) / den, kk * (d_r - b_r * p.lR) / den,
        -(d_r * a_l + b_r * c_l) / den, -(d_r * a_r - b_r * c_r) / den,
        kk * (d_l - b_l * p.lL) / den, kk * (d_l + b_l * p.lR) / den,
        -(d_l * a_l - b_l * c_l) / den, -(d_l * a_r + b_l * c_r) / den,
    );
    let b = Matrix4x2::new(p.U0 / ll, 0.0, 0.0, p.U0 / ll, 0.0, 0.0, 0.0, 0.0);
    Ok(ContinuousModel {
        a,
        b,
        c: output_matrix(p),
    })
}

/// Beyond the paper: how a force `F` \[N\] along the heading and a yaw moment `τ` \[N·m\] on
/// the chassis enter `dx_D/dt` (docs/model.md §1). They take the place of the losses
/// `−k_v v_B` and `−k_ω ω_B` in eqs (5)–(6), so the columns are `r_G [d_R, d_L] / den` and
/// `r_G [−b_R, b_L] / den` in the mechanical rows, with eq (10)'s coefficients.
pub fn chassis_force_matrix(p: &RobotParams) -> Matrix4x2<f64> {
    let rg = p.r_g();
    let q = rg * rg / (p.lL + p.lR);
    let b_l = p.J + p.m * p.lR * q;
    let b_r = p.J + p.m * p.lL * q;
    let d_l = p.J * p.lL + p.j_b() * q;
    let d_r = p.J * p.lR + p.j_b() * q;
    let den = b_l * d_r + b_r * d_l;
    Matrix4x2::new(
        0.0,
        0.0,
        0.0,
        0.0,
        rg * d_r / den,
        -rg * b_r / den,
        rg * d_l / den,
        rg * b_l / den,
    )
}

/// Beyond the paper: the chassis terms of a centre of mass `l_T` ahead of B at velocities
/// `[v_B, ω_B]`: the forward force `m l_T ω_B²` and the yaw moment `−m l_T v_B ω_B`.
pub fn com_coupling_forces(p: &RobotParams, v: f64, omega: f64) -> Vector2<f64> {
    let ml = p.m * p.lT;
    Vector2::new(ml * omega * omega, -ml * v * omega)
}

/// How a constant external torque on each wheel's axle `[τ_L, τ_R]` \[N·m\] (positive drives
/// forward, like the motor's) enters `dx_D/dt`: it adds `τ / p_G` to the motor torque `K i`,
/// so its columns are the current columns of `A_D`'s mechanical rows over `K p_G`.
pub fn load_torque_matrix(model: &ContinuousModel, p: &RobotParams) -> Matrix4x2<f64> {
    let mut b = Matrix4x2::zeros();
    for w in 0..2 {
        for r in 2..4 {
            b[(r, w)] = model.a[(r, w)] / (p.K * p.pG);
        }
    }
    b
}

/// Steady state of eq (9) (row 6 with `r_G k_ω`, docs/model.md §1):
/// `[i_L, i_R, ω_L, ω_R, M_L, M_R, v_B, ω_B]` for constant inputs `u_l, u_r` (fractions of `U0`).
pub fn steady_state(p: &RobotParams, u_l: f64, u_r: f64) -> Result<SVector<f64, 8>> {
    p.validate()?;
    finite("u_l", u_l)?;
    finite("u_r", u_r)?;
    let rg = p.r_g();
    let l = p.lL + p.lR;
    #[rustfmt::skip]
    let m = SMatrix::<f64, 8, 8>::from_row_slice(&[
        p.R + p.Rz, p.Rz, p.K, 0.0, 0.0, 0.0, 0.0, 0.0,
        p.Rz, p.R + p.Rz, 0.0, p.K, 0.0, 0.0, 0.0, 0.0,
        p.K, 0.0, -p.kr, 0.0, -1.0, 0.0, 0.0, 0.0,
        0.0, p.K, 0.0, -p.kr, 0.0, -1.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 1.0, 1.0, -rg * p.kv, 0.0,
        0.0, 0.0, 0.0, 0.0, -p.lL, p.lR, 0.0, -rg * p.kw,
        0.0, 0.0, p.lR, p.lL, 0.0, 0.0, -l / rg, 0.0,
        0.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0, -l / rg,
    ]);
    let mut rhs = SVector::<f64, 8>::zeros();
    rhs[0] = u_l * p.U0;
    rhs[1] = u_r * p.U0;
    m.lu().solve(&rhs).ok_or_else(|| {
        Error::invalid(
            "RobotParams",
            "kr = kv = kw = 0",
            "the steady state of eq (9) is singular (no losses)",
        )
    })
}

/// Wheel speeds `[ω_L, ω_R]` giving chassis velocities `[v, ω]` (inverse of eqs 7–8).
pub fn wheel_speeds(p: &RobotParams, v: f64, omega: f64) -> Vector2<f64> {
    let rg = p.r_g();
    Vector2::new((v - p.lL * omega) / rg, (v + p.lR * omega) / rg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn electrical_poles_are_fast_and_stable() {
        let m = dynamics_matrices(&RobotParams::default()).unwrap();
        let eig = m.a.complex_eigenvalues();
        let mut re: Vec<f64> = eig.iter().map(|z| z.re).collect();
        re.sort_by(f64::total_cmp);
        assert!(re.iter().all(|&r| r < 0.0), "{re:?}");
        assert!(re[0] < -600.0 && re[0] > -800.0, "{re:?}");
        assert!(re[1] < -400.0 && re[1] > -600.0, "{re:?}");
    }

    #[test]
    fn a_load_torque_is_a_motor_torque_through_the_gearbox() {
        // Independent: a torque τ on the left axle equals a left current of τ / (K p_G) in
        // the mechanical rows, so the steady state under u and τ matches eq (9)'s speeds with
        // the motor torque shifted.
        let p = RobotParams::default();
        let m = dynamics_matrices(&p).unwrap();
        let bt = load_torque_matrix(&m, &p);
        let tau = -0.04;
        let i_equiv = tau / (p.K * p.pG);
        let ax = m.a * Vector4::new(i_equiv, 0.0, 0.0, 0.0);
        let bx = bt * Vector2::new(tau, 0.0);
        for r in 2..4 {
            assert!((ax[r] - bx[r]).abs() < 1e-12 * ax[r].abs().max(1.0));
        }
        assert_eq!(bx[0], 0.0);
        // slowing: a negative torque lowers the steady speeds under the same input
        let x0 = -m.a.lu().solve(&(m.b * Vector2::new(0.5, 0.5))).unwrap();
        let x1 =
            -m.a.lu()
                .solve(&(m.b * Vector2::new(0.5, 0.5) + bt * Vector2::new(tau, tau)))
                .unwrap();
        assert!(x1[2] < x0[2] && x1[3] < x0[3] && x1[0] > x0[0]);
    }

    #[test]
    fn wheel_speeds_invert_output_matrix() {
        let p = RobotParams {
            lL: 0.1,
            lR: 0.2,
            ..Default::default()
        };
        let w = wheel_speeds(&p, 0.7, -1.3);
        let c = output_matrix(&p);
        let y = c.fixed_view::<2, 2>(0, 2) * w;
        assert!((y[0] - 0.7).abs() < 1e-12 && (y[1] + 1.3).abs() < 1e-12);
    }
}
