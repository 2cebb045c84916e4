//! Beyond the paper: the exactly discretised error model and currents bounded inside samples.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{DMatrix, Matrix4, Matrix4x2, SMatrix, Vector3};

use crate::config::ModelKind;
use crate::error::{Error, Result};
use crate::kernels::dot;
use crate::model::coupling::{CoupledMotors, SampleJacobian};
use crate::model::discretize::zoh;
use crate::model::dynamics::ContinuousModel;
use crate::reference::robot::Reference;
use crate::stages::ltv::LtvModel;

/// Panels of one sample for the quadrature: graded over the electrical transient, from
/// `h·|λ_max| = 0.5` growing by half each panel, up to `T/10` and to `0.5/|λ_min|`, so that every
/// mode still alive is resolved (four Gauss–Legendre nodes per panel are exact to degree 7).
fn graded_panels(continuous: &ContinuousModel, t_s: f64) -> Vec<(f64, f64)> {
    let mags: Vec<f64> = continuous
        .a
        .complex_eigenvalues()
        .iter()
        .map(|e| e.norm())
        .collect();
    let fastest = mags.iter().copied().fold(0.0, f64::max).max(1e-12);
    let slowest = mags
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .max(1e-12);
    let h_max = (t_s / 10.0).min(0.5 / slowest);
    let mut h = (0.5 / fastest).min(h_max);
    let mut panels = Vec::new();
    let mut t = 0.0;
    while t < t_s * (1.0 - 1e-12) {
        let step = h.min(t_s - t);
        panels.push((t, step));
        t += step;
        h = (h * 1.5).min(h_max);
    }
    panels
}

/// Gauss–Legendre nodes on `[−1, 1]` and their weights, four points.
const GAUSS_4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_85),
    (-0.339_981_043_584_856_26, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_26, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_85),
];

/// Beyond the paper: `x̄ = [x̄_D, x̄_K]` (7 states) with the continuous error dynamics along the
/// reference robot inside each sample,
/// `d/dt [x̄_D; x̄_K] = [[A_D, 0], [B_K(t) C_D, A_K(t)]] [x̄_D; x̄_K] + [B_D; 0] ū`,
/// discretised exactly: the motor block by the matrix exponential, the kinematic rows by
/// quadrature, since they are integrals of known functions. With `ξ = [x_D,r(k); u_D,r(k)]`,
/// the reference robot's speed is `v(τ) = r_v(τ)·ξ` and its heading `α(τ) = α_r(k) + r_α(τ)·ξ`,
/// where `r_v = c_v [e^{Aτ}, Γ(τ)]` and `r_α = ∫₀^τ c_ω [e^{As}, Γ(s)] ds` are the same for
/// every stage. The heading's sensitivity is `r_α` itself; the position's, written as
/// `w = z_x + i z_y`, obeys `dw/dτ = e^{iα} (r_v + i v r_α)`, so
/// `w(T) = w(0) + Σ_n ω_n e^{iα(τ_n)} (r_v(τ_n) + i v(τ_n) r_α(τ_n))` by Gauss–Legendre
/// quadrature on graded panels. The tables of `r_v`, `r_α` at the nodes are computed once; a
/// stage costs a rotation and a few multiply-adds per node, in blocks that vectorise. The
/// affine term is where the reference robot (from `pose_r(k)`, `x_D,r(k)` under `u_D,r(k)`)
/// lands minus `pose_r(k+1)`, so zero deviation is an equilibrium.
#[derive(Debug, Clone)]
pub(crate) struct ExactStages {
    disc_a: Matrix4<f64>,
    disc_b: Matrix4x2<f64>,
    /// The quadrature weight of each node.
    weights: Vec<f64>,
    /// `r_v(τ_n)` and `r_α(τ_n)`, entry by entry over the nodes: entry `j` of `r_v` at
    /// `j·n..(j+1)·n`, of `r_α` at `(6+j)·n..(7+j)·n` for `n` nodes.
    table: Vec<f64>,
    /// `r_α(T)`: the heading's sensitivity over the whole sample.
    r_a_end: [f64; 6],
    /// With `com_coupling`: the coupled sample map, whose derivatives replace the quadrature.
    coupled: Option<CoupledMotors>,
}

