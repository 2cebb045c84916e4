//! Beyond the paper: one sample of the motors and chassis with the centre-of-mass terms
//! (`RobotParams::com_coupling`, docs/model.md §1). `dx_D/dt = A_D x_D + B_D u + B_τ τ_load +
//! G q(C_D x_D)` with `q = m l_T [ω_B², −v_B ω_B]` is no longer linear, so it is integrated by
//! the fourth-order exponential Runge–Kutta rule of Cox and Matthews (ETDRK4) on sub-steps:
//! the linear part and the held input exactly (the stiff electrical poles stay harmless at
//! any sub-step), `q` through the φ-functions of `A_D h`. The same rule, differentiated,
//! gives the sample map's derivatives for the reference's inversion and the exact model's
//! stages.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{DMatrix, Matrix2, Matrix2x4, Matrix4, Matrix4x2, SMatrix, Vector2, Vector4};

use crate::error::Result;
use crate::model::discretize::zoh;
use crate::model::dynamics::{chassis_force_matrix, load_torque_matrix, ContinuousModel};
use crate::model::params::RobotParams;

/// Longest sub-step of the controller's sample map \[s\]. Its sub-steps start at half the
/// fastest electrical time constant, where the input's step excites the currents, and grow
/// by half each up to this: the exact model's stages are then within 1e-6 of central
/// differences of the plant on its 0.02 ms grid (`tests/com_coupling.rs`).
pub(crate) const MODEL_SUBSTEP_S: f64 = 1e-2;

/// `∂x_D(T)/∂[x_D(0), u]`: 4×6, the state's four columns then the input's two.
pub(crate) type SampleJacobian = SMatrix<f64, 4, 6>;

/// The operators of one sub-step length `h`: its two ETDRK4 steps of `e = h/2`.
#[derive(Debug, Clone)]
struct Operators {
    h: f64,
    /// `e^{A e/2}`, `e^{A e}`.
    e_half: Matrix4<f64>,
    e_full: Matrix4<f64>,
    /// `∫₀^{e/2} e^{As} ds` times `B_D`, times `G`, and times the load's `B_τ`.
    u_half: Matrix4x2<f64>,
    q_half: Matrix4x2<f64>,
    load_matrix_half: Matrix4x2<f64>,
    /// `∫₀^e e^{As} ds B_D`.
    u_full: Matrix4x2<f64>,
    /// ETDRK4's weights of `q` at the start, the two midpoints and the end:
    /// `e (φ₁ − 3φ₂ + 4φ₃) G`, `e (φ₂ − 2φ₃) G`, `e (4φ₃ − φ₂) G`, φ at `A e`.
    f1: Matrix4x2<f64>,
    f2: Matrix4x2<f64>,
    f3: Matrix4x2<f64>,
    /// The held load torque's parts over `e/2` and `e`.
    load_half: Vector4<f64>,
    load_full: Vector4<f64>,
}

/// `(h φ₁(Ah) G, h φ₂(Ah) G, h φ₃(Ah) G)` from one matrix exponential: with
/// `x' = A x + G c`, `c' = b/h`, `b' = a/h`, `a' = 0`, the state after `h` from
/// `[0, a, b, c]` is `h φ₃ G a + h φ₂ G b + h φ₁ G c`.
fn phi_weights(
    a: &Matrix4<f64>,
    g: &Matrix4x2<f64>,
    h: f64,
) -> Result<(Matrix4x2<f64>, Matrix4x2<f64>, Matrix4x2<f64>)> {
    let mut z = DMatrix::<f64>::zeros(10, 10);
    z.view_mut((0, 0), (4, 4)).copy_from_slice(a.as_slice());
    z.view_mut((0, 8), (4, 2)).copy_from_slice(g.as_slice());
    for i in 0..2 {
        z[(6 + i, 4 + i)] = 1.0 / h;
        z[(8 + i, 6 + i)] = 1.0 / h;
    }
    let (e, _) = zoh(&z, &DMatrix::zeros(10, 1), h)?;
    let block = |col: usize| Matrix4x2::from_fn(|r, c| e[(r, col + c)]);
    Ok((block(8), block(6), block(4)))
}

/// The sub-step operators of the coupled motor and chassis model.
#[derive(Debug, Clone)]
pub(crate) struct CoupledMotors {
    c: Matrix2x4<f64>,
    /// `m l_T`.
    ml: f64,
    /// One per distinct sub-step length.
    ops: Vec<Operators>,
    /// The sample's sub-steps in order, as indices into `ops`.
    schedule: Vec<usize>,
}

