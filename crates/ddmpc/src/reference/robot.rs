//! The reference robot, eqs (14)–(16), and its dynamic states `x_D,r`, `u_D,r` by discrete
//! inversion of the zero-order-hold model (docs/model.md §3).

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

use crate::error::{Error, Result};
use crate::model::discretize::DiscreteModel;
use crate::model::dynamics::{wheel_speeds, ContinuousModel};
use crate::model::params::RobotParams;
use crate::reference::trajectory::Trajectory;

/// Below this reference speed \[m/s\] the heading `α_r` is undefined.
pub const MIN_REFERENCE_SPEED: f64 = 1e-6;

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let w = a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor();
    if w <= -std::f64::consts::PI {
        w + two_pi
    } else {
        w
    }
}

/// The reference robot at one instant: pose, eqs (14)–(16), and the rates of `v_r`, `ω_r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferencePoint {
    /// `x_r` (m).
    pub x: f64,
    /// `y_r` (m).
    pub y: f64,
    /// `atan2(ẏ_r, ẋ_r)`, wrapped; unwrapped along time in [`Reference`].
    pub alpha: f64,
    /// `v_r`, eq (14) (m/s).
    pub v: f64,
    /// `ω_r`, eq (16) (rad/s).
    pub omega: f64,
    /// `dv_r/dt` (m/s²).
    pub dv: f64,
    /// `dω_r/dt` (rad/s²).
    pub domega: f64,
}

/// Eqs (14)–(16), eq (16) without the misprinted square root.
pub fn reference_point(traj: &dyn Trajectory, t: f64) -> Result<ReferencePoint> {
    let p = traj.eval(t);
    if let Some(v) = p.x.iter().chain(p.y.iter()).find(|v| !v.is_finite()) {
        return Err(Error::invalid(
            &format!("trajectory at t = {t}"),
            v,
            "must be finite",
        ));
    }
    let [x, xd, xdd, xddd, _] = p.x;
    let [y, yd, ydd, yddd, _] = p.y;
    let v2 = xd * xd + yd * yd;
    let v = v2.sqrt();
    if v < MIN_REFERENCE_SPEED {
        return Err(Error::invalid(
            &format!("trajectory speed v_r at t = {t}"),
            v,
            "the trajectory stops, so its heading alpha_r is undefined",
        ));
    }
    let num = xd * ydd - yd * xdd;
    let dv2 = 2.0 * (xd * xdd + yd * ydd);
    let rp = ReferencePoint {
        x,
        y,
        alpha: yd.atan2(xd),
        v,
        omega: num / v2,
        dv: dv2 / (2.0 * v),
        domega: ((xd * yddd - yd * xddd) * v2 - num * dv2) / (v2 * v2),
    };
    // Huge but finite positions can still overflow the squares above.
    for (name, val) in [
        ("v_r", rp.v),
        ("omega_r", rp.omega),
        ("dv_r", rp.dv),
        ("domega_r", rp.domega),
    ] {
        if !val.is_finite() {
            return Err(Error::invalid(
                &format!("trajectory {name} at t = {t}"),
                val,
                "must be finite",
            ));
        }
    }
    Ok(rp)
}

/// The reference sampled at `t_k = k T`, with the dynamic states that obey the discrete model.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// `T` (s).
    pub sample_time_s: f64,
    /// `[x_r, y_r, α_r]`, `α_r` unwrapped.
    pub pose: Vec<[f64; 3]>,
    /// `v_r(k)` (m/s).
    pub v: Vec<f64>,
    /// `ω_r(k)` (rad/s).
    pub omega: Vec<f64>,
    /// `x_D,r(k) = [i_L, i_R, ω_L, ω_R]`.
    pub x_d: Vec<Vector4<f64>>,
    /// `u_D,r(k)`, one fewer than the states.
    pub u_d: Vec<Vector2<f64>>,
}

