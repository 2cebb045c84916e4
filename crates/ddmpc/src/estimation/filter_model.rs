//! The stage model the filter runs on. For the exact model it is the prediction's own stage.
//! For the paper model it is the paper's stage without its one-step velocity delay in the
//! pose rows.
//!
//! # Why the paper model is not filtered as it predicts
//! Eq (20) moves the pose by the delayed velocity `ū_K(k) = C_D x̄_D(k − 1)` under forward
//! Euler, eq (19). The plant moves it by the velocity over the sample itself. So after every
//! change of speed or turn rate the paper model's one-step pose prediction is off by about
//! `T·(v(k) − v(k − 1))`, a sample and a half late. A filter on eq (20) cannot tell that
//! error from a kinematic disturbance. The yaw-rate disturbance takes it, since it moves the
//! heading at once: the estimate becomes roughly the last change of the turn rate. The MPC
//! then cancels that "disturbance" with a turn of its own, which the plant makes at once and
//! the model a sample late. The loop has a gain above one: on the nominal circle the robot
//! leaves the path by metres with the inputs at both bounds.
//!
//! The filter therefore moves the pose by the chassis velocity averaged over the sample
//! (trapezoidal in the velocity, from the stage's own blocks):
//! `x̄_K⁺ = A_K x̄_K + ½ B_K C_D ((I + A_Dd) x̄_D + B_Dd ū)`. The delay state stays as
//! bookkeeping, `ū_K⁺ = C_D x̄_D`, and is what the MPC's eq (20) starts from. Along a steady
//! motion both stages move the pose alike, so a constant disturbance estimated here is the
//! one the prediction needs (the rank condition is checked on this stage).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::config::ModelKind;
use crate::stages::ltv::{LtvModel, NU};

/// Buffers for the filter's `A(k)` and `B(k)` when they differ from the model's.
#[derive(Debug, Clone)]
pub(crate) struct FilterModel {
    a: Vec<f64>,
    b: Vec<f64>,
}

impl FilterModel {
    pub fn new(model: &LtvModel) -> Self {
        let (nx, own) = (model.nx, model.kind == ModelKind::Exact);
        Self {
            a: if own { Vec::new() } else { vec![0.0; nx * nx] },
            b: if own { Vec::new() } else { vec![0.0; nx * NU] },
        }
    }

    /// Makes stage `k` the one [`Self::stage`] returns.
    pub fn load(&mut self, model: &LtvModel, k: usize) {
        if model.kind == ModelKind::Paper {
            delay_free(model.a(k), model.b(k), model.nx, &mut self.a, &mut self.b);
        }
    }

    /// `(A, B)` of the filter at the stage `k` last loaded, column-major.
    pub fn stage<'a>(&'a self, model: &'a LtvModel, k: usize) -> (&'a [f64], &'a [f64]) {
        match model.kind {
            ModelKind::Exact => (model.a(k), model.b(k)),
            ModelKind::Paper => (&self.a, &self.b),
        }
    }
}

