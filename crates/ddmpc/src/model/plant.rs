//! The simulated robot: the continuous model of eqs (10)–(11) with the input held over each
//! sample. The linear motor/chassis part is integrated exactly (matrix exponential over each
//! sub-step, so the stiff electrical poles are harmless); the nonlinear kinematics by RK4 on
//! the same sub-steps, fed with the exact velocities at the sub-step's start, middle and end.
//! With `com_coupling` the motor/chassis part has the centre-of-mass terms and is integrated
//! by the exponential midpoint rule (`coupling.rs`).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{DMatrix, Matrix2x4, Matrix4, Matrix4x2, Vector2, Vector4};

use crate::error::{positive, Error, Result};
use crate::model::coupling::CoupledMotors;
use crate::model::discretize::zoh;
use crate::model::dynamics::{dynamics_matrices, load_torque_matrix};
use crate::model::params::RobotParams;

/// Plant state `[i_L, i_R, ω_L, ω_R, x, y, α]`.
pub type PlantState = [f64; 7];

/// The "real" robot in simulation: the nonlinear model with the input held over each sample,
/// never the controller's linear model.
#[derive(Debug, Clone)]
pub struct Plant {
    c: Matrix2x4<f64>,
    substeps: usize,
    h: f64,
    e_half: Matrix4<f64>,
    g_half: Matrix4x2<f64>,
    /// `Γ_τ(h/2) τ`: the constant load torque's part of a half sub-step.
    load_half: Vector4<f64>,
    load_torque: [f64; 2],
    g_load_half: Matrix4x2<f64>,
    /// With `com_coupling`: the sub-steps of the coupled motors and chassis.
    coupled: Option<CoupledMotors>,
}

/// What one sample of plant motion reports besides the new state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleExtremes {
    /// Largest `|i_L|, |i_R|` at the sub-step instants inside the sample \[A\].
    pub max_abs_current_a: f64,
}

impl Plant {
    /// `substep_s` bounds the sub-step length; the sample is split into equal sub-steps.
    pub fn new(params: &RobotParams, sample_time_s: f64, substep_s: f64) -> Result<Self> {
        positive("T", sample_time_s)?;
        positive("plant_substep", substep_s)?;
        let substeps = (sample_time_s / substep_s - 1e-9).ceil().max(1.0);
        if substeps > 1e6 {
            return Err(Error::invalid(
                "plant_substep",
                substep_s,
                "more than 1e6 sub-steps per sample",
            ));
        }
        let substeps = substeps as usize;
        let model = dynamics_matrices(params)?;
        let h = sample_time_s / substeps as f64;
        let a = DMatrix::from_column_slice(4, 4, model.a.as_slice());
        let b = DMatrix::from_column_slice(4, 2, model.b.as_slice());
        // inputs [u_L, u_R, τ_L, τ_R]: the load torque is held like the voltages
        let bt = load_torque_matrix(&model, params);
        let mut ab = DMatrix::zeros(4, 4);
        ab.view_mut((0, 0), (4, 2)).copy_from(&b);
        ab.view_mut((0, 2), (4, 2))
            .copy_from(&DMatrix::from_column_slice(4, 2, bt.as_slice()));
        let (eh, gh) = zoh(&a, &ab, 0.5 * h)?;
        let coupled = if params.com_coupling {
            Some(CoupledMotors::new(params, &model, sample_time_s, substeps)?)
        } else {
            None
        };
        Ok(Self {
            c: model.c,
            substeps,
            h,
            e_half: Matrix4::from_column_slice(eh.as_slice()),
            g_half: Matrix4x2::from_column_slice(&gh.as_slice()[..8]),
            load_half: Vector4::zeros(),
            load_torque: [0.0; 2],
            g_load_half: Matrix4x2::from_column_slice(&gh.as_slice()[8..]),
            coupled,
        })
    }

    /// The same plant with a constant external torque `[τ_L, τ_R]` \[N·m\] on the wheels' axles
    /// (positive drives forward; a slope or a towed load is negative).
    pub fn with_load_torque(mut self, load_torque: [f64; 2]) -> Result<Self> {
        for (i, &t) in load_torque.iter().enumerate() {
            crate::error::finite(&format!("load_torque[{i}]"), t)?;
        }
        self.load_torque = load_torque;
        self.load_half = self.g_load_half * Vector2::new(load_torque[0], load_torque[1]);
        if let Some(c) = &mut self.coupled {
            c.set_load_torque(load_torque);
        }
        Ok(self)
    }

    /// The external torque on the axles `[τ_L, τ_R]` \[N·m\].
    pub fn load_torque(&self) -> [f64; 2] {
        self.load_torque
    }

    /// Sub-steps per sample.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// Advances `state` by one sample under the held input `u`.
    pub fn advance(&self, state: &mut PlantState, u: [f64; 2]) -> SampleExtremes {
        let u = Vector2::new(u[0], u[1]);
        let mut xd = Vector4::new(state[0], state[1], state[2], state[3]);
        let (mut px, mut py, mut pa) = (state[4], state[5], state[6]);
        let mut max_i: f64 = 0.0;
        let h = self.h;
        let f = |a: f64, vel: &Vector2<f64>| (vel[0] * a.cos(), vel[0] * a.sin(), vel[1]);
        for _ in 0..self.substeps {
            let (x_mid, x_end) = match &self.coupled {
                Some(c) => c.substep(0, &xd, &u),
                None => {
                    let x_mid = self.e_half * xd + self.g_half * u + self.load_half;
                    (
                        x_mid,
                        self.e_half * x_mid + self.g_half * u + self.load_half,
                    )
                }
            };
            let (v0, v1, v2) = (self.c * xd, self.c * x_mid, self.c * x_end);
            let k1 = f(pa, &v0);
            let k2 = f(pa + 0.5 * h * k1.2, &v1);
            let k3 = f(pa + 0.5 * h * k2.2, &v1);
            let k4 = f(pa + h * k3.2, &v2);
            px += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            py += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
            pa += h / 6.0 * (k1.2 + 2.0 * k2.2 + 2.0 * k3.2 + k4.2);
            max_i = max_i
                .max(x_mid[0].abs())
                .max(x_mid[1].abs())
                .max(x_end[0].abs())
                .max(x_end[1].abs());
            xd = x_end;
        }
        state[..4].copy_from_slice(xd.as_slice());
        state[4] = px;
        state[5] = py;
        state[6] = pa;
        SampleExtremes {
            max_abs_current_a: max_i,
        }
    }
}