impl Reference {
    /// Samples `0..n_samples` of the trajectory, then inverts the ZOH model:
    /// `u_D,r(k) = (C B_d)⁻¹ ([v_r, ω_r](k+1) − C A_d x_D,r(k))`.
    pub fn new(
        traj: &dyn Trajectory,
        params: &RobotParams,
        cont: &ContinuousModel,
        disc: &DiscreteModel,
        n_samples: usize,
    ) -> Result<Self> {
        if n_samples < 2 {
            return Err(Error::invalid(
                "reference samples",
                n_samples,
                "need at least 2",
            ));
        }
        let t_s = disc.sample_time_s;
        let mut pose: Vec<[f64; 3]> = Vec::with_capacity(n_samples);
        let mut v = Vec::with_capacity(n_samples);
        let mut omega = Vec::with_capacity(n_samples);
        let mut first = None;
        for k in 0..n_samples {
            let t = k as f64 * t_s;
            let rp = reference_point(traj, t)?;
            let alpha = match pose.last() {
                None => rp.alpha,
                Some(&[_, _, prev]) => prev + wrap_angle(rp.alpha - prev),
            };
            if k > 0 && (rp.omega * t_s).abs() > std::f64::consts::FRAC_PI_2 {
                return Err(Error::invalid(
                    &format!("trajectory turn rate omega_r at t = {t}"),
                    rp.omega,
                    "turns more than pi/2 per sample; use a shorter sample time",
                ));
            }
            if first.is_none() {
                first = Some(rp);
            }
            pose.push([rp.x, rp.y, alpha]);
            v.push(rp.v);
            omega.push(rp.omega);
        }
        let rp0 = first.ok_or_else(|| Error::reference("empty reference"))?;
        let c = disc.c_d;
        let cb = c * disc.b_d;
        let cb_inv = cb.try_inverse().ok_or_else(|| {
            Error::reference("C_D B_d is singular: the inputs cannot steer v, omega")
        })?;
        let ca = c * disc.a_d;
        check_zero_dynamics(&(disc.a_d - disc.b_d * cb_inv * ca))?;

        let mut x = initial_dynamic_state(params, cont, &rp0)?;
        let mut x_d = Vec::with_capacity(n_samples);
        let mut u_d = Vec::with_capacity(n_samples - 1);
        x_d.push(x);
        for k in 0..n_samples - 1 {
            let y_next = Vector2::new(v[k + 1], omega[k + 1]);
            let u = cb_inv * (y_next - ca * x);
            x = disc.a_d * x + disc.b_d * u;
            u_d.push(u);
            x_d.push(x);
        }
        Ok(Self {
            sample_time_s: t_s,
            pose,
            v,
            omega,
            x_d,
            u_d,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.pose.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.pose.is_empty()
    }
}

/// `x_D,r(0)` from the continuous model: wheel speeds from `(v_r, ω_r)`, currents from the
/// mechanical rows of eq (10) with the wheel accelerations.
fn initial_dynamic_state(
    p: &RobotParams,
    cont: &ContinuousModel,
    rp: &ReferencePoint,
) -> Result<Vector4<f64>> {
    let w = wheel_speeds(p, rp.v, rp.omega);
    let dw = wheel_speeds(p, rp.dv, rp.domega);
    let a_i: Matrix2<f64> = cont.a.fixed_view::<2, 2>(2, 0).into_owned();
    let a_w: Matrix2<f64> = cont.a.fixed_view::<2, 2>(2, 2).into_owned();
    let i = a_i
        .try_inverse()
        .ok_or_else(|| Error::reference("torque rows of A_D are singular"))?
        * (dw - a_w * w);
    Ok(Vector4::new(i[0], i[1], w[0], w[1]))
}

/// The zero dynamics of the inversion must be stable, or `x_D,r` diverges.
fn check_zero_dynamics(z: &Matrix4<f64>) -> Result<()> {
    let rho = z
        .complex_eigenvalues()
        .iter()
        .map(|e| e.norm())
        .fold(0.0f64, f64::max);
    if rho.is_nan() || rho >= 1.0 - 1e-9 {
        return Err(Error::reference(format!(
            "zero dynamics of the discrete inversion are unstable (spectral radius {rho:.6}); \
             this robot and sample time cannot follow the reference exactly"
        )));
    }
    Ok(())
}

/// Spectral radius of the inversion's zero dynamics `A_d − B_d (C B_d)⁻¹ C A_d`.
pub fn zero_dynamics_radius(disc: &DiscreteModel) -> Option<f64> {
    let cb_inv = (disc.c_d * disc.b_d).try_inverse()?;
    let z = disc.a_d - disc.b_d * cb_inv * disc.c_d * disc.a_d;
    Some(
        z.complex_eigenvalues()
            .iter()
            .map(|e| e.norm())
            .fold(0.0, f64::max),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_range() {
        use std::f64::consts::PI;
        for a in [-7.0, -PI, -3.0, 0.0, 3.0, PI, 7.0, 100.0] {
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert!(
                ((a - w) / (2.0 * PI)).fract().abs() < 1e-9
                    || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9
            );
        }
        assert_eq!(wrap_angle(-PI), PI);
    }
}
