//! The motors' response inside one sample, under the held input: what the current limits
//! between the samples bound (docs/model.md §7).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::DMatrix;

use crate::error::Result;
use crate::model::discretize::zoh;
use crate::model::dynamics::ContinuousModel;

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