impl ExactStages {
    pub fn new(
        continuous: &ContinuousModel,
        disc_a: &Matrix4<f64>,
        disc_b: &Matrix4x2<f64>,
        sample_time_s: f64,
        coupled: Option<CoupledMotors>,
    ) -> Result<Self> {
        // Φ(τ) = e^{[[A, B], [0, 0]] τ} = [[e^{Aτ}, Γ(τ)], [0, I]] and Ψ(τ) = ∫₀^τ Φ at each node
        let mut aug = DMatrix::<f64>::zeros(6, 6);
        aug.view_mut((0, 0), (4, 4))
            .copy_from(&DMatrix::from_column_slice(4, 4, continuous.a.as_slice()));
        aug.view_mut((0, 4), (4, 2))
            .copy_from(&DMatrix::from_column_slice(4, 2, continuous.b.as_slice()));
        let eye = DMatrix::<f64>::identity(6, 6);
        let c = continuous.c;
        let row = |r: usize, m: &DMatrix<f64>| -> [f64; 6] {
            std::array::from_fn(|j| (0..4).map(|i| c[(r, i)] * m[(i, j)]).sum())
        };
        let mut nodes = Vec::new();
        for (t0, h) in graded_panels(continuous, sample_time_s) {
            for (x, w) in GAUSS_4 {
                let (phi, psi) = zoh(&aug, &eye, t0 + 0.5 * h * (1.0 + x))?;
                nodes.push((0.5 * h * w, row(0, &phi), row(1, &psi)));
            }
        }
        let r_a_end = row(1, &zoh(&aug, &eye, sample_time_s)?.1);
        Ok(Self {
            disc_a: *disc_a,
            disc_b: *disc_b,
            weights: nodes.iter().map(|n| n.0).collect(),
            table: (0..12)
                .flat_map(|j| {
                    nodes
                        .iter()
                        .map(move |n| if j < 6 { n.1[j] } else { n.2[j - 6] })
                })
                .collect(),
            r_a_end,
            coupled,
        })
    }

    /// An empty ring of `capacity` stages; the pattern is the motor block's and full kinematic
    /// rows.
    pub fn ring(&self, capacity: usize) -> LtvModel {
        let nx = 7;
        let mut m = LtvModel::zeros(ModelKind::Exact, nx, 4, capacity);
        let a = (0..nx * nx)
            .map(|i| {
                let (r, col) = (i % nx, i / nx);
                r >= 4 || (col < 4 && (self.coupled.is_some() || self.disc_a[(r, col)] != 0.0))
            })
            .collect();
        let b = (0..nx * 2)
            .map(|i| {
                let (r, col) = (i % nx, i / nx);
                r >= 4 || self.coupled.is_some() || self.disc_b[(r, col)] != 0.0
            })
            .collect();
        m.set_structure(a, b);
        m
    }