impl CoupledMotors {
    /// `lengths` gives the sample's sub-steps in order; no load torque.
    fn with_lengths(
        params: &RobotParams,
        model: &ContinuousModel,
        lengths: &[f64],
    ) -> Result<Self> {
        let a = DMatrix::from_column_slice(4, 4, model.a.as_slice());
        // inputs [u_L, u_R, F, τ, τ_L, τ_R], all held over the half sub-step
        let mut b = DMatrix::zeros(4, 6);
        b.view_mut((0, 0), (4, 2))
            .copy_from_slice(model.b.as_slice());
        b.view_mut((0, 2), (4, 2))
            .copy_from_slice(chassis_force_matrix(params).as_slice());
        b.view_mut((0, 4), (4, 2))
            .copy_from_slice(load_torque_matrix(model, params).as_slice());
        let g = chassis_force_matrix(params);
        let mut ops: Vec<Operators> = Vec::new();
        let mut schedule = Vec::with_capacity(lengths.len());
        for &h in lengths {
            let i = match ops.iter().position(|o| o.h == h) {
                Some(i) => i,
                None => {
                    // each sub-step is two ETDRK4 steps of h/2, which need h/4 and h/2
                    let (e, gh) = zoh(&a, &b, 0.25 * h)?;
                    let (e1, g1) = zoh(&a, &b, 0.5 * h)?;
                    let gh = gh.as_slice();
                    let (p1, p2, p3) = phi_weights(&model.a, &g, 0.5 * h)?;
                    ops.push(Operators {
                        h,
                        e_half: Matrix4::from_column_slice(e.as_slice()),
                        e_full: Matrix4::from_column_slice(e1.as_slice()),
                        u_half: Matrix4x2::from_column_slice(&gh[..8]),
                        q_half: Matrix4x2::from_column_slice(&gh[8..16]),
                        load_matrix_half: Matrix4x2::from_column_slice(&gh[16..24]),
                        u_full: Matrix4x2::from_column_slice(&g1.as_slice()[..8]),
                        f1: p1 - 3.0 * p2 + 4.0 * p3,
                        f2: p2 - 2.0 * p3,
                        f3: 4.0 * p3 - p2,
                        load_half: Vector4::zeros(),
                        load_full: Vector4::zeros(),
                    });
                    ops.len() - 1
                }
            };
            schedule.push(i);
        }
        Ok(Self {
            c: model.c,
            ml: params.m * params.lT,
            ops,
            schedule,
        })
    }

    /// `substeps` equal sub-steps per sample of `sample_time_s` (the plant's grid).
    pub fn new(
        params: &RobotParams,
        model: &ContinuousModel,
        sample_time_s: f64,
        substeps: usize,
    ) -> Result<Self> {
        let n = substeps.max(1);
        Self::with_lengths(params, model, &vec![sample_time_s / n as f64; n])
    }

    /// The controller's map: graded sub-steps from half the fastest time constant, growing by
    /// half up to [`MODEL_SUBSTEP_S`], no load torque.
    pub fn for_model(
        params: &RobotParams,
        model: &ContinuousModel,
        sample_time_s: f64,
    ) -> Result<Self> {
        let fastest = model
            .a
            .complex_eigenvalues()
            .iter()
            .map(|e| e.norm())
            .fold(0.0, f64::max)
            .max(1e-12);
        let h_max = MODEL_SUBSTEP_S.min(sample_time_s);
        let mut h = (0.5 / fastest).min(h_max);
        let mut lengths = Vec::new();
        let mut t = 0.0;
        while t < sample_time_s * (1.0 - 1e-12) {
            let step = if t + h >= sample_time_s * (1.0 - 1e-9) || t + 1.5 * h > sample_time_s {
                sample_time_s - t
            } else {
                h
            };
            lengths.push(step);
            t += step;
            h = (h * 1.5).min(h_max);
        }
        Self::with_lengths(params, model, &lengths)
    }

    /// A constant external torque `[τ_L, τ_R]` on the axles, held like the voltages.
    pub fn set_load_torque(&mut self, load_torque: [f64; 2]) {
        let t = Vector2::new(load_torque[0], load_torque[1]);
        for o in &mut self.ops {
            o.load_half = o.load_matrix_half * t;
            // over h: the half step's twice, e^{Ah/2} between
            o.load_full = o.e_half * o.load_half + o.load_half;
        }
    }

    /// The sample's sub-steps: `(operators, length)`.
    pub fn schedule(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.schedule.iter().map(|&i| (i, self.ops[i].h))
    }

    /// `C_D`.
    pub fn output(&self) -> &Matrix2x4<f64> {
        &self.c
    }

    /// `q(y) = m l_T [ω², −v ω]` at `y = [v, ω]`.
    fn q(&self, y: Vector2<f64>) -> Vector2<f64> {
        Vector2::new(self.ml * y[1] * y[1], -self.ml * y[0] * y[1])
    }

    /// `∂q/∂y`.
    fn dq(&self, y: Vector2<f64>) -> Matrix2<f64> {
        Matrix2::new(0.0, 2.0 * self.ml * y[1], -self.ml * y[1], -self.ml * y[0])
    }

