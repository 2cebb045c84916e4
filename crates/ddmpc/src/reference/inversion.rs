//! The reference robot's dynamic states `x_D,r`, `u_D,r` by discrete inversion of the
//! zero-order-hold model (docs/model.md §3), one sample at a time.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

use crate::error::{Error, Result};
use crate::model::coupling::CoupledMotors;
use crate::model::discretize::DiscreteModel;
use crate::model::dynamics::{
    chassis_force_matrix, com_coupling_forces, wheel_speeds, ContinuousModel,
};
use crate::model::params::RobotParams;
use crate::reference::robot::{point_from_path, wrap_angle, Reference, ReferencePoint, Sample};
use crate::reference::trajectory::Trajectory;

impl Reference {
    /// Samples `0..n_samples` of the trajectory (a ring large enough to hold them all), the
    /// dynamic states by discrete inversion: `u_D,r(k) = (C B_d)⁻¹ ([v_r, ω_r](k+1) − C A_d x_D,r(k))`.
    pub fn new(
        traj: &dyn Trajectory,
        params: &RobotParams,
        cont: &ContinuousModel,
        disc: &DiscreteModel,
        n_samples: usize,
    ) -> Result<Self> {
        if !(2..=crate::limits::MAX_SAMPLES).contains(&n_samples) {
            return Err(Error::invalid(
                "reference samples",
                n_samples,
                &format!("need 2..={}", crate::limits::MAX_SAMPLES),
            ));
        }
        let inv = Inversion::new(params, cont, disc)?;
        let mut r = Self::try_with_capacity(disc.sample_time_s, n_samples)?;
        inv.restart(&mut r, traj, 0)?;
        for _ in 1..n_samples {
            inv.extend(&mut r, traj)?;
        }
        Ok(r)
    }
}

/// The discrete inversion's constant part, and its recursion one sample at a time.
#[derive(Debug, Clone)]
pub(crate) struct Inversion {
    params: RobotParams,
    cont: ContinuousModel,
    disc: DiscreteModel,
    cb_inv: Matrix2<f64>,
    ca: nalgebra::Matrix2x4<f64>,
    /// With `com_coupling`: the coupled sample map the inversion solves, by a chord method
    /// from the linear inversion.
    coupled: Option<CoupledMotors>,
    /// Samples after which the recursion has forgotten its start to rounding: the zero
    /// dynamics' spectral radius `ρ` raised to it is below `1e−17`.
    pub memory_steps: usize,
}

/// Most samples a jump re-derives (a robot with zero dynamics near 1 would need more; its
/// reference after a far jump then agrees with the forward recursion to `ρ^MAX_MEMORY_STEPS`).
pub(crate) const MAX_MEMORY_STEPS: usize = 20_000;

impl Inversion {
    /// Checks that `C_D B_d` is invertible and the zero dynamics are stable.
    pub fn new(params: &RobotParams, cont: &ContinuousModel, disc: &DiscreteModel) -> Result<Self> {
        let c = disc.c_d;
        let cb = c * disc.b_d;
        let cb_inv = cb.try_inverse().ok_or_else(|| {
            Error::reference("C_D B_d is singular: the inputs cannot steer v, omega")
        })?;
        let ca = c * disc.a_d;
        let rho = check_zero_dynamics(&(disc.a_d - disc.b_d * cb_inv * ca))?;
        let memory_steps = if rho <= 0.0 {
            1
        } else {
            ((1e-17f64.ln() / rho.ln()).ceil() as usize + 10).min(MAX_MEMORY_STEPS)
        };
        let coupled = if params.com_coupling {
            Some(CoupledMotors::for_model(params, cont, disc.sample_time_s)?)
        } else {
            None
        };
        Ok(Self {
            params: *params,
            cont: *cont,
            disc: *disc,
            cb_inv,
            ca,
            coupled,
            memory_steps,
        })
    }

    fn point(traj: &dyn Trajectory, k: usize, t_s: f64) -> Result<ReferencePoint> {
        point_from_path(&traj.eval_sample(k as u64, t_s), k as f64 * t_s)
    }

    /// Starts the ring at sample `k` from the continuous model: `x_D,r(k)` from the wheel
    /// speeds and accelerations there (exact at `k = 0`, where the reference is defined to
    /// start; elsewhere the recursion forgets this start within `memory_steps`).
    pub fn restart(&self, r: &mut Reference, traj: &dyn Trajectory, k: usize) -> Result<()> {
        let rp = Self::point(traj, k, r.sample_time_s)?;
        let x_d = initial_dynamic_state(&self.params, &self.cont, &rp)?;
        r.reset(
            k,
            Sample {
                pose: [rp.x, rp.y, rp.alpha],
                v: rp.v,
                omega: rp.omega,
                x_d,
                u_d: Vector2::zeros(),
            },
        );
        Ok(())
    }