    /// Writes stage `k` into its slot from the reference at `k` and `k + 1`.
    pub fn stage(&self, model: &mut LtvModel, k: usize, reference: &Reference) -> Result<()> {
        if let Some(c) = &self.coupled {
            return coupled_stage(c, model, k, reference);
        }
        let (x_r, u_r) = (reference.x_d(k), reference.u_d(k));
        let xi = [x_r[0], x_r[1], x_r[2], x_r[3], u_r[0], u_r[1]];
        let p0 = reference.pose(k);
        // Σ ω e^{iα} r_v and Σ ω v e^{iα} r_α, real and imaginary parts, and Σ ω v e^{iα}.
        let (mut a_re, mut a_im, mut b_re, mut b_im) = ([0.0; 6], [0.0; 6], [0.0; 6], [0.0; 6]);
        let (mut sum_re, mut sum_im) = (0.0, 0.0);
        let (mut sa, mut ca) = p0[2].sin_cos();
        let mut turned = 0.0;
        const BLOCK: usize = 64;
        let n_nodes = self.weights.len();
        for start in (0..n_nodes).step_by(BLOCK) {
            let len = BLOCK.min(n_nodes - start);
            let range = start..start + len;
            let (mut v, mut al) = ([0.0; BLOCK], [0.0; BLOCK]);
            for j in 0..6 {
                axpy(
                    xi[j],
                    &self.table[j * n_nodes..][range.clone()],
                    &mut v[..len],
                );
                axpy(
                    xi[j],
                    &self.table[(6 + j) * n_nodes..][range.clone()],
                    &mut al[..len],
                );
            }
            let (mut er, mut ei, mut vr, mut vi) =
                ([0.0; BLOCK], [0.0; BLOCK], [0.0; BLOCK], [0.0; BLOCK]);
            for (i, w) in self.weights[range.clone()].iter().enumerate() {
                // e^{iα} advanced by the small turn since the last node (nodes are at most
                // T/10 apart): cheaper than a sine and a cosine per node
                let (sd, cd) = small_sin_cos(al[i] - turned);
                turned = al[i];
                (sa, ca) = (sa * cd + ca * sd, ca * cd - sa * sd);
                (er[i], ei[i]) = (w * ca, w * sa);
                (vr[i], vi[i]) = (er[i] * v[i], ei[i] * v[i]);
            }
            for j in 0..6 {
                a_re[j] += dot(&er[..len], &self.table[j * n_nodes..][range.clone()]);
                a_im[j] += dot(&ei[..len], &self.table[j * n_nodes..][range.clone()]);
                b_re[j] += dot(&vr[..len], &self.table[(6 + j) * n_nodes..][range.clone()]);
                b_im[j] += dot(&vi[..len], &self.table[(6 + j) * n_nodes..][range.clone()]);
            }
            sum_re += vr[..len].iter().sum::<f64>();
            sum_im += vi[..len].iter().sum::<f64>();
        }
        let r_end = &self.r_a_end;
        // z: ∂x̄_K(T)/∂[x̄_D0, x̄_K0, ū] (3×9); ξ's entry j is column j (x̄_D0) or j + 3 (ū).
        let mut z = SMatrix::<f64, 3, 9>::zeros();
        for j in 0..6 {
            let col = if j < 4 { j } else { j + 3 };
            z[(0, col)] = a_re[j] - b_im[j];
            z[(1, col)] = a_im[j] + b_re[j];
            z[(2, col)] = r_end[j];
        }
        z.fixed_view_mut::<3, 3>(0, 4).fill_with_identity();
        z[(0, 6)] = -sum_im;
        z[(1, 6)] = sum_re;
        let pose = Vector3::new(
            p0[0] + sum_re,
            p0[1] + sum_im,
            p0[2] + r_end.iter().zip(&xi).map(|(a, b)| a * b).sum::<f64>(),
        );
        let p1 = reference.pose(k + 1);
        let landing = [pose[0] - p1[0], pose[1] - p1[1], pose[2] - p1[2]];
        write_stage(
            model,
            k,
            (&self.disc_a, &self.disc_b),
            &z,
            [0.0; 4],
            landing,
        )
    }
}