    /// One ETDRK4 step of `o`'s length from `x` under `u`.
    fn etd(&self, o: &Operators, x: &Vector4<f64>, u: &Vector2<f64>) -> Vector4<f64> {
        let held = o.u_half * u + o.load_half;
        let qx = self.q(self.c * x);
        let lin = o.e_half * x + held;
        let sa = lin + o.q_half * qx;
        let qa = self.q(self.c * sa);
        let sb = lin + o.q_half * qa;
        let qb = self.q(self.c * sb);
        let sc = o.e_half * sa + held + o.q_half * (2.0 * qb - qx);
        let qc = self.q(self.c * sc);
        o.e_full * x + o.u_full * u + o.load_full + o.f1 * qx + 2.0 * o.f2 * (qa + qb) + o.f3 * qc
    }

    /// [`Self::etd`] and the derivatives at its end from `s` at its start.
    fn etd_with_jacobian(
        &self,
        o: &Operators,
        x: &Vector4<f64>,
        s: &SampleJacobian,
        u: &Vector2<f64>,
    ) -> (Vector4<f64>, SampleJacobian) {
        let input = |m: &Matrix4x2<f64>| {
            let mut d = SampleJacobian::zeros();
            d.fixed_view_mut::<4, 2>(0, 4).copy_from(m);
            d
        };
        // q and its derivative at a stage with state `v` and derivatives `dv`
        let q_at = |v: &Vector4<f64>, dv: &SampleJacobian| {
            let y = self.c * v;
            (self.q(y), self.dq(y) * (self.c * dv))
        };
        let held = o.u_half * u + o.load_half;
        let d_held = input(&o.u_half);
        let (qx, dqx) = q_at(x, s);
        let lin = o.e_half * x + held;
        let d_lin = o.e_half * s + d_held;
        let sa = lin + o.q_half * qx;
        let d_sa = d_lin + o.q_half * dqx;
        let (qa, dqa) = q_at(&sa, &d_sa);
        let sb = lin + o.q_half * qa;
        let d_sb = d_lin + o.q_half * dqa;
        let (qb, dqb) = q_at(&sb, &d_sb);
        let sc = o.e_half * sa + held + o.q_half * (2.0 * qb - qx);
        let d_sc = o.e_half * d_sa + d_held + o.q_half * (2.0 * dqb - dqx);
        let (qc, dqc) = q_at(&sc, &d_sc);
        let end = o.e_full * x
            + o.u_full * u
            + o.load_full
            + o.f1 * qx
            + 2.0 * o.f2 * (qa + qb)
            + o.f3 * qc;
        let d_end =
            o.e_full * s + input(&o.u_full) + o.f1 * dqx + 2.0 * o.f2 * (dqa + dqb) + o.f3 * dqc;
        (end, d_end)
    }

    /// Sub-step `j` of [`Self::schedule`] from `x` under `u`: `(x at h/2, x at h)`, by two
    /// ETDRK4 steps of `h/2`, so the kinematics' RK4 gets a fourth-order midpoint too.
    pub fn substep(
        &self,
        j: usize,
        x: &Vector4<f64>,
        u: &Vector2<f64>,
    ) -> (Vector4<f64>, Vector4<f64>) {
        let o = &self.ops[j];
        let mid = self.etd(o, x, u);
        (mid, self.etd(o, &mid, u))
    }

    /// [`Self::substep`] with its derivatives: `s` holds `∂x/∂[x_D(0), u]` at the start;
    /// returns the states and the derivatives at `h/2` and at `h`.
    pub fn substep_with_jacobian(
        &self,
        j: usize,
        x: &Vector4<f64>,
        s: &SampleJacobian,
        u: &Vector2<f64>,
    ) -> (Vector4<f64>, SampleJacobian, Vector4<f64>, SampleJacobian) {
        let o = &self.ops[j];
        let (mid, s_mid) = self.etd_with_jacobian(o, x, s, u);
        let (end, s_end) = self.etd_with_jacobian(o, &mid, &s_mid, u);
        (mid, s_mid, end, s_end)
    }

    /// `x_D` one sample after `x` under the held `u`.
    pub fn advance(&self, x: &Vector4<f64>, u: &Vector2<f64>) -> Vector4<f64> {
        let mut x = *x;
        for &j in &self.schedule {
            x = self.substep(j, &x, u).1;
        }
        x
    }

    /// [`Self::advance`] and `∂x_D(T)/∂[x_D(0), u]`.
    pub fn advance_with_jacobian(
        &self,
        x: &Vector4<f64>,
        u: &Vector2<f64>,
    ) -> (Vector4<f64>, SampleJacobian) {
        let mut x = *x;
        let mut s = SampleJacobian::zeros();
        s.fixed_view_mut::<4, 4>(0, 0).fill_with_identity();
        for &j in &self.schedule {
            let (_, _, end, s_end) = self.substep_with_jacobian(j, &x, &s, u);
            x = end;
            s = s_end;
        }
        (x, s)
    }
}
