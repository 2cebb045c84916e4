//! Beyond the paper: the exactly discretised error model and currents bounded inside samples.

use nalgebra::{DMatrix, Matrix4, Matrix4x2, SMatrix, Vector3};

use crate::config::ModelKind;
use crate::error::{Error, Result};
use crate::model::discretize::zoh;
use crate::model::dynamics::ContinuousModel;
use crate::model::stage::LtvModel;
use crate::reference::robot::Reference;

/// Instants inside a sample where the current is bounded: geometric over the electrical
/// transient, from half the fastest time constant to ten of the slower electrical one.
pub(crate) fn intra_sample_instants(
    continuous: &ContinuousModel,
    sample_time_s: f64,
    count: usize,
) -> Vec<f64> {
    let mut mags: Vec<f64> = continuous
        .a
        .complex_eigenvalues()
        .iter()
        .map(|e| e.norm())
        .collect();
    mags.sort_by(|a, b| b.total_cmp(a));
    let lo = (0.5 / mags[0].max(1e-12)).min(sample_time_s * 0.5);
    let hi = (10.0 / mags[1].max(1e-12)).min(sample_time_s).max(lo);
    if count == 1 {
        return vec![lo];
    }
    (0..count)
        .map(|m| lo * (hi / lo).powf(m as f64 / (count - 1) as f64))
        .collect()
}

/// Rows of `e^{A_D τ}` and of `Γ(τ)` for the two currents.
pub(crate) type CurrentResponse = ([[f64; 4]; 2], [[f64; 2]; 2]);

/// The currents' response at the instants inside a sample: for each instant `τ`, the current
/// rows `E` (2×4) of `e^{A_D τ}` and `Γ` (2×2) of `∫₀^τ e^{A_D s} ds B_D`, so that
/// `i(t_k + τ) = E x_D(t_k) + Γ u(k)` under the held input.
pub(crate) fn intra_sample_response(
    continuous: &ContinuousModel,
    sample_time_s: f64,
    count: usize,
) -> Result<Vec<CurrentResponse>> {
    let a = DMatrix::from_column_slice(4, 4, continuous.a.as_slice());
    let b = DMatrix::from_column_slice(4, 2, continuous.b.as_slice());
    intra_sample_instants(continuous, sample_time_s, count)
        .into_iter()
        .map(|tau| {
            let (e, g) = zoh(&a, &b, tau)?;
            let e_rows = [0, 1].map(|i| [0, 1, 2, 3].map(|c| e[(i, c)]));
            let g_rows = [0, 1].map(|i| [0, 1].map(|c| g[(i, c)]));
            Ok((e_rows, g_rows))
        })
        .collect()
}

/// Sub-steps of one sample for the variational integration: graded, fine over the electrical
/// transient (`h·|λ_max| ≤ 0.05`) and growing by 15 % up to `T/50`.
fn graded_substeps(continuous: &ContinuousModel, t_s: f64) -> Vec<f64> {
    let lam = continuous
        .a
        .complex_eigenvalues()
        .iter()
        .map(|e| e.norm())
        .fold(0.0, f64::max);
    let h_max = t_s / 50.0;
    let mut h = (0.05 / lam.max(1e-12)).min(h_max);
    let mut steps = Vec::new();
    let mut t = 0.0;
    while t < t_s * (1.0 - 1e-12) {
        let step = h.min(t_s - t);
        steps.push(step);
        t += step;
        h = (h * 1.15).min(h_max);
    }
    steps
}

/// One sub-step of the grid: its length, the motor response over half of it, and the
/// sensitivities `S_D` at its start, middle and end with their velocity rows `C_D S_D` — the
/// same for every stage, so they are computed once.
#[derive(Debug, Clone)]
struct SubStep {
    h: f64,
    e: Matrix4<f64>,
    g: Matrix4x2<f64>,
    cs: [SMatrix<f64, 2, 9>; 3],
}

/// Beyond the paper: `x̄ = [x̄_D, x̄_K]` (7 states) with the continuous error dynamics along the
/// reference robot inside each sample,
/// `d/dt [x̄_D; x̄_K] = [[A_D, 0], [B_K(t) C_D, A_K(t)]] [x̄_D; x̄_K] + [B_D; 0] ū`,
/// discretised exactly: the motor block by the matrix exponential, the kinematic rows by RK4 of
/// the variational equations on graded sub-steps driven by the exact motor response. The affine
/// term is where the reference robot (from `pose_r(k)`, `x_D,r(k)` under `u_D,r(k)`) lands minus
/// `pose_r(k+1)`, so zero deviation is an equilibrium.
#[derive(Debug, Clone)]
pub(crate) struct ExactStages {
    c: nalgebra::Matrix2x4<f64>,
    disc_a: Matrix4<f64>,
    disc_b: Matrix4x2<f64>,
    grid: Vec<SubStep>,
}

