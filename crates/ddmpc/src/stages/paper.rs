//! The paper's stage model, eq (20), with the velocity delay of eq (19).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::model::discretize::DiscreteModel;
use crate::reference::robot::Sample;

/// Eq (20) with `x̄ = [x̄_D, ū_K, x̄_K]`: `x̄_D⁺ = A_d x̄_D + B_d ū`, `ū_K⁺ = C_D x̄_D`,
/// `x̄_K⁺ = B_K(k) ū_K + A_K(k) x̄_K` (eq 19, forward Euler).
pub(crate) fn paper_stage(
    (a, b, _): (&mut [f64], &mut [f64], &mut [f64]),
    nx: usize,
    s: &Sample,
    disc: &DiscreteModel,
) {
    let t = disc.sample_time_s;
    let [_, _, alpha] = s.pose;
    let v = s.v;
    let (sn, c) = alpha.sin_cos();
    let mut set = |r: usize, col: usize, v: f64| a[col * nx + r] = v;
    for r in 0..4 {
        for col in 0..4 {
            set(r, col, disc.a_d[(r, col)]);
        }
    }
    for r in 0..2 {
        for col in 0..4 {
            set(4 + r, col, disc.c_d[(r, col)]);
        }
    }
    set(6, 4, c * t);
    set(7, 4, sn * t);
    set(8, 5, t);
    set(6, 6, 1.0);
    set(7, 7, 1.0);
    set(8, 8, 1.0);
    set(6, 8, -v * sn * t);
    set(7, 8, v * c * t);
    for r in 0..4 {
        for col in 0..2 {
            b[col * nx + r] = disc.b_d[(r, col)];
        }
    }
}