/// The paper stage `(a, b)` (eq 20, `x̄ = [x̄_D, ū_K, x̄_K]`) with its pose rows driven by the
/// trapezoidal chassis velocity over the sample instead of the delayed one (module docs).
pub(crate) fn delay_free(a: &[f64], b: &[f64], nx: usize, a_out: &mut [f64], b_out: &mut [f64]) {
    a_out.copy_from_slice(a);
    b_out.copy_from_slice(b);
    let at = |r: usize, c: usize| a[c * nx + r];
    // B_K C_D / 2 (3 × 4): the pose rows' delay columns times the delay rows
    let mut kc = [[0.0; 4]; 3];
    for (r, row) in kc.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = 0.5 * (at(6 + r, 4) * at(4, c) + at(6 + r, 5) * at(5, c));
        }
    }
    for (r, row) in kc.iter().enumerate() {
        a_out[4 * nx + 6 + r] = 0.0;
        a_out[5 * nx + 6 + r] = 0.0;
        // ½ B_K C_D (I + A_Dd)
        for c in 0..4 {
            let mut s = row[c];
            for (j, &kj) in row.iter().enumerate() {
                s += kj * at(j, c);
            }
            a_out[c * nx + 6 + r] = s;
        }
        // ½ B_K C_D B_Dd
        for u in 0..NU {
            b_out[u * nx + 6 + r] = (0..4).map(|j| row[j] * b[u * nx + j]).sum();
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, SMatrix};

    use super::*;

    #[test]
    fn the_delay_free_stage_moves_the_pose_by_the_mean_velocity_over_the_sample() {
        // independent: build the blocks by hand and form ½ B_K C_D [(I + A_d), B_d] densely
        let mut seed = 7u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let nx = 9;
        let (ad, bd) = (
            SMatrix::<f64, 4, 4>::from_fn(|_, _| next()),
            SMatrix::<f64, 4, 2>::from_fn(|_, _| next()),
        );
        let cd = SMatrix::<f64, 2, 4>::from_fn(|_, _| next());
        let bk = SMatrix::<f64, 3, 2>::from_fn(|_, _| next());
        let ak = SMatrix::<f64, 3, 3>::from_fn(|_, _| next());
        let mut a = DMatrix::zeros(nx, nx);
        a.view_mut((0, 0), (4, 4)).copy_from(&ad);
        a.view_mut((4, 0), (2, 4)).copy_from(&cd);
        a.view_mut((6, 4), (3, 2)).copy_from(&bk);
        a.view_mut((6, 6), (3, 3)).copy_from(&ak);
        let mut b = DMatrix::zeros(nx, 2);
        b.view_mut((0, 0), (4, 2)).copy_from(&bd);
        let (mut a_out, mut b_out) = (vec![0.0; nx * nx], vec![0.0; nx * 2]);
        delay_free(a.as_slice(), b.as_slice(), nx, &mut a_out, &mut b_out);
        let (a_out, b_out) = (
            DMatrix::from_column_slice(nx, nx, &a_out),
            DMatrix::from_column_slice(nx, 2, &b_out),
        );
        let half = bk * cd * 0.5;
        let pose_x = half * (SMatrix::<f64, 4, 4>::identity() + ad);
        let pose_u = half * bd;
        for r in 0..nx {
            for c in 0..nx {
                let want = match (r, c) {
                    (6..=8, 0..=3) => pose_x[(r - 6, c)],
                    (6..=8, 4..=5) => 0.0,
                    _ => a[(r, c)],
                };
                assert!((a_out[(r, c)] - want).abs() < 1e-15, "A[{r}, {c}]");
            }
            for c in 0..2 {
                let want = if r >= 6 {
                    pose_u[(r - 6, c)]
                } else {
                    b[(r, c)]
                };
                assert!((b_out[(r, c)] - want).abs() < 1e-15, "B[{r}, {c}]");
            }
        }
    }

    /// The cause (module docs): after a change of wheel speeds the paper's stage (eq 20) moves
    /// the pose by nothing until a sample later, the plant at once. The exact discretisation
    /// (matrix exponential of the continuous model) is the independent reference.
    #[test]
    fn after_a_speed_change_the_filter_moves_the_pose_as_the_plant_and_eq_20_does_not() {
        use crate::{Circle, Controller, ModelKind, MpcConfig, MpcSettings, RobotParams};
        let circle = Circle {
            radius_m: 1.0,
            angular_rate_rad_s: 0.5,
            center: [0.0, 0.0],
            phase_rad: 0.3,
            duration_s: 10.0,
        };
        let ctrl = |model| {
            let cfg = MpcConfig::new(MpcSettings {
                model,
                ..Default::default()
            })
            .unwrap();
            Controller::new(RobotParams::default(), cfg, &circle).unwrap()
        };
        let (paper, exact) = (ctrl(ModelKind::Paper), ctrl(ModelKind::Exact));
        let (pm, em) = (paper.model(), exact.model());
        let k = 2;
        // wheel speeds up by 1 and 0.5 rad/s, the delayed velocity still the reference's
        let dx = [0.0, 0.0, 1.0, 0.5];
        let pose = |a: &[f64], nx: usize, po: usize| -> [f64; 3] {
            core::array::from_fn(|r| (0..4).map(|c| a[c * nx + po + r] * dx[c]).sum())
        };
        let want = pose(em.a(k), em.nx, em.pose_offset);
        let mut filter = FilterModel::new(pm);
        filter.load(pm, k);
        let got = pose(filter.stage(pm, k).0, pm.nx, pm.pose_offset);
        let eq20 = pose(pm.a(k), pm.nx, pm.pose_offset);
        let dist = |p: [f64; 3]| -> f64 {
            p.iter()
                .zip(&want)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let norm = want.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(norm > 1e-3, "the plant moves: {want:?}");
        assert!(dist(got) < 0.05 * norm, "filter {got:?}, plant {want:?}");
        assert!(dist(eq20) > 0.95 * norm, "eq (20) {eq20:?}, plant {want:?}");
    }
}
