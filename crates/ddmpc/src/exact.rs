//! Beyond the paper: the exactly discretised error model and currents bounded inside samples.

use nalgebra::DMatrix;

use crate::config::MpcConfig;
use crate::discretize::zoh;
use crate::dynamics::ContinuousModel;
use crate::error::{Error, Result};
use crate::ltv::LtvModel;
use crate::qp::SoftFamily;
use crate::reference::Reference;
use crate::trajectory::Trajectory;

/// Instants inside a sample where the current is bounded: geometric over the electrical
/// transient, from half the fastest time constant to ten of the slower electrical one.
pub fn intra_sample_instants(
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

/// Currents at `t_k + τ`: `x_D(t_k + τ) = e^{A_D τ} x_D(t_k) + Γ(τ) u(k)` for the intra-sample
/// instants, as soft rows over stages `0..N−1`.
pub fn intra_sample_current_family(
    config: &MpcConfig,
    model: &LtvModel,
    reference: &Reference,
    continuous: &ContinuousModel,
    i_max: f64,
) -> Result<SoftFamily> {
    let np = model.np();
    let nx = model.nx;
    let taus = intra_sample_instants(continuous, config.sample_time_s, config.intra_sample_points);
    let a = DMatrix::from_column_slice(4, 4, continuous.a.as_slice());
    let b = DMatrix::from_column_slice(4, 2, continuous.b.as_slice());
    let n_rows = 2 * taus.len();
    let mut coeffs = vec![0.0; n_rows * np];
    let mut du_coeffs = vec![[0.0; 2]; n_rows];
    let n_ref = reference.len();
    let mut offsets = vec![0.0; n_ref * n_rows];
    for (m, &tau) in taus.iter().enumerate() {
        let (e, g) = zoh(&a, &b, tau)?;
        for i in 0..2 {
            let row = 2 * m + i;
            for c in 0..4 {
                coeffs[row * np + c] = e[(i, c)];
            }
            for c in 0..2 {
                coeffs[row * np + nx + c] = g[(i, c)];
                du_coeffs[row][c] = g[(i, c)];
            }
            for k in 0..n_ref {
                let u = reference.u_d[k.min(n_ref - 2)];
                let x = reference.x_d[k];
                let mut v = 0.0;
                for c in 0..4 {
                    v += e[(i, c)] * x[c];
                }
                v += g[(i, 0)] * u[0] + g[(i, 1)] * u[1];
                offsets[k * n_rows + row] = v;
            }
        }
    }
    Ok(SoftFamily {
        name: "current_between_samples",
        n_rows,
        coeffs,
        du_coeffs,
        offsets,
        lower: vec![-i_max; n_rows],
        upper: vec![i_max; n_rows],
        first_stage: 0,
        last_stage: config.horizon - 1,
    })
}

/// The 7-state exact model (filled in by the exact-model work).
pub fn exact_model(
    _traj: &dyn Trajectory,
    _reference: &Reference,
    _continuous: &ContinuousModel,
) -> Result<LtvModel> {
    Err(Error::invalid(
        "model",
        "exact",
        "not available in this build",
    ))
}