/// Beyond the paper (`com_coupling`): stage `k` as the derivatives of the coupled sample map
/// along the reference robot, `x_D,r(k)` under `u_D,r(k)`, by the plant's own rule: the
/// motors' ETDRK4 steps and RK4 on the kinematics fed with their velocities at
/// each sub-step's start, middle and end, differentiated step by step. The affine term is
/// where the reference robot lands minus sample `k + 1`, as without the coupling.
fn coupled_stage(
    c: &CoupledMotors,
    model: &mut LtvModel,
    k: usize,
    reference: &Reference,
) -> Result<()> {
    // derivatives by [x̄_D0 (4), x̄_K0 (3), ū (2)]; the motors' own are by [x̄_D0, ū]
    type Row = SMatrix<f64, 1, 9>;
    let wide = |s: &SampleJacobian| -> SMatrix<f64, 2, 9> {
        let cs = c.output() * s;
        let mut out = SMatrix::<f64, 2, 9>::zeros();
        out.fixed_view_mut::<2, 4>(0, 0)
            .copy_from(&cs.fixed_view::<2, 4>(0, 0));
        out.fixed_view_mut::<2, 2>(0, 7)
            .copy_from(&cs.fixed_view::<2, 2>(0, 4));
        out
    };
    // f = [v cos α, v sin α, ω] and its derivative
    let f = |a: f64, y: &nalgebra::Vector2<f64>, da: &Row, dy: &SMatrix<f64, 2, 9>| {
        let (sa, ca) = a.sin_cos();
        let v = [y[0] * ca, y[0] * sa, y[1]];
        let dv = [
            dy.row(0) * ca - da * (y[0] * sa),
            dy.row(0) * sa + da * (y[0] * ca),
            dy.row(1).into_owned(),
        ];
        (v, dv)
    };
    let u = reference.u_d(k);
    let mut x = reference.x_d(k);
    let mut s = SampleJacobian::zeros();
    s.fixed_view_mut::<4, 4>(0, 0).fill_with_identity();
    let p0 = reference.pose(k);
    let mut pose = p0;
    let mut dpose = SMatrix::<f64, 3, 9>::zeros();
    dpose.fixed_view_mut::<3, 3>(0, 4).fill_with_identity();
    for (j, h) in c.schedule() {
        let (y0, dy0) = (c.output() * x, wide(&s));
        let (xm, sm, xe, se) = c.substep_with_jacobian(j, &x, &s, &u);
        let (ym, dym) = (c.output() * xm, wide(&sm));
        let (ye, dye) = (c.output() * xe, wide(&se));
        let (a0, da0) = (pose[2], dpose.row(2).into_owned());
        let (k1, d1) = f(a0, &y0, &da0, &dy0);
        let (k2, d2) = f(a0 + 0.5 * h * k1[2], &ym, &(da0 + d1[2] * (0.5 * h)), &dym);
        let (k3, d3) = f(a0 + 0.5 * h * k2[2], &ym, &(da0 + d2[2] * (0.5 * h)), &dym);
        let (k4, d4) = f(a0 + h * k3[2], &ye, &(da0 + d3[2] * h), &dye);
        for r in 0..3 {
            pose[r] += h / 6.0 * (k1[r] + 2.0 * k2[r] + 2.0 * k3[r] + k4[r]);
            let d = (d1[r] + (d2[r] + d3[r]) * 2.0 + d4[r]) * (h / 6.0);
            let mut row = dpose.row_mut(r);
            row += d;
        }
        (x, s) = (xe, se);
    }
    let (x1, p1) = (reference.x_d(k + 1), reference.pose(k + 1));
    let motor_a: Matrix4<f64> = s.fixed_view::<4, 4>(0, 0).into_owned();
    let motor_b: Matrix4x2<f64> = s.fixed_view::<4, 2>(0, 4).into_owned();
    write_stage(
        model,
        k,
        (&motor_a, &motor_b),
        &dpose,
        [x[0] - x1[0], x[1] - x1[1], x[2] - x1[2], x[3] - x1[3]],
        [pose[0] - p1[0], pose[1] - p1[1], pose[2] - p1[2]],
    )
}

/// Writes stage `k`'s slot: the motor block `(A, B)` (its rows do not depend on the pose),
/// the kinematic rows `kin = ∂x̄_K(T)/∂[x̄_D0, x̄_K0, ū]` (3×9) and the affine term
/// `[motor; landing]`; an error when an entry is not finite.
fn write_stage(
    model: &mut LtvModel,
    k: usize,
    (motor_a, motor_b): (&Matrix4<f64>, &Matrix4x2<f64>),
    kin: &SMatrix<f64, 3, 9>,
    motor: [f64; 4],
    landing: [f64; 3],
) -> Result<()> {
    const NX: usize = 7;
    let (am, bm, cm) = model.slot_mut(k);
    for col in 0..NX {
        for r in 0..4 {
            am[col * NX + r] = if col < 4 { motor_a[(r, col)] } else { 0.0 };
        }
        for r in 0..3 {
            am[col * NX + 4 + r] = kin[(r, col)];
        }
    }
    for col in 0..2 {
        for r in 0..4 {
            bm[col * NX + r] = motor_b[(r, col)];
        }
        for r in 0..3 {
            bm[col * NX + 4 + r] = kin[(r, 7 + col)];
        }
    }
    cm[..4].copy_from_slice(&motor);
    cm[4..].copy_from_slice(&landing);
    if cm
        .iter()
        .chain(am.iter())
        .chain(bm.iter())
        .any(|v| !v.is_finite())
    {
        return Err(Error::reference(format!(
            "exact model is not finite at stage {k}"
        )));
    }
    Ok(())
}

/// `y ← y + a x`.
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += a * x;
    }
}

/// `(sin δ, cos δ)`, by their series where `|δ| ≤ 0.1` (truncation below 1e-17).
fn small_sin_cos(d: f64) -> (f64, f64) {
    if d.abs() > 0.1 {
        return d.sin_cos();
    }
    let d2 = d * d;
    let s = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0 * (1.0 - d2 / 72.0))));
    let c = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0)));
    (s, c)
}