    /// Appends sample `r.end()` of `traj`: `u_D,r` of the last sample, then the model step.
    /// On an error the ring is unchanged.
    pub fn extend(&self, r: &mut Reference, traj: &dyn Trajectory) -> Result<()> {
        let t_s = r.sample_time_s;
        let k = r.end();
        let rp = Self::point(traj, k, t_s)?;
        if (rp.omega * t_s).abs() > std::f64::consts::FRAC_PI_2 {
            return Err(Error::invalid(
                &format!("trajectory turn rate omega_r at t = {}", k as f64 * t_s),
                rp.omega,
                "turns more than pi/2 per sample; use a shorter sample time",
            ));
        }
        let last = r.last_mut();
        let prev = last.pose[2];
        let y_next = Vector2::new(rp.v, rp.omega);
        let u = self.cb_inv * (y_next - self.ca * last.x_d);
        let (u, x) = match &self.coupled {
            Some(c) => coupled_inversion(c, &last.x_d, u, &y_next, k)?,
            None => (u, self.disc.a_d * last.x_d + self.disc.b_d * u),
        };
        last.u_d = u;
        r.push(Sample {
            pose: [rp.x, rp.y, prev + wrap_angle(rp.alpha - prev)],
            v: rp.v,
            omega: rp.omega,
            x_d: x,
            u_d: Vector2::zeros(),
        });
        Ok(())
    }
}

/// Beyond the paper (`com_coupling`): the input that takes the coupled motors from `x` to the
/// output `y_next` one sample later, by a chord method from the linear inversion's `u`;
/// `(u, x_D(k+1))`. The map is smooth and nearly linear, so it converges in a few steps.
fn coupled_inversion(
    c: &CoupledMotors,
    x: &Vector4<f64>,
    mut u: Vector2<f64>,
    y_next: &Vector2<f64>,
    k: usize,
) -> Result<(Vector2<f64>, Vector4<f64>)> {
    let scale = 1.0 + y_next.abs().max();
    // a chord method: the map's input derivative at the linear inversion's `u`, which the
    // few per mille the coupling moves `u` leave all but unchanged
    let (mut x1, s) = c.advance_with_jacobian(x, &u);
    let j: Matrix2<f64> = c.output() * s.fixed_view::<4, 2>(0, 4);
    if let Some(j_inv) = j.try_inverse() {
        for _ in 0..30 {
            let miss = c.output() * x1 - y_next;
            if miss.abs().max() <= 1e-14 * scale {
                return Ok((u, x1));
            }
            let d = j_inv * miss;
            if !d.iter().all(|v| v.is_finite()) {
                break;
            }
            u -= d;
            x1 = c.advance(x, &u);
        }
    }
    // the last iterate, if it is as close as rounding allows
    let x1 = c.advance(x, &u);
    let miss = (c.output() * x1 - y_next).abs().max();
    if miss <= 1e-10 * scale {
        return Ok((u, x1));
    }
    Err(Error::reference(format!(
        "the reference robot with com_coupling cannot reach [v_r, omega_r] at sample {} \
         (miss {miss:e})",
        k + 1
    )))
}

/// `x_D,r(0)` from the continuous model: wheel speeds from `(v_r, ω_r)`, currents from the
/// mechanical rows of eq (10) with the wheel accelerations (and, with `com_coupling`, the
/// chassis terms at `(v_r, ω_r)`).
fn initial_dynamic_state(
    p: &RobotParams,
    cont: &ContinuousModel,
    rp: &ReferencePoint,
) -> Result<Vector4<f64>> {
    let w = wheel_speeds(p, rp.v, rp.omega);
    let dw = wheel_speeds(p, rp.dv, rp.domega);
    let a_i: Matrix2<f64> = cont.a.fixed_view::<2, 2>(2, 0).into_owned();
    let a_w: Matrix2<f64> = cont.a.fixed_view::<2, 2>(2, 2).into_owned();
    let coupling = if p.com_coupling {
        let g = chassis_force_matrix(p);
        let g_w: Matrix2<f64> = g.fixed_view::<2, 2>(2, 0).into_owned();
        g_w * com_coupling_forces(p, rp.v, rp.omega)
    } else {
        Vector2::zeros()
    };
    let i = a_i
        .try_inverse()
        .ok_or_else(|| Error::reference("torque rows of A_D are singular"))?
        * (dw - a_w * w - coupling);
    Ok(Vector4::new(i[0], i[1], w[0], w[1]))
}

/// The zero dynamics of the inversion must be stable, or `x_D,r` diverges; returns their
/// spectral radius.
fn check_zero_dynamics(z: &Matrix4<f64>) -> Result<f64> {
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
    Ok(rho)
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