impl ExactStages {
    pub fn new(
        continuous: &ContinuousModel,
        disc_a: &Matrix4<f64>,
        disc_b: &Matrix4x2<f64>,
        sample_time_s: f64,
    ) -> Result<Self> {
        let a = DMatrix::from_column_slice(4, 4, continuous.a.as_slice());
        let b = DMatrix::from_column_slice(4, 2, continuous.b.as_slice());
        let c = continuous.c;
        // S_D: ∂x̄_D(τ)/∂[x̄_D0, x̄_K0, ū] (4×9)
        let mut s_d = SMatrix::<f64, 4, 9>::zeros();
        s_d.fixed_view_mut::<4, 4>(0, 0).fill_with_identity();
        let mut grid = Vec::new();
        for h in graded_substeps(continuous, sample_time_s) {
            let (e, g) = zoh(&a, &b, 0.5 * h)?;
            let e = Matrix4::from_column_slice(e.as_slice());
            let g = Matrix4x2::from_column_slice(g.as_slice());
            let advance = |s: &SMatrix<f64, 4, 9>| {
                let mut n = e * s;
                let gi = n.fixed_view::<4, 2>(0, 7) + g;
                n.fixed_view_mut::<4, 2>(0, 7).copy_from(&gi);
                n
            };
            let s_mid = advance(&s_d);
            let s_end = advance(&s_mid);
            grid.push(SubStep {
                h,
                e,
                g,
                cs: [c * s_d, c * s_mid, c * s_end],
            });
            s_d = s_end;
        }
        Ok(Self {
            c,
            disc_a: *disc_a,
            disc_b: *disc_b,
            grid,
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
                r >= 4 || (col < 4 && self.disc_a[(r, col)] != 0.0)
            })
            .collect();
        let b = (0..nx * 2)
            .map(|i| {
                let (r, col) = (i % nx, i / nx);
                r >= 4 || self.disc_b[(r, col)] != 0.0
            })
            .collect();
        m.set_structure(a, b);
        m
    }

    /// Writes stage `k` into its slot from the reference at `k` and `k + 1`.
    pub fn stage(&self, model: &mut LtvModel, k: usize, reference: &Reference) -> Result<()> {
        let (nx, nu) = (7, 2);
        let c = self.c;
        let u_r = reference.u_d(k);
        let mut x_r = reference.x_d(k);
        let p0 = reference.pose(k);
        let mut pose = Vector3::new(p0[0], p0[1], p0[2]);
        // Z: ∂x̄_K(τ)/∂[x̄_D0, x̄_K0, ū] (3×9)
        let mut z = SMatrix::<f64, 3, 9>::zeros();
        z.fixed_view_mut::<3, 3>(0, 4).fill_with_identity();
        for st in &self.grid {
            let (h, e, g) = (st.h, &st.e, &st.g);
            let x_mid = e * x_r + g * u_r;
            let x_end = e * x_mid + g * u_r;
            let vel = [c * x_r, c * x_mid, c * x_end];
            // d/dτ [pose; Z] with the kinematics linearised at the reference robot's own pose.
            let f = |q: &Vector3<f64>, zz: &SMatrix<f64, 3, 9>, i: usize| {
                let (v, w) = (vel[i][0], vel[i][1]);
                let (sa, ca) = q[2].sin_cos();
                let dq = Vector3::new(v * ca, v * sa, w);
                let cs = &st.cs[i];
                let mut dz = SMatrix::<f64, 3, 9>::zeros();
                for col in 0..9 {
                    let al = zz[(2, col)];
                    dz[(0, col)] = ca * cs[(0, col)] - v * sa * al;
                    dz[(1, col)] = sa * cs[(0, col)] + v * ca * al;
                    dz[(2, col)] = cs[(1, col)];
                }
                (dq, dz)
            };
            let (q1, z1) = f(&pose, &z, 0);
            let (q2, z2) = f(&(pose + 0.5 * h * q1), &(z + 0.5 * h * z1), 1);
            let (q3, z3) = f(&(pose + 0.5 * h * q2), &(z + 0.5 * h * z2), 1);
            let (q4, z4) = f(&(pose + h * q3), &(z + h * z3), 2);
            pose += h / 6.0 * (q1 + 2.0 * q2 + 2.0 * q3 + q4);
            z += h / 6.0 * (z1 + 2.0 * z2 + 2.0 * z3 + z4);
            x_r = x_end;
        }
        let p1 = reference.pose(k + 1);
        let (am, bm, cm) = model.slot_mut(k);
        for col in 0..nx {
            for r in 0..4 {
                am[col * nx + r] = if col < 4 { self.disc_a[(r, col)] } else { 0.0 };
            }
            for r in 0..3 {
                am[col * nx + 4 + r] = z[(r, col)];
            }
        }
        for col in 0..nu {
            for r in 0..4 {
                bm[col * nx + r] = self.disc_b[(r, col)];
            }
            for r in 0..3 {
                bm[col * nx + 4 + r] = z[(r, 7 + col)];
            }
        }
        cm[4] = pose[0] - p1[0];
        cm[5] = pose[1] - p1[1];
        cm[6] = pose[2] - p1[2];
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
}