#[cfg(test)]
mod tests {
    use nalgebra::{SMatrix, SVector};

    use crate::config::{MpcConfig, MpcSettings};
    use crate::model::dynamics::dynamics_matrices;
    use crate::model::params::RobotParams;
    use crate::reference::trajectory::PaperSCurve;
    use crate::stages::window::precomputed;
    use crate::ModelKind;

    /// The reference robot and the sensitivities `∂[x̄_D, x̄_K](T)/∂[x̄_D0, x̄_K0, ū]` by plain
    /// RK4 of the full variational system on a uniform grid far finer than the motor's time
    /// constants — nothing shared with the quadrature but the continuous model.
    #[test]
    fn stages_match_a_fine_integration_of_the_variational_system() {
        let p = RobotParams::default();
        let cm = dynamics_matrices(&p).unwrap();
        for (t, steps) in [(0.1, 40_000), (0.01, 4_000), (0.5, 200_000)] {
            let cfg = MpcConfig::new(MpcSettings {
                T: t,
                model: ModelKind::Exact,
                ..Default::default()
            })
            .unwrap();
            let n = ((3.0 / t) as usize).max(8);
            let (r, m) = precomputed(&p, &cfg, &PaperSCurve, n).unwrap();
            // state: x_D,r (4), pose (3), Φ (7×9, column-major)
            type S = SVector<f64, 70>;
            let f = |s: &S, u: &[f64; 2]| -> S {
                let mut d = S::zeros();
                let x = s.fixed_rows::<4>(0);
                let xd = cm.a * x + cm.b * nalgebra::Vector2::new(u[0], u[1]);
                let vel = cm.c * x;
                let (sa, ca) = s[6].sin_cos();
                d.fixed_rows_mut::<4>(0).copy_from(&xd);
                d[4] = vel[0] * ca;
                d[5] = vel[0] * sa;
                d[6] = vel[1];
                let mut j = SMatrix::<f64, 7, 7>::zeros();
                j.fixed_view_mut::<4, 4>(0, 0).copy_from(&cm.a);
                for col in 0..4 {
                    j[(4, col)] = ca * cm.c[(0, col)];
                    j[(5, col)] = sa * cm.c[(0, col)];
                    j[(6, col)] = cm.c[(1, col)];
                }
                j[(4, 6)] = -vel[0] * sa;
                j[(5, 6)] = vel[0] * ca;
                let phi = SMatrix::<f64, 7, 9>::from_column_slice(&s.as_slice()[7..]);
                let mut dphi = j * phi;
                for col in 0..2 {
                    for row in 0..4 {
                        dphi[(row, 7 + col)] += cm.b[(row, col)];
                    }
                }
                d.rows_mut(7, 63).copy_from_slice(dphi.as_slice());
                d
            };
            for k in [0, n / 3, n - 2] {
                let (xd, ud, pose) = (r.x_d(k), r.u_d(k), r.pose(k));
                let u = [ud[0], ud[1]];
                let mut s = S::zeros();
                s.fixed_rows_mut::<4>(0).copy_from(&xd);
                s[4] = pose[0];
                s[5] = pose[1];
                s[6] = pose[2];
                for i in 0..7 {
                    s[7 + i * 7 + i] = 1.0;
                }
                let h = t / steps as f64;
                for _ in 0..steps {
                    let k1 = f(&s, &u);
                    let k2 = f(&(s + 0.5 * h * k1), &u);
                    let k3 = f(&(s + 0.5 * h * k2), &u);
                    let k4 = f(&(s + h * k3), &u);
                    s += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
                }
                let p1 = r.pose(k + 1);
                let want_c = [0.0, 0.0, 0.0, 0.0, s[4] - p1[0], s[5] - p1[1], s[6] - p1[2]];
                let got = m.a(k).iter().chain(m.b(k)).chain(m.c(k));
                let want = s.as_slice()[7..].iter().chain(&want_c);
                for (i, (g, w)) in got.zip(want).enumerate() {
                    assert!(
                        (g - w).abs() <= 5e-12 * (1.0 + w.abs()),
                        "T = {t}, k = {k}, entry {i}: quadrature {g:e}, fine RK4 {w:e}"
                    );
                }
            }
        }
    }
}
